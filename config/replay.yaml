# replay_node: play a rosbag2 folder or a .mcap file (ros2 run imu_ipp_ros replay_node
#   --ros-args --params-file config/replay.yaml -p bag_path:=<bag>)
# Every key is a parameter of imu_ipp_ros.ros.replay_node.ReplayConfig; a misspelt key stops start-up.
replay_node:
  ros__parameters:
    # bag_path: required, no default (rosbag2 folder with metadata.yaml, or a single .mcap)
    rate: 1.0              # playback speed factor [-]; 1e6 = as fast as possible
    loop: false            # start again at the end
    topics: []             # recorded topic names to play; empty = all
    exclude_topics: []     # topics never to play
    start_offset: 0.0      # skip this much bag time [s]
    duration: 0.0          # bag time to play [s]; 0 = to the end
    publish_clock: false   # rosgraph_msgs/Clock on /clock with the bag time (ros2 bag play --clock)
    clock_frequency: 100.0 # /clock rate [Hz]
    start_paused: false    # wait for ~/resume (std_srvs/Trigger)
    progress_period: 5.0   # log progress every [s] (wall time)
    read_ahead: 20000      # messages decoded ahead of the clock
    spin_window: 0.002     # busy-wait this long before each due time [s]
    qos_depth: 100         # publisher history depth
