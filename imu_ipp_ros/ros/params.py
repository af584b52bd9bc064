"""ROS parameters <-> frozen config dataclasses, with descriptors and strict start-up checks.

Every node keeps its settings in one frozen dataclass (validated in ``__post_init__``). This module
declares each field as a ROS parameter with a ``rcl_interfaces/ParameterDescriptor`` (description,
integer / floating-point range, ``read_only``), reads the values from the params file and
``-p name:=value`` overrides, and builds the dataclass. It never uses
``automatically_declare_parameters_from_overrides``: after declaring, any override left that no field
claims (a misspelt key) stops start-up with a :class:`~imu_ipp_ros.core.errors.ConfigError`, as do a
missing required parameter, a wrong type and an out-of-range value. Messages name the parameter, the
value and what is allowed.

How to use it in a node (planner_node, arm_sim_node, ... follow the same pattern)::

    @dataclass(frozen=True)
    class MyConfig:
        bag_path: str = param_field(None, "Bag folder or .mcap file")     # required: no default
        rate: float = param_field(1.0, "Playback speed factor [-]", low=1e-3, high=1e3)
        topics: tuple[str, ...] = param_field((), "Allow-list of topics; empty = all")
        mode: str = param_field("a", "Mode", choices=("a", "b"))
        gain: float = param_field(0.5, "Gain you may change at run time", read_only=False)

        def __post_init__(self) -> None:  # the dataclass checks itself against the same specs
            check_fields(self)

    class MyNode(Node):
        def __init__(self, **kwargs):
            super().__init__("my_node", allow_undeclared_parameters=False, **kwargs)
            self.config = declare_config(self, MyConfig)

Supported field types: ``bool``, ``int``, ``float``, ``str``, ``typing.Literal["a", "b", ...]``
(a string parameter whose choices are the literal's values), ``tuple[bool|int|float|str, ...]``,
the same with ``| None`` (optional: unset is ``None``), and nested frozen dataclasses (declared as
dotted names, ``noise.accel_noise_std``). A field's description, range and choices are its
:func:`~imu_ipp_ros.core.config.param_field` metadata, the same
:class:`~imu_ipp_ros.core.config.ParamSpec` the dataclass checks itself against in
``__post_init__`` (:func:`~imu_ipp_ros.core.config.check_fields`); a field without it is a
``TypeError``. An integer given for a float parameter (``-p rate:=2``) is accepted as
``2.0``. :func:`parameter_defaults` lists the dotted names and defaults, so a test can check that a
shipped YAML file and the dataclass agree.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import sys
import types
import typing
from collections.abc import Collection, Mapping
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.config import ParamSpec, field_spec, literal_choices, with_literal_choices
from ..core.errors import ConfigError

__all__ = [
    "check_no_unknown_overrides",
    "declare_config",
    "dotted_parameters",
    "parameter_defaults",
    "parameter_overrides",
]

T = TypeVar("T")

# Overrides that rclpy or the middleware consume themselves; never reported as misspelt.
_FOREIGN_PREFIXES = ("qos_overrides.",)
_INT_MAX = 2**63 - 1
_FLOAT_MAX = sys.float_info.max

_SCALAR_TYPES: dict[type, Parameter.Type] = {
    bool: Parameter.Type.BOOL,
    int: Parameter.Type.INTEGER,
    float: Parameter.Type.DOUBLE,
    str: Parameter.Type.STRING,
}
_ARRAY_TYPES: dict[type, Parameter.Type] = {
    bool: Parameter.Type.BOOL_ARRAY,
    int: Parameter.Type.INTEGER_ARRAY,
    float: Parameter.Type.DOUBLE_ARRAY,
    str: Parameter.Type.STRING_ARRAY,
}


def _literal_choices(tp: Any) -> tuple[str, ...]:
    """The values of a ``Literal[...]`` of strings (``()`` for any other type)."""
    values = literal_choices(tp)
    if not all(isinstance(v, str) for v in values):
        raise TypeError(f"unsupported parameter type {tp}: Literal values must be strings")
    return tuple(values)


def _resolve(tp: Any) -> tuple[Any, bool, bool]:
    """Split a field type into (element type, is_array, optional); ``Literal[str, ...]`` -> str."""
    optional = False
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        optional = len(args) < len(typing.get_args(tp))
        if len(args) != 1:
            raise TypeError(f"unsupported parameter type {tp}")
        tp = args[0]
        origin = typing.get_origin(tp)
    if origin is typing.Literal:
        _literal_choices(tp)
        return str, False, optional
    if origin is tuple:
        elems = typing.get_args(tp)
        if len(elems) != 2 or elems[1] is not Ellipsis or elems[0] not in _ARRAY_TYPES:
            raise TypeError(f"unsupported parameter type {tp}: use tuple[T, ...]")
        return elems[0], True, optional
    if tp in _SCALAR_TYPES or dataclasses.is_dataclass(tp):
        return tp, False, optional
    raise TypeError(f"unsupported parameter type {tp}")


def _fields(cls: type, prefix: str) -> list[tuple[str, dataclasses.Field[Any], Any]]:
    """(dotted name, field, resolved type) of every leaf field, nested dataclasses flattened."""
    hints = typing.get_type_hints(cls)
    out: list[tuple[str, dataclasses.Field[Any], Any]] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = f"{prefix}{f.name}"
        elem, _, _ = _resolve(hints[f.name])
        if dataclasses.is_dataclass(elem):
            out.extend(_fields(typing.cast(type, elem), name + "."))
        else:
            out.append((name, f, hints[f.name]))
    return out


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None


def dotted_parameters(values: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """A params file's nested ``ros__parameters`` mapping under the dotted names ROS gives its
    entries (``{"rrt_star": {"k": 6}}`` -> ``{"rrt_star.k": 6}``)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, Mapping):
            out.update(dotted_parameters(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def parameter_overrides(values: Mapping[str, Any]) -> list[Parameter]:
    """``parameter_overrides`` for a node built in-process from a nested ``ros__parameters``
    mapping, as a params file would set them (tuples as lists)."""
    return [
        Parameter(name, value=list(v) if isinstance(v, tuple) else v)
        for name, v in dotted_parameters(values).items()
    ]


def parameter_defaults(cls: type) -> dict[str, Any]:
    """Dotted parameter name -> default value (``None`` = required/unset) of a config dataclass."""
    return {name: _default(f) for name, f, _ in _fields(cls, "")}


def _descriptor(
    name: str, spec: ParamSpec, elem: type, ptype: Parameter.Type
) -> ParameterDescriptor:
    desc = ParameterDescriptor(
        name=name, type=ptype.value, description=spec.description, read_only=spec.read_only
    )
    if spec.choices:
        desc.additional_constraints = "one of: " + ", ".join(spec.choices)
    if elem is int and (spec.low is not None or spec.high is not None):
        # ROS ranges are closed: an open bound becomes the next integer inside it.
        lo, hi = -_INT_MAX, _INT_MAX
        if spec.low is not None:
            lo = math.floor(spec.low) + 1 if spec.low_open else math.ceil(spec.low)
        if spec.high is not None:
            hi = math.ceil(spec.high) - 1 if spec.high_open else math.floor(spec.high)
        desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=0)]
    elif elem is float and (spec.low is not None or spec.high is not None):
        # ROS ranges are closed: an open bound becomes the next float inside it.
        lo_f = -_FLOAT_MAX if spec.low is None else float(spec.low)
        hi_f = _FLOAT_MAX if spec.high is None else float(spec.high)
        if spec.low_open:
            lo_f = math.nextafter(lo_f, math.inf)
        if spec.high_open:
            hi_f = math.nextafter(hi_f, -math.inf)
        desc.floating_point_range = [FloatingPointRange(from_value=lo_f, to_value=hi_f, step=0.0)]
    return desc


