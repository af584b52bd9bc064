"""The ``main()`` every console-script node shares, after the rclpy Jazzy demos.

``rclpy.init()``; build the node; spin; on ``KeyboardInterrupt`` / ``ExternalShutdownException``
leave quietly; finally ``destroy_node()`` and ``rclpy.try_shutdown()``. Errors of the package's tree
raised while building the node (a misspelt or out-of-range parameter, an unreadable bag) and the
command-line checks of :mod:`.arguments` (an empty ``-p name:=``, a missing params file, a params
file for other nodes only) are logged as one line and end the process with exit code 2, without a
traceback.
SIGINT and SIGTERM are the node's own (rclpy's handlers are not installed): each only asks the spin
loop to stop, so a Ctrl-C while the node is still being built, or a second one while it shuts down,
ends it quietly, and the node's threads never publish through a context a signal already shut down
("publisher's context is invalid").

The executor is a ``SingleThreadedExecutor``, for every node. Jazzy's ``MultiThreadedExecutor``
hands each callback to a thread pool through a future and rebuilds its wait set for every one: on
the real 250 Hz ``phidgets_imu_upside_down`` bag the estimator fell 1.6 s (p50) to 3.8 s (p99)
behind and its queue overflowed (the "IMU gap" warnings of issue 14), while one thread kept the lag
at a few milliseconds (``bench/bench_estimator_rate.py``). No callback of ours blocks: the planner
plans in its own worker thread and the replay plays from its own threads, so services and timers
stay responsive with one executor thread, and a node's callbacks never run concurrently (no locks
between them). ``rclpy.experimental.EventsExecutor`` would be faster still, but on this rclpy it
aborted the process ("terminate called without an active exception") with a subscription that
takes ``MessageInfo``, which the nodes use to measure their input lag.

A node that finishes on its own (the replay at the end of a bag) sets an integer attribute
``exit_code`` (``None`` while running); the loop then stops and ``main`` returns it. Usage::

    def main(argv: Sequence[str] | None = None) -> int:
        return run_node(MyNode, argv)
"""

from __future__ import annotations

import atexit
import signal
import sys
import threading
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ..core.errors import ImuIppError
from .arguments import check_params_files_apply, check_ros_arguments

__all__ = ["EXIT_CONFIG_ERROR", "run_node"]

EXIT_CONFIG_ERROR = 2
_POLL_S = 0.1  # how often the spin loop checks ``exit_code`` [s]


def _catch_stop_signals(stop: threading.Event) -> dict[int, object]:
    """SIGINT and SIGTERM only set ``stop`` (every one of them: a second Ctrl-C while the node
    shuts down neither kills it mid-way nor prints a traceback); returns the handlers replaced.
    Only the main thread can install handlers; elsewhere rclpy's own stay in charge."""
    if threading.current_thread() is not threading.main_thread():
        return {}
    atexit.unregister(_ignore_stop_signals)  # once, however many nodes this process runs
    atexit.register(_ignore_stop_signals)
    return {
        sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)
    }


def _ignore_stop_signals() -> None:
    """At interpreter exit, after the node is gone: ignore SIGINT and SIGTERM. Python's teardown
    otherwise puts the default actions back, and a second Ctrl-C landing then killed the finished
    process with -SIGINT instead of its exit code (seen on a loaded machine)."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def run_node(node_factory: Callable[[], Node], argv: Sequence[str] | None = None) -> int:
    """Initialise rclpy, build and spin one node until shutdown or until it sets ``exit_code``.

    Args:
        node_factory: Builds the node (typically the node class); called after ``rclpy.init``.
        argv: Command line (``sys.argv`` when ``None``, a console script: the stop handlers
            then stay in place while the process exits, so a late Ctrl-C is ignored rather than
            raised; an in-process caller passing ``argv`` gets its own handlers back).

    Returns:
        The process exit code: 0 on a clean stop, 2 on a configuration/start-up error, or the
        node's own ``exit_code``.
    """
    name = getattr(node_factory, "__name__", "node")
    args = list(argv) if argv is not None else list(sys.argv)
    stop = threading.Event()
    replaced = _catch_stop_signals(stop)  # empty off the main thread: rclpy's handlers then
    # A console script ends after this: nothing to give back.
    previous = replaced if argv is not None else {}
    try:
        check_ros_arguments(args)
        # With our handlers, the context stays valid until the node is destroyed: its threads
        # never publish through a context a signal already shut down.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO if replaced else None)
    except ImuIppError as err:
        get_logger(name).fatal(f"{err}")
        return _restore(previous, EXIT_CONFIG_ERROR)
    except Exception as err:  # what rcl rejects otherwise: one line, not a traceback
        get_logger(name).fatal(f"{type(err).__name__}: {err}".splitlines()[0])
        return _restore(previous, EXIT_CONFIG_ERROR)
    node: Node | None = None
    code = 0
    try:
        node = node_factory()
        check_params_files_apply(node.get_fully_qualified_name(), args)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not stop.is_set():
            exit_code = getattr(node, "exit_code", None)
            if exit_code is not None:
                code = int(exit_code)
                break
            executor.spin_once(timeout_sec=_POLL_S)
        executor.shutdown(timeout_sec=1.0)
    except ImuIppError as err:
        get_logger(name).fatal(f"{err}")
        code = EXIT_CONFIG_ERROR
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok() and not stop.is_set():
            raise
        # stopped (Ctrl-C) while the node was being built: not an error
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return _restore(previous, code)


def _restore(previous: dict[int, object], code: int) -> int:
    """Put the replaced signal handlers back (for an in-process caller); returns ``code``."""
    for sig, handler in previous.items():
        signal.signal(sig, handler)  # type: ignore[arg-type]
    return code
