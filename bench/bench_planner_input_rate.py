"""Planner latency against input rate: does planning slow down when the inputs arrive faster?

Run: ``.venv/bin/python bench/bench_planner_input_rate.py [--duration 40] [--rounds 1]``.

planner_node runs as deployed (its own process here, a ``SingleThreadedExecutor`` spun by the main
thread, planning in its worker thread, ``use_sim_time``), fed by a rig in a second process: an arm
that executes the published trajectories as the UR driver does and publishes its joint states at
``J`` Hz, a ROVIO-like estimate of the IMU pose (FK of the executed motion: odometry and biases) at
``E`` Hz, and ``/clock`` (wall time) at ``C`` Hz. Per setting, p50 / p90 over every stretch of
the latency from receiving the estimate it was planned from to publishing its trajectory
(``PlannerNode.latencies``; at 5 Hz it includes the estimate's age, up to 0.2 s, when the tick
takes it) and of the plan's own wall time in the worker thread (``Stretch.planning_s``: what
starving callbacks would stretch), and the number of plans. The settings alternate, the slow one first and last, so that a
change of the machine's load shows as a difference between its two runs:

* reference: 10 Hz joints, 5 Hz estimates, 10 Hz ``/clock``;
* fast: 125 Hz joints (the UR driver), 200 Hz estimates (ROVIO at the IMU rate), 100 Hz ``/clock``.

Issue 14's target: the fast p50 within 20 % of the reference's (before, callbacks starved the
planning thread: 7.6-38.8 s against 6-7 s). The tree is small (30 nodes, 1-6 s stretches, 1 s lead)
so that a run holds many plans; ``uptime``'s load is printed with each row.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

SETTINGS = {"reference": (10.0, 5.0, 10.0), "fast": (125.0, 200.0, 100.0)}
PLANNER = {
    "estimator_profile": "rovio",
    "estimator_frame": "base_link",
    "frame_alignment": "identity",
    "use_sim_time": True,
    "lead_time": 1.0,
    "rrt_star": {"max_nodes": 30, "k": 3, "budget": 6.0, "min_duration": 1.0},
}


def feed(joint_hz: float, estimate_hz: float, clock_hz: float) -> None:
    """The rig (module docstring), until stdin closes."""
    import select

    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    from trajectory_msgs.msg import JointTrajectory

    from imu_ipp_ros.core.arm.config import JOINT_NAMES, load_arm_settings
    from imu_ipp_ros.core.arm.joint_motion import JointMotion
    from imu_ipp_ros.core.arm.ur5 import UR5
    from imu_ipp_ros.core.config import config_path
    from imu_ipp_ros.ros import msgs, topics

    rclpy.init()
    node = Node("rig")
    arm = UR5.from_config(load_arm_settings(config_path("arm.yaml")).arm)
    motion: list[JointMotion] = []

    def execute(msg: JointTrajectory) -> None:
        pts = msgs.joint_trajectory_from_msg(msg)
        start = pts.stamp or time.time()
        motion[:] = [JointMotion(start + pts.t, pts.q, pts.qd, pts.qdd)]

    def joints(t: float) -> tuple[np.ndarray, np.ndarray]:
        if not motion:
            return np.array(arm.home), np.zeros(6)
        q, qd, _ = motion[0].evaluate([t])
        return q[0], qd[0]

    pub_joints = node.create_publisher(JointState, topics.JOINT_STATES, 10)
    pub_odom = node.create_publisher(Odometry, topics.ODOMETRY, 10)
    pub_bias = node.create_publisher(Imu, topics.IMU_BIASES, 10)
    pub_clock = node.create_publisher(Clock, topics.CLOCK, 10)
    node.create_subscription(JointTrajectory, topics.JOINT_TRAJECTORY, execute, 10)

    def publish_joints() -> None:
        now = time.time()
        q, qd = joints(now)
        pub_joints.publish(msgs.joint_state_to_msg(now, JOINT_NAMES, q, qd))

    def publish_estimate() -> None:
        now = time.time()
        q, qd = joints(now)
        T, twist = arm.fk(q), arm.jacobian(q) @ qd  # [v_W; omega_W]
        v, omega = T[:3, :3].T @ twist[:3], T[:3, :3].T @ twist[3:]  # in the IMU frame (REP 105)
        zero, P = np.zeros(3), np.diag([1e-6] * 6)
        pub_odom.publish(
            msgs.odometry_to_msg(
                now, T[:3, 3], T[:3, :3], v, omega, P, "base_link", "imu", np.eye(6) * 1e-4
            )
        )
        pub_bias.publish(
            msgs.biases_to_msg(now, zero, zero, np.eye(3) * 1e-2, np.eye(3) * 1e-4, "imu")
        )

    node.create_timer(1.0 / joint_hz, publish_joints)
    node.create_timer(1.0 / estimate_hz, publish_estimate)
    node.create_timer(
        1.0 / clock_hz, lambda: pub_clock.publish(Clock(clock=msgs.time_from_sec(time.time())))
    )
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while not select.select([sys.stdin], [], [], 0)[0]:
        executor.spin_once(timeout_sec=0.01)
    node.destroy_node()
    rclpy.try_shutdown()


def run(setting: str, duration: float) -> dict[str, Any]:
    """One setting: the rig in a child process, planner_node here for ``duration`` seconds."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from imu_ipp_ros.core.config import config_path, deep_merge, read_yaml
    from imu_ipp_ros.ros.params import parameter_overrides
    from imu_ipp_ros.ros.planner_node import PlannerNode

    rig = subprocess.Popen(
        [sys.executable, __file__, "--feed", *map(str, SETTINGS[setting])], stdin=subprocess.PIPE
    )
    values = read_yaml(config_path("planner.yaml"))["planner_node"]["ros__parameters"]
    context = rclpy.Context()
    rclpy.init(context=context)
    planner = PlannerNode(
        context=context, parameter_overrides=parameter_overrides(deep_merge(values, PLANNER))
    )
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(planner)
    end = time.monotonic() + duration
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    latencies = np.array(planner.latencies)
    planning = np.array([s.planning_s for s in planner.stretches])
    assert rig.stdin is not None
    rig.stdin.close()
    rig.wait(timeout=30)
    planner.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown(context=context)
    load = os.getloadavg()[0]
    return {"plans": latencies.size, "latency": latencies, "planning": planning, "load": load}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="wall seconds per run")
    parser.add_argument("--rounds", type=int, default=1, help="fast runs (each between references)")
    parser.add_argument("--feed", type=float, nargs=3, help=argparse.SUPPRESS)
    opts = parser.parse_args()
    if opts.feed:
        feed(*opts.feed)
        return
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    order = ["reference"] + ["fast", "reference"] * opts.rounds
    print(f"planner_node latency, estimate -> published trajectory, {opts.duration:g} s per run")
    p50: dict[tuple[str, str], list[float]] = {}
    for setting in order:
        r = run(setting, opts.duration)
        joint_hz, estimate_hz, clock_hz = SETTINGS[setting]
        figures = []
        for key in ("latency", "planning"):
            x = r[key]
            if x.size:
                p50.setdefault((setting, key), []).append(float(np.median(x)))
                figures.append(f"{key} p50/p90 {np.median(x):.3f}/{np.quantile(x, 0.9):.3f} s")
        print(
            f"{setting:9s} joints {joint_hz:3.0f} Hz, estimates {estimate_hz:3.0f} Hz, /clock "
            f"{clock_hz:3.0f} Hz: {r['plans']:3d} plans, {', '.join(figures) or 'no plan'}, "
            f"load {r['load']:.1f}"
        )
    for key in ("latency", "planning"):
        fast, ref = p50.get(("fast", key)), p50.get(("reference", key))
        if fast and ref:
            ratio = np.median(fast) / np.median(ref)
            print(f"{key}: fast p50 / reference p50 = {ratio:.2f} (target 0.80-1.20)")


if __name__ == "__main__":
    main()
