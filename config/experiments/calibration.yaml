# Candidate scenarios for the baseline-only calibration (imu-ipp experiment calibrate;
# imu_ipp_ros.experiments.calibration). The paper states its baselines' magnitudes (position trace
# 28.04 m after 600 s, greedy 0.062 m/s^2 accel-bias error after 390 s, min snap 5.39 m and
# 0.0468 m/s^2 over 300 s) but not the scenario. Each candidate below is deep-merged over every
# study's configuration; only the baseline methods are run, on seed 1 (the studies use seed 0),
# and the candidate whose baseline figures are closest to the paper's (mean |ln(ours/paper)|) is
# chosen. The candidates were written down before any of them was run, from what should move the
# baselines toward metre-level drift: less aiding (reach), longer unaided excursions (step sizes)
# and biases that do not stay converged (random walk).
# The search ran on 2026-12-21 and chose "transit", which common.yaml now holds (24 m steps); the
# 2 m steps the search started from are therefore written out below (an explicit max_step: 2.0 in
# "current" and "short_reach"), so that this file still reproduces the runs of the record.
candidates:
  - name: current          # the scenario of common.yaml before the search
    reason: "The default scenario: 4 m reach, 2 m planner steps in the 24 m box, bias random walk 1e-4 / 1e-5."  # baseline of the search
    overrides:
      greedy: {max_step: 2.0}    # [m] the pre-search default
      rrt_star: {max_step: 2.0}  # [m]
  - name: short_reach      # less aiding
    reason: "Beacons reach 2.5 m instead of 4 m: the filter is aided only close to the prior's cluster."  # aiding availability
    overrides:
      sensors: {max_range_m: 2.5}  # [m]
      greedy: {max_step: 2.0}      # [m] the pre-search default
      rrt_star: {max_step: 2.0}    # [m]
  - name: long_steps       # longer excursions
    reason: "Planner steps of up to 6 m: a greedy decision can leave the beacons' reach in one segment."  # how the region is sampled
    overrides:
      greedy: {max_step: 6.0}    # [m, weighted 6-D]
      rrt_star: {max_step: 6.0}  # the same edge length for the tree
  - name: long_steps_short_reach  # both
    reason: "6 m steps and 2.5 m reach: long unaided stretches for every planner."  # both effects
    overrides:
      sensors: {max_range_m: 2.5}  # [m]
      greedy: {max_step: 6.0}      # [m]
      rrt_star: {max_step: 6.0}    # [m]
  - name: long_steps_fast_walk  # biases that wander
    reason: "6 m steps and a bias random walk ten times larger (1e-3 m/s^2/sqrt(s), 1e-4 rad/s/sqrt(s), the upper end of consumer MEMS): a converged bias walks off again while unaided."  # bias random walk
    overrides:
      greedy: {max_step: 6.0}      # [m]
      rrt_star: {max_step: 6.0}    # [m]
      truth: {accel_bias_rw_std: 1.0e-3, gyro_bias_rw_std: 1.0e-4}  # [m/s^2/sqrt(s)], [rad/s/sqrt(s)]
  - name: transit          # every segment a transit
    reason: "Steps across the whole box (24 m): every segment is a long transit, mostly out of reach (the variant tried before the calibration existed)."  # extreme sampling
    overrides:
      greedy: {max_step: 24.0}     # [m]
      rrt_star: {max_step: 24.0}   # [m]
