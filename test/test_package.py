"""Package-level properties: core stays ROS-free, and colcon builds and installs the executables."""

from __future__ import annotations

import ast
import os
import pkgutil
import shutil
import subprocess
import sys
from collections.abc import Collection, Mapping
from pathlib import Path

import imu_ipp_ros.core

REPO = Path(__file__).resolve().parents[1]
EXECUTABLES = ("planner_node", "replay_node", "estimator_node", "arm_sim_node", "imu-ipp")


# Top-level packages that core must never load: ROS, ament, plotting, the study harness's tools.
FORBIDDEN_IN_CORE = (
    "rclpy",
    "ament_index_python",
    "matplotlib",
    "dask",
    "distributed",
    "tqdm",
)

# The layers, lowest first; a module may import its own layer and the layers below, never above.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("core.so3", "core.so3_compiled", "core.errors", "core.checks", "core.config"),
    ("core.estimation", "core.trajectories"),
    ("core.planning", "core.arm"),
    ("experiments", "ros"),
    ("demo", "demo_animation", "demo_driver", "demo_figure", "demo_progress", "cli"),
)


def _modules() -> dict[str, Path]:
    """Every module of the package by dotted name, with its source file."""
    package = REPO / "imu_ipp_ros"
    out = {}
    for path in sorted(package.rglob("*.py")):
        parts = path.relative_to(REPO).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name: str, path: Path, modules: Collection[str]) -> set[str]:
    """The package modules ``name`` imports anywhere in its source (function-local and
    ``TYPE_CHECKING`` imports included: a cycle hidden in a function is still a cycle)."""
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base[: len(base) - node.level + (1 if is_package else 0)]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            # ``from pkg import sub`` imports the submodule ``pkg.sub`` when there is one.
            targets = [
                f"{module}.{alias.name}" if f"{module}.{alias.name}" in modules else module
                for alias in node.names
            ]
        else:
            continue
        found.update(t for t in targets if t in modules and t != name)
    return found


def _import_graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _external_imports(path: Path) -> set[str]:
    """Top-level names of everything a source file imports absolutely (anywhere in it)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return names


MAX_MODULE_LINES = 450
"""Issue 10: a module with one job reads in one sitting; a longer one holds two jobs to split."""


def test_no_module_is_longer_than_the_limit() -> None:
    """Every module of the package has at most ``MAX_MODULE_LINES`` lines."""
    lengths = {name: len(path.read_text().splitlines()) for name, path in _modules().items()}
    too_long = {name: n for name, n in lengths.items() if n > MAX_MODULE_LINES}
    assert not too_long, f"modules over {MAX_MODULE_LINES} lines: {too_long}"


def test_core_loads_no_ros_ament_plotting_or_harness_module() -> None:
    """Importing imu_ipp_ros.core and then every core module (in a fresh interpreter) loads no
    rclpy, ament_index_python, matplotlib, dask, distributed, tqdm nor any message package."""
    modules = [
        m.name for m in pkgutil.walk_packages(imu_ipp_ros.core.__path__, prefix="imu_ipp_ros.core.")
    ]
    assert len(modules) >= 3
    code = (
        "import importlib, sys\n"
        "import imu_ipp_ros.core\n"
        f"for name in {modules!r}:\n"
        "    importlib.import_module(name)\n"
        f"forbidden = {FORBIDDEN_IN_CORE!r}\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in forbidden or m.endswith('_msgs'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "", f"core pulled in: {out.stdout.strip()}"


def test_no_core_source_imports_ros_ament_plotting_or_harness_anywhere() -> None:
    """Not even a function-local import in core names rclpy, ament_index_python, matplotlib,
    dask, distributed or tqdm (so no call path of core can load them either)."""
    bad = {
        str(path.relative_to(REPO)): sorted(_external_imports(path) & set(FORBIDDEN_IN_CORE))
        for name, path in _modules().items()
        if name.startswith("imu_ipp_ros.core")
    }
    assert not {k: v for k, v in bad.items() if v}


def _cycle(graph: Mapping[str, Collection[str]]) -> list[str] | None:
    """One cycle of a directed graph (its nodes in order, the first repeated at the end)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(node: str, path: list[str]) -> list[str] | None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state:
                found = visit(nxt, [*path, nxt])
                if found:
                    return found
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state:
            found = visit(start, [start])
            if found:
                return found
    return None


def test_cycle_finder_finds_a_cycle_and_accepts_a_dag() -> None:
    """The checker itself: a three-module ring is reported, a diamond is not."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"d"}, "c": {"d"}, "d": set()}) is None


def test_no_import_cycle_among_the_package_modules() -> None:
    """The module import graph (every import statement, function-local ones included) is acyclic."""
    graph = _import_graph()
    assert len(graph) > 40
    assert _cycle(graph) is None, f"import cycle: {' -> '.join(_cycle(graph) or [])}"


def _layer(module: str) -> int | None:
    """The layer of a module (``None`` for the package roots ``imu_ipp_ros`` and ``.core``)."""
    rel = module.removeprefix("imu_ipp_ros").lstrip(".")
    for rank, names in enumerate(LAYERS):
        if any(rel == n or rel.startswith(n + ".") for n in names):
            return rank
    return None


def test_layers_point_one_way() -> None:
    """core.{so3, so3_compiled, errors, checks, config} <- core.{estimation, trajectories} <- core.{planning,
    arm} <- {experiments, ros} <- {demo, cli}: no module imports a layer above its own, so core
    never imports experiments or ros; every module has a layer."""
    graph = _import_graph()
    unplaced = [
        m for m in graph if _layer(m) is None and m not in ("imu_ipp_ros", "imu_ipp_ros.core")
    ]
    assert not unplaced, f"modules outside every layer: {unplaced}"
    upward = sorted(
        f"{m} -> {t}"
        for m, targets in graph.items()
        for t in targets
        if _layer(m) is not None and _layer(t) is not None and _layer(t) > _layer(m)  # type: ignore[operator]
    )
    assert not upward, f"imports against the layers: {upward}"
    roots = {t for t in graph["imu_ipp_ros.core"] if _layer(t) is not None}
    assert all(_layer(t) <= 2 for t in roots)  # type: ignore[operator]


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
