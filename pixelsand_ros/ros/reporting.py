"""How the node says how it is doing: ~/stats twice a second, /diagnostics
once a second while anyone listens, and a status log line every
``status_period``."""

from __future__ import annotations

import time
from typing import Any, Callable, Protocol

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

STATS_PERIOD_S = 0.5
DIAGNOSTICS_PERIOD_S = 1.0
#: /diagnostics says WARN below this real-time factor
SLOW_REAL_TIME_FACTOR = 0.9
#: the real-time factor and frame rate are taken over windows of this many seconds
WINDOW_S = 1.0


class Source(Protocol):
    """What the reporter reads, all of it on demand (a particle count can be a GPU readback)."""

    backend: str           # gl, cpu or numpy
    backend_reason: str    # why auto took it
    label: str             # the backend as the log shows it
    canvas: str            # WxH
    paused: bool
    sim_time: float        # simulated seconds so far
    dropped_s: float       # simulated seconds dropped so far
    ticks: int             # frames so far, idle ones included
    lost: int              # messages the middleware lost so far, all topics

    def figures(self) -> dict[str, Any]:
        """Every counter and figure ~/stats carries."""

    def particles(self) -> int: ...

    def subscribers(self) -> dict[str, int]:
        """Subscribers of each image topic."""


class Reporter:
    """Publishes a :class:`Source`'s figures.

    Parameters
    ----------
    node
        The node (its publishers, clock, logger and full name).
    source
        Where the figures come from.
    param
        The node's live parameters by name (rate, time_scale, status_period).
    """

    def __init__(self, node, source: Source, param: Callable[[str], Any]) -> None:
        self.node = node
        self.source = source
        self.param = param
        self.pub_stats = node.create_publisher(DiagnosticStatus, "~/stats", 10)
        self.pub_diagnostics = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        now = time.perf_counter()
        self._window = (now, source.sim_time, source.ticks, source.dropped_s, source.lost, time.process_time())
        self.rtf, self.fps, self.dropping, self.losing = 0.0, 0.0, False, 0
        self.cpu = 0.0    # the process's CPU seconds (every thread) a wall second, over the last window
        self._last_stats = self._last_diagnostics = 0.0
        self._last_status = now

    def report(self) -> None:
        """Whatever is due now."""
        wall, src = time.perf_counter(), self.source
        t0, sim0, ticks0, dropped0, lost0, cpu0 = self._window
        if wall - t0 >= WINDOW_S:
            cpu = time.process_time()
            self.rtf = (src.sim_time - sim0) / (wall - t0)
            self.fps = (src.ticks - ticks0) / (wall - t0)
            self.cpu = (cpu - cpu0) / (wall - t0)
            self.dropping = src.dropped_s > dropped0
            self.losing = src.lost - lost0
            self._window = (wall, src.sim_time, src.ticks, src.dropped_s, src.lost, cpu)
        values = None     # the figures, gathered once for whichever of the two goes out now
        if wall - self._last_stats >= STATS_PERIOD_S:
            self._last_stats = wall
            values = self.values()
            self.pub_stats.publish(self.stats_message(values))
        if wall - self._last_diagnostics >= DIAGNOSTICS_PERIOD_S and self.pub_diagnostics.get_subscription_count():
            self._last_diagnostics = wall
            array_msg = DiagnosticArray(status=[self.diagnostic_status(values or self.values())])
            array_msg.header.stamp = self.node.get_clock().now().to_msg()
            self.pub_diagnostics.publish(array_msg)
        period = self.param("status_period")
        if period > 0 and wall - self._last_status >= period:
            self._last_status = wall
            subs = " ".join(f"{name}={n}" for name, n in src.subscribers().items())
            self.node.get_logger().info(
                f"{self.fps:5.1f} fps | real-time factor {self.rtf:4.2f} | {src.particles()} particles"
                f" | {src.label}, {self.cpu:.2f} cores | dropped {src.dropped_s:.2f} s | subscribers {subs}")

    def values(self) -> dict[str, Any]:
        return {**self.source.figures(), "real_time_factor": round(self.rtf, 4), "fps": round(self.fps, 2),
                "cpu_cores": round(self.cpu, 3)}

    def stats_message(self, values: dict[str, Any]) -> DiagnosticStatus:
        src = self.source
        return DiagnosticStatus(level=DiagnosticStatus.OK, name=self.node.get_fully_qualified_name(),
                                message=f"running on {src.label}: {src.backend_reason}", hardware_id=src.backend,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])

    def diagnostic_status(self, values: dict[str, Any]) -> DiagnosticStatus:
        """The node's health for /diagnostics: WARN while paused, slower than
        real time, dropping time or losing messages, with the key figures as values."""
        src = self.source
        problems = []
        if src.paused:
            problems.append("paused")
        elif self.rtf < SLOW_REAL_TIME_FACTOR and self.param("time_scale") > 0:
            problems.append(f"real-time factor {self.rtf:.2f} < {SLOW_REAL_TIME_FACTOR}")
        if self.dropping:
            problems.append("dropping simulated time")
        if self.losing:
            problems.append(f"{self.losing} messages lost by the middleware in the last {WINDOW_S:g} s (*_lost)")
        level = DiagnosticStatus.WARN if problems else DiagnosticStatus.OK
        values = {"backend": src.backend, "backend_reason": src.backend_reason, "canvas": src.canvas,
                  "particles": src.particles(), "rate": self.param("rate"), **values}
        return DiagnosticStatus(level=level, name=self.node.get_fully_qualified_name(),
                                message="; ".join(problems) if problems else "running", hardware_id=src.backend,
                                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
