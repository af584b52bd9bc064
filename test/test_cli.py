"""The ``imu-ipp`` command line: sub-commands start and bad input ends with a one-line error."""

from __future__ import annotations

from pathlib import Path

import pytest

from imu_ipp_ros.cli import main


def test_estimator_only_demo_writes_its_figure(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`imu-ipp demo --estimator-only` runs the ESKF alone and saves the standard-deviation plot."""
    code = main(["demo", "--estimator-only", "--duration", "6", "--out", str(tmp_path)])
    assert code == 0
    assert (tmp_path / "experiments.estimator_demo.png").stat().st_size > 10_000
    assert "bias" in capsys.readouterr().out.lower()


def test_package_errors_end_the_command_with_exit_code_2(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """An error of the package's tree (here a node budget below 2) is one line on stderr, exit 2."""
    code = main(["bench", "plan", "--planner", "rrt_star", "--nodes", "1", "--json"])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("imu-ipp: error:") and "nodes" in err.lower()


def test_demo_takes_verbose() -> None:
    """`imu-ipp demo --verbose` asks for one progress line per published stretch; off by default."""
    from imu_ipp_ros.cli import build_parser

    assert build_parser().parse_args(["demo", "--verbose"]).verbose is True
    assert build_parser().parse_args(["demo"]).verbose is False


def test_an_out_that_is_a_file_or_a_garbage_manifest_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--out` naming a file, and `--resume` on a study.json that is not JSON: a one-line error
    naming it, exit 2, before any run (both were tracebacks)."""
    afile = tmp_path / "afile"
    afile.write_text("")
    code = main(["experiment", "adaptive-vs-position", "--runs", "1", "--out", str(afile)])
    assert code == 2
    assert f"--out {afile} is a file, not a directory" in capsys.readouterr().err
    (tmp_path / "study").mkdir()
    (tmp_path / "study" / "study.json").write_text("{not json")
    args = ["experiment", "adaptive-vs-position", "--runs", "1", "--resume"]
    code = main([*args, "--out", str(tmp_path / "study")])
    assert code == 2
    err = capsys.readouterr().err
    assert "study.json is not a study manifest" in err and "Traceback" not in err
