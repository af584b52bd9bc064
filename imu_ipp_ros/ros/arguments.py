"""Checks of a node's command line that rcl makes badly or not at all.

rcl rejects an empty ``-p name:=`` or a missing ``--params-file`` with a C error on two log lines
(and, before this module, a Python traceback), and it silently ignores a params file whose node key
is not the node's (``estimator:`` for ``estimator_node``): the node runs on its defaults. So:

* :func:`check_ros_arguments`, before ``rclpy.init``: every ``-p`` is ``name:=value`` with a
  value, every ``--params-file`` exists and is a YAML mapping of node keys to ``ros__parameters``;
* :func:`check_params_files_apply`, once the node exists: every params file names this node under
  one of its keys (its name, its fully qualified name, or a wildcard such as ``/**``), else the
  error lists the keys the file has.

Each raises :class:`~imu_ipp_ros.core.errors.ConfigError` with one line naming the argument, so the
node's ``main`` exits 2 with that line.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import yaml

from ..core.errors import ConfigError

__all__ = ["check_params_files_apply", "check_ros_arguments", "params_files"]

_END_OF_ROS_ARGS = "--"


def _ros_arguments(argv: Sequence[str]) -> list[str]:
    """The arguments inside ``--ros-args ... [--]`` sections."""
    out: list[str] = []
    inside = False
    for arg in argv:
        if arg == "--ros-args":
            inside = True
        elif arg == _END_OF_ROS_ARGS:
            inside = False
        elif inside:
            out.append(arg)
    return out


def _pairs(args: list[str], flags: tuple[str, ...]) -> list[str]:
    """The values following any of ``flags`` (a flag without a value gives ``""``)."""
    return [args[k + 1] if k + 1 < len(args) else "" for k, a in enumerate(args) if a in flags]


def params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths of the command line, in order."""
    return _pairs(_ros_arguments(argv), ("--params-file",))


def _node_keys(path: str) -> list[str]:
    """The node keys of a params file.

    Raises:
        ConfigError: the file is missing, unreadable, not YAML, or not ``{node: {ros__parameters:
            {...}}}``.
    """
    file = Path(path)
    if not path or not file.is_file():
        raise ConfigError(f"--params-file '{path}' does not exist (or is not a file)")
    try:
        data = yaml.safe_load(file.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ConfigError(f"--params-file '{path}' is not readable YAML: {first}") from None
    if not isinstance(data, dict) or not data:
        raise ConfigError(
            f"--params-file '{path}' must map node names to 'ros__parameters:' sections, "
            f"got {type(data).__name__}"
        )
    for key, section in data.items():
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise ConfigError(
                f"--params-file '{path}': node key '{key}' has no 'ros__parameters:' section"
            )
    return [str(k) for k in data]


def check_ros_arguments(argv: Sequence[str]) -> None:
    """Check the ``-p`` overrides and ``--params-file`` paths before rcl parses them.

    Raises:
        ConfigError: naming the argument: ``-p`` without ``name:=value`` or with an empty value,
            or a params file that is missing or malformed.
    """
    args = _ros_arguments(argv)
    for rule in _pairs(args, ("-p", "--param")):
        name, sep, value = rule.partition(":=")
        if not sep or not name:
            raise ConfigError(f"-p '{rule}' must be name:=value")
        if not value.strip():
            raise ConfigError(
                f"parameter '{name}' is given an empty value (-p {rule}): give one, e.g. "
                f"-p {name}:=<value> (or -p {name}:=\"''\" for an empty string)"
            )
    for path in params_files(argv):
        _node_keys(path)


def _key_pattern(key: str) -> re.Pattern[str]:
    """A params-file node key as a regex over fully qualified node names (a leading ``/`` is
    implied; ``*`` in a name: any characters but ``/``; a ``**`` segment: any namespaces)."""
    regex = ""
    for segment in key.strip("/").split("/"):
        if segment == "**":
            regex += "(/[^/]+)*"
        else:
            regex += "/" + re.escape(segment).replace(r"\*", "[^/]*")
    return re.compile(regex)


def check_params_files_apply(fully_qualified_name: str, argv: Sequence[str]) -> None:
    """Every params file has a node key that applies to this node.

    Args:
        fully_qualified_name: The node's name with its namespace, e.g. ``/estimator_node``.
        argv: The command line.

    Raises:
        ConfigError: a params file configures only other nodes (the keys it has are listed).
    """
    for path in params_files(argv):
        keys = _node_keys(path)
        if not any(_key_pattern(k).fullmatch(fully_qualified_name) for k in keys):
            raise ConfigError(
                f"--params-file '{path}' configures no parameter of node "
                f"'{fully_qualified_name}': its node keys are {keys} (use "
                f"'{fully_qualified_name.rsplit('/', 1)[-1]}:' or '/**:')"
            )
