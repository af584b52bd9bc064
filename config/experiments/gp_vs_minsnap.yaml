# Paper §GP regression trajectories vs minimal snap trajectory: the same waypoints and time
# allocation (same v_max, a_max), connected by GP regression or minimum snap; 50 runs of 300 s.
study:
  methods: [gp, minsnap]  # paper: the two compared interpolations
  runs: 50                 # paper
  duration_s: 300.0        # paper
planning:
  bounds_min: [-6.0, -6.0, 0.5]  # not in the paper: the random waypoint walk stays within +-6 m of the
  bounds_max: [6.0, 6.0, 4.0]    # beacon cluster, so it leaves and re-enters the beacons' reach
                                 # (metre-level drift, as in the paper's table) instead of wandering
                                 # off for minutes (hundreds of metres of pure inertial drift)
