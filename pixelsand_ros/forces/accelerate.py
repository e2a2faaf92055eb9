"""Accelerate: a uniform acceleration (gravity, wind) inside a region, an add force."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from ..compiled import in_region, jit, rect
from ..validate import GRAVITY_LIMIT, check_range, check_vector
from .base import NO_REGION, Family, Region, StepClock, Timed, array_uniform


@dataclass(frozen=True)
class Accelerate(Timed):
    """Uniform acceleration (gravity, wind) inside its region: ``vector``
    (ax, ay) px/s², or ``magnitude`` px/s² along ``angle`` (radians, 0 = +x,
    π/2 = down). An *add* force, applied after gravity; in 8-bit precision
    its sub-code increments are carried between steps as gravity's are."""

    vector: tuple[float, float] | None = None
    angle: float | None = None
    magnitude: float | None = None
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind: ClassVar[str] = "accelerate"
    SCENE_KEYS: ClassVar[dict[str, str]] = {"vector": "pair", "angle": "number", "magnitude": "number"}
    MAX_COUNT: ClassVar[int] = 4

    def __post_init__(self) -> None:
        polar = (self.angle, self.magnitude)
        if (self.vector is None) == (polar == (None, None)) or (self.vector is None and None in polar):
            raise ValueError("accelerate takes either vector [ax, ay] or both angle and magnitude")
        if self.vector is not None:   # frozen: normalise in place once
            object.__setattr__(self, "vector", check_vector("accelerate vector", self.vector, GRAVITY_LIMIT))
        else:
            check_range("accelerate angle", self.angle, -1e3, 1e3)
            check_range("accelerate magnitude", self.magnitude, -GRAVITY_LIMIT, GRAVITY_LIMIT)
        self._check_common()

    @property
    def strength(self) -> float:   # what Timed checks
        return float(np.hypot(*self.acceleration))

    @property
    def acceleration(self) -> tuple[float, float]:
        """(ax, ay) in px/s²."""
        if self.vector is not None:
            return (float(self.vector[0]), float(self.vector[1]))
        return (self.magnitude * float(np.cos(self.angle)), self.magnitude * float(np.sin(self.angle)))

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "Accelerate":
        return cls(vector=None if "vector" not in entry else tuple(entry["vector"]), angle=entry.get("angle"),
                   magnitude=entry.get("magnitude"), **life)


@dataclass(frozen=True, eq=False)
class AccelRecord:
    increment: np.ndarray                # this step's speed increment, as gravity's (float32 px/s or speed codes)
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act


class AccelPack(NamedTuple):
    """The records of a batch of steps for the compiled step: per step and force, its speed
    increment and its region (x0, y0, x1, y1 px)."""

    increment: np.ndarray
    region: np.ndarray


@jit(inner=True)
def accelerate(pack, k, band):
    """The accelerations' compiled rule over a band's particles, in configuration order (mirrors
    accelerate_add in accelerate.glsl and reference_add)."""
    columns, counts, speed = band.columns, band.counts, band.speed
    for i in range(pack.region.shape[1]):
        region, ax, ay = rect(pack.region[k, i]), pack.increment[k, i, 0], pack.increment[k, i, 1]
        for y in range(band.y0, band.y1):
            for j in range(counts[y]):
                x = columns[y, j]
                if in_region(x, y, region):
                    speed[y, x, 0], speed[y, x, 1] = speed[y, x, 0] + ax, speed[y, x, 1] + ay


class AccelerateFamily(Family):
    name = "accelerate"
    order = 20     # in "add", right after gravity, before the fields
    kinds = (Accelerate,)
    adds_to_gravity = True
    Pack = AccelPack
    compiled_rules = {"add": accelerate}

    def records(self, forces: list, clock: StepClock) -> tuple:
        """Its carry (rgba8) moves only while it acts."""
        out = []
        idle = np.zeros(2, np.int32 if clock.rgba8 else np.float32)
        for i, force in enumerate(forces):
            if force.active(clock.t, clock.dt):
                out.append(AccelRecord(clock.increment(force.acceleration, ("accelerate", i)),
                                       force.region.pixels(clock.t, clock.width, clock.height)))
            else:
                out.append(AccelRecord(idle, NO_REGION))
        return tuple(out)

    def defines(self, forces: list) -> dict[str, object]:
        return {"ACCEL_COUNT": len(forces)}

    def set_uniforms(self, set_uniform, records: tuple, rgba8: bool) -> None:
        cast = int if rgba8 else float
        set_uniform("u_accel", array_uniform([tuple(cast(v) for v in r.increment) for r in records]))
        set_uniform("u_accel_region", array_uniform([r.region for r in records]))

    def settle_key(self, records: tuple, salt: int) -> tuple:
        return tuple((tuple(r.increment.tolist()), r.region) for r in records)

    def pack(self, steps, rgba8: bool, layers: np.ndarray) -> "AccelPack":
        n, count = len(steps), len(steps[0])
        return AccelPack(np.array([[r.increment for r in records] for records in steps],
                                  np.int32 if rgba8 else np.float32).reshape(n, count, 2),
                         np.array([[r.region for r in records] for records in steps], np.int64).reshape(n, count, 4))

    def reference_add(self, b, records: tuple, vx, vy, salt: int):
        for r in records:
            inside = b.in_region(r.region)
            vx, vy = np.where(inside, vx + r.increment[0], vx), np.where(inside, vy + r.increment[1], vy)
        return vx, vy
