"""The ROS 2 side: thin rclpy nodes around :mod:`imu_ipp_ros.core`, and what they share.

Each node (``planner_node``, ``estimator_node``, ``arm_sim_node``, ``replay_node``) turns its
parameters into a frozen config dataclass (``params``; the planner's in ``planner_config``), its
messages into numpy (``msgs``), calls the core, and publishes; ``belief_input`` assembles the
planner's start belief from each estimator's messages, ``callback_guard`` keeps a node alive on a bad
message, ``topics`` names every topic, ``bag`` and ``mcap_recorder`` read and write recordings, and
``node_main`` is every console script's ``main``. Modules here may import :mod:`imu_ipp_ros.core`,
rclpy, the message packages and each other; nothing in ``core`` or ``experiments`` imports them.
This ``__init__`` re-exports nothing, so that ``import imu_ipp_ros.ros.topics`` (the demo, at
import time) or ``ros.bag`` (offline analysis) loads no rclpy: import the module you need.
"""
