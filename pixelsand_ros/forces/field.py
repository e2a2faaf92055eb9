"""Static fields: noise winds and collects, any number of them (up to
MAX_FIELDS), one layer each of one field texture, composed in configuration
order: their brakes multiply (after set forces), their pulls add (after
gravity and accelerations)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import SPEED_CODE_MAX
from .base import NO_REGION, Family, StepClock, array_uniform
from .collect import Collect
from .noise_wind import NoiseWind

F32 = np.float32


def field_ticks(strength: float, max_speed: float, dt: float, codes: bool) -> int:
    """Steps between applications of a field force: 1, or in 8-bit precision
    as many as it takes a pull of ``strength`` to make one speed code
    (max_speed/127), applied with that many steps' time, so it acts in kicks
    instead of rounding away. Weaker parts of the field still round away."""
    if not codes or strength == 0:
        return 1
    return max(1, -(-int(np.ceil(max_speed / float(SPEED_CODE_MAX) / (strength * dt)))))


@dataclass(frozen=True)
class FieldRecord:
    dt: float                            # how long it acts for this step, s (8-bit: several steps at once)
    region: tuple[int, int, int, int]    # px, end exclusive; empty when it does not act
    brake: float                         # the multiply inside its brake mask


class FieldFamily(Family):
    name = "field"
    kinds = (NoiseWind, Collect)
    calls = {"multiply": "for (int i = 0; i < FIELD_COUNT; ++i) v = field_brake(p, v, i);",
             "add": "for (int i = 0; i < FIELD_COUNT; ++i) { precise SVEC2 with_field = v + field_push(p, i); "
                    "v = with_field; }"}

    def records(self, forces: list, clock: StepClock) -> tuple:
        out = []
        for force in forces:
            k = field_ticks(force.strength, clock.max_speed, clock.dt, clock.codes)
            if not force.active(clock.t, clock.dt) or clock.steps % k:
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

    def set_uniforms(self, set_uniform, records: tuple, codes: bool) -> None:
        set_uniform("u_field_dt", array_uniform([r.dt for r in records]))
        set_uniform("u_field_region", array_uniform([r.region for r in records]))
        set_uniform("u_field_brake", array_uniform([r.brake for r in records]))

    def pack(self, records: tuple, codes: bool) -> tuple[np.ndarray, ...]:
        return (np.array([(r.dt, r.brake) for r in records], np.float32).reshape(-1, 2),
                np.array([r.region for r in records], np.int64).reshape(-1, 4))

    def cpu_multiply(self, b, records: tuple, vx, vy, salt: int):
        """Inside a collect target: speed times the brake factor."""
        for layer, r in zip(b.fields, records):
            braked = b.in_region(r.region) & (layer[..., 2] > F32(0.5))
            bx, by = b.arith.times(r.brake, vx), b.arith.times(r.brake, vy)
            vx, vy = np.where(braked, bx, vx), np.where(braked, by, vy)
        return vx, vy

    def cpu_add(self, b, records: tuple, vx, vy, salt: int):
        """Speed change from each static field (mirrors field_push in field.glsl)."""
        for layer, r in zip(b.fields, records):
            inside = b.in_region(r.region)
            dvx, dvy = b.arith.as_speed(layer[..., 0] * F32(r.dt)), b.arith.as_speed(layer[..., 1] * F32(r.dt))
            vx = vx + np.where(inside, dvx, b.arith.zero)
            vy = vy + np.where(inside, dvy, b.arith.zero)
        return vx, vy
