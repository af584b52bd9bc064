"""Where the UR5 description comes from, and the fingerprint of an arm built from it.

The robot model is the UR5 of ``example-robot-data`` (URDF, SRDF and collision meshes under the
installed package's cmeel prefix ``share/example-robot-data/robots/ur_description/``).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from .config import ArmConfig

__all__ = ["PACKAGE", "SRDF_NAME", "URDF_NAME", "check_description", "find_ur_description"]

PACKAGE = "example-robot-data"
"""The distribution that ships the UR5 description."""
_DESCRIPTION = Path("cmeel.prefix/share/example-robot-data/robots/ur_description")
URDF_NAME = "urdf/ur5_robot.urdf"
SRDF_NAME = "srdf/ur5.srdf"


def find_ur_description(package: str = PACKAGE) -> Path:
    """The ``ur_description`` folder of the installed ``package`` (via its cmeel prefix).

    Raises:
        ConfigError: the package is not installed, or its UR5 URDF is missing.
    """
    try:
        dist = importlib.metadata.distribution(package)
    except importlib.metadata.PackageNotFoundError as err:
        raise ConfigError(
            f"package {package!r} is not installed; it provides the UR5 URDF under "
            f"{_DESCRIPTION} (pip install {package})"
        ) from err
    root = Path(str(dist.locate_file(_DESCRIPTION)))
    check_description(root, package)
    return root


def check_description(root: Path, package: str = PACKAGE) -> None:
    """Check that ``root`` holds the UR5 URDF and SRDF; else a ConfigError naming both paths."""
    for name in (URDF_NAME, SRDF_NAME):
        if not (root / name).is_file():
            raise ConfigError(
                f"UR5 description of package {package!r} not found: searched {root / name}"
            )


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def fingerprint(root: Path, config: ArmConfig) -> str:
    """SHA-256 of the URDF, the SRDF and the arm configuration (a cache key)."""
    h = hashlib.sha256()
    h.update((root / URDF_NAME).read_bytes())
    h.update((root / SRDF_NAME).read_bytes())
    h.update(json.dumps(_jsonable(asdict(config)), sort_keys=True).encode())
    return h.hexdigest()
