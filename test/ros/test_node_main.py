"""The shared console-script main: how nodes start and stop as processes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path


def _start(args: list[str]) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env=env,
    )  # fmt: skip


def _wait_for_line(proc: subprocess.Popen[str], text: str, timeout: float) -> list[str]:
    lines: list[str] = []
    end = time.monotonic() + timeout
    assert proc.stdout is not None
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    raise AssertionError(f"{text!r} never printed: {''.join(lines)}")


def test_two_sigints_while_replaying_end_the_process_quietly(bags_dir: Path) -> None:
    """Ctrl-C twice in a row while a bag plays: exit code 0, no traceback, no "publisher's
    context is invalid" from the playback thread (both were printed before)."""
    proc = _start(
        ["imu_ipp_ros.ros.replay_node", "--ros-args", "-p",
         f"bag_path:={bags_dir / 'phidgets_imu_upside_down'}", "-p", "progress_period:=0.2"]
    )  # fmt: skip
    try:
        _wait_for_line(proc, "played", 60.0)
        proc.send_signal(signal.SIGINT)
        time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    assert "Traceback" not in out and "context is invalid" not in out, out


def test_a_missing_params_file_is_one_line_and_exit_2(tmp_path: Path) -> None:
    """--params-file naming a file that does not exist: exit code 2 and one line, no traceback."""
    proc = subprocess.run(
        [sys.executable, "-m", "imu_ipp_ros.ros.replay_node", "--ros-args", "--params-file",
         str(tmp_path / "nowhere.yaml")],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "nowhere.yaml" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def _run(args: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], capture_output=True, text=True, timeout=60)


def test_an_empty_parameter_value_is_one_line_and_exit_2() -> None:
    """``-p bag_path:=`` (an empty value) names the parameter in one line, exit code 2."""
    proc = _run(["imu_ipp_ros.ros.replay_node", "--ros-args", "-p", "bag_path:="])
    assert proc.returncode == 2, proc.stderr
    assert "parameter 'bag_path' is given an empty value" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


def test_a_params_file_for_another_node_key_is_an_error_listing_its_keys(tmp_path: Path) -> None:
    """A params file under ``estimator:`` (not ``estimator_node:``) used to be ignored silently,
    the node running on its defaults; now it is exit 2 naming the keys the file has."""
    params = tmp_path / "estimator.yaml"
    params.write_text("estimator:\n  ros__parameters:\n    max_dt: 0.2\n")
    proc = _run(["imu_ipp_ros.ros.estimator_node", "--ros-args", "--params-file", str(params)])
    assert proc.returncode == 2, proc.stderr
    assert "configures no parameter of node '/estimator_node'" in proc.stderr
    assert "['estimator']" in proc.stderr and "Traceback" not in proc.stderr
