"""How the node turns bad input away: a warning throttled per kind of reason,
counted, and a guard so that no callback can end the node."""

from __future__ import annotations

import math
import re
import time
from typing import Callable

#: the same kind of refusal is logged at most once per this many seconds
WARN_THROTTLE_S = 2.0


class Refusals:
    """Refused input: counted in ``counters["refused"]`` and warned about,
    throttled per kind of reason (reasons that differ only in their numbers
    are one kind), so a second, different reason is always logged."""

    def __init__(self, logger, counters: dict[str, int], period: float = WARN_THROTTLE_S) -> None:
        self._logger = logger
        self._counters = counters
        self._period = period
        self._last: dict[tuple[str, str], float] = {}

    def refuse(self, what: str, reason: str) -> None:
        self._counters["refused"] += 1
        self.warn(what, reason)

    def warn(self, what: str, reason: str) -> None:
        key = (what, re.sub(r"[-+]?\d[\d.e+-]*", "#", reason))
        now = time.monotonic()
        if now - self._last.get(key, -math.inf) >= self._period:
            self._last[key] = now
            self._logger.warn(f"refused {what}: {reason}")

    def error(self, what: str, exc: Exception) -> None:
        """An unexpected error in a callback: counted in ``counters["errors"]`` and warned about."""
        self._counters["errors"] += 1
        self.warn(f"{what} (internal error)", f"{type(exc).__name__}: {exc}")


def guarded(callback: Callable) -> Callable:
    """A callback of an object with ``refusals`` that logs and counts an unexpected error
    instead of ending the node; a service callback then answers with its response as it stands."""
    def run(self, *args):
        try:
            return callback(self, *args)
        except Exception as exc:  # noqa: BLE001 - the last line of defence; validation comes first
            self.refusals.error(callback.__name__, exc)
            return args[-1] if len(args) == 2 else None
    run.__name__ = callback.__name__
    return run
