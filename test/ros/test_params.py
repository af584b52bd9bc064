"""ros.params: descriptors, strict start-up checks and agreement of the shipped YAML with the code."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import pytest
import rclpy
import yaml
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from ros_harness import RosHarness

from imu_ipp_ros.core.config import param_field
from imu_ipp_ros.core.errors import ConfigError
from imu_ipp_ros.ros.params import declare_config, dotted_parameters, parameter_defaults
from imu_ipp_ros.ros.replay_node import ReplayConfig

REPO = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Inner:
    """A nested dataclass: its parameters are declared with dotted names."""

    gain: float = param_field(0.5, "Inner gain [-]", low=0.0, high=1.0)
    label: str = param_field("x", "Label")


@dataclass(frozen=True)
class Sample:
    """Every supported field type."""

    path: str = param_field(None, "Required path")
    rate: float = param_field(1.0, "Rate [Hz]", low=0.001, high=100.0)
    count: int = param_field(3, "Count [-]", low=1, high=10)
    flag: bool = param_field(False, "A flag", read_only=False)
    mode: str = param_field("a", "Mode", choices=("a", "b"))
    names: tuple[str, ...] = param_field((), "Names")
    weights: tuple[float, ...] = param_field((1.0, 2.0), "Weights [-]", low=0.0)
    limit: float | None = param_field(None, "Optional limit [m]")
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self) -> None:
        if self.count == 7:
            raise ConfigError("parameter 'count' = 7 is unlucky (allowed: anything else)")


def _declare(ros: RosHarness, **overrides: Any) -> tuple[Node, Sample]:
    node = ros.add(
        Node,
        node_name="sample_node",
        parameter_overrides=[Parameter(k, value=v) for k, v in {"path": "/p", **overrides}.items()],
    )
    return node, declare_config(node, Sample)


def test_defaults_and_overrides_build_the_config(ros: RosHarness) -> None:
    """Unset parameters take the dataclass defaults, overrides their values (nested ones by dotted
    name), an integer for a float parameter becomes a float, and arrays become tuples."""
    _, cfg = _declare(ros, rate=5, names=["p", "q"], **{"inner.gain": 0.25})
    assert cfg == Sample(path="/p", rate=5.0, names=("p", "q"), inner=Inner(gain=0.25))
    assert isinstance(cfg.rate, float) and cfg.limit is None


def test_every_parameter_has_a_descriptor_with_description_range_and_read_only(
    ros: RosHarness,
) -> None:
    """Descriptors carry the description, the integer/float range, the type and read_only."""
    node, _ = _declare(ros)
    rate, count, flag, gain = node.describe_parameters(["rate", "count", "flag", "inner.gain"])
    assert (
        rate.description == "Rate [Hz]"
        and rate.read_only
        and rate.type == ParameterType.PARAMETER_DOUBLE
    )
    assert (rate.floating_point_range[0].from_value, rate.floating_point_range[0].to_value) == (
        0.001,
        100.0,
    )
    assert (count.integer_range[0].from_value, count.integer_range[0].to_value) == (1, 10)
    assert not flag.read_only
    assert gain.description == "Inner gain [-]" and gain.floating_point_range[0].to_value == 1.0


@dataclass(frozen=True)
class WithLiterals:
    """``Literal`` fields: with a description only, with narrowed choices, and optional."""

    kind: Literal["rrt_star", "greedy"] = param_field("rrt_star", "Planner kind")
    near: Literal["knn", "radius"] = param_field("knn", "Neighbours")
    style: Literal["a", "b"] | None = param_field(None, "Optional style")


def _declare_literals(ros: RosHarness, **overrides: Any) -> tuple[Node, WithLiterals]:
    node = ros.add(
        Node,
        node_name="literal_node",
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
    )
    return node, declare_config(node, WithLiterals)


def test_literal_fields_are_string_parameters_whose_choices_are_the_literal_values(
    ros: RosHarness,
) -> None:
    """A ``Literal[...]`` field is a string parameter: defaults and allowed overrides build the
    config, and the descriptor lists the literal's values as its constraint."""
    node, cfg = _declare_literals(ros, near="radius", style="b")
    assert cfg == WithLiterals(kind="rrt_star", near="radius", style="b")
    kind, near = node.describe_parameters(["kind", "near"])
    assert kind.type == ParameterType.PARAMETER_STRING and kind.description == "Planner kind"
    assert kind.additional_constraints == "one of: rrt_star, greedy"
    assert near.additional_constraints == "one of: knn, radius"


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"kind": "rrt"}, r"'kind' = 'rrt' is out of range: allowed one of 'rrt_star', 'greedy'"),
        ({"near": "all"}, r"'near' = 'all' is out of range: allowed one of 'knn', 'radius'"),
        ({"style": "c"}, r"'style' = 'c' is out of range: allowed one of 'a', 'b'"),
        ({"kind": 3}, r"'kind' = 3 has the wrong type: expected string"),
    ],
)
def test_a_value_outside_a_literal_stops_start_up_naming_the_allowed_values(
    ros: RosHarness, overrides: dict[str, Any], match: str
) -> None:
    """A string that is not one of the literal's values (or not a string) is a ConfigError naming
    the parameter, the value and the allowed values."""
    with pytest.raises(ConfigError, match=match):
        _declare_literals(ros, **overrides)


