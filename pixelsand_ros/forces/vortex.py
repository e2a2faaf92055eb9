"""Vortex: a swirl around a point, an add force (the proof that a force is one module and one GLSL
file: nothing else in the package names it)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, NamedTuple

import numpy as np

from ..compiled import as_speed, in_region, jit, rect
from ..validate import check_finite, check_range, check_vector
from .base import NO_REGION, Family, Region, StepClock, Timed, array_uniform
from .field import field_ticks

F32 = np.float32


@dataclass(frozen=True)
class Vortex(Timed):
    """A swirl: a particle within ``radius`` of ``center`` gains
    strength·(1 − d/radius) px/s² at right angles to the line from the
    centre, counter-clockwise on screen (y down) for a positive strength,
    clockwise for a negative one; ``pull`` (a share of that, 0 to 1) adds an
    acceleration toward the centre too, which holds the sand on its circles
    instead of letting it fly out. ``center`` and ``radius`` are fractions of the canvas (the
    radius of its width), as a scene's explosions are. An *add* force, after
    gravity and the other add forces; in 8-bit precision it acts in kicks
    that each make at least one speed code, as the fields do."""

    strength: float
    center: tuple[float, float] = (0.5, 0.5)
    radius: float = 0.25
    pull: float = 0.0
    region: Region = field(default_factory=Region)
    start: float = 0.0
    duration: float | None = None
    kind: ClassVar[str] = "vortex"
    SCENE_KEYS: ClassVar[dict[str, str]] = {"strength": "number", "center": "pair", "radius": "number",
                                            "pull": "number"}
    MAX_COUNT: ClassVar[int] = 4

    def __post_init__(self) -> None:
        check_range("vortex strength", self.strength, -1e6, 1e6)
        object.__setattr__(self, "center", check_vector("vortex center", self.center, 10.0))
        check_range("vortex radius", self.radius, 0.0, 10.0)
        if self.radius <= 0:
            raise ValueError(f"vortex radius must be > 0, got {self.radius:g}")
        check_range("vortex pull", self.pull, 0.0, 1.0)
        check_range("vortex start", self.start, 0.0, 1e9)
        if self.duration is not None:
            check_range("vortex duration", self.duration, 0.0, 1e9)

    @classmethod
    def from_scene(cls, entry: dict, life: dict) -> "Vortex":
        return cls(check_finite("vortex strength", entry["strength"]),
                   center=tuple(entry.get("center", (0.5, 0.5))), radius=entry.get("radius", 0.25),
                   pull=entry.get("pull", 0.0), **life)


@dataclass(frozen=True)
class VortexRecord:
    center: tuple[float, float]          # px, float32-exact
    radius: float                        # px, float32-exact
    swirl: float                         # speed gained at the centre this step, px/s (0 when it does not act)
    inward: float                        # the same toward the centre
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act


class VortexPack(NamedTuple):
    """The records of a batch of steps for the compiled step: per step and force, centre x, y,
    radius, swirl and inward gains (float32), and the region (x0, y0, x1, y1 px)."""

    params: np.ndarray
    region: np.ndarray


@jit(inner=True)
def swirl(pack, k, band):
    """The vortices' compiled rule over a band's particles, in configuration order (mirrors
    vortex_add in vortex.glsl and reference_add)."""
    columns, counts, speed, prec = band.columns, band.counts, band.speed, band.prec
    for i in range(pack.region.shape[1]):
        region, cx, cy, r = rect(pack.region[k, i]), pack.params[k, i, 0], pack.params[k, i, 1], pack.params[k, i, 2]
        gain, inward = pack.params[k, i, 3], pack.params[k, i, 4]
        for y in range(band.y0, band.y1):
            for j in range(counts[y]):
                x = columns[y, j]
                if not in_region(x, y, region):
                    continue
                dx, dy = (F32(x) + F32(0.5)) - cx, (F32(y) + F32(0.5)) - cy
                d = np.sqrt(dx * dx + dy * dy)
                if not (d < r and d > 0):
                    continue
                fall = F32(1) - d / r
                ux, uy = dx / d, dy / d
                ax, ay = (uy * gain - ux * inward) * fall, (-ux * gain - uy * inward) * fall
                speed[y, x, 0] = speed[y, x, 0] + as_speed(prec, ax)
                speed[y, x, 1] = speed[y, x, 1] + as_speed(prec, ay)


class VortexFamily(Family):
    name = "vortex"
    order = 35     # in "add", after gravity, the accelerations and the fields
    kinds = (Vortex,)
    Pack = VortexPack
    compiled_rules = {"add": swirl}

    def records(self, forces: list, clock: StepClock) -> tuple:
        out = []
        size = min(clock.width, clock.height)
        for force in forces:
            ticks = field_ticks(abs(force.strength), clock.max_speed, clock.dt, clock.rgba8)
            region = force.region.pixels(clock.t, clock.width, clock.height)
            dt = float(F32(clock.dt) * F32(ticks))
            if not force.active(clock.t, clock.dt) or clock.step % ticks or region == NO_REGION:
                out.append(VortexRecord((0.0, 0.0), 1.0, 0.0, 0.0, NO_REGION))
                continue
            gain = float(F32(force.strength) * F32(dt))
            out.append(VortexRecord((float(F32(force.center[0] * clock.width)),
                                     float(F32(force.center[1] * clock.height))),
                                    float(F32(max(force.radius * clock.width, 1e-3 * size))), gain,
                                    float(F32(abs(gain)) * F32(force.pull)), region))
        return tuple(out)

    def defines(self, forces: list) -> dict[str, object]:
        return {"VORTEX_COUNT": len(forces)}

    def set_uniforms(self, set_uniform, records: tuple, rgba8: bool) -> None:
        set_uniform("u_vortex", array_uniform([(*r.center, r.radius, r.swirl) for r in records]))
        set_uniform("u_vortex_inward", array_uniform([r.inward for r in records]))
        set_uniform("u_vortex_region", array_uniform([r.region for r in records]))

    def settle_key(self, records: tuple, salt: int) -> tuple:
        return tuple((r.center, r.radius, r.swirl, r.inward, r.region) for r in records)

    def pack(self, steps, rgba8: bool, layers: np.ndarray) -> VortexPack:
        n, count = len(steps), len(steps[0])
        return VortexPack(
            np.array([[(*r.center, r.radius, r.swirl, r.inward) for r in records] for records in steps],
                     np.float32).reshape(n, count, 5),
            np.array([[r.region for r in records] for records in steps], np.int64).reshape(n, count, 4))

    def reference_add(self, b, records: tuple, vx, vy, salt: int):
        """Speed change from each vortex (mirrors vortex_add in vortex.glsl)."""
        for r in records:
            dx, dy = b.xc - F32(r.center[0]), b.yc - F32(r.center[1])
            d = np.sqrt(dx * dx + dy * dy)
            radius, gain, inward = F32(r.radius), F32(r.swirl), F32(r.inward)
            acts = b.in_region(r.region) & (d < radius) & (d > 0)
            fall = F32(1) - d / radius
            ux, uy = dx / d, dy / d
            ax, ay = (uy * gain - ux * inward) * fall, (-ux * gain - uy * inward) * fall
            vx = np.where(acts, vx + b.arith.as_speed(ax), vx)
            vy = np.where(acts, vy + b.arith.as_speed(ay), vy)
        return vx, vy
