"""ament_python build of imu_ipp_ros (``colcon build`` in a ROS 2 workspace, or ``pip install -e .``)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "imu_ipp_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(include=[PACKAGE, f"{PACKAGE}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/experiments", glob("config/experiments/*.yaml")),
    ],
    package_data={PACKAGE: ["py.typed"]},
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="imu_ipp_ros developers",
    maintainer_email="imu-ipp@example.org",
    description="Informative motion planning for IMU bias convergence on a UR5 (ROS 2 Jazzy).",
    license="BSD-3-Clause",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            f"planner_node = {PACKAGE}.ros.planner_node:main",
            f"replay_node = {PACKAGE}.ros.replay_node:main",
            f"estimator_node = {PACKAGE}.ros.estimator_node:main",
            f"arm_sim_node = {PACKAGE}.ros.arm_sim_node:main",
            f"imu-ipp = {PACKAGE}.cli:main",
        ],
    },
)
