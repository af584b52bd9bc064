"""arm_sim_node: a simulated UR5 with an IMU and a range sensor on the flange.

Executes trajectory_msgs/JointTrajectory messages from
``/scaled_joint_trajectory_controller/joint_trajectory`` (:data:`.topics.JOINT_TRAJECTORY`) as the UR
driver does (a new trajectory
replaces the current one from its ``header.stamp``, 0 = now; quintic interpolation through
positions, velocities and accelerations), at the driver's ``rate_hz`` (125 Hz), and publishes:

* ``/joint_states`` (sensor_msgs/JointState: positions and velocities of the six UR joints);
* ``/imu`` (sensor_msgs/Imu in ``imu_frame``): the executed motion's specific force and body rate
  with random-walk biases and white noise (``core.estimation.imu.simulate_imu``);
* ``/ranges`` (sensor_msgs/Range, ``frame_id = landmark_<id>``, as ``estimator_node`` consumes them)
  to the scenario's landmarks at ``range_rate_hz``;
* ``/arm_sim/ground_truth`` (nav_msgs/Odometry): the true IMU pose, and ``/arm_sim/true_biases``
  (sensor_msgs/Imu, ROVIO's bias convention, zero covariances): the true biases, for plots;
* ``/clock`` (rosgraph_msgs/Clock) when ``publish_clock`` is set: the node then owns simulated time.

Stepping: ``timer`` advances time by ``1/rate_hz`` every ``1/(rate_hz·real_time_factor)`` wall
seconds (with ``publish_clock``; otherwise it follows the node clock); ``external`` leaves it to the
caller of :meth:`ArmSimNode.advance` (the demo steps the simulation deterministically).

A trajectory that is not for the six UR joints, starts more than ``max_start_offset`` from the
current joints or is malformed is refused with a warning (throttled per cause,
:class:`~imu_ipp_ros.ros.callback_guard.CallbackGuard`); the current motion goes on.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, Range
from trajectory_msgs.msg import JointTrajectory

from ..core.arm.config import JOINT_NAMES, load_arm_settings
from ..core.arm.flange_sim import FlangeSimulator, SimStep
from ..core.arm.joint_motion import JointMotion
from ..core.arm.ur5 import UR5
from ..core.config import check_fields, config_path, param_field
from ..core.errors import ConfigError, InputError
from ..core.planning.scenario import load_scenario
from . import msgs, topics
from .callback_guard import CallbackGuard
from .diagnostics import OK, DiagnosticsPublisher, Status
from .node_main import run_node
from .package_node import PackageNode
from .params import declare_config

__all__ = ["ArmSimConfig", "ArmSimNode", "main"]


@dataclass(frozen=True)
class ArmSimConfig:
    """Parameters of arm_sim_node (``config/arm_sim.yaml``)."""

    rate_hz: float = param_field(
        125.0, "Driver rate: joint states and execution [Hz]", low=1.0, high=2000.0
    )
    range_rate_hz: float = param_field(20.0, "Range measurement rate [Hz]", low=0.1, high=1000.0)
    stepping: str = param_field("timer", "Who advances time", choices=("timer", "external"))
    publish_clock: bool = param_field(False, "Own simulated time and publish /clock")
    real_time_factor: float = param_field(
        1.0, "Simulated seconds per wall second with publish_clock [-]", low=1e-3, high=1000.0
    )
    start_time: float = param_field(
        0.0, "Simulated start time with publish_clock [s]", low=0.0, high=1e9
    )
    scenario_file: str = param_field(
        "", "Scenario YAML: landmarks, IMU noise, extrinsics (empty: default)"
    )
    arm_file: str = param_field("", "Arm YAML (empty: config/arm.yaml)")
    initial_q: tuple[float, ...] = param_field(
        (), "Initial joint angles [rad] (empty: the arm's home)"
    )
    accel_bias: tuple[float, ...] = param_field(
        (0.05, -0.08, 0.06), "True initial accelerometer bias [m/s^2]"
    )
    gyro_bias: tuple[float, ...] = param_field(
        (0.004, -0.003, 0.005), "True initial gyroscope bias [rad/s]"
    )
    max_start_offset: float = param_field(
        0.1,
        "Reject a trajectory starting farther than this from the current joints [rad]",
        low=1e-6,
        high=10.0,
    )
    world_frame: str = param_field("base_link", "Frame of the ground truth")
    imu_frame: str = param_field("imu", "frame_id of /imu")
    seed: int = param_field(0, "Seed of the sensor noise", low=0, high=2**31 - 1)

    def __post_init__(self) -> None:
        check_fields(self)
        for name, n in (("initial_q", 6), ("accel_bias", 3), ("gyro_bias", 3)):
            value = getattr(self, name)
            if len(value) not in ((0, n) if name == "initial_q" else (n,)):
                raise ConfigError(f"parameter '{name}' = {list(value)} must have {n} values")


class ArmSimNode(PackageNode):
    """The simulated arm (module docstring); ``trajectories`` counts the executed trajectories."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("arm_sim_node", **kwargs)
        cfg = self.config = declare_config(self, ArmSimConfig)
        scenario = load_scenario(cfg.scenario_file or None)
        arm_settings = load_arm_settings(cfg.arm_file or config_path("arm.yaml"))
        self.arm = UR5.from_config(arm_settings.arm)
        q0 = np.asarray(cfg.initial_q) if cfg.initial_q else self.arm.home
        t0 = cfg.start_time if cfg.publish_clock else self.get_clock().now().nanoseconds * 1e-9
        self.sim = FlangeSimulator(
            self.arm,
            scenario.imu,
            scenario.sensors()[0],
            scenario.extrinsics,
            np.random.default_rng(cfg.seed),
            q0,
            t0=t0,
            accel_bias0=cfg.accel_bias,
            gyro_bias0=cfg.gyro_bias,
            range_rate_hz=cfg.range_rate_hz,
            joint_rate_hz=cfg.rate_hz,
        )
        self.trajectories = 0
        self.last_counts: dict[str, int] = {}  # messages per topic of the last step
        self.guard = CallbackGuard(self.get_logger())
        self.warnings = self.guard.warnings
        noise = scenario.imu
        self._accel_cov = np.eye(3) * noise.accel_noise_std**2
        self._gyro_cov = np.eye(3) * noise.gyro_noise_std**2
        self.pub_joints = self.create_publisher(JointState, topics.JOINT_STATES, 10)
        self.pub_imu = self.create_publisher(Imu, topics.IMU, 400)
        self.pub_range = self.create_publisher(Range, topics.RANGES, 400)
        self.pub_truth = self.create_publisher(Odometry, topics.GROUND_TRUTH, 10)
        self.pub_bias = self.create_publisher(Imu, topics.TRUE_BIASES, 10)
        self.pub_clock = (
            self.create_publisher(ClockMsg, topics.CLOCK, 10) if cfg.publish_clock else None
        )
        self.create_subscription(
            JointTrajectory,
            topics.JOINT_TRAJECTORY,
            partial(self.guard.call, "trajectory", self._execute),
            10,
        )
        self.diagnostics = DiagnosticsPublisher(self, "simulation", self.status)
        if cfg.stepping == "timer":
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            period = 1.0 / (cfg.rate_hz * (cfg.real_time_factor if cfg.publish_clock else 1.0))
            self.create_timer(period, self._on_timer, clock=steady if cfg.publish_clock else None)

    @property
    def t(self) -> float:
        """Simulated time [s]."""
        return self.sim.t

    def status(self) -> Status:
        """Simulated time, trajectories executed and refused (``/diagnostics``)."""
        values = {
            "simulated time [s]": f"{self.sim.t:.3f}",
            "trajectories executed": str(self.trajectories),
            "trajectories refused": str(self.guard.rejected.get("trajectory", 0)),
        }
        if self.warnings:
            values["last warning"] = self.warnings[-1]
        return Status(OK, f"simulating ({self.config.stepping} stepping)", values)

    def _execute(self, msg: JointTrajectory) -> None:
        """Replace the executing motion from the trajectory's stamp (0 = now), as the driver does;
        a trajectory that is not for the six UR joints or starts away from the arm is refused."""
        traj = msgs.joint_trajectory_from_msg(msg)
        names = list(traj.names)
        if sorted(names) != sorted(JOINT_NAMES):
            raise InputError(f"joint_names {names} are not the six UR joints {list(JOINT_NAMES)}")
        order = [names.index(n) for n in JOINT_NAMES]
        stamp = traj.stamp or self.sim.t
        motion = JointMotion(
            traj.t + stamp, traj.q[:, order], traj.qd[:, order], traj.qdd[:, order]
        )
        now_q = self.sim.joints([max(stamp, self.sim.t)])[0][0]
        offset = float(np.max(np.abs(motion.evaluate([max(stamp, self.sim.t)])[0][0] - now_q)))
        if offset > self.config.max_start_offset:
            raise InputError(f"trajectory starts {offset:.3g} rad from the current joints")
        self.sim.execute(motion)
        self.trajectories += 1

    def _on_timer(self) -> None:
        if self.config.publish_clock:
            self.advance(1.0 / self.config.rate_hz)
        else:
            now = self.get_clock().now().nanoseconds * 1e-9
            if now > self.sim.t:
                self._publish(self.sim.step(now))

    def advance(self, dt: float) -> SimStep:
        """Advance simulated time by ``dt`` [s], publish everything new, return it."""
        step = self.sim.step(self.sim.t + dt)
        self._publish(step)
        return step

    def _publish(self, step: SimStep) -> None:
        n_imu = 0 if step.imu is None else len(step.imu)
        n_range = sum(len(m.ids) for _, m in step.ranges)
        self.last_counts = {
            topics.IMU: n_imu,
            topics.RANGES: n_range,
            topics.JOINT_STATES: step.t_joints.size,
        }
        if self.pub_clock is not None:
            self.pub_clock.publish(ClockMsg(clock=msgs.time_from_sec(step.t)))
        if step.imu is not None:
            s = step.imu
            for k in range(len(s)):
                self.pub_imu.publish(
                    msgs.imu_to_msg(
                        float(s.t[k]), s.accel[k], s.gyro[k], self.config.imu_frame,
                        accel_cov=self._accel_cov, gyro_cov=self._gyro_cov,
                    )
                )  # fmt: skip
        for tk, m in step.ranges:
            for lid, z in zip(m.ids, m.z[:, 0], strict=True):
                self.pub_range.publish(msgs.range_to_msg(tk, int(lid), float(z)))
        for k in range(step.t_joints.size):
            self.pub_joints.publish(
                msgs.joint_state_to_msg(float(step.t_joints[k]), JOINT_NAMES, step.q[k], step.qd[k])
            )
        truth = msgs.odometry_to_msg(
            step.t,
            step.p,
            step.R,
            np.zeros(3),
            np.zeros(3),
            None,
            self.config.world_frame,
            self.config.imu_frame,
        )
        self.pub_truth.publish(truth)
        zero = np.zeros((3, 3))
        self.pub_bias.publish(
            msgs.biases_to_msg(
                step.t, self.sim.accel_bias, self.sim.gyro_bias, zero, zero, self.config.imu_frame
            )
        )


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``arm_sim_node``."""
    return run_node(ArmSimNode, argv)
