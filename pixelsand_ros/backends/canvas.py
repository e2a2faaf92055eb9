"""What the two array backends share: the state as numpy arrays
(:class:`ArrayCanvas`: loading, edits and read-backs) and the arithmetic of
the two precisions (:class:`FloatArith`, :class:`Rgba8Arith`), so the
reference and the compiled CPU backend differ in their step only."""

from __future__ import annotations

import numpy as np

from ..config import SimConfig
from ..forces import active_families
from ..model import (MOVE_CODES_PER_PX, NONE, SPEED_CODE_MAX, StepConstants, codes_to_speed, speed_color,
                     speed_to_codes)
from .interface import Box, Explosion, State, window

F32 = np.float32


def explosion_box(e: Explosion, h: int, w: int) -> tuple[int, int, int, int]:
    """The pixels an explosion can reach, with a pixel's margin: x0, y0, x1, y1 (end exclusive),
    clipped to the canvas (empty if it lies off it)."""
    x0, x1 = max(0, int(np.floor(e.x - e.radius)) - 1), min(w, int(np.ceil(e.x + e.radius)) + 1)
    y0, y1 = max(0, int(np.floor(e.y - e.radius)) - 1), min(h, int(np.ceil(e.y + e.radius)) + 1)
    return x0, y0, x1, y1


def round_half_away(x: np.ndarray) -> np.ndarray:
    """Round to nearest, halves away from zero (as the shaders do)."""
    return np.sign(x) * np.floor(np.abs(x) + F32(0.5))


class FloatArith:
    """Speed in px/s and move in px, both float32."""

    def __init__(self, c: StepConstants):
        self.max_speed = c.max_speed
        self.max2 = c.max2
        self.target = c.clamp_target
        self.half_dt = c.half_dt
        self.zero = F32(0)
        self.rest2 = c.rest2

    def empty_state(self, h: int, w: int) -> np.ndarray:
        return np.zeros((h, w, 2), np.float32)

    def from_speed(self, v: np.ndarray) -> np.ndarray:
        return v.astype(np.float32).copy()

    def explosion_push(self, f, ux, uy):
        return f * ux, f * uy

    def clamp(self, vx, vy):
        m2 = vx * vx + vy * vy
        over = m2 > self.max2
        s = self.target / np.sqrt(m2)
        return np.where(over, vx * s, vx), np.where(over, vy * s, vy)

    def reflect(self, v, factor: float):
        return -(F32(factor) * v)

    def slow(self, vx, vy) -> np.ndarray:
        """At most the rest rule's speed (model.rest_speed2)."""
        return vx * vx + vy * vy <= self.rest2

    def accumulate(self, m, v0, v1):
        """move += (v0 + v1)·dt/2, the speeds before and after the forces: exact for an
        acceleration constant over the step (v0·dt + a·dt²/2); returns (intent −1/0/1, move after
        giving up that pixel)."""
        m = m + (v0 + v1) * self.half_dt
        step = (m >= F32(0.5)).astype(np.int32) - (m <= F32(-0.5)).astype(np.int32)
        return step, m - step.astype(np.float32)

    def transfer(self, ratio: float, v):
        return F32(ratio) * v

    def times(self, factor: float, v):
        """A speed times a factor (a multiply force)."""
        return v * F32(factor)

    def as_speed(self, v):
        """A float32 px/s speed (change) as this precision stores it."""
        return v

    def to_speed(self, v):
        return v

    def to_move(self, m):
        return m