def test_a_literal_of_non_strings_or_foreign_choices_is_a_type_error(ros: RosHarness) -> None:
    """Only string literals map to parameters, and a spec cannot allow values the type forbids."""

    @dataclass(frozen=True)
    class Numbers:
        n: Literal[1, 2] = param_field(1, "Number")

    @dataclass(frozen=True)
    class Wider:
        kind: Literal["a", "b"] = param_field("a", "Kind", choices=("a", "z"))

    node = ros.add(Node, node_name="bad_literal_node")
    with pytest.raises(TypeError, match=r"Literal values must be strings"):
        declare_config(node, Numbers)
    with pytest.raises(TypeError, match=r"choices \('a', 'z'\) of 'kind' are not values of"):
        declare_config(node, Wider)


def test_a_field_without_a_param_spec_is_a_type_error(ros: RosHarness) -> None:
    """Every declared field needs its description: a plain default is refused by name."""

    @dataclass(frozen=True)
    class Bare:
        gain: float = 0.5

    node = ros.add(Node, node_name="bare_node")
    with pytest.raises(TypeError, match=r"config field 'gain' of Bare has no ParamSpec"):
        declare_config(node, Bare)


def test_read_only_parameters_refuse_changes_at_run_time(ros: RosHarness) -> None:
    """Setting a read-only parameter after start-up fails; a dynamic one succeeds."""
    node, _ = _declare(ros)
    assert not node.set_parameters([Parameter("rate", value=2.0)])[0].successful
    assert node.set_parameters([Parameter("flag", value=True)])[0].successful


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        (
            {"rate": -1.0},
            r"parameter 'rate' = -1.0 is out of range: allowed \[0.001, 100\] \(Rate \[Hz\]\)",
        ),
        ({"count": 11}, r"parameter 'count' = 11 is out of range: allowed \[1, 10\]"),
        (
            {"weights": [1.0, -2.0]},
            r"parameter 'weights' = .*-2.0.* is out of range: allowed \[0, inf\)",
        ),
        ({"mode": "c"}, r"parameter 'mode' = 'c' is out of range: allowed one of 'a', 'b'"),
        ({"rate": "fast"}, r"parameter 'rate' = 'fast' has the wrong type: expected double"),
        ({"inner.gain": 2.0}, r"parameter 'inner.gain' = 2.0 is out of range: allowed \[0, 1\]"),
        ({"count": 7}, r"parameter 'count' = 7 is unlucky"),
        (
            {"rat": 2.0},
            r"unknown parameter 'rat' = 2.0 for node 'sample_node'; did you mean 'rate'\?",
        ),
    ],
)
def test_bad_values_stop_start_up_naming_parameter_value_and_range(
    ros: RosHarness, overrides: dict[str, Any], match: str
) -> None:
    """Out-of-range, wrongly typed, invalid and misspelt parameters each raise ConfigError whose
    message names the parameter, the value and what is allowed."""
    with pytest.raises(ConfigError, match=match):
        _declare(ros, **overrides)


