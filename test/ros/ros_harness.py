"""In-process rclpy test harness: one rclpy context per test and an executor spun in a thread.

``ros`` gives a :class:`RosHarness`: build nodes with ``ros.add(NodeClass, parameter_overrides=[...])``
(the harness passes its context), wait for conditions with ``ros.wait_for(predicate, timeout)``,
call a Trigger service with ``ros.trigger(name)``. Everything is destroyed after the test.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

N = TypeVar("N", bound=Node)


class RosHarness:
    """Nodes on a private context, spun by a SingleThreadedExecutor in a background thread."""

    def __init__(self) -> None:
        self.context = Context()
        # A domain of its own (101..200, apart from conftest's 1..100 that other suites use), so
        # a concurrently running suite or demo on this host cannot feed /clock or /imu into ours.
        self.domain_id = 101 + os.getpid() % 100
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self.processes: list[subprocess.Popen[str]] = []
        self._logs: dict[int, Any] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok() and not self._stop.is_set():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:  # the context went down while spinning
                if self.context.ok():
                    raise

    def add(self, factory: Callable[..., N], **kwargs: Any) -> N:
        """Build a node on the harness context and spin it."""
        node = factory(context=self.context, **kwargs)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str) -> Node:
        """A plain helper node (for subscriptions and clients)."""
        return self.add(Node, node_name=name)

    @staticmethod
    def wait_for(predicate: Callable[[], bool], timeout: float) -> bool:
        """Poll ``predicate`` until it holds or ``timeout`` [s] passes; returns its last value."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return True
            time.sleep(0.01)
        return predicate()

    def trigger(self, service: str, timeout: float = 10.0) -> Trigger.Response:
        """Call a std_srvs/Trigger service and return its response."""
        client = self.node(f"client_{len(self.nodes)}").create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=timeout), f"service {service} not available"
        future = client.call_async(Trigger.Request())
        assert self.wait_for(future.done, timeout), f"service {service} did not answer"
        result = future.result()
        assert result is not None
        return result

    def process(self, module: str, *ros_args: str) -> subprocess.Popen[str]:
        """Start ``python -m module --ros-args ...`` (a node's real ``main``: its own executor)
        on this harness's ROS domain; :meth:`output` gives what it printed so far."""
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id), PYTHONUNBUFFERED="1")
        # A file, not a pipe: it never fills up; closed with the harness.
        log = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115
        proc = subprocess.Popen(
            [sys.executable, "-m", module, "--ros-args", *ros_args],
            stdout=log, stderr=subprocess.STDOUT, text=True, env=env,
        )  # fmt: skip
        self.processes.append(proc)
        self._logs[proc.pid] = log
        return proc

    def output(self, proc: subprocess.Popen[str]) -> str:
        """Everything ``proc`` (from :meth:`process`) has printed so far."""
        log = self._logs[proc.pid]
        log.flush()
        log.seek(0)
        return log.read()

    def close(self) -> None:
        # Stop spinning before destroying anything: a callback still running on the spin thread
        # would otherwise publish through a destroyed node (InvalidHandle).
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
        for log in self._logs.values():
            log.close()
        self._stop.set()
        self._thread.join(timeout=2.0)
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self.executor.shutdown(timeout_sec=1.0)
