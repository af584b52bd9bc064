# Paper §RRT* optimal path vs greedy planning: both with the adaptive trace, 390 s; RRT* with 3000
# nodes and no goal (planning.rrt_nodes), greedy with 5 samples. Overrides common.yaml.
study:
  methods: [rrt_star, greedy]  # paper: the two compared planners
  runs: 50                 # paper (Monte Carlo count not stated for this study; the others use 50)
  duration_s: 390.0        # paper
  rrt_star_path: per_run   # the RRT* runs replan from their own filter when a branch ends, as greedy
                           # does (closed loop, a fair comparison); shared: one chain of trees grown
                           # from the forecast at the prior's end and flown by every run (the paper's
                           # "optimal RRT* path"), kept as an option

rrt_star:
  k: 6                     # not in the paper: near-set cap; k = 10 costs 60 % more edges for under
                           # 1 % of plan information rate (README, "What the near-set cap costs")
  budget: 120.0            # not in the paper: a branch lasts at most 120 s ...
  min_duration: 60.0       # ... and at least 60 s, so six or seven trees cover the 370 s after the
                           # prior (eq. ipp alone prefers the first, steepest few seconds)
