"""Every node reports on /diagnostics once a second, named after itself."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from ros_harness import RosHarness
from test_planner_node import planner_params

from imu_ipp_ros.ros import topics
from imu_ipp_ros.ros.arm_sim_node import ArmSimNode
from imu_ipp_ros.ros.estimator_node import EstimatorNode
from imu_ipp_ros.ros.planner_node import PlannerNode
from imu_ipp_ros.ros.replay_node import ReplayNode


def test_every_node_publishes_its_status(ros: RosHarness, bags_dir: Path) -> None:
    """estimator, planner, replay and arm simulation each publish a DiagnosticStatus named
    ``<node>: <what>`` with a message and figures; before any input the estimator and the
    planner say what they wait for."""
    statuses: dict[str, Any] = {}
    ros.node("diag").create_subscription(
        DiagnosticArray, topics.DIAGNOSTICS,
        lambda m: statuses.update({s.name: s for s in m.status}), 50,
    )  # fmt: skip
    ros.add(EstimatorNode)
    ros.add(PlannerNode, parameter_overrides=planner_params(estimator_profile="rovio"))
    ros.add(ReplayNode, parameter_overrides=[
        Parameter("bag_path", value=str(bags_dir / "sparkfun_razor")),
        Parameter("start_paused", value=True),
    ])  # fmt: skip
    ros.add(ArmSimNode, parameter_overrides=[Parameter("stepping", value="external")])
    names = {
        "estimator_node: estimation", "planner_node: planning", "replay_node: playback",
        "arm_sim_node: simulation",
    }  # fmt: skip
    assert ros.wait_for(lambda: names <= set(statuses), 60.0), sorted(statuses)
    assert statuses["estimator_node: estimation"].message.startswith("waiting for a still period")
    planner = statuses["planner_node: planning"]
    assert planner.message == "waiting for joint states"
    assert {kv.key for kv in planner.values} >= {"frame alignment", "trajectories published"}
    assert statuses["replay_node: playback"].message.startswith("paused at 0 %")
    assert statuses["arm_sim_node: simulation"].message.startswith("simulating")
