# Paper §GP regression trajectories vs minimal snap trajectory: the same waypoints, connected by GP
# regression, minimum snap or the paper's block-form GP, each segment timed for the same peak
# acceleration (planning.waypoint_timing); 50 runs of 300 s.
study:
  methods: [gp, minsnap, gp_block]  # paper: GP vs min snap; gp_block: the paper's block-form GP
                                    # (eq. gp_mat), to see whether its node spikes are the excitation
  runs: 50                 # paper
  duration_s: 300.0        # paper
planning:
  bounds_min: [-6.0, -6.0, 0.5]  # not in the paper: the random waypoint walk stays within +-6 m of the
  bounds_max: [6.0, 6.0, 4.0]    # beacon cluster, so it leaves and re-enters the beacons' reach
                                 # (metre-level drift, as in the paper's table) instead of wandering
                                 # off for minutes (hundreds of metres of pure inertial drift)
