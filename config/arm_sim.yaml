# arm_sim_node: a simulated UR5 with the IMU and range sensor of config/scenario.yaml on its flange.
# ROS 2 parameter file: ros2 run imu_ipp_ros arm_sim_node --ros-args --params-file config/arm_sim.yaml
arm_sim_node:
  ros__parameters:
    rate_hz: 125.0            # the UR driver's control rate: joint states and execution [Hz]
    range_rate_hz: 20.0       # range measurements at the planner's forecast rate (update_every 1)
    stepping: timer           # advance with a timer; "external": the caller steps (imu-ipp demo)
    publish_clock: false      # true: own simulated time, publish /clock (others use_sim_time)
    real_time_factor: 1.0     # simulated seconds per wall second when publish_clock is true
    start_time: 0.0           # [s] simulated start time when publish_clock is true
    scenario_file: ""         # "" = config/scenario.yaml (landmarks, IMU noise, extrinsics)
    arm_file: ""              # "" = config/arm.yaml (mount, limits, home)
    initial_q: []             # [] = the arm's home configuration
    # True turn-on biases, inside the scenario prior (0.1 m/s^2, 0.01 rad/s std) so the estimator's
    # initial covariance is consistent with them.
    accel_bias: [0.05, -0.08, 0.06]     # [m/s^2]
    gyro_bias: [0.004, -0.003, 0.005]   # [rad/s]
    max_start_offset: 0.1     # [rad] reject a trajectory starting farther from the current joints
    world_frame: base_link
    imu_frame: imu
    seed: 0
