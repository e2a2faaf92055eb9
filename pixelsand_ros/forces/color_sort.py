"""Colour sort: a set force pulling each particle toward the place its colour names."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from ..compiled import as_speed, in_region, jit, rect, pixel_coin as coin, zero
from ..model import pixel_coin
from ..validate import check_finite, check_range
from .base import Family, Region, StepClock, Timed

F32 = np.float32


@dataclass(frozen=True)
class ColorSort(Timed):
    """Sets the speed of a particle of colour (r, g, ·) to min(strength,
    distance) px/s toward ((1 − r/255)·W, (1 − g/255)·H): far away it travels
    at ``strength``, close by it slows as it arrives, so the sand sorts itself
    into a colour gradient. A *set* force: it comes before multiplying and
    adding ones (gravity) in the original's order. ``jitter`` (0 in the
    original) adds a sideways component of jitter times that speed, to one
    side or the other by a coin per pixel and step: the speed toward the place
    stays what it was, and grains that meet head-on slip past each other
    instead of blocking each other for good."""

    strength: float
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    jitter: float = 0.0
    kind: ClassVar[str] = "color_sort"
    SCENE_KEYS: ClassVar[dict[str, str]] = {"strength": "number", "jitter": "number"}

    def __post_init__(self) -> None:
        self._check_common()
        check_range("color_sort jitter", self.jitter, 0.0, 10.0)

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "ColorSort":
        return cls(check_finite("color_sort strength", entry["strength"]),
                   jitter=check_finite("color_sort jitter", entry.get("jitter", 0.0)), **life)


@dataclass(frozen=True)
class SortRecord:
    strength: float
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act
    jitter: float                        # float32-exact


class SortPack(NamedTuple):
    """The records of a batch of steps for the compiled step: per step and force, strength and
    jitter (float32) and the region (x0, y0, x1, y1 px)."""

    params: np.ndarray
    region: np.ndarray


@jit(inner=True)
def sort_speed(pack, k, band):
    """The colour sort's compiled rule, over a band's particles (mirrors color_sort_set in color_sort.glsl
    and reference_set): each speed inside the region set toward its colour's place."""
    columns, counts, color, speed, prec = band.columns, band.counts, band.color, band.speed, band.prec
    fw, fh = F32(band.width), F32(band.height)
    for i in range(pack.region.shape[1]):
        region, strength, jitter = rect(pack.region[k, i]), pack.params[k, i, 0], pack.params[k, i, 1]
        for y in range(band.y0, band.y1):
            for j in range(counts[y]):
                x = columns[y, j]
                if not in_region(x, y, region):
                    continue
                tx = (F32(1) - F32(color[y, x, 0]) / F32(255)) * fw
                ty = (F32(1) - F32(color[y, x, 1]) / F32(255)) * fh
                dx, dy = tx - (F32(x) + F32(0.5)), ty - (F32(y) + F32(0.5))
                dist = np.sqrt(dx * dx + dy * dy)
                if dist == 0:
                    speed[y, x, 0], speed[y, x, 1] = zero(prec), zero(prec)
                    continue
                pull = min(strength, dist)
                sx, sy = dx / dist * pull, dy / dist * pull
                if jitter != 0:
                    side = F32(coin(x, y, band.salt) * 2 - 1) * jitter
                    sx, sy = sx + -sy * side, sy + sx * side
                speed[y, x, 0], speed[y, x, 1] = as_speed(prec, sx), as_speed(prec, sy)


class ColorSortFamily(Family):
    name = "color_sort"
    order = 10
    kinds = (ColorSort,)
    Pack = SortPack
    compiled_rules = {"set": sort_speed}

    def records(self, forces: list, clock: StepClock) -> tuple:
        return tuple(SortRecord(f.strength, clock.region(f), float(F32(f.jitter))) for f in forces)

    def uses_coin(self, forces: list) -> bool:
        return any(f.jitter > 0 for f in forces)    # to pick the side of the jitter

    def defines(self, forces: list) -> dict[str, object]:
        return {"SORT_JITTER": self.uses_coin(forces)}

    def set_uniforms(self, set_uniform, records: tuple, rgba8: bool) -> None:
        (r,) = records
        set_uniform("u_sort_strength", float(F32(r.strength)))
        set_uniform("u_sort_region", r.region)
        set_uniform("u_sort_jitter", r.jitter)

    def settle_key(self, records: tuple, salt: int) -> tuple:
        # with jitter its coin changes every step, so a settled tile is settled for one step only
        return records, (salt if records[0].jitter else None)

    def pack(self, steps, rgba8: bool, layers: np.ndarray) -> "SortPack":
        n, count = len(steps), len(steps[0])
        return SortPack(np.array([[(r.strength, r.jitter) for r in records] for records in steps],
                                 np.float32).reshape(n, count, 2),
                        np.array([[r.region for r in records] for records in steps], np.int64).reshape(n, count, 4))

    def reference_set(self, b, records: tuple, vx, vy, salt: int):
        """Speeds with the colour sort set where it acts (mirrors color_sort.glsl)."""
        (r,) = records
        h, w = b.color.shape[:2]
        inside = b.in_region(r.region)
        tx = (F32(1) - b.color[..., 0].astype(np.float32) / F32(255)) * F32(w)
        ty = (F32(1) - b.color[..., 1].astype(np.float32) / F32(255)) * F32(h)
        dx, dy = tx - b.xc, ty - b.yc
        dist = np.sqrt(dx * dx + dy * dy)
        pull = np.minimum(F32(r.strength), dist)
        sx, sy = dx / dist * pull, dy / dist * pull
        if r.jitter != 0:    # a sideways component, to one side or the other by a coin
            side = (pixel_coin(b.xs, b.ys, salt) * 2 - 1).astype(np.float32) * F32(r.jitter)
            sx, sy = sx + -sy * side, sy + sx * side
        sx, sy = b.arith.as_speed(sx), b.arith.as_speed(sy)
        zero = dist == 0
        sx, sy = np.where(zero, b.arith.zero, sx), np.where(zero, b.arith.zero, sy)
        return np.where(inside, sx, vx), np.where(inside, sy, vy)
