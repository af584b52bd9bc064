# Paper §Evaluation of proposed adaptive trace method: greedy planner (5 samples), adaptive trace vs
# position trace, 50 runs of 600 s (12000 steps at 20 Hz). Overrides config/experiments/common.yaml.
study:
  methods: [adaptive, position_trace]  # paper: the two compared costs
  runs: 50                 # paper
  duration_s: 600.0        # paper: 12000 steps
