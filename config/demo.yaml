# imu-ipp demo: arm_sim_node + estimator_node + planner_node in one process (imu_ipp_ros/demo.py).
# Each node section overrides that node's parameters (planner_node on top of config/planner.yaml,
# arm_sim_node on top of its defaults = config/arm_sim.yaml). The demo itself sets: use_sim_time for
# the planner and the estimator, external stepping and /clock for the arm sim, the --seed, and the
# estimator's landmarks, range noise, IMU noise and extrinsics from config/scenario.yaml (so the
# three nodes share one scenario) and its initial_position / initial_yaw: the IMU pose at the arm's
# start joints, fk(home) in base_link (about [0.61, 0.11, 0.26] m, yaw pi).
demo:
  step_hz: 25.0           # simulation steps per simulated second [Hz]; each step publishes the
                          # 125 Hz joint states, 200 Hz IMU and 20 Hz ranges it spans (40 ms: the
                          # per-step overhead is paid 25 instead of 125 times a second)

planner_node:
  ros__parameters:
    estimator_profile: imu_ipp   # the package's estimator publishes the full covariance
    lead_time: 5.5               # [s] plan the next stretch 5.5 s before the current one ends:
                                 # with the arm moving while it plans (realtime pace) a 100-node
                                 # plan took mean 2.0 s, max 2.6 s on the idle 2-core machine with
                                 # the host at half speed (imu-ipp demo, 2026-12-21 21:35; mean
                                 # 3.7 s, max 4.5 s in the afternoon's code), so the arm does not
                                 # wait
    rrt_star:
      # 100 nodes per stretch: ~2.8 s per plan with the UR5 edge validator (about half of it),
      # so 60 s of closed loop run in about a minute on two cores; the paper's 3000 nodes plan
      # offline (imu-ipp bench plan).
      max_nodes: 100
      k: 6
      budget: 12.0               # [s] longest stretch
      min_duration: 6.0          # [s] shortest stretch worth executing (above lead_time)
      max_failed_samples: 60

estimator_node:
  ros__parameters:
    world_frame: base_link       # the simulation's world is the UR5 base
    imu_frame: imu
    publish_rate: 20.0           # [Hz] the planner's forecast rate; enough for the figure
    init_duration: 0.5           # [s] still period for static initialisation (the arm waits)
    sigma_yaw0: 0.02             # [rad] the start yaw is known (the arm's kinematics)
    sigma_c0: 0.001              # [m] calibrated lever arm, as the scenario prior
    sigma_z0: 0.001              # [rad]

arm_sim_node:
  ros__parameters:
    range_rate_hz: 20.0
