"""One guard for node callbacks: a bad input (or a bug) is logged, counted and dropped.

A node never dies on a message and never acts on a bad one: :meth:`CallbackGuard.call` runs one
callback's work, and if it raises, the node's state stays what it was before the call (the last good
state), the failure is counted under the callback's ``kind`` and a warning names the kind, the
exception type when it is not one of the package's errors, and the message.

Warnings are throttled per *cause*: a failure's cause is its ``kind`` and exception type, a plain
warning's cause is whatever the caller names. A cause is logged at most once per ``throttle_s``
(steady clock); the next line it logs says how many repeats were suppressed meanwhile, so a bad
stream at 200 Hz gives one line a second while a different problem still shows at once. Every
warning, logged or not, is kept in :attr:`CallbackGuard.warnings` (the latest ``history``), and
:attr:`CallbackGuard.rejected` counts failures per kind, for tests and diagnostics.

This module imports no rclpy: it needs only a logger with a ``warning(message)`` method (a node's
``get_logger()``).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Protocol, TypeVar

from ..core.errors import ConfigError, ImuIppError

__all__ = ["CallbackGuard", "Logger"]

T = TypeVar("T")


class Logger(Protocol):
    """What the guard logs to: ``rclpy``'s ``Node.get_logger()`` is one."""

    def warning(self, message: str) -> object: ...


@dataclass
class _Throttle:
    last_logged: float
    suppressed: int = 0


class CallbackGuard:
    """Runs callbacks so that a failure is logged (throttled per cause), counted and dropped.

    Args:
        logger: Where warnings go (the node's logger).
        throttle_s: Shortest interval between two log lines of one cause [s], >= 0.
        history: How many of the latest warnings :attr:`warnings` keeps, >= 1.
        clock: Steady clock [s] for the throttle (``time.monotonic``; tests pass a fake).

    Attributes:
        rejected: Failures per kind.
        warnings: The latest warnings, in order, whether logged or suppressed.
    """

    def __init__(
        self,
        logger: Logger,
        *,
        throttle_s: float = 1.0,
        history: int = 100,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not throttle_s >= 0.0:
            raise ConfigError(f"throttle_s = {throttle_s!r} must be >= 0 [s]")
        if history < 1:
            raise ConfigError(f"history = {history!r} must be >= 1")
        self._logger = logger
        self._throttle_s = float(throttle_s)
        self._clock = clock
        self._throttles: dict[Hashable, _Throttle] = {}
        # Callbacks of a multi-threaded executor may fail at the same time.
        self._lock = threading.Lock()
        self.rejected: dict[str, int] = {}
        self.warnings: deque[str] = deque(maxlen=history)

    def call(self, kind: str, fn: Callable[..., T], *args: object) -> T | None:
        """``fn(*args)``, or ``None`` after :meth:`reject` if it raises any ``Exception``."""
        try:
            return fn(*args)
        except Exception as err:  # a bug must not take the node down either: drop it, say so
            self.reject(kind, err)
            return None

    def reject(self, kind: str, err: Exception, action: str | None = None) -> None:
        """Count a failure of ``kind`` and warn ``"<action>: <err>"``.

        Args:
            kind: What failed (a topic, ``"imu"``, ``"plan"``): the key of :attr:`rejected`.
            err: The exception; one outside the package's error tree is named as unexpected.
            action: What the node does about it; default ``"ignoring <kind>"``.
        """
        with self._lock:
            self.rejected[kind] = self.rejected.get(kind, 0) + 1
        unexpected = (
            "" if isinstance(err, ImuIppError) else f" after an unexpected {type(err).__name__}"
        )
        self.warn(f"{action or f'ignoring {kind}'}{unexpected}: {err}", cause=(kind, type(err)))

    def warn(self, text: str, cause: Hashable) -> None:
        """Keep ``text`` in :attr:`warnings` and log it unless ``cause`` logged within ``throttle_s``."""
        now = self._clock()
        with self._lock:
            self.warnings.append(text)
            throttle = self._throttles.get(cause)
            if throttle is not None and now - throttle.last_logged < self._throttle_s:
                throttle.suppressed += 1
                return
            self._throttles[cause] = _Throttle(now)
        if throttle is not None and throttle.suppressed:
            since = now - throttle.last_logged
            text += f" ({throttle.suppressed} repeats suppressed in the last {since:.1f} s)"
        self._logger.warning(text)
