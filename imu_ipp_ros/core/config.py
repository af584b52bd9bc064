"""The package's one configuration loader: YAML files, their search path, and typed dataclasses.

* **Files.** :func:`config_path` finds ``config/<name>`` on one search path (:func:`config_dirs`):
  the source tree (a development or editable install), then ``share/imu_ipp_ros/config`` under
  every prefix of ``$AMENT_PREFIX_PATH`` (a colcon or apt install; the variable is read, ament is
  never imported), then under ``sys.prefix`` (a pip install). :func:`read_yaml` reads a file's
  top-level mapping and :func:`deep_merge` lays one mapping over another.
* **Fields.** :func:`param_field` declares a dataclass field together with its
  :class:`ParamSpec` (description with the unit, allowed range or choices, read-only). A config
  dataclass calls :func:`check_fields` in ``__post_init__``, which converts every field to its
  annotated type and checks it against its spec; ``ros/params.py`` turns the same specs into the
  ROS ``ParameterDescriptor``\\ s, so the check and the declared range have one source.
* **Construction.** :func:`from_mapping` builds a frozen dataclass from a mapping, recursing into
  nested dataclasses and converting YAML values to the annotated types; :func:`load_config` does it
  for a whole file. An unknown key is a :class:`ConfigError` naming it with its dotted path, the
  closest valid key ("did you mean") and every valid key.

This module imports only the standard library, PyYAML and :mod:`.errors`, so every layer may use it.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
import numbers
import os
import re
import sys
import types
import typing
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .errors import ConfigError, ImuIppError

__all__ = [
    "PACKAGE",
    "ParamSpec",
    "check_fields",
    "check_keys",
    "config_dirs",
    "config_path",
    "deep_merge",
    "effective_spec",
    "field_spec",
    "from_mapping",
    "literal_choices",
    "load_config",
    "param_field",
    "read_yaml",
    "with_literal_choices",
]

PACKAGE = "imu_ipp_ros"

T = TypeVar("T")

# The metadata key under which param_field stores a field's ParamSpec.
_SPEC_KEY = "param"
# PyYAML reads YAML 1.1, where an exponent needs a sign and a dot ("1.0e+6"): "1.0e6" or "1e-3"
# arrive as strings. A float field takes such a decimal string as its number (never "nan" or "inf").
_DECIMAL = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


# -- files ----------------------------------------------------------------------------------------
def config_dirs() -> list[Path]:
    """Where ``config/`` files are looked for, in order (see the module docstring)."""
    dirs = [Path(__file__).resolve().parents[2] / "config"]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share" / PACKAGE / "config")
    dirs.append(Path(sys.prefix) / "share" / PACKAGE / "config")
    return list(dict.fromkeys(dirs))


def config_path(name: str) -> Path:
    """The path of ``config/<name>`` (e.g. ``"planner.yaml"``, ``"experiments/common.yaml"``):
    the first match on :func:`config_dirs`.

    Raises:
        ConfigError: when no candidate exists (the message lists where it looked).
    """
    candidates = [folder / name for folder in config_dirs()]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ConfigError(f"config file {name!r} not found; looked in {[str(c) for c in candidates]}")


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML file's top-level mapping (``{}`` for an empty file).

    Raises:
        ConfigError: when the file cannot be read, is not YAML, or does not hold a mapping.
    """
    try:
        with Path(path).open() as stream:
            data = yaml.safe_load(stream)
    except OSError as err:
        raise ConfigError(f"cannot read config file {str(path)!r}: {err}") from err
    except yaml.YAMLError as err:
        raise ConfigError(f"config file {str(path)!r} is not valid YAML: {err}") from err
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(
            f"config file {str(path)!r} must hold a mapping, got {type(data).__name__}"
        )
    return data


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``override`` laid over it; nested mappings are merged key by key."""
    out = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = value
    return out


# -- field specs ----------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """What a config field admits, and how it appears as a ROS parameter.

    Attributes:
        description: What the field is, with its unit, e.g. ``"Playback speed factor [-]"``.
        low: Smallest allowed value (a number, or each element of a numeric tuple); ``None`` = none.
            NaN and infinity are never allowed.
        high: Largest allowed value; ``None`` = none.
        choices: Allowed values of a string field; empty = any (a ``Literal`` field's values are
            its choices without being listed here).
        read_only: True where a change needs a restart (the default): the ROS parameter server
            then refuses ``ros2 param set``.
        low_open: ``low`` itself is excluded (``> low``, e.g. a positive duration).
        high_open: ``high`` itself is excluded (``< high``).
    """

    description: str
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    read_only: bool = True
    low_open: bool = False
    high_open: bool = False

    def allowed(self) -> str:
        """The allowed values in words, for messages: ``one of 'a', 'b'`` or ``(0, 10]``."""
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.low is None else f"{self.low:g}"
        hi = "inf" if self.high is None else f"{self.high:g}"
        opening = "(" if self.low_open or self.low is None else "["
        closing = ")" if self.high_open or self.high is None else "]"
        return f"{opening}{lo}, {hi}{closing}"

    def admits(self, item: Any) -> bool:
        """Whether one value (not a tuple) lies in the range or among the choices."""
        if self.choices:
            return item in self.choices
        if isinstance(item, str | bool) or not isinstance(item, numbers.Real):
            return True  # a range constrains numbers only; the type check is check_fields'
        x = float(item)
        if not math.isfinite(x):
            return False  # no config value is NaN or infinite
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            return False
        return self.high is None or not (x > self.high or (self.high_open and x == self.high))

    def check(self, name: str, value: Any) -> None:
        """Raise unless ``value`` (each element of a tuple or list) is admitted.

        Raises:
            ConfigError: ``<name> = <value> is out of range: allowed <range> (<description>)``.
        """
        items = value if isinstance(value, tuple | list) else (value,)
        if not all(self.admits(item) for item in items):
            what = f" ({self.description})" if self.description else ""
            raise ConfigError(f"{name} = {value!r} is out of range: allowed {self.allowed()}{what}")


def param_field(
    default: Any,
    description: str,
    *,
    low: float | None = None,
    high: float | None = None,
    choices: tuple[str, ...] = (),
    read_only: bool = True,
    low_open: bool = False,
    high_open: bool = False,
    default_factory: Any = None,
) -> Any:
    """A dataclass field carrying its :class:`ParamSpec` (arguments as there).

    ``default=None`` on a field that is not ``Optional`` makes the parameter required (ROS);
    ``default_factory`` replaces ``default`` for mutable defaults (arrays).

    Returns:
        A ``dataclasses.field`` to assign in the class body.
    """
    spec = ParamSpec(description, low, high, tuple(choices), read_only, low_open, high_open)
    if default_factory is not None:
        return dataclasses.field(default_factory=default_factory, metadata={_SPEC_KEY: spec})
    return dataclasses.field(default=default, metadata={_SPEC_KEY: spec})


def field_spec(f: dataclasses.Field[Any]) -> ParamSpec | None:
    """The :class:`ParamSpec` of a field declared with :func:`param_field` (else ``None``)."""
    spec = f.metadata.get(_SPEC_KEY)
    return spec if isinstance(spec, ParamSpec) else None


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _optional(tp: Any) -> tuple[Any, bool]:
    """``(T, True)`` for ``T | None``; ``(tp, False)`` otherwise."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(args) < len(typing.get_args(tp)):
            return args[0], True
    return tp, False


