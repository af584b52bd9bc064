# Connector parameters for imu_ipp_ros (read by imu_ipp_ros.core.trajectories.gp.load_trajectory_config,
# e.g. in bench/plot_gp_vs_minsnap.py). A plain YAML file (not a ROS parameter file): the planner
# and the studies carry the same sections in config/planner.yaml and config/experiments/common.yaml.
# Every key is required to be known: a misspelt key is a ConfigError, not a silent default, and the
# values below equal the dataclass defaults (a test checks it); each key's range is on its field.

connector:
  # ConnectorConfig: sampling and time allocation, shared by the GP and the min-snap connectors so
  # that both are compared "for the same maximum acceleration setting" (paper §GP vs min snap).

  # Paper §Experiments: "A sampling rate of 20Hz is used for sampling the GP regression trajectory".
  rate_hz: 20.0
  # Maximum TCP speed [m/s] of the trapezoid time allocation. Half the UR5's customary 1 m/s
  # collaborative TCP limit: the smooth profiles peak up to ~2x above the trapezoid's cruise speed
  # (a quintic reaches 1.875 d/T against d/T), which keeps the executed speed under 1 m/s.
  v_max: 0.5
  # Maximum linear acceleration [m/s^2]. 1 m/s^2 is 50x the accelerometer noise of the paper
  # (0.0196 m/s^2), plenty of excitation for bias observability, and the smooth profiles' ~1.5x
  # overshoot of the trapezoid peak stays well inside what the UR5 joints (5 rad/s^2) can follow.
  a_max: 1.0
  # Maximum angular speed [rad/s]: a third of the UR5 wrist limit (pi rad/s), leaving margin for
  # the smooth profile's overshoot and for the IK's wrist motion.
  omega_max: 1.0
  # Maximum angular acceleration [rad/s^2]: 40 % of MoveIt's conservative 5 rad/s^2 joint limit.
  alpha_max: 2.0
  # Shortest segment [s]: even a pure re-orientation or a near-zero move lasts 10 samples at 20 Hz,
  # which gives the GP room to absorb a non-zero start velocity and acceleration.
  min_duration: 0.5

gp:
  # GPConfig: SE-kernel hyperparameters of the GP connector (paper §GPs for Continuous
  # Trajectories).

  # Length scale l = ratio * T, derived from the segment duration T (used when length_scale is
  # null). With l/T fixed the Gram matrix is the same in normalized time for every segment, so one
  # Cholesky factor serves a whole batch. 0.5: the Gram matrix of p, v, a at both ends has
  # condition number ~8e2 (1.0 gives 5e4, 2.0 gives 2e7), and a rest-to-rest move stays between
  # its ends with a peak acceleration of 6.5 d/T^2 (a quintic: 5.8 d/T^2).
  length_scale_ratio: 0.5
  # A fixed length scale [s] for every segment instead of the ratio (null: derive from T).
  length_scale: null
  # Prior standard deviation of the displacement per axis [m]: the typical segment length in the
  # UR5 workspace around the feature board (~0.3 m). Only the posterior std depends on it.
  position_std: 0.3
  # Prior standard deviation of the rotation vector per axis [rad]: ~30 deg, a typical
  # re-orientation between two sampled poses.
  rotation_std: 0.5
  # Noise std of each boundary constraint relative to the prior std, in normalized time. 1e-8
  # keeps the Gram matrix strictly positive definite without jitter for every allowed l/T
  # (condition number <= ~1e8 at the largest allowed l/T, 2) while the segment ends reproduce their constraints to
  # < 1e-10 of the displacement (1e-6 would let l/T = 2 miss them by 4e-6; l/T = 3 would miss by 5e-8 even at 1e-8, so 2 is
  # the upper bound of the ratio); chained segments are
  # then continuous far below 1e-6. The connector checks this and refuses a worse setting.
  constraint_noise: 1.0e-8
