"""Package-level properties: core stays ROS-free, and colcon builds and installs the executables."""

from __future__ import annotations

import os
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import imu_ipp_ros.core

REPO = Path(__file__).resolve().parents[1]
EXECUTABLES = ("planner_node", "replay_node", "estimator_node", "arm_sim_node", "imu-ipp")


def test_core_never_imports_rclpy() -> None:
    """Importing every module of imu_ipp_ros.core loads neither rclpy nor any message package."""
    modules = [
        m.name for m in pkgutil.walk_packages(imu_ipp_ros.core.__path__, prefix="imu_ipp_ros.core.")
    ]
    assert len(modules) >= 3
    code = (
        "import importlib, sys\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy' or m.endswith('_msgs'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", f"core pulled in ROS modules: {out.stdout.strip()}"


def test_colcon_build_installs_executables(tmp_path: Path) -> None:
    """`colcon build` of a workspace holding the package puts every executable in lib/imu_ipp_ros."""
    colcon = Path(sys.executable).with_name("colcon")
    assert colcon.exists(), "colcon is not installed in the venv (requirements.txt)"
    src = tmp_path / "ws" / "src" / "imu_ipp_ros"
    shutil.copytree(
        REPO,
        src,
        ignore=shutil.ignore_patterns(
            ".venv",
            ".git",
            "build",
            "install",
            "log",
            "demo_out",
            "*.egg-info",
            "__pycache__",
            ".mypy_cache",
            ".ruff_cache",
            ".pytest_cache",
            ".hypothesis",
        ),
    )
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}:{os.environ['PATH']}")
    result = subprocess.run(
        [str(colcon), "build"],
        cwd=tmp_path / "ws",
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    lib = tmp_path / "ws" / "install" / "imu_ipp_ros" / "lib" / "imu_ipp_ros"
    for exe in EXECUTABLES:
        assert (lib / exe).is_file(), f"{exe} missing from {lib}: {sorted(os.listdir(lib))}"
    share = tmp_path / "ws" / "install" / "imu_ipp_ros" / "share" / "imu_ipp_ros"
    assert (share / "package.xml").is_file()
    # The installed entry point starts: `imu-ipp --help` exits 0.
    helped = subprocess.run(
        [str(lib / "imu-ipp"), "--help"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        cwd=tmp_path,
    )
    assert helped.returncode == 0, helped.stderr
