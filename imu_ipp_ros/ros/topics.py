"""The package's topic names, in one place: every node, the demo and the tests use these.

Each is remappable with ``--ros-args -r old:=new``; the estimator node's input topics are also
parameters (``imu_topic``, ``gyro_topic``, ``accel_topic``, ``pose_topic``, ``range_topic``) whose
defaults are the names here.
"""

from __future__ import annotations

__all__ = [
    "ACCEL",
    "BIAS_TRACE",
    "CAMERA_INFO",
    "CLOCK",
    "COVARIANCE",
    "DIAGNOSTICS",
    "GROUND_TRUTH",
    "GYRO",
    "IMU",
    "IMU_BIASES",
    "JOINT_STATES",
    "JOINT_TRAJECTORY",
    "LANDMARKS",
    "ODOMETRY",
    "PLANNER_PATH",
    "PLANNER_TREE",
    "POSE",
    "POSITION_STD",
    "RANGES",
    "ROBOT_DESCRIPTION",
    "TF",
    "TF_STATIC",
    "TRUE_BIASES",
]

# Sensors (the arm simulation, a replayed bag, or the real drivers).
IMU = "/imu"
"""sensor_msgs/Imu: one IMU stream."""
GYRO = "gyro/sample"
"""sensor_msgs/Imu: RealSense's separate gyroscope stream (relative: under the camera namespace)."""
ACCEL = "accel/sample"
"""sensor_msgs/Imu: RealSense's separate accelerometer stream."""
RANGES = "/ranges"
"""sensor_msgs/Range, ``header.frame_id = "landmark_<id>"``."""
POSE = "/pose"
"""geometry_msgs/PoseWithCovarianceStamped: sensor-frame pose fixes."""
CAMERA_INFO = "/camera/camera/color/camera_info"
"""sensor_msgs/CameraInfo of the RealSense colour camera."""

# The estimator's output (ours, or ROVIO/OpenVINS remapped onto these).
ODOMETRY = "/estimator/odometry"
"""nav_msgs/Odometry."""
IMU_BIASES = "/estimator/imu_biases"
"""sensor_msgs/Imu in ROVIO's bias convention."""
COVARIANCE = "/estimator/covariance"
"""std_msgs/Float64MultiArray: the full 21×21 error-state covariance."""
LANDMARKS = "/estimator/landmarks"
"""sensor_msgs/PointCloud2: the estimator's map."""

# The arm (the UR driver or the arm simulation).
JOINT_STATES = "/joint_states"
"""sensor_msgs/JointState."""
JOINT_TRAJECTORY = "/scaled_joint_trajectory_controller/joint_trajectory"
"""trajectory_msgs/JointTrajectory: the planner's command to the UR driver."""

# The planner's visualisation.
PLANNER_PATH = "/planner/path"
"""nav_msgs/Path: the planned IMU path."""
PLANNER_TREE = "/planner/tree"
"""visualization_msgs/MarkerArray: the tree and the chosen branch."""

# The arm in a recording (written by the demo's recorder from FK of the joint states, as
# robot_state_publisher would publish them; ros.tf_tree).
ROBOT_DESCRIPTION = "/robot_description"
"""std_msgs/String, latched: the UR5 URDF with the sensor frames."""
TF = "/tf"
"""tf2_msgs/TFMessage: the revolute joints' transforms, one message per joint state."""
TF_STATIC = "/tf_static"
"""tf2_msgs/TFMessage, latched: the fixed joints and tool0 -> imu -> camera."""

# Plot-ready uncertainty in a recording (the demo's recorder, ros.uncertainty_topics).
BIAS_TRACE = "/demo/bias_trace"
"""std_msgs/Float64: ``tr(P_b)`` of each covariance [(m/s^2)^2 + (rad/s)^2]."""
POSITION_STD = "/demo/position_std"
"""geometry_msgs/Vector3: the position standard deviation per axis of each covariance [m]."""

# Every node.
DIAGNOSTICS = "/diagnostics"
"""diagnostic_msgs/DiagnosticArray: each node's status, once a second."""

# Simulation.
CLOCK = "/clock"
"""rosgraph_msgs/Clock: simulated time (replay with ``publish_clock``, the arm simulation)."""
GROUND_TRUTH = "/arm_sim/ground_truth"
"""nav_msgs/Odometry: the simulated IMU's true pose."""
TRUE_BIASES = "/arm_sim/true_biases"
"""sensor_msgs/Imu in ROVIO's bias convention: the simulated true biases."""
