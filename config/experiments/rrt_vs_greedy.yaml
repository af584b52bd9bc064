# Paper §RRT* optimal path vs greedy planning: both with the adaptive trace, 390 s; RRT* with 3000
# nodes and no goal (planning.rrt_nodes), greedy with 5 samples. Overrides common.yaml.
study:
  methods: [rrt_star, greedy]  # paper: the two compared planners
  runs: 50                 # paper (Monte Carlo count not stated for this study; the others use 50)
  duration_s: 390.0        # paper
