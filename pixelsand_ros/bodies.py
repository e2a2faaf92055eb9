"""Bodies: footprints (polygons, concave ones too) that move over the canvas, block sand as walls do
and push the sand in their way (SimConfig.walls: they are moving walls).

A body's footprint is a polygon in pixel coordinates (x right, y down; pixel (i, j) has its centre
at (i + 0.5, j + 0.5)); it covers the pixels whose centres lie inside it (even-odd rule). Sent a
new footprint with a time to reach it, a body moves there vertex by vertex, its pose updated at
the step its farthest vertex has gone a pixel (every moving body's then); its speed meanwhile is
its centroid's. Sand on a
pixel a body comes to cover moves to the nearest free pixels with the body's velocity (it is
pushed ahead and aside, never inside and never lost), as sand under a new wall does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .backends.interface import Box
from .model import speed_to_codes
from .validate import COORD_LIMIT, shown
from .walls import distance_transform, place

#: bodies a simulation takes
MAX_BODIES = 8
#: vertices a footprint may have (a robot's footprint has a handful)
MAX_VERTICES = 256
#: a moving body's pose is updated whenever its farthest vertex has gone this far (px) since the last
#: update (every moving body's at once)
INCREMENT_PX = 1.0


def check_polygon(name: str, points) -> np.ndarray:
    """A footprint: 3 to MAX_VERTICES finite (x, y) points (px) enclosing an area, no two of its
    edges crossing; as an Nx2 float64 array. ValueError saying what is wrong otherwise."""
    try:
        p = np.asarray(points, np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a list of (x, y) points, got {shown(points)}") from None
    if p.ndim != 2 or p.shape[1] != 2 or not 3 <= len(p) <= MAX_VERTICES:
        raise ValueError(f"{name} must be 3 to {MAX_VERTICES} (x, y) points, got shape {p.shape}")
    if not np.all(np.isfinite(p)) or np.abs(p).max() > COORD_LIMIT:
        raise ValueError(f"{name} must have finite points within ±{COORD_LIMIT:g} px")
    if _self_intersecting(p):
        raise ValueError(f"{name} crosses itself: accepted: a simple polygon (concave is fine)")
    if abs(_area(p)) < 1e-9:
        raise ValueError(f"{name} encloses no area (its points lie on a line)")
    return p


def _area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _self_intersecting(p: np.ndarray) -> bool:
    """Whether two edges that do not share a vertex cross or touch."""
    a, b = p, np.roll(p, -1, axis=0)
    n = len(p)
    i, j = np.triu_indices(n, 2)
    keep = ~((i == 0) & (j == n - 1))    # the first and last edges share a vertex
    i, j = i[keep], j[keep]

    def orient(o, q, r):
        return np.sign((q[:, 0] - o[:, 0]) * (r[:, 1] - o[:, 1]) - (q[:, 1] - o[:, 1]) * (r[:, 0] - o[:, 0]))
    d1, d2 = orient(a[i], b[i], a[j]), orient(a[i], b[i], b[j])
    d3, d4 = orient(a[j], b[j], a[i]), orient(a[j], b[j], b[i])
    return bool(np.any((d1 * d2 <= 0) & (d3 * d4 <= 0) & ~((d1 == 0) & (d2 == 0) & (d3 == 0) & (d4 == 0)))
                or np.any(_collinear_overlap(a[i], b[i], a[j], b[j])))


def _collinear_overlap(a, b, c, d) -> np.ndarray:
    """Collinear edge pairs that overlap (share more than nothing)."""
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    cross2 = (b[:, 0] - a[:, 0]) * (d[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (d[:, 0] - a[:, 0])
    on_line = (cross == 0) & (cross2 == 0)
    lo1, hi1 = np.minimum(a, b), np.maximum(a, b)
    lo2, hi2 = np.minimum(c, d), np.maximum(c, d)
    return on_line & np.all(np.maximum(lo1, lo2) <= np.minimum(hi1, hi2), axis=1)


def rasterise(polygon: np.ndarray, width: int, height: int) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """The pixels a polygon covers: (mask of its box, the box x0, y0, x1, y1 on the canvas, end
    exclusive; empty where it lies off the canvas)."""
    (lo_x, lo_y), (hi_x, hi_y) = polygon.min(axis=0).tolist(), polygon.max(axis=0).tolist()
    x0, x1 = max(0, math.floor(lo_x)), min(width, math.ceil(hi_x) + 1)
    y0, y1 = max(0, math.floor(lo_y)), min(height, math.ceil(hi_y) + 1)
    if x0 >= x1 or y0 >= y1:
        return np.zeros((0, 0), bool), (0, 0, 0, 0)
    xs = np.arange(x0, x1) + 0.5
    ys = (np.arange(y0, y1) + 0.5)[:, None]
    inside = np.zeros((y1 - y0, x1 - x0), bool)
    points = polygon.tolist()    # (a loop over a few vertices: Python floats cost less than numpy scalars)
    for (ax, ay), (bx, by) in zip(points, points[1:] + points[:1]):
        if ay == by:    # even-odd: an edge crossing the row right of the centre flips it
            continue
        spans = (ys >= min(ay, by)) & (ys < max(ay, by))
        cross = ax + (ys - ay) * (bx - ax) / (by - ay)
        inside ^= spans & (xs[None, :] < cross)
    return inside, (x0, y0, x1, y1)


@dataclass
class Body:
    """One body: the footprint last applied (``now``, at step ``applied``) and its move, from
    ``start`` at step ``begin`` to ``target`` at step ``end``."""

    now: np.ndarray
    start: np.ndarray
    target: np.ndarray
    begin: int
    end: int
    applied: int
    #: the move's rates, worked out when first asked for (they hold for the whole move): the farthest
    #: vertex's px a step (due) and the centroid's speed (velocity)
    _pace: float | None = field(default=None, repr=False, compare=False)
    _speed: tuple[float, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @classmethod
    def at(cls, footprint: np.ndarray, step: int) -> "Body":
        """A body standing at ``footprint`` (applied) from ``step`` on."""
        return cls(footprint, footprint, footprint, step, step, step)

    def move(self, target: np.ndarray, step: int, steps: int) -> None:
        """Go from where it is to ``target`` over the ``steps`` steps after ``step`` (0: at once)."""
        self.start, self.target, self.begin, self.end = self.now, target, step, step + steps
        self._pace = self._speed = None

    def arrive(self) -> None:
        """It has reached its target: it stands still there."""
        self.start, self.begin = self.target, self.end
        self._pace = self._speed = None

    @property
    def moving(self) -> bool:
        return self.now is not self.target

    def pose(self, step: int) -> np.ndarray:
        """Where its move puts it at ``step``: vertex by vertex on straight lines (at once between
        footprints of different vertex counts)."""
        if step >= self.end or self.start.shape != self.target.shape:
            return self.target
        return self.start + (self.target - self.start) * ((step - self.begin) / (self.end - self.begin))

    def due(self) -> int | None:
        """The step its pose is next updated at: when its farthest vertex has gone INCREMENT_PX
        since the last update, or the move ends; None when it stands still."""
        if not self.moving:
            return None
        if self.start.shape != self.target.shape or self.end <= self.begin:
            return self.begin
        if self._pace is None:
            self._pace = float(np.abs(self.target - self.start).max()) / (self.end - self.begin)
        per_step = self._pace
        return min(self.end, self.applied + max(1, math.ceil(INCREMENT_PX / per_step))) if per_step else self.end

    def velocity(self, max_speed: float) -> np.ndarray:
        """Its centroid's speed while it moves (px/s, at most max_speed), given to the sand it pushes."""
        if self.end == self.begin or self.start.shape != self.target.shape:
            return np.zeros(2)
        if self._speed is None or self._speed[0] != max_speed:
            v = (self.target.mean(axis=0) - self.start.mean(axis=0)) * max_speed / (self.end - self.begin)
            size, cap = float(np.hypot(*v)), 0.999 * max_speed    # (|v| <= max_speed after float rounding too)
            self._speed = max_speed, (v if size <= cap else v * (cap / size))
        return self._speed[1]


