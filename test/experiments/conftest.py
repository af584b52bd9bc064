"""Small study configurations shared by the experiment tests (seconds, not minutes)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from imu_ipp_ros.experiments.config import ExperimentConfig, load_study_config

SMALL_YAML = """
prior:
  duration_s: 5.0
greedy:
  duration: 4.0
study:
  record_rate_hz: 2.0
"""

SmallConfig = Callable[..., ExperimentConfig]


@pytest.fixture(scope="session")
def small_yaml(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A user override file (``--config``) that shortens the prior and the greedy horizon."""
    path = tmp_path_factory.mktemp("cfg") / "small.yaml"
    path.write_text(SMALL_YAML)
    return path


@pytest.fixture(scope="session")
def small_config(small_yaml: Path) -> SmallConfig:
    """Factory: a study's config shortened to ``runs`` runs of ``duration_s`` seconds."""

    def make(study: str, runs: int = 4, duration_s: float = 15.0) -> ExperimentConfig:
        return load_study_config(study, override_file=small_yaml, runs=runs, duration_s=duration_s)

    return make