def literal_choices(tp: Any) -> tuple[Any, ...]:
    """The values of a ``Literal[...]`` type (or ``T | None`` of one); ``()`` for other types."""
    tp, _ = _optional(tp)
    return typing.get_args(tp) if typing.get_origin(tp) is typing.Literal else ()


def effective_spec(f: dataclasses.Field[Any], tp: Any) -> ParamSpec | None:
    """The field's :class:`ParamSpec` (see :func:`with_literal_choices`)."""
    return with_literal_choices(field_spec(f), tp, f.name)


def with_literal_choices(spec: ParamSpec | None, tp: Any, name: str) -> ParamSpec | None:
    """``spec`` with the values of a ``Literal`` type ``tp`` as its choices (when it lists none);
    a spec with only those choices when there is no spec; ``spec`` itself for other types.

    Raises:
        TypeError: when the spec's choices are not all values of the ``Literal``.
    """
    literal = literal_choices(tp)
    if not literal:
        return spec
    if spec is None:
        return ParamSpec("", choices=literal)
    if spec.choices and not set(spec.choices) <= set(literal):
        raise TypeError(f"choices {spec.choices} of {name!r} are not values of {tp}")
    return dataclasses.replace(spec, choices=spec.choices or literal)


def _convert(tp: Any, value: Any, path: str) -> Any:
    """``value`` as the annotated type ``tp``: nested dataclasses from mappings, tuples from
    lists, ``float`` from any real number (or a decimal string, see ``_DECIMAL``), ``int`` from
    integers; other types pass unchanged."""
    tp, optional = _optional(tp)
    if value is None and optional:
        return None
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return value if isinstance(value, tp) else from_mapping(tp, value, path)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{path} must be a list, got {value!r}")
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, f"{path}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{path} must be a list of {len(args)} entries, got {value!r}")
        return tuple(
            _convert(a, v, f"{path}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if tp is float:
        if isinstance(value, str) and _DECIMAL.fullmatch(value.strip()):
            return float(value)
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ConfigError(f"{path} must be a number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ConfigError(f"{path} must be an integer, got {value!r}")
        return int(value)
    if tp is bool and not isinstance(value, bool):
        raise ConfigError(f"{path} must be true or false, got {value!r}")
    if (tp is str or origin is typing.Literal) and not isinstance(value, str):
        raise ConfigError(f"{path} must be a string, got {value!r}")
    return value


def check_fields(obj: Any, section: str = "") -> None:
    """Convert every field of the dataclass instance ``obj`` to its annotated type and check it
    against its :class:`ParamSpec` and, for a ``Literal`` field, against the literal's values.

    Call it first in ``__post_init__`` (frozen dataclasses too: converted values are set with
    ``object.__setattr__``); nested dataclass fields have checked themselves, and ``None`` is
    "unset" (an optional field, or a required ROS parameter that ``ros/params.py`` reports).

    Args:
        obj: The dataclass instance.
        section: Prefix of the names in messages, e.g. ``"rrt_star"`` gives ``rrt_star.k``.

    Raises:
        ConfigError: naming the field, the value and what is allowed.
    """
    cls: type = type(obj)
    hints = _type_hints(cls)
    for f in dataclasses.fields(obj):
        tp, value = hints[f.name], getattr(obj, f.name)
        if value is None or dataclasses.is_dataclass(_optional(tp)[0]):
            continue
        name = f"{section}.{f.name}" if section else f.name
        converted = _convert(tp, value, name)
        spec = effective_spec(f, tp)
        if converted is not None and spec is not None:
            spec.check(name, converted)
        if converted is not value:
            object.__setattr__(obj, f.name, converted)


# -- construction ---------------------------------------------------------------------------------
def check_keys(data: Mapping[str, Any], valid: Collection[str], where: str = "") -> None:
    """Raise on the first key of ``data`` that is not in ``valid``.

    Raises:
        ConfigError: ``unknown key '<where>.<key>' (did you mean '<closest>'?); valid keys: [...]``.
    """
    for key in data:
        if key not in valid:
            path = f"{where}.{key}" if where else str(key)
            close = difflib.get_close_matches(str(key), sorted(valid), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"unknown key {path!r}{hint}; valid keys: {sorted(valid)}")


def from_mapping(cls: type[T], data: Any, where: str = "") -> T:
    """Build the dataclass ``cls`` from a mapping of its field names, recursively.

    Missing keys keep their defaults; values are converted to the annotated types (nested
    dataclasses, tuples, numbers) and then validated by ``cls`` itself.

    Args:
        cls: A dataclass type.
        data: Its fields by name (``None``: all defaults).
        where: Dotted path of ``data`` for messages (``"rrt_star"``; empty at the top level).

    Raises:
        ConfigError: on a non-mapping, an unknown key (see :func:`check_keys`), a value of the
            wrong type, or a value ``cls`` rejects (any of the package's errors, re-raised as a
            ConfigError with ``where`` in front unless the message already names the field).
    """
    if not (dataclasses.is_dataclass(cls) and isinstance(cls, type)):
        raise TypeError(f"{cls!r} is not a dataclass type")
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where or cls.__name__} must be a mapping of its keys, got {data!r}")
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    check_keys(data, fields, where)
    required = [
        f.name
        for f in dataclasses.fields(cls)
        if f.init
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
        and f.name not in data
    ]
    if required:
        names = [f"{where}.{name}" if where else name for name in required]
        raise ConfigError(f"missing required key(s) {names}")
    hints = _type_hints(cls)
    kwargs = {
        key: _convert(hints[key], value, f"{where}.{key}" if where else key)
        for key, value in data.items()
    }
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except ImuIppError as err:
        raise ConfigError(f"{where or cls.__name__}: {err}") from err


def load_config(cls: type[T], path: str | Path) -> T:
    """The dataclass ``cls`` from a whole YAML file (its top-level keys are the fields).

    Raises:
        ConfigError: as :func:`read_yaml` and :func:`from_mapping`, with the file named in front.
    """
    data = read_yaml(path)
    try:
        return from_mapping(cls, data)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from err