def _coerce_int_override(node: Node, name: str, elem: type, is_array: bool) -> None:
    """Accept ``2`` for a float parameter (YAML and ``-p`` write integers without a dot)."""
    overrides: dict[str, Parameter] = node._parameter_overrides
    if elem is not float or name not in overrides:
        return
    value = overrides[name].value
    if not is_array and isinstance(value, int) and not isinstance(value, bool):
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(value))
    elif is_array and value is not None and all(isinstance(v, int) for v in value):
        overrides[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])


def _declare_one(node: Node, name: str, f: dataclasses.Field[Any], tp: Any, spec: ParamSpec) -> Any:
    elem, is_array, optional = _resolve(tp)
    spec = typing.cast(ParamSpec, with_literal_choices(spec, tp, name))
    ptype = (_ARRAY_TYPES if is_array else _SCALAR_TYPES)[elem]
    default = _default(f)
    _coerce_int_override(node, name, elem, is_array)
    descriptor = _descriptor(name, spec, elem, ptype)
    # Declare by type when the default cannot carry one (None, empty list); value stays None if
    # neither the default nor an override sets it.
    initial: Any = ptype if default is None or (is_array and len(default) == 0) else default
    if is_array and initial is not ptype:
        initial = list(initial)
    try:
        value = node.declare_parameter(name, initial, descriptor).value
    except InvalidParameterTypeException as err:
        given = node._parameter_overrides[name].value
        raise ConfigError(
            f"parameter '{name}' = {given!r} has the wrong type: expected {ptype.name.lower()} "
            f"({spec.description})"
        ) from err
    except InvalidParameterValueException as err:
        # The descriptor's range refused the value: the spec it came from says so in its words.
        given = node._parameter_overrides[name].value
        try:
            spec.check(f"parameter '{name}'", given)
        except ConfigError as refused:
            raise refused from err
        raise ConfigError(f"parameter '{name}' = {given!r} was refused: {err}") from err
    if value is None:
        if is_array and default is not None:
            return ()
        if optional:
            return None
        given = [k for k in node._parameter_overrides if k not in node._parameters]
        close = difflib.get_close_matches(name, given, n=1)
        hint = f" (a misspelling? '{close[0]}' is given but is no parameter)" if close else ""
        raise ConfigError(
            f"required parameter '{name}' is not set ({spec.description}){hint}; give it in the "
            f"params file or as --ros-args -p {name}:=<value>"
        )
    # The descriptor's range does not reach array elements, and its float bounds carry a tolerance.
    spec.check(f"parameter '{name}'", value)
    return tuple(value) if is_array else value


