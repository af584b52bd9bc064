"""ROS-free core: numpy / scipy / pinocchio only. Never imports rclpy or any message package."""
