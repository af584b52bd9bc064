# The paper's hardware experiment in simulation (imu-ipp experiment arm): a UR5 with a D455 on its
# flange, the adaptive trace with GP connect against the position trace with minimum snap, 58
# executed segments. Maps onto imu_ipp_ros.experiments.arm_config.ArmStudyConfig; a misspelt key is
# an error. Read, not copied, when loaded: the planner's settings from config/planner.yaml (the
# online tree size rrt_star.max_nodes among them; --nodes replaces it), the IMU noise (the BMI055
# at 200 Hz) and the start belief from config/scenario.yaml, and the arm, the camera extrinsics and
# the feature board from config/arm.yaml. "paper" marks values from the paper; every other value
# gives its reason.

study:
  methods: [adaptive_gp, position_minsnap, adaptive_minsnap, position_gp]  # paper: the first two;
                           # the other two separate the cost from the connector (which one matters)
  runs: 20                 # the issue's default (the paper ran the arm once per method)
  segments: 58             # paper: 58 segments; a segment is one planned edge (waypoint to
                           # waypoint) of the executed trajectory, as the paper's "segments added
                           # to the trajectory"
  step_s: 0.05             # the arm sim advances one camera frame at a time (20 Hz)
  arm_file: ""             # config/arm.yaml
  start: facing_board      # not in the paper: arm.yaml's home looks straight down at the table and
                           # sees no feature of the board (ROVIO could not start there); the start
                           # is the centre of the planning box of scenario.yaml with the camera
                           # looking at the board's centre (IK nearest to home)

camera:                    # the D455 colour stream (paper: 20 Hz global-shutter RGB)
  fx: 390.0                # [px] D455 colour intrinsics at 640x480 (as planner.yaml's camera.*)
  fy: 390.0                # [px] square pixels
  cx: 320.0                # [px] principal point at the image centre
  cy: 240.0                # [px]
  width: 640               # [px] the D455 colour stream at 640x480 (about 79 x 63 deg at 390 px)
  height: 480              # [px]
  rate_hz: 20.0            # paper: 20 Hz images (= the forecast's update rate, update_every 1)
  noise_std: 1.0           # [px] not in the paper: a tracked corner to about a pixel (as planner.yaml)
  min_depth: 0.1           # [m] nearer than this a feature is out of focus
  max_depth: 5.0           # [m] far beyond the cell: never limiting here

features:                  # the features of the textured board (arm.yaml obstacles.feature_board)
  rows: 5                  # 5 x 5 = 25 features: ROVIO tracks 25 features by default
  cols: 5                  # a square grid over the 1.2 m x 1 m face
  margin_m: 0.05           # [m] outer features 5 cm inside the board's edge
  map_std_m: 0.005         # [m] not in the paper: the map's feature positions are off by 5 mm per
                           # axis (drawn per run). The position is then only observable relative to
                           # an imperfect map while features are in view; see docs/experiments.md

planner:                   # overrides of config/planner.yaml (everything else is read from it)
  forecast_threads: 1      # one thread per worker process: the study runs its processes in
                           # parallel instead (the plan does not depend on it)
  rrt_star:
    batch: 8                   # the recorded runs (docs/experiments.md) used 8, planner.yaml's
                               # batch then; kept so they reproduce (32 plans as well: README)
    roadmap_probability: 0.5   # paper: RRT* sampling biased toward the HAP roadmap, by an unstated
                               # amount; half of the samples near the roadmap, half uniform