def check_no_unknown_overrides(node: Node, known: Collection[str] = ()) -> None:
    """Raise if a params-file key or ``-p`` override matches no declared parameter.

    Args:
        node: A node whose parameters are all declared.
        known: Further names to accept (parameters whose declaration was attempted but failed).

    Raises:
        ConfigError: Naming the unknown key, its value, the closest declared name and the list of
            declared parameters.
    """
    declared = set(node._parameters) | set(known)
    for name, override in node._parameter_overrides.items():
        if name in declared or name.startswith(_FOREIGN_PREFIXES):
            continue
        close = difflib.get_close_matches(name, sorted(declared), n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ""
        raise ConfigError(
            f"unknown parameter '{name}' = {override.value!r} for node '{node.get_name()}'{hint} "
            f"(declared: {', '.join(sorted(declared))})"
        )


def declare_config(
    node: Node,
    cls: type[T],
    *,
    prefix: str = "",
    check_unknown: bool = True,
) -> T:
    """Declare every field of ``cls`` as a parameter of ``node`` and build the config.

    Args:
        node: The node, created with ``allow_undeclared_parameters=False`` (the default).
        cls: A frozen config dataclass.
        prefix: Namespace of the parameters, e.g. ``"estimator."`` (empty: top level).
        check_unknown: Run :func:`check_no_unknown_overrides` afterwards; pass False when the node
            declares more configs and calls it itself at the end.

    Returns:
        The config instance (its ``__post_init__`` validated it).

    Raises:
        ConfigError: Unknown, missing, mistyped or out-of-range parameter, or the dataclass's own
            validation failed.
    """
    values: dict[str, Any] = {}
    first_error: ConfigError | None = None
    for name, f, tp in _fields(cls, ""):
        spec = field_spec(f)
        if spec is None:
            raise TypeError(f"config field '{name}' of {cls.__name__} has no ParamSpec")
        try:
            values[name] = _declare_one(node, prefix + name, f, tp, spec)
        except ConfigError as err:  # report a misspelt key first: it often explains a missing one
            first_error = first_error or err
    if check_unknown:
        check_no_unknown_overrides(node, [prefix + name for name in parameter_defaults(cls)])
    if first_error is not None:
        raise first_error
    return typing.cast(T, _build(cls, values, ""))


def _build(cls: type, values: Mapping[str, Any], prefix: str) -> Any:
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        elem, _, _ = _resolve(hints[f.name])
        if dataclasses.is_dataclass(elem):
            kwargs[f.name] = _build(typing.cast(type, elem), values, f"{prefix}{f.name}.")
        else:
            kwargs[f.name] = values[prefix + f.name]
    return cls(**kwargs)
