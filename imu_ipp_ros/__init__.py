"""imu_ipp_ros: informative planning for inertial-aided systems (core math in ``imu_ipp_ros.core``)."""

__version__ = "0.1.0"
