"""ros.topics is the one place a topic name is written."""

from __future__ import annotations

import ast
from pathlib import Path

import imu_ipp_ros
from imu_ipp_ros.ros import topics

PACKAGE = Path(imu_ipp_ros.__file__).parent


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the string constants that are docstrings (module, class, function, attribute)."""
    ids = set()
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list):
            for stmt in body:
                if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant):
                    ids.add(id(stmt.value))
    return ids


def test_no_module_writes_a_topic_name_of_its_own() -> None:
    """Outside ros/topics.py no string literal in the package (docstrings aside) is one of the
    topic names, so a rename happens in one place."""
    names = {getattr(topics, n) for n in topics.__all__}
    assert len(names) == len(topics.__all__), "two constants share a topic name"
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if path == PACKAGE / "ros" / "topics.py":
            continue
        tree = ast.parse(path.read_text())
        docs = _docstrings(tree)
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and node.value in names and id(node) not in docs:
                found.append(f"{path.relative_to(PACKAGE)}:{node.lineno} {node.value!r}")
    assert not found, found


def test_the_search_sees_a_literal_topic_name() -> None:
    """The check above finds a topic literal where there is one (it can fail)."""
    tree = ast.parse(f'"""doc {topics.IMU}"""\nx = {topics.IMU!r}\n')
    docs = _docstrings(tree)
    literals = [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and id(n) not in docs]
    assert [n.value for n in literals] == [topics.IMU]