class Rgba8Arith:
    """The 8-bit mode: integer speed and move codes (see model.py)."""

    def __init__(self, c: StepConstants):
        self.max_speed = c.max_speed
        self.scale = c.code_scale      # px/s → codes
        self.push_cap = c.push_cap
        self.zero = 0

    def slow(self, vx, vy) -> np.ndarray:
        """At most one speed code on each axis (the rest rule's speed)."""
        return np.maximum(np.abs(vx), np.abs(vy)) <= 1

    def empty_state(self, h: int, w: int) -> np.ndarray:
        return np.zeros((h, w, 2), np.int32)

    def from_speed(self, v: np.ndarray) -> np.ndarray:
        return speed_to_codes(v, float(self.max_speed))

    def explosion_push(self, f, ux, uy):
        # Cap the push at 2·max_speed: anything beyond clamps the same way,
        # and it keeps the integer codes small.
        f = np.minimum(np.maximum(f, -self.push_cap), self.push_cap)
        return (round_half_away(f * ux * self.scale).astype(np.int32),
                round_half_away(f * uy * self.scale).astype(np.int32))

    def clamp(self, vx, vy):
        fx, fy = vx.astype(np.float32), vy.astype(np.float32)
        m2 = fx * fx + fy * fy
        over = m2 > F32(SPEED_CODE_MAX * SPEED_CODE_MAX)
        s = F32(SPEED_CODE_MAX) / np.sqrt(m2)
        return (np.where(over, np.trunc(fx * s).astype(np.int32), vx),
                np.where(over, np.trunc(fy * s).astype(np.int32), vy))

    def reflect(self, v, factor: float):
        return -round_half_away(F32(factor) * v.astype(np.float32)).astype(np.int32)

    def accumulate(self, m, v0, v1):
        """move += the speed after the forces (in codes: 1 code of speed moves 2 move codes a step;
        the original's update, which this precision reproduces); returns (intent, move)."""
        half = MOVE_CODES_PER_PX // 2
        m = m + 2 * v1
        step = (m >= half).astype(np.int32) - (m <= -half).astype(np.int32)
        return step, m - step * MOVE_CODES_PER_PX

    def transfer(self, ratio: float, v):
        return round_half_away(F32(ratio) * v.astype(np.float32)).astype(np.int32)

    def times(self, factor: float, v):
        """A speed times a factor (a multiply force), rounded to a code."""
        return round_half_away(v.astype(np.float32) * F32(factor)).astype(np.int32)

    def as_speed(self, v):
        """A float32 px/s speed (change) as codes, rounded halves away from zero."""
        return round_half_away(v * self.scale).astype(np.int32)

    def to_speed(self, v):
        return codes_to_speed(v, float(self.max_speed))

    def to_move(self, m):
        return (m.astype(np.float32) / F32(MOVE_CODES_PER_PX)).astype(np.float32)


