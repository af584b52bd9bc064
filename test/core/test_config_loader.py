"""core.config: the config search path, YAML reading and merging, typed dataclass construction,
and field specs (the ranges both the dataclasses and the ROS descriptors use)."""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pytest

from imu_ipp_ros.core import config as cfg
from imu_ipp_ros.core.config import (
    ParamSpec,
    check_fields,
    config_dirs,
    config_path,
    deep_merge,
    field_spec,
    from_mapping,
    load_config,
    param_field,
    read_yaml,
)
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.core.planning.settings import PlannerSettings, load_planner_settings

REPO = Path(__file__).resolve().parents[2]


def _share(prefix: Path, name: str, text: str = "a: 1\n") -> Path:
    path = prefix / "share" / "imu_ipp_ros" / "config" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_search_path_is_source_tree_then_every_ament_prefix_then_sys_prefix(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """config_dirs lists the repo's config/, each $AMENT_PREFIX_PATH prefix's share folder in
    order, then sys.prefix's; config_path returns the first existing file."""
    first, second = tmp_path / "ws1", tmp_path / "ws2"
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{first}:{second}")
    share = Path("share") / "imu_ipp_ros" / "config"
    assert config_dirs() == [
        REPO / "config",
        first / share,
        second / share,
        Path(sys.prefix) / share,
    ]
    assert config_path("planner.yaml") == REPO / "config" / "planner.yaml"  # the source tree wins
    only_second = _share(second, "installed_only.yaml")
    assert config_path("installed_only.yaml") == only_second
    in_first = _share(first, "installed_only.yaml")
    assert config_path("installed_only.yaml") == in_first
    assert config_path("experiments/common.yaml") == REPO / "config/experiments/common.yaml"


def test_a_missing_config_file_names_every_place_looked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without a match the error lists each candidate path (source tree, ament prefix, sys.prefix)."""
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path))
    with pytest.raises(
        ConfigError, match=r"config file 'nowhere.yaml' not found; looked in"
    ) as info:
        config_path("nowhere.yaml")
    for folder in config_dirs():
        assert str(folder / "nowhere.yaml") in str(info.value)
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    assert len(config_dirs()) == 2


def test_read_yaml_returns_the_mapping_and_names_unreadable_files(tmp_path: Path) -> None:
    """An empty file is {}; a list, broken YAML or a missing file is a ConfigError naming it."""
    path = tmp_path / "c.yaml"
    path.write_text("")
    assert read_yaml(path) == {}
    path.write_text("a: {b: 2}\n")
    assert read_yaml(path) == {"a": {"b": 2}}
    path.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match=r"must hold a mapping, got list"):
        read_yaml(path)
    path.write_text("a: [1, 2\n")
    with pytest.raises(ConfigError, match=r"c.yaml' is not valid YAML"):
        read_yaml(path)
    with pytest.raises(ConfigError, match=r"cannot read config file .*missing.yaml"):
        read_yaml(tmp_path / "missing.yaml")


def test_deep_merge_lays_the_override_over_nested_sections_without_touching_the_base() -> None:
    """Nested mappings merge key by key; any other value (a list, a scalar) replaces."""
    base = {"a": {"x": 1, "y": {"p": 1, "q": 2}}, "b": [1, 2], "c": 3}
    override = {"a": {"y": {"q": 20}, "z": 5}, "b": [9], "d": {"k": 1}}
    assert deep_merge(base, override) == {
        "a": {"x": 1, "y": {"p": 1, "q": 20}, "z": 5},
        "b": [9],
        "c": 3,
        "d": {"k": 1},
    }
    assert base == {"a": {"x": 1, "y": {"p": 1, "q": 2}}, "b": [1, 2], "c": 3}


@dataclass(frozen=True)
class Inner:
    gain: float = param_field(0.5, "Gain [-]", low=0.0, high=1.0)
    mode: Literal["a", "b"] = "a"

    def __post_init__(self) -> None:
        check_fields(self, "inner")


@dataclass(frozen=True)
class Outer:
    name: str
    count: int = param_field(3, "Count", low=1)
    rate: float = param_field(1.0, "Rate [Hz]", low=0.0, low_open=True)
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    weights: tuple[float, ...] = param_field((), "Weights [-]", low=0.0)
    limit: float | None = None
    flag: bool = False
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self) -> None:
        check_fields(self)


def test_from_mapping_converts_yaml_values_to_the_annotated_types() -> None:
    """Lists become tuples, integers floats where a float is declared, PyYAML's unsigned-exponent
    strings numbers, nested mappings dataclasses; missing keys keep their defaults."""
    built = from_mapping(
        Outer,
        {
            "name": "x",
            "rate": 2,
            "point": [1, 2, "1.0e3"],
            "weights": [1, 0.5],
            "limit": None,
            "inner": {"gain": 1},
        },
    )
    assert built == Outer(
        "x", rate=2.0, point=(1.0, 2.0, 1000.0), weights=(1.0, 0.5), inner=Inner(gain=1.0)
    )
    assert isinstance(built.rate, float) and isinstance(built.inner.gain, float)
    assert isinstance(built.point, tuple) and isinstance(built.weights, tuple)
    assert from_mapping(Outer, dataclasses.asdict(built)) == built


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"name": "x", "rat": 1.0}, r"unknown key 'rat' \(did you mean 'rate'\?\); valid keys: \["),
        (
            {"name": "x", "inner": {"gian": 0.1}},
            r"unknown key 'inner.gian' \(did you mean 'gain'\?\); valid keys: \['gain', 'mode'\]",
        ),
        ({"name": "x", "zzz": 1}, r"unknown key 'zzz'; valid keys: \['count', 'flag', 'inner'"),
        ({"count": 2}, r"missing required key\(s\) \['name'\]"),
        ({"name": "x", "count": 2.5}, r"count must be an integer, got 2.5"),
        ({"name": "x", "count": True}, r"count must be an integer, got True"),
        ({"name": "x", "rate": "fast"}, r"rate must be a number, got 'fast'"),
        ({"name": "x", "rate": "nan"}, r"rate must be a number, got 'nan'"),
        ({"name": 3}, r"name must be a string, got 3"),
        ({"name": "x", "flag": "yes"}, r"flag must be true or false, got 'yes'"),
        ({"name": "x", "point": [1, 2]}, r"point must be a list of 3 entries, got \[1, 2\]"),
        ({"name": "x", "weights": 1.0}, r"weights must be a list, got 1.0"),
        ({"name": "x", "inner": 3}, r"inner must be a mapping of its keys, got 3"),
        (
            {"name": "x", "inner": {"mode": "c"}},
            r"inner.mode = 'c' is out of range: allowed one of 'a', 'b'",
        ),
        ({"name": "x", "count": 0}, r"count = 0 is out of range: allowed \[1, inf\) \(Count\)"),
        ({"name": "x", "rate": 0.0}, r"rate = 0.0 is out of range: allowed \(0, inf\)"),
        ({"name": "x", "weights": [1.0, -1.0]}, r"weights = \(1.0, -1.0\) is out of range"),
        (
            {"name": "x", "inner": {"gain": 1.5}},
            r"inner.gain = 1.5 is out of range: allowed \[0, 1\]",
        ),
    ],
)
def test_bad_mappings_are_config_errors_naming_key_value_and_what_is_allowed(
    data: dict[str, Any], match: str
) -> None:
    """Unknown, missing, mistyped and out-of-range keys each raise a ConfigError saying which."""
    with pytest.raises(ConfigError, match=match):
        from_mapping(Outer, data)


def test_range_bounds_are_inclusive_unless_open_and_never_admit_nan_or_inf() -> None:
    """At the bound: a closed bound admits it, an open one does not; NaN and ±inf never pass;
    a choice list admits only its values; a range says nothing about strings."""
    closed = ParamSpec("d", low=1.0, high=2.0)
    half = ParamSpec("d", low=1.0, high=2.0, low_open=True, high_open=True)
    assert closed.admits(1.0) and closed.admits(2.0) and closed.admits(1)
    assert not half.admits(1.0) and not half.admits(2.0) and half.admits(1.5)
    assert not closed.admits(math.nextafter(1.0, 0.0)) and not closed.admits(2.0 + 1e-12)
    unbounded = ParamSpec("d")
    assert unbounded.admits(-1e300) and unbounded.admits("text")
    assert not any(unbounded.admits(x) for x in (math.nan, math.inf, -math.inf))
    assert ParamSpec("d", choices=("a",)).admits("a") and not ParamSpec("d", choices=("a",)).admits(
        "b"
    )
    assert closed.allowed() == "[1, 2]" and half.allowed() == "(1, 2)"
    assert unbounded.allowed() == "(-inf, inf)" and ParamSpec("d", low=0.0).allowed() == "[0, inf)"


def test_check_fields_converts_programmatic_values_as_the_loader_does() -> None:
    """A dataclass built in code gets the same conversion and checks as one built from YAML."""
    direct = Outer("x", rate=3, point=[1, 2, 3])  # type: ignore[arg-type]
    assert direct == from_mapping(Outer, {"name": "x", "rate": 3, "point": [1, 2, 3]})
    assert isinstance(direct.rate, float) and direct.point == (1.0, 2.0, 3.0)
    with pytest.raises(ConfigError, match=r"inner.gain = -0.1 is out of range"):
        Inner(gain=-0.1)


def test_load_config_names_the_file_in_every_error(tmp_path: Path) -> None:
    """A whole-file load puts the file's path in front of the key's message."""
    path = tmp_path / "outer.yaml"
    path.write_text("name: x\ninner:\n  gain: 0.25\n")
    assert load_config(Outer, path) == Outer("x", inner=Inner(gain=0.25))
    path.write_text("name: x\ncout: 2\n")
    with pytest.raises(
        ConfigError, match=rf"{path}: unknown key 'cout' \(did you mean 'count'\?\)"
    ):
        load_config(Outer, path)


def _numeric_leaves(cls: type, prefix: str = "") -> list[tuple[str, type, ParamSpec]]:
    """(dotted name, type, spec) of every numeric field with a bound, nested dataclasses included."""
    hints = cfg._type_hints(cls)
    out: list[tuple[str, type, ParamSpec]] = []
    for f in dataclasses.fields(cls):
        tp, _ = cfg._optional(hints[f.name])
        if dataclasses.is_dataclass(tp):
            out.extend(_numeric_leaves(tp, f"{prefix}{f.name}."))  # type: ignore[arg-type]
            continue
        spec = field_spec(f)
        assert spec is not None and spec.description, f"{prefix}{f.name} has no description"
        if tp in (int, float) and (spec.low is not None or spec.high is not None):
            out.append((f"{prefix}{f.name}", tp, spec))
    return out


def _nested(dotted: str, value: Any) -> dict[str, Any]:
    head, _, rest = dotted.partition(".")
    return {head: _nested(rest, value) if rest else value}


def test_every_planner_setting_checks_the_range_its_ros_descriptor_declares() -> None:
    """Each numeric leaf of PlannerSettings (what planner_node declares with its spec's range) is
    refused by the dataclass just outside that range, naming the dotted parameter."""
    leaves = _numeric_leaves(PlannerSettings)
    assert len(leaves) >= 25
    base = dataclasses.asdict(load_planner_settings())
    for name, tp, spec in leaves:
        for bound, step in ((spec.low, -1.0), (spec.high, 1.0)):
            if bound is None:
                continue
            outside = bound + step if tp is int else bound + step * max(abs(bound), 1.0) * 1e-6
            # rrt_star.max_nodes < 2 is the planner's own PlanningError (no plan at all).
            with pytest.raises(ConfigError, match=rf"{name}( = .* is out of range| must be)"):
                from_mapping(PlannerSettings, deep_merge(base, _nested(name, outside)))
