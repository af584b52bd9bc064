# Planner parameters (imu_ipp_ros.core.scenario.load_planner_settings), as a ROS 2 parameter file for
# planner_node. The ROS node adds its own node-only keys next to these sections; inside a section an
# unknown key is an error. "paper" marks values from the paper; every other value gives its reason.
planner_node:
  ros__parameters:
    planner: rrt_star        # paper: the RRT* variant (greedy is the baseline)
    connector_kind: gp       # paper: GP regression connect (minsnap is the baseline)
    update_every: 1          # a range update after every 20 Hz forecast step (the sensor's rate)

    cost:                    # imu_ipp_ros.core.cost.CostConfig
      mode: adaptive         # paper eq. (utility_fxn); "position" is the non-adaptive baseline
      criterion: A           # paper: A-optimality (trace); "D" = log-det for comparison
      delta: sqrt_trace      # not in the paper: delta = sqrt(tr P_b), the RMS of the six bias stds
      threshold: 0.02        # lambda, not in the paper: the prior's delta is 0.17; 0.02 means the
                             # accelerometer bias is known to about 1 cm/s^2 per axis

    rrt_star:                # imu_ipp_ros.core.planning.rrt_star.RRTStarConfig
      max_nodes: 3000        # paper: 3000 nodes, no goal
      near: k_nearest        # a fixed cap; the theoretical k = 446 log n would make every node a
                             # neighbour (see README: best cost vs k)
      k: 10                  # near-set cap: see README for the cost in plan quality
      radius_gamma: 1.0      # only for near: radius [m, weighted metric]
      orientation_weight: 0.1   # 1 rad counts as 0.1 m: a 0.4 m box vs 1 rad of orientation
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

    greedy:                  # imu_ipp_ros.core.planning.greedy.GreedyConfig
      candidates: 5          # paper: five sampled points per step
      duration: 600.0        # paper: 12000 steps at 20 Hz = 600 s
      max_step: 0.15         # candidate poses within 0.15 m (weighted) of the current pose
      orientation_weight: 0.1
      roadmap_probability: 0.0
      max_failed_steps: 20

    connector:               # imu_ipp_ros.core.connectors.ConnectorConfig
      rate_hz: 20.0          # paper: the GP trajectory is sampled at 20 Hz
      v_max: 0.5             # [m/s] not in the paper: a moderate UR5 tool speed
      a_max: 1.0             # [m/s^2] not in the paper: well inside the UR5's joint limits
      omega_max: 1.0         # [rad/s]
      alpha_max: 2.0         # [rad/s^2]
      min_duration: 0.5      # [s] no segment shorter than 10 samples

    gp:                      # imu_ipp_ros.core.gp.GPConfig
      length_scale_ratio: 0.5
      position_std: 0.3
      rotation_std: 0.5
