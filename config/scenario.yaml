# The default simulation scenario of the planner (imu-ipp bench plan, the planner tests, the demo):
# a UR5 carries an IMU + range sensor in its workspace; everything is in the UR5 base_link frame W
# (z up). Loaded by imu_ipp_ros.core.planning.scenario.load_scenario into frozen, validated dataclasses; an
# unknown key is an error. "paper" marks values from the paper; every other value gives its reason.

landmarks:
  # Not in the paper: eight range beacons on the corners of a 2 m x 2 m x 1.2 m box around the arm
  # (the map the prior exploration built). All of them are in range of the whole workspace, so the
  # position stays observable and the biases become observable once the IMU is excited.
  positions:
    - [-1.0, -1.0, 0.0]
    - [1.0, -1.0, 0.0]
    - [1.0, 1.0, 0.0]
    - [-1.0, 1.0, 0.0]
    - [-1.0, -1.0, 1.2]
    - [1.0, -1.0, 1.2]
    - [1.0, 1.0, 1.2]
    - [-1.0, 1.0, 1.2]

range_sensor:
  noise_std: 0.02       # paper: 0.02 m range noise
  max_range: 3.0        # not in the paper: covers every beacon from every pose in the bounds (< 2.6 m)

imu:                    # imu_ipp_ros.core.estimation.imu.ImuNoise
  accel_noise_std: 0.0196    # paper [m/s^2] per sample
  gyro_noise_std: 0.0017     # paper [rad/s] per sample
  accel_bias_rw_std: 1.0e-4  # not in the paper: MEMS datasheet order [m/s^2/sqrt(s)]
  gyro_bias_rw_std: 1.0e-5   # not in the paper: [rad/s/sqrt(s)]
  rate_hz: 200.0             # paper: the D455's BMI055 streams at 200 Hz; the per-sample stds refer
                             # to it (the forecast integrates the densities over its 20 Hz steps)

extrinsics:
  c: [0.05, 0.0, 0.0]   # not in the paper: a 5 cm lever arm from the IMU to the range sensor, so ranges
                        # also depend on attitude (as on a real rig)
  rpy: [0.0, 0.0, 0.0]  # sensor rotation R_IS (irrelevant for a range sensor)

bounds:
  # Not in the paper: a box inside the UR5's reach (0.85 m) in front of its base, clear of the base
  # and the table, and orientations within 1 rad of "IMU z up": the arm can reach most of them.
  lower: [0.25, -0.35, 0.20]   # [m]
  upper: [0.65, 0.35, 0.70]    # [m]
  reference_rpy: [0.0, 0.0, 0.0]
  max_angle: 1.0               # [rad]

start:
  p: [0.45, 0.0, 0.45]         # centre of the box [m]: where the prior exploration ended
  rpy: [0.0, 0.0, 0.0]

prior:                         # start belief standard deviations (diagonal covariance)
  position: 0.01               # [m] after the prior exploration the map pins the position to ~1 cm
  velocity: 0.01               # [m/s] the arm is at rest
  attitude: 0.02               # [rad] roll/pitch levelled by gravity, yaw from the map
  accel_bias: 0.1              # [m/s^2] consumer MEMS turn-on bias, unobservable while at rest
  gyro_bias: 0.01              # [rad/s] (~0.6 deg/s)
  extrinsic_position: 1.0e-3   # [m] calibrated lever arm
  extrinsic_rotation: 1.0e-3   # [rad]
