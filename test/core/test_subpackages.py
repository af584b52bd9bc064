"""The core subpackages: each re-exports what its ``__all__`` names, says what it may import, and
loads nothing heavier than its layer allows (no arm model below ``core.arm``)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

# Modules no core subpackage below core.arm may load: ROS, ament, plotting, Dask, progress bars,
# and the arm's model (Pinocchio, coal).
FORBIDDEN = ("rclpy", "ament_index_python", "matplotlib", "dask", "tqdm", "pinocchio", "coal")
PACKAGES = (
    "imu_ipp_ros.core",
    "imu_ipp_ros.core.estimation",
    "imu_ipp_ros.core.trajectories",
    "imu_ipp_ros.core.planning",
)


@pytest.mark.parametrize("name", PACKAGES)
def test_importing_a_subpackage_loads_no_forbidden_module(name: str) -> None:
    """In a fresh interpreter, importing the subpackage (all its re-exports) loads none of FORBIDDEN."""
    code = (
        f"import sys, {name}\n"
        f"print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", f"{name} loaded {out.stdout.strip()}"


def test_importing_core_loads_no_subpackage() -> None:
    """``import imu_ipp_ros.core`` stays the foundation only: no estimation, planning, arm, ..."""
    code = (
        "import sys, imu_ipp_ros.core\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith('imu_ipp_ros.core.')"
        " and m.split('.')[2] not in ('checks', 'errors'))))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", f"imu_ipp_ros.core loaded {out.stdout.strip()}"


@pytest.mark.parametrize("name", PACKAGES)
def test_every_reexported_name_resolves_and_the_package_documents_its_imports(name: str) -> None:
    """Each ``__all__`` entry is an attribute of the package, listed once, and the docstring says
    what the package may import."""
    package = importlib.import_module(name)
    names = package.__all__
    assert len(names) == len(set(names))
    missing = [n for n in names if not hasattr(package, n)]
    assert missing == []
    assert package.__doc__ is not None and "import" in package.__doc__