class ArrayCanvas:
    """The state as numpy arrays, and everything but the step: loading,
    edits, read-backs. The reference (:class:`NumpyBackend`) and the compiled
    CPU backend (:mod:`pixelsand_ros.backends.cpu`) share it, so the two differ
    in their step only."""

    idle = False     # every step runs
    threads = 1      # on the calling thread

    def __init__(self, cfg: SimConfig, intent_dtype=np.int32):
        self.cfg = cfg
        self.constants = cfg.step_constants
        self.arith = (FloatArith if cfg.precision == "float" else Rgba8Arith)(self.constants)
        h, w = cfg.height, cfg.width
        self.color = np.zeros((h, w, 4), np.uint8)
        self.prev_filled = np.zeros((h, w), bool)
        self.prev_rest = np.zeros((h, w), bool)    # rest flags of the previous step (config.resting)
        self.vel = self.arith.empty_state(h, w)
        self.move = self.arith.empty_state(h, w)
        self.intent = np.full((h, w), NONE, intent_dtype)
        self.delete = np.full((h, w), NONE, intent_dtype)
        self.gone = 0
        #: HxW bool wall cells (SimConfig.walls; None without the wall rule)
        self.walls = np.zeros((h, w), bool) if cfg.walls else None
        self.families = active_families(cfg.forces)
        #: each layered family's static HxWx4 fields, by its name (Family.layered)
        self.layers = {family.name: family.field_layers(members, w, h, cfg.seed)
                       for family, members in self.families if family.layered}

    # -- state in and out ------------------------------------------------
    def load(self, rgba: np.ndarray, speed: np.ndarray) -> None:
        self.color = np.array(rgba, np.uint8, order="C")
        self.prev_filled = self.color[..., 3] > 0     # occupancy sliding looks at (see _slide)
        self.prev_rest[:] = False
        self.vel = self.arith.from_speed(speed)
        self.move = self.arith.empty_state(*rgba.shape[:2])
        self.intent.fill(NONE)
        self.delete.fill(NONE)

    def set_walls(self, mask: np.ndarray, box: Box | None = None) -> None:
        """The wall cells, HxW bool (none of them holds sand: the simulation moved it first); in
        place, so the compiled step's record of them stays valid."""
        win = window(box)
        self.walls[win] = mask[win]

    def export_state(self, box: Box | None = None) -> State:
        win = window(box)
        return State(self.color[win].copy(), self.vel[win].copy(), self.move[win].copy(), self.prev_filled[win].copy(),
                     self.prev_rest[win].copy(), self.intent[win].astype(np.uint8), self.delete[win].astype(np.uint8),
                     self.gone, None if self.walls is None else self.walls[win].copy())

    def import_state(self, state: State, box: Box | None = None, changed: tuple | None = None) -> None:
        """Go on from another backend's state (Backend.export_state) as if it had run here; of a box
        whose ``changed`` pixels are listed, only those are written (the rest are as they are here)."""
        win = window(box)
        pairs = ((self.color, state.color), (self.vel, state.speed), (self.move, state.move),
                 (self.prev_filled, state.filled_before), (self.prev_rest, state.rest_before),
                 (self.intent, state.intent), (self.delete, state.delete))
        if box is None or changed is None:
            for mine, theirs in pairs:
                mine[win] = theirs
        else:    # (a body's update changes a few dozen pixels of a box of thousands)
            here = (changed[0] + box[1], changed[1] + box[0])
            for mine, theirs in pairs:
                mine[here] = theirs[changed]
        self.gone = state.gone
        if self.walls is not None and state.walls is not None:
            self.walls[win] = state.walls

    def read_color(self) -> np.ndarray:
        return self.color.copy()

    def read_speed(self) -> np.ndarray:
        return self.arith.to_speed(self.vel).astype(np.float32)

    def read_move(self) -> np.ndarray:
        return self.arith.to_move(self.move)

    def read_intent(self) -> np.ndarray:
        return self.intent.astype(np.uint8)

    def read_delete(self) -> np.ndarray:
        return self.delete.astype(np.uint8)

    def particle_count(self) -> int:
        return int(np.count_nonzero(self.color[..., 3]))

    def shift(self, dx: int, dy: int) -> None:
        for name in ("color", "vel", "move"):
            setattr(self, name, np.roll(getattr(self, name), (dy, dx), axis=(0, 1)))
        self.prev_filled = self.color[..., 3] > 0     # as after a load (see GLBackend._after_edit)
        self.prev_rest[:] = False

    def stamp(self, rgba: np.ndarray, x: int, y: int, speed: np.ndarray) -> int:
        h, w = self.color.shape[:2]
        sh, sw = rgba.shape[:2]
        x0, y0, x1, y1 = max(0, x), max(0, y), min(w, x + sw), min(h, y + sh)
        if x0 >= x1 or y0 >= y1:
            return 0
        src = rgba[y0 - y:y1 - y, x0 - x:x1 - x]
        win = (slice(y0, y1), slice(x0, x1))
        place = (src[..., 3] > 0) & (self.color[win][..., 3] == 0)
        self.color[win][place] = src[place]
        self.vel[win][place] = self.arith.from_speed(speed.reshape(1, 2))[0]
        self.move[win][place] = 0
        self.prev_filled[win] |= place    # placed particles join the previous occupancy too, not resting
        return int(place.sum())

    def read_into(self, what: str, buffer) -> None:
        data = {"image": lambda: self.color, "speed": self.read_speed,    # (the colours as they are: one copy)
                "speed_color": lambda: speed_color(self.read_speed(), self.cfg.max_speed)}[what]()
        np.copyto(np.frombuffer(buffer, data.dtype).reshape(data.shape), data)

    def memory_bytes(self) -> int:
        walls = () if self.walls is None else (self.walls,)
        return sum(a.nbytes for a in (self.color, self.vel, self.move, self.intent, self.delete, *walls))

    def sync(self) -> None:
        """Steps run when called: nothing to wait for."""

    def prepare(self) -> None:
        """Nothing to compile (the compiled CPU backend overrides this)."""

    def active_fraction(self) -> float:
        return 1.0   # every step covers the whole canvas

    def close(self) -> None:
        pass
