# Parameters shared by the paper's three simulation studies (imu-ipp experiment ...).
# Every key maps onto a frozen dataclass of imu_ipp_ros.experiments.config (or the module named
# in the section comment); a misspelt key is an error that lists the valid ones. Values the paper
# gives are marked "paper"; every other value carries the reason it was chosen.

sensors:
  imu_rate_hz: 20.0        # paper: 12000 steps in 600 s = 20 Hz (GP sampling rate); one ESKF step per
                           # sample keeps a 600 s run at 12000 filter steps (fast enough for 50 runs)
  accel_noise_std: 0.0196  # paper [m/s^2] per sample at noise_rate_hz
  gyro_noise_std: 0.0017   # paper [rad/s] per sample at noise_rate_hz
  noise_rate_hz: 200.0     # the paper gives per-sample stds without a rate; a std per sample means
                           # nothing without its rate, so we read them, as the rest of the package
                           # does (config/scenario.yaml, estimator.yaml, core/estimation/imu.py), at
                           # the rate of the paper's sensor, the D455's BMI055 at 200 Hz; the 20 Hz
                           # filter step averages ten such samples (std / sqrt(10)). The other
                           # reading (stds at the 20 Hz simulation rate, a 3.2x larger density):
                           # docs/experiments.md "Noise convention"
  range_noise_std: 0.02    # paper [m]
  range_every: 4           # not in the paper: a range update every 4th IMU sample (5 Hz), a usual UWB
                           # rate; a filter update costs twice a prediction, so this keeps a 600 s
                           # run near 15 s (the forecast uses the same schedule)
  max_range_m: 4.0         # not in the paper: range sensors are limited (UWB-like); with the beacon
                           # layout below, most of the planning box is out of reach
  lever_arm_m: [0.05, 0.0, 0.0]  # not in the paper: a small known lever arm (as on a real rig), so
                                 # ranges also depend on attitude

truth:
  accel_bias_std: 0.1      # not in the paper: initial accel bias per axis [m/s^2]; consumer MEMS turn-on
                           # bias, and the paper's final errors (0.03-0.06 m/s^2) are below it
  gyro_bias_std: 0.01      # not in the paper: initial gyro bias per axis [rad/s] (~0.6 deg/s, MEMS)
  accel_bias_rw_std: 1.0e-4  # not in the paper: bias random walk [m/s^2/sqrt(s)], MEMS datasheet order
  gyro_bias_rw_std: 1.0e-5   # not in the paper: [rad/s/sqrt(s)]

landmarks:
  # Not in the paper: a cluster of four range beacons around the prior's loop, 1.6-4.4 m from it, so
  # at least two are in reach everywhere on the loop. The map holds only what the prior exploration
  # could observe (experiments.methods.prior_map drops any landmark never within max_range_m of it:
  # the prior "generates the map"); with max_range_m = 4 m most of the planning box is out of reach,
  # so localization there is inertial only and drifts with the bias and attitude errors.
  positions:
    - [-2.0, -2.0, 0.5]
    - [2.0, -2.0, 2.5]
    - [2.0, 2.0, 0.5]
    - [-2.0, 2.0, 2.5]

prior:
  duration_s: 20.0         # not in the paper: long enough for the filter to settle on the map, short
                           # against the studies' 300-600 s; identical for every method and run
  center: [0.0, 0.0, 1.5]  # centre of the landmark box
  amplitude_m: [1.0, 1.0, 0.2]    # a gentle loop: little excitation, so biases are still uncertain
  period_s: [20.0, 10.0, 10.0]    # one figure-eight in 20 s
  attitude_amplitude_rad: [0.05, 0.05, 0.1]  # small wobble: the attitude is observable but biases
                                             # are not yet converged when planning starts
  position_std: 0.05       # initial belief [m]: a good start pose (the estimator was initialised)
  velocity_std: 0.05       # [m/s]
  attitude_std: 0.02       # [rad] (static initialisation levels roll/pitch to about 1 deg)
  extrinsic_position_std: 1.0e-3  # [m] the lever arm is calibrated
  extrinsic_rotation_std: 1.0e-3  # [rad]

