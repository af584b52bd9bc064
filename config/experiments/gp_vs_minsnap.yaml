# Paper §GP regression trajectories vs minimal snap trajectory: the same waypoints and time
# allocation (same v_max, a_max), connected by GP regression or minimum snap; 50 runs of 300 s.
study:
  methods: [gp, minsnap]  # paper: the two compared interpolations
  runs: 50                 # paper
  duration_s: 300.0        # paper
