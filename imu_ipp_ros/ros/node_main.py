"""The ``main()`` every console-script node shares, after the rclpy Jazzy demos.

``rclpy.init()``; build the node; spin; on ``KeyboardInterrupt`` / ``ExternalShutdownException``
leave quietly; finally ``destroy_node()`` and ``rclpy.try_shutdown()``. Errors of the package's tree
raised while building the node (a misspelt or out-of-range parameter, an unreadable bag) are logged
as one line and end the process with exit code 2, without a traceback.

A node that finishes on its own (the replay at the end of a bag) sets an integer attribute
``exit_code`` (``None`` while running); the loop then stops and ``main`` returns it. Usage::

    def main(argv: Sequence[str] | None = None) -> int:
        return run_node(MyNode, argv)
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.logging import get_logger
from rclpy.node import Node

from ..core.errors import ImuIppError

__all__ = ["EXIT_CONFIG_ERROR", "run_node"]

EXIT_CONFIG_ERROR = 2
_POLL_S = 0.1  # how often the spin loop checks ``exit_code`` [s]


def run_node(
    node_factory: Callable[[], Node], argv: Sequence[str] | None = None, *, threads: int = 2
) -> int:
    """Initialise rclpy, build and spin one node until shutdown or until it sets ``exit_code``.

    Args:
        node_factory: Builds the node (typically the node class); called after ``rclpy.init``.
        argv: Command line (``sys.argv`` when ``None``), including ``--ros-args ...``.
        threads: Executor threads (a MultiThreadedExecutor, so slow callbacks do not block
            services).

    Returns:
        The process exit code: 0 on a clean stop, 2 on a configuration/start-up error, or the
        node's own ``exit_code``.
    """
    rclpy.init(args=list(argv) if argv is not None else sys.argv)
    node: Node | None = None
    code = 0
    try:
        node = node_factory()
        executor = MultiThreadedExecutor(num_threads=threads)
        executor.add_node(node)
        while rclpy.ok():
            exit_code = getattr(node, "exit_code", None)
            if exit_code is not None:
                code = int(exit_code)
                break
            executor.spin_once(timeout_sec=_POLL_S)
        executor.shutdown(timeout_sec=1.0)
    except ImuIppError as err:
        name = getattr(node_factory, "__name__", "node")
        get_logger(name).fatal(f"{err}")
        code = EXIT_CONFIG_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
