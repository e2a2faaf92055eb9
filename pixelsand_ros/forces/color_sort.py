"""Colour sort: a set force pulling each particle toward the place its colour names."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ..config import check_range
from ..model import pixel_coin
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
        return cls(float(entry["strength"]), jitter=float(entry.get("jitter", 0.0)), **life)


@dataclass(frozen=True)
class SortRecord:
    strength: float
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act
    jitter: float                        # float32-exact


class ColorSortFamily(Family):
    name = "color_sort"
    kinds = (ColorSort,)
    calls = {"set": "v = color_sort(p, c, v);"}

    def records(self, forces: list, clock: StepClock) -> tuple:
        return tuple(SortRecord(f.strength, clock.region(f), float(F32(f.jitter))) for f in forces)

    def defines(self, forces: list) -> dict[str, object]:
        return {"COLOR_SORT": True, "SORT_JITTER": any(f.jitter > 0 for f in forces)}

    def set_uniforms(self, set_uniform, records: tuple, codes: bool) -> None:
        (r,) = records
        set_uniform("u_sort_strength", float(F32(r.strength)))
        set_uniform("u_sort_region", r.region)
        set_uniform("u_sort_jitter", r.jitter)

    def settle_key(self, records: tuple, salt: int) -> tuple:
        # with jitter its coin changes every step, so a settled tile is settled for one step only
        return records, (salt if records[0].jitter else None)

    def pack(self, records: tuple, codes: bool) -> tuple[np.ndarray, ...]:
        r = records[0] if records else SortRecord(0.0, (0, 0, 0, 0), 0.0)
        return np.array((r.strength, r.jitter), np.float32), np.array(r.region, np.int64)

    def cpu_set(self, b, records: tuple, vx, vy, salt: int):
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