connector:                 # imu_ipp_ros.core.trajectories.connectors.ConnectorConfig (shared by GP and min snap)
  rate_hz: 20.0            # paper: 20 Hz sampling of the GP trajectory
  v_max: 1.0               # not in the paper: time allocation [m/s], a drone-like pace
  a_max: 1.0               # not in the paper: [m/s^2]; the same for GP and min snap (paper: "same
                           # maximum acceleration setting")
  omega_max: 1.0           # [rad/s] rotation time allocation
  alpha_max: 2.0           # [rad/s^2]
  min_duration: 1.0        # [s] no segment shorter than 20 samples

gp:                        # imu_ipp_ros.core.trajectories.gp.GPConfig (SE kernel hyperparameters)
  length_scale_ratio: 0.7118  # not in the paper: l/T = sqrt(5)/pi, from the kernel (Rice's formula):
                              # the SE prior's acceleration then changes sign once per segment on
                              # average, as a rest-to-rest move does (core/trajectories/gp_length_scale);
                              # with noise-free constraints l/T is the only parameter of the mean
  position_std: 0.3        # not in the paper: prior std of the displacement; the constraint noise is
                           # relative to it, so the mean (the flown motion) does not depend on it
  rotation_std: 0.5        # prior std of the rotation vector [rad]

cost:                      # imu_ipp_ros.core.planning.cost.CostConfig (the method sets cost.mode)
  criterion: A             # paper: A-optimality (trace)
  delta: sqrt_trace        # not in the paper: delta = sqrt(tr(P_b)), one number over both biases
  threshold: 0.02          # lambda, not in the paper: the bias block is "converged" once its RMS std
                           # sqrt(tr P_b) is 0.02 (the initial value is about 0.17)

planning:
  bounds_min: [-12.0, -12.0, 0.5]  # not in the paper: the free-flying box [m], much larger than the
  bounds_max: [12.0, 12.0, 5.0]    # beacons' reach, so the planner can leave it
  max_angle_rad: 3.141592653589793 # a free flyer: any orientation
  step_radius_m: 2.0       # GP vs min snap: waypoints 1-2 m apart (a 1.5-3 s segment at v_max, a_max)
  rotation_step_rad: 1.0   # and up to 1 rad of rotation each: excites the gyro and the accel axes
  waypoint_segments: 5     # waypoints connected per stretch before the next stretch is drawn
  waypoint_timing: peak_acceleration  # paper: "for the same maximum acceleration setting": each
                           # waypoint segment lasts the shortest time at which its own peak |a| is
                           # connector.a_max, so every connector flies at the same peak acceleration

greedy:                    # imu_ipp_ros.core.planning.greedy.GreedyConfig
  candidates: 5            # paper: five sampled points per step
  duration: 10.0           # not in the paper: closed-loop horizon [s]: plan 10 s greedily from the
                           # filter's covariance, fly it with the filter running, replan
  max_step: 24.0           # not in the paper: candidates within 24 m (weighted 6-D) of the current
                           # pose, i.e. across the whole box, so every segment is a transit that
                           # leaves the beacons' reach; chosen by the baseline-only calibration
                           # (config/experiments/calibration.yaml, candidate "transit"; record in
                           # docs/experiments.md "Calibration"); the former 2 m kept both baselines
                           # at the range-noise level, 3-7 e-folds below the paper's magnitudes
  orientation_weight: 1.0  # 1 rad of rotation counts as 1 m, so steps rotate as well as translate

rrt_star:                  # imu_ipp_ros.core.planning.rrt_star.RRTStarConfig
  max_nodes: 3000          # paper: RRT* limited to 3000 nodes, grown without a goal
  max_step: 24.0           # as greedy.max_step (calibration "transit"): edges of at most 24 m
  orientation_weight: 1.0  # as greedy.orientation_weight
  k: 10                    # near-set cap (the theoretical k_rrt log n would connect every node)
  extraction: info_rate    # paper eq. (ipp): the branch of most information gain per second
  budget: 60.0             # not in the paper: a branch lasts at most 60 s; RRT* replans after it

study:
  record_rate_hz: 2.0      # error series stored at 2 Hz (the filter runs at 20 Hz); metrics use them
