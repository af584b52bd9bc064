# UR5 + IMU/camera arm model for imu_ipp_ros (read by imu_ipp_ros.core.arm.config.load_arm_settings).
# Frames: W = base_link of the UR5 (z up, the table top at z = 0); tool0 = the UR flange frame.
# A plain YAML file (not a ROS parameter file): nodes take its path as a parameter.

mount:
  # Pose of the IMU in tool0. The RealSense D455 sits on a printed bracket 45 mm in front of the
  # flange, its long side across the flange, so the IMU axes are tool0 turned +90 deg about z and the
  # BMI055 (off-centre in the D455 housing) is 30 mm to the side of the flange axis.
  T_tool0_imu:
    - [0.0, -1.0, 0.0, 0.0]
    - [1.0, 0.0, 0.0, -0.030]
    - [0.0, 0.0, 1.0, 0.045]
    - [0.0, 0.0, 0.0, 1.0]

camera:
  # Pose of the colour camera in the IMU frame (extrinsics c, R_IS): the D455 factory IMU-to-colour
  # offset; axes aligned because the driver reports the IMU in the optical frame. Replace with the
  # Kalibr result of the real rig.
  T_imu_camera:
    - [1.0, 0.0, 0.0, 0.0302]
    - [0.0, 1.0, 0.0, -0.0074]
    - [0.0, 0.0, 1.0, -0.0160]
    - [0.0, 0.0, 0.0, 1.0]

payload:
  # Collision box of camera + bracket in tool0: the D455 is 124 x 29 x 26 mm; 10 mm are added on
  # each side for the bracket and the USB plug, and it starts 5 mm in front of the flange face.
  size: [0.144, 0.049, 0.060]
  center: [0.0, -0.010, 0.035]
  rpy: [0.0, 0.0, 1.5707963267948966]

limits:
  # UR5 joint ranges: +-2 pi except the elbow (+-pi, its cable inside the arm), pi rad/s (the UR5
  # datasheet's 180 deg/s), 5 rad/s^2 (MoveIt's conservative UR acceleration limit).
  lower: [-6.283185307179586, -6.283185307179586, -3.141592653589793, -6.283185307179586, -6.283185307179586, -6.283185307179586]
  upper: [6.283185307179586, 6.283185307179586, 3.141592653589793, 6.283185307179586, 6.283185307179586, 6.283185307179586]
  velocity: 3.141592653589793
  acceleration: 5.0

# Security margin on every collision pair [m]: 1 cm covers the camera cable clips taped along the
# arm and the tape-measure accuracy of the obstacle positions below.
collision_margin: 0.01

# Reference configuration [rad]: elbow up, the sensor 0.5 m in front of the base looking down and
# forward at the feature board; the default IK seed and the roadmap's reference.
home: [0.0, -1.3, 1.6, -1.87, -1.5708, 0.0]

obstacles:
  table:
    # The table top the base is bolted to. base_link and shoulder_link are exempt: the base touches
    # it by construction and the shoulder only turns about the table normal (constant distance).
    type: halfspace
    normal: [0.0, 0.0, 1.0]
    offset: 0.0
    ignore_links: [base_link, shoulder_link]
  feature_board:
    # The textured board the camera observes, 0.95 m in front of the base (1.2 m wide, 1 m high).
    type: box
    size: [0.02, 1.2, 1.0]
    center: [0.95, 0.0, 0.5]
  control_box:
    # The UR control box and the PC on the table behind the robot.
    type: box
    size: [0.45, 0.35, 0.55]
    center: [-0.65, 0.0, 0.275]
  camera_cable:
    # Keep-out volume of the camera's USB cable where it leaves the arm near the base and hangs in a
    # loop to the PC behind the robot: the arm and the sensor must never sweep through it.
    type: cylinder
    radius: 0.08
    length: 0.6
    center: [-0.28, 0.0, 0.3]

joint_trajectory:
  # A branch flip of the IK moves some joint by >= 1 rad; one 50 ms sample at pi rad/s moves it at
  # most 0.16 rad. 0.5 rad separates the two with margin for slower sampling.
  max_jump: 0.5
  # Points per interval where the quintic joint spline the driver follows is checked against the
  # position, speed and acceleration limits (cheap, vectorized): 4 catch overshoot between samples.
  substeps: 4
  # Collision checks along that spline are at most 0.05 rad apart in every joint: with the 0.85 m
  # reach that is <= ~4 cm of tool motion, and with the 1 cm margin an obstacle thinner than that
  # between two checks is not a concern for this cell. Slow intervals need no extra checks.
  collision_step: 0.05
  # The planner's edges are judged at their planned timing (the forecast depends on it), so limits
  # reject instead of retiming; the executed branch is retimed by the caller when asked.
  retime: false
  # Slowing down more than 3x changes the excitation too much for the plan to stay meaningful.
  max_time_scale: 3.0
  # A Jacobian condition number above 1e6 means the joint rates for a pose rate are ill-defined.
  singular_cond: 1.0e6

roadmap:
  # 2000 poses cover the workspace box at ~5 cm / 0.2 rad spacing and build in seconds.
  n_vertices: 2000
  # 10 nearest neighbours give a connected graph on random samples (k > log n) without long edges.
  k: 10
  # One radian of sensor rotation counts as 0.4 m: a 0.4 m move of the sensor costs about as much
  # joint motion (~1 rad over shoulder, elbow and wrists) as turning it by 1 rad with the wrists.
  rotation_weight: 0.4
  # null: fit the joint-per-task scale as the median ratio over candidate pairs.
  scale: null
  # Gromov-Hausdorff distortion bound |d_q - scale * d_x| <= 0.5 rad: an edge may cost at most 0.5
  # rad more (or less) joint motion than its task-space length predicts. Neighbours are ~0.3 apart
  # in d_x (2000 poses in 6-D), so this admits ~+-40 % around the fitted scale; it drops the pairs
  # that need a wrist wound the other way round (d_q ~ 2 pi) and keeps ~98 % of the vertices.
  distortion: 0.5
  # Collision checks along each edge's straight joint-space path.
  edge_checks: 3
  # Joint box the vertices are drawn from: the arm facing the board (shoulder pan within +-pi/2,
  # which also fixes the shoulder branch), elbow up (shoulder lift in [-pi, 0], elbow in [0, pi]),
  # one wrist branch (wrist 2 in [-pi, 0]) and wrist 3 within +-pi so the camera cable never winds
  # more than half a turn; this keeps one IK branch, so close poses have close configurations.
  q_lower: [-1.5707963267948966, -3.141592653589793, 0.0, -3.141592653589793, -3.141592653589793, -3.141592653589793]
  q_upper: [1.5707963267948966, 0.0, 3.141592653589793, 3.141592653589793, 0.0, 3.141592653589793]
  # Sensor positions the planner may use [m]: in front of the base, above the table, short of the
  # feature board (the camera needs >= 0.3 m to focus).
  workspace_lower: [0.15, -0.5, 0.1]
  workspace_upper: [0.65, 0.5, 0.8]
  # Samples are perturbed by 1 cm / 0.02 rad around roadmap vertices and edges.
  position_noise: 0.01
  rotation_noise: 0.02
  # Half of the samples along edges, half near vertices.
  edge_fraction: 0.5
  seed: 0
  # null: $XDG_CACHE_HOME/imu_ipp_ros (or ~/.cache/imu_ipp_ros).
  cache_dir: null
