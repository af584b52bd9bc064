# estimator_node: the 21-state ESKF (imu_ipp_ros.core.estimation.eskf) on ROS topics
#   ros2 run imu_ipp_ros estimator_node --ros-args --params-file config/estimator.yaml
# Every key is a parameter of imu_ipp_ros.ros.estimator_node.EstimatorNodeConfig; a misspelt key
# stops start-up. Only the estimation parameters are set here; topics and frames keep their defaults.
# Start pose: static initialisation gives roll, pitch and the gyro bias; position and yaw are not
# observable from a still IMU, so they are given (initial_position, initial_yaw below).
estimator_node:
  ros__parameters:
    noise:
      accel_noise_std: 0.0196    # [m/s^2] per sample: the paper's simulated accelerometer noise
      gyro_noise_std: 0.0017     # [rad/s] per sample: the paper's simulated gyroscope noise
      accel_bias_rw_std: 1.0e-4  # [m/s^2/sqrt(s)] bias random walk (eq. 8): order of a consumer MEMS
                                 #   IMU (D455's BMI055 Allan-variance figures are 1e-4..3e-4)
      gyro_bias_rw_std: 1.0e-5   # [rad/s/sqrt(s)] bias random walk (eq. 9): same source, 1e-5..2e-5
      rate_hz: 200.0             # [Hz] rate the per-sample stds refer to: the paper's/D455 IMU rate
    max_dt: 0.1                  # [s] longest IMU gap integrated: 20 samples at 200 Hz; a longer
                                 #   dropout would make dead reckoning silently wrong
    init_duration: 1.0           # [s] still period for gravity alignment: 200 samples average the
                                 #   0.0196 m/s^2 noise to 1.4e-3 m/s^2, i.e. 0.008 deg of tilt
    init_max_gyro_std: 0.05      # [rad/s] per-axis gyro std below which the IMU counts as still
                                 #   (30x the white noise; hand-held jitter is well above it)
    init_gravity_tol: 1.0        # [m/s^2] allowed | |f| - g | while still: catches motion and unit
                                 #   errors, tolerates uncalibrated accelerometer scale
    gravity: 9.81                # [m/s^2] as core.trajectories.trajectory.GRAVITY_W
    initial_position: [0.0, 0.0, 0.0]  # [m] IMU start position in world_frame: the origin, i.e.
                                 #   the world frame is where the IMU starts (set it when the world
                                 #   is a fixed frame, e.g. the arm's base_link: fk(home))
    initial_yaw: 0.0             # [rad] IMU start yaw in world_frame: 0 = the world x axis is the
                                 #   IMU's heading at start (yaw is unobservable from gravity)
    sigma_r0: 0.01               # [m] initial position std: the world frame starts at the IMU
    sigma_v0: 0.01               # [m/s] initial velocity std: starts still
    sigma_tilt0: 0.02            # [rad] roll/pitch std after alignment: covers a 0.2 m/s^2
                                 #   horizontal accel bias, which is confounded with tilt
    sigma_yaw0: 0.1              # [rad] yaw is unobservable at start; wide but linearisable
    sigma_bf0: 0.1               # [m/s^2] accel bias std: typical MEMS turn-on bias
    sigma_bw0: 0.01              # [rad/s] gyro bias std left after the still-period mean
    sigma_c0: 0.01               # [m] extrinsic position std: CAD-level knowledge of the mount
    sigma_z0: 0.01               # [rad] extrinsic rotation std: CAD-level knowledge of the mount
    range_noise_std: 0.02        # [m] range noise: the paper's simulated range sensor
    max_range: 10.0              # [m] range sensor reach: covers the UR5 workspace landmarks
