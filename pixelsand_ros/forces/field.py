"""Static fields: noise winds and collects, any number of them (up to
MAX_FIELDS), one layer each of one field texture, composed in configuration
order: their brakes multiply (after set forces), their pulls add (after
gravity and accelerations)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..compiled import as_speed, in_region, jit, rect, times, zero
from ..model import SPEED_CODE_MAX
from .base import NO_REGION, Family, StepClock, array_uniform
from .collect import Collect
from .noise_wind import MAX_FIELDS, NoiseWind

F32 = np.float32


def field_ticks(strength: float, max_speed: float, dt: float, rgba8: bool) -> int:
    """Steps between applications of a field force: 1, or in 8-bit precision
    as many as it takes a pull of ``strength`` to make one speed code
    (max_speed/127), applied with that many steps' time, so it acts in kicks
    instead of rounding away. Weaker parts of the field still round away."""
    if not rgba8 or strength == 0:
        return 1
    return max(1, -(-int(np.ceil(max_speed / float(SPEED_CODE_MAX) / (strength * dt)))))


@dataclass(frozen=True)
class FieldRecord:
    dt: float                            # how long it acts for this step, s (8-bit: several steps at once)
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act
    brake: float                         # the multiply inside its brake mask


class FieldPack(NamedTuple):
    """The fields and the records of a batch of steps for the compiled step: the static layers
    (one HxWx4 per force), and per step and force its time and brake (float32) and its region."""

    layers: np.ndarray
    factors: np.ndarray
    region: np.ndarray


@jit(inner=True)
def brake(pack, k, band):
    """Inside a collect target: speed times its brake factor, over a band's particles (mirrors
    field_multiply and reference_multiply)."""
    columns, counts, speed, prec = band.columns, band.counts, band.speed, band.prec
    for i in range(pack.region.shape[1]):
        region, factor, layer = rect(pack.region[k, i]), pack.factors[k, i, 1], pack.layers[i]
        for y in range(band.y0, band.y1):
            for j in range(counts[y]):
                x = columns[y, j]
                if in_region(x, y, region) and layer[y, x, 2] > F32(0.5):
                    speed[y, x, 0], speed[y, x, 1] = times(prec, factor, speed[y, x, 0]), times(prec, factor,
                                                                                               speed[y, x, 1])


@jit(inner=True)
def pull(pack, k, band):
    """Speed change from each static field over a band's particles (mirrors field_add in
    field.glsl and reference_add)."""
    columns, counts, speed, prec = band.columns, band.counts, band.speed, band.prec
    z = zero(prec)
    for i in range(pack.region.shape[1]):
        region, dt, layer = rect(pack.region[k, i]), pack.factors[k, i, 0], pack.layers[i]
        for y in range(band.y0, band.y1):
            for j in range(counts[y]):
                x = columns[y, j]
                inside = in_region(x, y, region)
                px, py = layer[y, x, 0] * dt, layer[y, x, 1] * dt
                speed[y, x, 0] = speed[y, x, 0] + (as_speed(prec, px) if inside else z)
                speed[y, x, 1] = speed[y, x, 1] + (as_speed(prec, py) if inside else z)


class FieldFamily(Family):
    name = "field"
    order = 30     # in "add", after gravity and the accelerations
    kinds = (NoiseWind, Collect)
    layered = True
    max_members = MAX_FIELDS
    Pack = FieldPack
    compiled_rules = {"multiply": brake, "add": pull}

    def records(self, forces: list, clock: StepClock) -> tuple:
        out = []
        for force in forces:
            k = field_ticks(force.strength, clock.max_speed, clock.dt, clock.rgba8)
            if not force.active(clock.t, clock.dt) or clock.step % k:
                out.append(FieldRecord(0.0, NO_REGION, 1.0))
                continue
            dt = float(F32(clock.dt) * F32(k))
            out.append(FieldRecord(dt, force.region.pixels(clock.t, clock.width, clock.height),
                                   force.brake_factor(dt)))
        return tuple(out)

    def defines(self, forces: list) -> dict[str, object]:
        return {"FIELD_COUNT": len(forces)}

    def field_layers(self, forces: list, width: int, height: int, seed: int) -> list[np.ndarray]:
        return [f.layer(width, height, seed) for f in forces]

    def set_uniforms(self, set_uniform, records: tuple, rgba8: bool) -> None:
        set_uniform("u_field_dt", array_uniform([r.dt for r in records]))
        set_uniform("u_field_region", array_uniform([r.region for r in records]))
        set_uniform("u_field_brake", array_uniform([r.brake for r in records]))

    def pack(self, steps, rgba8: bool, layers: np.ndarray) -> "FieldPack":
        n, count = len(steps), len(steps[0])
        return FieldPack(layers, np.array([[(r.dt, r.brake) for r in records] for records in steps],
                                          np.float32).reshape(n, count, 2),
                         np.array([[r.region for r in records] for records in steps], np.int64).reshape(n, count, 4))

    def reference_multiply(self, b, records: tuple, vx, vy, salt: int):
        """Inside a collect target: speed times the brake factor."""
        for layer, r in zip(b.layers[self.name], records):
            braked = b.in_region(r.region) & (layer[..., 2] > F32(0.5))
            bx, by = b.arith.times(r.brake, vx), b.arith.times(r.brake, vy)
            vx, vy = np.where(braked, bx, vx), np.where(braked, by, vy)
        return vx, vy

    def reference_add(self, b, records: tuple, vx, vy, salt: int):
        """Speed change from each static field (mirrors field_add in field.glsl)."""
        for layer, r in zip(b.layers[self.name], records):
            inside = b.in_region(r.region)
            dvx, dvy = b.arith.as_speed(layer[..., 0] * F32(r.dt)), b.arith.as_speed(layer[..., 1] * F32(r.dt))
            vx = vx + np.where(inside, dvx, b.arith.zero)
            vy = vy + np.where(inside, dvy, b.arith.zero)
        return vx, vy