def test_missing_required_parameter_says_how_to_set_it(ros: RosHarness) -> None:
    """A field with no default and no override is a ConfigError naming it and the -p syntax."""
    node = ros.add(Node, node_name="sample_node")
    with pytest.raises(
        ConfigError, match=r"required parameter 'path' is not set \(Required path\).*-p path:="
    ):
        declare_config(node, Sample)


def test_params_file_with_nested_section_and_misspelt_key(tmp_path: Path) -> None:
    """A real --params-file: nested YAML sections map to dotted names, an empty list is an empty
    tuple, and a misspelt key inside a section is reported with its dotted name."""
    good = tmp_path / "good.yaml"
    good.write_text(
        "sample_node:\n  ros__parameters:\n    path: /x\n    names: []\n    inner:\n      gain: 0.75\n"
    )
    bad = tmp_path / "bad.yaml"
    bad.write_text("sample_node:\n  ros__parameters:\n    path: /x\n    inner:\n      gian: 0.75\n")
    for params, expect in (
        (good, None),
        (bad, r"unknown parameter 'inner.gian' .*did you mean 'inner.gain'"),
    ):
        context = Context()
        rclpy.init(args=["x", "--ros-args", "--params-file", str(params)], context=context)
        try:
            node = Node("sample_node", context=context)
            if expect is None:
                cfg = declare_config(node, Sample)
                assert cfg.inner.gain == 0.75 and cfg.names == ()
            else:
                with pytest.raises(ConfigError, match=expect):
                    declare_config(node, Sample)
            node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)


def test_shipped_replay_yaml_matches_the_config_defaults() -> None:
    """config/replay.yaml lists every ReplayConfig parameter except the required bag_path, with
    the dataclass default (no default hidden in code that contradicts the YAML)."""
    shipped = yaml.safe_load((REPO / "config" / "replay.yaml").read_text())["replay_node"][
        "ros__parameters"
    ]
    defaults = parameter_defaults(ReplayConfig)
    assert set(shipped) == set(defaults) - {"bag_path"}
    for name, value in shipped.items():
        want = defaults[name]
        assert (tuple(value) if isinstance(value, list) else value) == want, name


def test_shipped_estimator_yaml_names_only_real_parameters_with_their_defaults() -> None:
    """Every key of config/estimator.yaml (nested noise section included) is a parameter of
    EstimatorNodeConfig and its value equals the dataclass default."""
    from imu_ipp_ros.ros.estimator_config import EstimatorNodeConfig

    shipped = yaml.safe_load((REPO / "config" / "estimator.yaml").read_text())
    flat = dotted_parameters(shipped["estimator_node"]["ros__parameters"])
    defaults = parameter_defaults(EstimatorNodeConfig)
    assert set(flat) <= set(defaults), set(flat) - set(defaults)
    for name, value in flat.items():
        assert value == pytest.approx(defaults[name]), name


@dataclass(frozen=True)
class OpenBounds:
    """Fields whose bounds exclude the bound itself."""

    rate: float = param_field(1.0, "Rate [Hz]", low=0.0, low_open=True)
    n: int = param_field(2, "Count [-]", low=0, high=10, low_open=True, high_open=True)


def test_open_bounds_become_the_nearest_closed_ros_range_and_exclude_the_bound(
    ros: RosHarness,
) -> None:
    """``> 0`` is declared from the next float above 0, ``(0, 10)`` for an integer as [1, 9]; the
    bound itself is refused at start-up, naming the open range."""
    node = ros.add(Node, node_name="open_node")
    declare_config(node, OpenBounds)
    rate, n = node.describe_parameters(["rate", "n"])
    assert rate.floating_point_range[0].from_value == math.nextafter(0.0, math.inf) > 0.0
    assert (n.integer_range[0].from_value, n.integer_range[0].to_value) == (1, 9)
    for name, value, allowed in (("rate", 0.0, r"\(0, inf\)"), ("n", 10, r"\(0, 10\)")):
        bad = ros.add(
            Node, node_name=f"open_{name}", parameter_overrides=[Parameter(name, value=value)]
        )
        with pytest.raises(
            ConfigError, match=rf"'{name}' = {value} is out of range: allowed {allowed}"
        ):
            declare_config(bad, OpenBounds)