class Bodies:
    """A simulation's bodies by name, applied to its backend as walls (with the static ``walls``)
    whenever one appears, goes, or reaches its next pose (:meth:`apply_due`, between steps)."""

    def __init__(self, walls: np.ndarray, max_speed: float, rgba8: bool) -> None:
        self.walls = walls              # the static walls (HxW bool), the bodies' ground
        self.max_speed, self.rgba8 = max_speed, rgba8
        self.items: dict[str, Body] = {}
        self._covers: dict[str, tuple[np.ndarray, Box]] = {}    # each body's pixels now (rasterise)
        self._solid = walls.copy()      # the walls and the bodies' pixels, kept up to date box by box
        self.changes = 0                # how often that mask changed (its readers redraw it on a change)
        self.wall_changes = 0           # how often the static walls were set (walls_changed)
        distance_transform()    # (imported now, not in the middle of a run by the first update that needs it)

    def footprints(self) -> dict[str, np.ndarray]:
        return {name: body.now.copy() for name, body in self.items.items()}

    @property
    def solid(self) -> np.ndarray:
        """The static walls and every body's pixels, HxW bool (the live array: read it, do not keep it)."""
        return self._solid

    def walls_changed(self) -> None:
        """The static walls were set anew (in place): the mask follows them everywhere."""
        self.wall_changes += 1
        self._refresh(None)

    def pixels(self) -> np.ndarray:
        """Flat indices (row-major on the canvas) of the bodies' pixels now; a pixel two bodies
        cover is listed twice."""
        width = self.walls.shape[1]
        parts = [(ys + y0) * width + xs + x0
                 for cover, (x0, y0, _, _) in self._covers.values() for ys, xs in [np.nonzero(cover)]]
        return np.concatenate(parts) if parts else np.zeros(0, np.int64)

    def _refresh(self, box: Box | None) -> None:
        """Make the walls-and-bodies mask right again in ``box`` (everywhere: None)."""
        h, w = self.walls.shape
        x0, y0, x1, y1 = box or (0, 0, w, h)
        self.changes += 1
        self._solid[y0:y1, x0:x1] = self.walls[y0:y1, x0:x1]
        for cover, (cx0, cy0, cx1, cy1) in self._covers.values():
            ox0, oy0, ox1, oy1 = max(x0, cx0), max(y0, cy0), min(x1, cx1), min(y1, cy1)
            if ox0 < ox1 and oy0 < oy1:
                self._solid[oy0:oy1, ox0:ox1] |= cover[oy0 - cy0:oy1 - cy0, ox0 - cx0:ox1 - cx0]

    def set(self, backend, name: str, footprint: np.ndarray, step: int, steps: int) -> int:
        """Body ``name`` to ``footprint``: a new one (or with ``steps`` 0) at once, moving sand off
        it at rest; otherwise over the ``steps`` after ``step``. Returns the particles moved now."""
        if name in self.items and steps > 0:
            self.items[name].move(footprint, step, steps)
            return 0
        self.items[name] = Body.at(footprint, step)
        return self._pose(backend, name, footprint, np.zeros(2))

    def remove(self, backend, name: str) -> None:
        """Body ``name`` goes: its pixels are free again."""
        self.items.pop(name)
        _, box = self._covers.pop(name)
        if box[2] > box[0]:
            self._refresh(box)
            backend.set_walls(self._solid, box)

    def next_due(self) -> int | None:
        """The step the next pose update of any body is due at."""
        steps = [due for body in self.items.values() if (due := body.due()) is not None]
        return min(steps) if steps else None

    def apply_due(self, backend, step: int) -> int:
        """Where an update is due at ``step`` or before, every moving body to its pose at ``step``
        (all together, so their updates share the steps between them); the particles they moved."""
        due = self.next_due()
        if due is None or due > step:
            return 0
        moved = 0
        for name, body in self.items.items():
            if body.moving:
                moved += self._pose(backend, name, body.pose(step), body.velocity(self.max_speed))
                body.applied = step
                if body.now is body.target:
                    body.arrive()
        return moved

    def _pose(self, backend, name: str, pose: np.ndarray, velocity: np.ndarray) -> int:
        """Put body ``name`` at ``pose``: what it comes to cover moves off at ``velocity`` (px/s)."""
        h, w = self.walls.shape
        self.items[name].now = pose
        old_cover, old = self._covers.get(name, (None, (0, 0, 0, 0)))
        self._covers[name] = cover = rasterise(pose, w, h)
        if old == cover[1] and np.array_equal(old_cover, cover[0]):
            return 0    # (it moved less than to the next pixel centre: nothing changed on the canvas)
        box = _union(old, cover[1])
        if box[2] <= box[0]:
            return 0
        self._refresh(box)
        speed = speed_to_codes(velocity[None, :], self.max_speed)[0] if self.rgba8 else velocity.astype(np.float32)
        return place(backend, self._solid, box, speed, ahead=velocity)


def _union(a: Box, b: Box) -> Box:
    """The smallest box holding both (an empty box holds nothing)."""
    if a[2] <= a[0]:
        return b
    if b[2] <= b[0]:
        return a
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
