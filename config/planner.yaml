# Planner parameters (imu_ipp_ros.core.planning.settings.PlannerSettings, loaded by
# load_planner_settings), as a ROS 2 parameter file for planner_node. The ROS node adds its own
# node-only keys next to these sections; inside a section an unknown key is an error. Each key's
# description and allowed range are on its dataclass field (ros2 param describe shows them; the
# dataclass checks the same range). "paper" marks values from the paper; every other value gives
# its reason.
planner_node:
  ros__parameters:
    planner: rrt_star        # paper: the RRT* variant (greedy is the baseline)
    connector_kind: gp       # paper: GP regression connect (minsnap is the baseline)
    update_every: 1          # a range update after every 20 Hz forecast step (the sensor's rate)
    forecast_threads: -1     # compiled forecast threads: every core but one, which stays free for
                             # the ROS executor's callbacks (2 cores: 1 thread); 0 = every core,
                             # n > 0 = n. The plan is the same for any value

    cost:                    # imu_ipp_ros.core.planning.cost.CostConfig
      mode: adaptive         # paper eq. (utility_fxn); "position" is the non-adaptive baseline
      criterion: A           # paper: A-optimality (trace); "D" = log-det for comparison
      delta: sqrt_trace      # not in the paper: delta = sqrt(tr P_b), the RMS of the six bias stds
      threshold: 0.02        # lambda, not in the paper: the prior's delta is 0.17; 0.02 means the
                             # accelerometer bias is known to about 1 cm/s^2 per axis

    rrt_star:                # imu_ipp_ros.core.planning.rrt_star.RRTStarConfig
      max_nodes: 500         # online: a tree whose closed-loop p90 latency stays well below
                             # lead_time idle and loaded, arm checks included
                             # (bench/bench_planner_latency.py --shipped, 2 cores, 2026-12-21):
                             # idle p90 500 nodes 4.4 s, 750 nodes 6.3 s (a load of 4.5 added ~20 %,
                             # leaving 750 about 0.5 s); with the host at half speed (21:58) 500
                             # nodes 5.8 s, 750 nodes 7.6 s (0.4 s under lead_time); in the default
                             # scenario 500 nodes find the plan 3000 would. The paper's 3000 run
                             # offline (imu-ipp bench plan, the studies)
      near: k_nearest        # a fixed cap; the theoretical k = 446 log n would make every node a
                             # neighbour (see README: best cost vs k)
      k: 6                   # near-set cap: see README (best cost vs k) for what it costs
      radius_gamma: 1.0      # only for near: radius [m, weighted metric]
      orientation_weight: 0.3   # 1 rad counts as 0.3 m (the box is 0.4-0.7 m, the ball 1 rad), so
                                # a 0.15 m step turns at most 0.5 rad: edges of ~1 s
      max_step: 0.15         # steering distance [m]: ~1 s segments at the connector's a_max
      min_step: 0.001        # samples closer than 1 mm to the tree are dropped
      roadmap_probability: 0.0  # set > 0 with the arm's roadmap sampler (planner_node does)
      rewire: true
      extraction: info_rate  # paper eq. (ipp): max information gain per second within the budget
      budget: 30.0           # [s] the longest stretch the arm executes before the next plan
      min_duration: 10.0     # [s] not in the paper: eq. (ipp) alone favours one-edge plans (the
                             # bias trace falls fastest at first); a plan lasts 10-30 s
      max_failed_samples: 200
      max_samples_factor: 10.0
      batch: 32              # samples evaluated per batched forecast call (1 = sequential RRT*; the
                             # batch grows as n / 8, so trees below 256 nodes use fewer): a speed
                             # setting. Batches of 16-64 extract plans of the same information rate
                             # on seeds 0-5 at 500 and 3000 nodes, within the seed-to-seed spread of
                             # the sequential RRT* (bench_planner.py --batch-only, README); 32 is
                             # the fastest of them (3000 nodes: 5.3 s against 6.1 s for 8)

    greedy:                  # imu_ipp_ros.core.planning.greedy.GreedyConfig
      candidates: 5          # paper: five sampled points per step
      duration: 600.0        # paper: 12000 steps at 20 Hz = 600 s
      max_step: 0.15         # candidate poses within 0.15 m (weighted) of the current pose
      orientation_weight: 0.3
      roadmap_probability: 0.0
      max_failed_steps: 20

    connector:               # imu_ipp_ros.core.trajectories.connectors.ConnectorConfig
      rate_hz: 20.0          # paper: the GP trajectory is sampled at 20 Hz
      v_max: 0.5             # [m/s] not in the paper: a moderate UR5 tool speed
      a_max: 1.0             # [m/s^2] not in the paper: well inside the UR5's joint limits
      omega_max: 1.0         # [rad/s]
      alpha_max: 2.0         # [rad/s^2]
      min_duration: 0.5      # [s] no segment shorter than 10 samples

    gp:                      # imu_ipp_ros.core.trajectories.gp.GPConfig
      length_scale_ratio: 0.5  # length scale = T/2: smooth, and the end constraints still bind
      position_std: 0.3        # [m] prior std of the displacement, about a segment's length
      rotation_std: 0.5        # [rad] prior std of the rotation vector, about a segment's turn

    # ---- planner_node's node-only keys (imu_ipp_ros.ros.planner_config.PlannerNodeConfig) ---------
    # Topics are those of imu_ipp_ros.ros.topics; remap them with --ros-args -r old:=new.
    estimator_profile: imu_ipp    # imu_ipp (full covariance topic), rovio (odometry + biases),
                                  # openvins (odometry only)
    openvins_bias_source: shadow_filter  # openvins: bias covariance from a shadow ESKF on /imu
                                  # updated with the odometry positions, or "prior"
    shadow_position_std: 0.005    # [m] floor of the shadow filter's position update noise
    world_frame: base_link        # the planning frame: the UR5 base the trajectories are meant in
    estimator_frame: ""           # frame of the estimator's odometry and landmarks; "" = the
                                  # profile's: imu_ipp base_link, rovio world, openvins global
    frame_alignment: auto         # pose of estimator_frame in world_frame: identity, static
                                  # (alignment.translation/rpy) or joint_state (estimated from FK
                                  # while the arm is still); auto = the profile's: imu_ipp identity,
                                  # rovio and openvins joint_state
    alignment:
      translation: [0.0, 0.0, 0.0]  # static: origin of estimator_frame in world_frame [m]
      rpy: [0.0, 0.0, 0.0]        # static: its roll, pitch, yaw in world_frame [rad]
      window: 2.0                 # [s] joint_state: the arm holds still this long at start
      dof: 4                      # joint_state: ROVIO and OpenVINS are gravity-aligned: yaw and
                                  # translation only (6 = the full pose)
      min_samples: 3              # fewest joint states and estimates in the window
      max_joint_spread: 0.002     # [rad] "still": no joint ranges over more than this
      max_position_spread: 0.01   # [m] a steady estimate of a still arm stays within 1 cm
      max_rotation_spread: 0.01   # [rad]
      max_tilt: 0.05              # [rad] dof 4: the two frames' vertical axes agree to 3 deg,
                                  # else the mount in arm.yaml or the frame is wrong
    max_pose_disagreement:        # before every plan: aligned estimate vs FK at the joint state
      position: 0.05              # [m] a wrong mount or transform is off by more; drift too
      rotation: 0.1               # [rad]
    max_estimate_age: 1.0         # [s] an older estimate is stale: the estimator runs at >= 20 Hz
    lead_time: 8.0                # [s] plan the next stretch when the current one has 8 s left:
                                  # above a 500-node plan's p90 latency in closed loop (6.3 s at
                                  # load 4.5), below the shortest stretch (10.1 s measured,
                                  # min_duration 10 s)
    start_tolerance: 0.05         # [rad] a trajectory's first point vs the joint state (one 125 Hz
                                  # tick at pi rad/s is 0.025 rad)
    tick_period: 0.1              # [s] how often the node checks whether to plan
    warm_up: true                 # plan one 6-node stretch at start-up and discard it: the first
                                  # real plan then does not wait ~1 min for numba to compile
    scenario_file: ""             # "" = config/scenario.yaml (IMU noise, extrinsics, bounds, prior)
    arm_file: ""                  # "" = config/arm.yaml
    map_source: file              # landmarks from landmarks_file (or the scenario), or "topic"
                                  # (/estimator/landmarks, e.g. ROVIO's rovio/pcl)
    landmarks_file: ""            # "" = the scenario's landmarks
    sensor_model: range           # the forecast simulates ranges (simulation) or "camera" features
    camera_info_source: topic     # camera intrinsics from CameraInfo, or "parameters" (camera.*)
    camera:                       # D455 colour stream at 640x480 (used with camera_info_source:
      fx: 390.0                   # parameters)
      fy: 390.0
      cx: 320.0
      cy: 240.0
      width: 640
      height: 480
      noise_std: 1.0              # [px] feature noise
    orientation_reference: start  # sample orientations around the IMU's at the first plan
    seed: 0
    prior:                        # stds of blocks an estimator does not publish
      velocity_std: 0.01          # [m/s] when the odometry twist covariance is unknown (zeros)
      accel_bias_std: 0.1         # [m/s^2] openvins with openvins_bias_source: prior
      gyro_bias_std: 0.01         # [rad/s]
      extrinsic_position_std: 1.0e-3  # [m] calibrated lever arm
      extrinsic_rotation_std: 1.0e-3  # [rad]
      variance_floor: 1.0e-12     # added to the diagonal so zero-published blocks stay PD
