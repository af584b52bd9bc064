"""Experiment configuration: loading, validation and clear errors for bad keys and values."""

from __future__ import annotations

from pathlib import Path

import pytest

from imu_ipp_ros.core.config import config_path, from_mapping
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.experiments.config import STUDY_FILES, ExperimentConfig, load_study_config


@pytest.mark.parametrize("study", sorted(STUDY_FILES))
def test_every_study_loads_with_the_papers_defaults(study: str) -> None:
    """Each study's YAML loads; runs, duration and RRT*/greedy budgets are the paper's."""
    cfg = load_study_config(study)
    assert cfg.study.runs == 50
    assert cfg.study.duration_s == {"adaptive-vs-position": 600.0, "rrt-vs-greedy": 390.0}.get(
        study, 300.0
    )
    assert cfg.rrt_star.max_nodes == 3000
    assert cfg.greedy.candidates == 5
    assert cfg.sensors.accel_noise_std == 0.0196
    assert cfg.sensors.gyro_noise_std == 0.0017
    assert cfg.sensors.range_noise_std == 0.02


def test_every_scalar_in_the_yaml_files_carries_a_reason() -> None:
    """Every ``key: value`` line of the experiment YAML files has a comment (the value's reason)."""
    missing = []
    for path in sorted(config_path("experiments/common.yaml").parent.glob("*.yaml")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            stripped = line.strip()
            if not stripped or stripped.startswith(("#", "- ")):
                continue
            _key, _, value = stripped.partition(":")
            if value.strip() and "#" not in value:
                missing.append(f"{path.name}:{number}: {stripped}")
    assert not missing, missing


def test_config_round_trips_through_a_plain_dict() -> None:
    """``from_mapping(to_dict(cfg))`` rebuilds an equal config (what workers receive)."""
    cfg = load_study_config("rrt-vs-greedy")
    assert from_mapping(ExperimentConfig, cfg.to_dict()) == cfg


def test_unknown_top_level_key_is_named_with_the_valid_keys(tmp_path: Path) -> None:
    """A misspelt section is an error naming it and listing the sections that exist."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("sensor:\n  imu_rate_hz: 20\n")
    with pytest.raises(
        ConfigError,
        match=r"unknown key 'sensor' \(did you mean 'sensors'\?\); valid keys: \[.*'sensors'",
    ):
        load_study_config("gp-vs-minsnap", override_file=bad)


def test_unknown_nested_key_is_named_with_its_path(tmp_path: Path) -> None:
    """A misspelt key inside a section (also another module's config) is named with its path."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("rrt_star:\n  max_node: 10\n")
    with pytest.raises(
        ConfigError, match=r"unknown key 'rrt_star.max_node' \(did you mean 'max_nodes'\?\)"
    ):
        load_study_config("rrt-vs-greedy", override_file=bad)


def test_unknown_experiment_is_rejected() -> None:
    """An experiment name that does not exist lists the valid ones."""
    with pytest.raises(ConfigError, match=r"unknown experiment 'rrt-vs-random'; valid"):
        load_study_config("rrt-vs-random")


def test_unknown_method_is_rejected(tmp_path: Path) -> None:
    """A method name that does not exist lists the valid ones."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("study:\n  methods: [gp, bspline]\n")
    with pytest.raises(ConfigError, match=r"unknown method 'bspline'; valid methods: \['adaptive'"):
        load_study_config("gp-vs-minsnap", override_file=bad)


def test_runs_below_one_is_rejected() -> None:
    """``--runs 0`` is an error naming the parameter and the bad value."""
    with pytest.raises(
        ConfigError, match=r"study.runs = 0 is out of range: allowed \[1, inf\) \(.*--runs"
    ):
        load_study_config("gp-vs-minsnap", runs=0)


def test_duration_not_longer_than_the_prior_is_rejected() -> None:
    """A duration that ends inside the prior exploration trajectory is an error naming both."""
    with pytest.raises(
        ConfigError, match=r"study.duration_s \(--duration\) = 15.0 s must exceed .* 20.0 s"
    ):
        load_study_config("adaptive-vs-position", duration_s=15.0)


def test_wrongly_typed_value_is_rejected(tmp_path: Path) -> None:
    """A string where a number belongs is named with its path."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("sensors:\n  max_range_m: far\n")
    with pytest.raises(ConfigError, match=r"sensors.max_range_m must be a number, got 'far'"):
        load_study_config("gp-vs-minsnap", override_file=bad)


def test_out_of_range_value_in_another_modules_section_is_rejected(tmp_path: Path) -> None:
    """The connectors' own validation runs on the YAML values (here a negative a_max)."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("connector:\n  a_max: -1.0\n")
    with pytest.raises(ConfigError, match=r"a_max"):
        load_study_config("gp-vs-minsnap", override_file=bad)
