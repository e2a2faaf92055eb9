"""~/bodies/NAME: the footprints of the robots (or blades, buckets) that push the sand, one topic for
each name of the ``bodies`` parameter (geometry_msgs/PolygonStamped, as nav2 publishes
``published_footprint``): in ``world_frame`` (metres) or in pixels (an empty frame_id).

A footprint is checked where it arrives; between two ticks the newest of each body is handed to
the simulation, which moves the body there over the time between that footprint's stamp and the
one before (the speed the two messages give), pushing the sand in its way. A body's first footprint
puts it there at once, moving the sand under it off; a body whose footprint is not renewed for
``body_timeout`` s is taken away.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from geometry_msgs.msg import PolygonStamped

from ..bodies import MAX_VERTICES, check_polygon
from ..world import World
from .frames import FrameLoop
from .losses import subscribe
from .refusals import Refusals, guarded
from .world_topics import input_frame


class BodiesInput:
    """The subscriptions of the bodies the ``bodies`` parameter names, feeding the simulation.

    Parameters
    ----------
    node
        The node the subscriptions belong to.
    loop
        The frame loop, whose simulation (the one running now) is given the bodies.
    refusals, counters
        Where refusals go; the node's counters (footprints_received, bodies_timed_out).
    world
        Where the canvas lies (None: not placed; footprints then only in pixels).
    param
        The node's parameters by name (bodies, body_timeout, rate, time_scale).
    """

    def __init__(self, node, loop: FrameLoop, refusals: Refusals, counters: dict[str, int],
                 world: Callable[[], World | None], param: Callable[[str], Any]) -> None:
        self.loop, self.refusals, self.counters, self.world, self.param = loop, refusals, counters, world, param
        self.clock = node.get_clock()
        self._pending: dict[str, tuple[np.ndarray, float]] = {}    # the newest footprint (px) and its move time
        self._stamps: dict[str, float] = {}      # each body's last footprint stamp (s)
        self._seen: dict[str, float] = {}        # when each body's last footprint arrived (the node's clock, s)
        for name in param("bodies"):
            subscribe(node, PolygonStamped, f"~/bodies/{name}", lambda msg, name=name: self._on_footprint(name, msg),
                      10, counters)

    def _now(self) -> float:
        return self.clock.now().nanoseconds * 1e-9

    @guarded
    def _on_footprint(self, name: str, msg: PolygonStamped) -> None:
        self.counters["footprints_received"] += 1
        what = f"bodies/{name}"
        frame = msg.header.frame_id
        if (reason := input_frame(self.world(), frame)) is not None:
            return self.refusals.refuse(what, reason)
        points = msg.polygon.points
        if not 3 <= len(points) <= MAX_VERTICES:    # (before looking at them: a flood of vertices costs nothing)
            return self.refusals.refuse(what, f"{len(points)} points; accepted: a polygon of 3 to {MAX_VERTICES}")
        xy = np.array([(p.x, p.y) for p in points], np.float64)
        if frame and np.all(np.isfinite(xy)):
            xy = np.stack(self.world().to_pixels(xy[:, 0], xy[:, 1]), axis=1)
        try:
            footprint = check_polygon(what, xy)
        except ValueError as exc:
            return self.refusals.refuse(what, str(exc))
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        now = self._now()
        last = self._stamps.get(name)
        # the move takes the time between the two stamps (the arrival times where stamps are not set)
        span = stamp - last if last is not None and stamp > last else now - self._seen.get(name, now)
        self._stamps[name], self._seen[name] = stamp, now
        span = max(span, 0.0)
        if name in self._pending:    # two in one tick: the newest is gone to over the time of both
            self.counters["footprints_replaced"] += 1
            span += self._pending[name][1]
        self._pending[name] = (footprint, min(span, self.param("body_timeout")))

    def apply(self) -> None:
        """Between two ticks: each body to its newest footprint; bodies not renewed in time go."""
        scale = self.param("time_scale")
        for name, (footprint, span) in self._pending.items():
            first = name not in self.loop.sim.bodies
            try:
                self.loop.sim.set_body(name, footprint, 0.0 if first else span * scale)
            except ValueError as exc:    # (a first footprint whose sand there is no room for)
                self.refusals.refuse(f"bodies/{name}", str(exc))
        self._pending.clear()
        now, timeout = self._now(), self.param("body_timeout")
        for name in [n for n in self.loop.sim.bodies if now - self._seen.get(n, now) > timeout]:
            self.loop.sim.remove_body(name)
            self._stamps.pop(name, None)
            self.counters["bodies_timed_out"] += 1
