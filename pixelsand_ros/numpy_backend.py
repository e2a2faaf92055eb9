"""The CPU reference: DESIGN.md §2 in vectorised numpy.

It is the oracle of the tests, so it is written for clarity and mirrors the
GL shaders operation by operation (same float32 operations in the same order),
which is what lets the two agree exactly on occupancy.
"""

from __future__ import annotations

import numpy as np

from .config import SimConfig
from .forces import active_families
from .model import (BORDER_CODES, LEAVE, MOVE_CODES_PER_PX, NONE, RING, SPEED_CODE_MAX, clamp_target, rest_speed2,
                    codes_to_speed, opposite, pixel_coin, scan_ring, speed_color, speed_to_codes, step_dt)
from .step_params import Explosion, StepParams

F32 = np.float32
CLOSED, OPEN = BORDER_CODES["closed"], BORDER_CODES["open"]
#: ring index of the unit move (ix, iy), looked up at (iy + 1) * 3 + (ix + 1)
_MOVE_INDEX = np.full(9, NONE, np.int32)
for _i, (_dx, _dy) in enumerate(RING):
    _MOVE_INDEX[(_dy + 1) * 3 + (_dx + 1)] = _i


def neighbour(a: np.ndarray, dx: int, dy: int, fill) -> np.ndarray:
    """b[y, x] = a[y + dy, x + dx], ``fill`` where that lies off the canvas."""
    h, w = a.shape[:2]
    out = np.full_like(a, fill)
    ys, yd = (slice(dy, h), slice(0, h - dy)) if dy >= 0 else (slice(0, h + dy), slice(-dy, h))
    xs, xd = (slice(dx, w), slice(0, w - dx)) if dx >= 0 else (slice(0, w + dx), slice(-dx, w))
    out[yd, xd] = a[ys, xs]
    return out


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

    def __init__(self, cfg: SimConfig):
        self.max_speed = F32(cfg.max_speed)
        self.max2 = self.max_speed * self.max_speed
        self.target = clamp_target(cfg.max_speed)
        self.dt = step_dt(cfg.max_speed)
        self.zero = F32(0)
        self.rest2 = rest_speed2(cfg.max_speed)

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

    def accumulate(self, m, v):
        """move += v·dt; returns (intent −1/0/1, move after giving up that pixel)."""
        m = m + v * self.dt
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


class CodeArith:
    """The 8-bit mode: integer speed and move codes (see model.py)."""

    def __init__(self, cfg: SimConfig):
        self.max_speed = F32(cfg.max_speed)
        self.scale = F32(SPEED_CODE_MAX / cfg.max_speed)   # px/s → codes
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
        cap = F32(2) * self.max_speed
        f = np.minimum(np.maximum(f, -cap), cap)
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

    def accumulate(self, m, v):
        half = MOVE_CODES_PER_PX // 2
        m = m + 2 * v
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
    CPU backend (:mod:`pixelsand_ros.cpu_backend`) share it, so the two differ
    in their step only."""

    idle = False     # every step runs
    threads = 1      # on the calling thread

    def __init__(self, cfg: SimConfig, intent_dtype=np.int32):
        self.cfg = cfg
        self.arith = FloatArith(cfg) if cfg.precision == "float" else CodeArith(cfg)
        h, w = cfg.height, cfg.width
        self.color = np.zeros((h, w, 4), np.uint8)
        self.prev_filled = np.zeros((h, w), bool)
        self.prev_rest = np.zeros((h, w), bool)    # rest flags of the previous step (config.resting)
        self.vel = self.arith.empty_state(h, w)
        self.move = self.arith.empty_state(h, w)
        self.intent = np.full((h, w), NONE, intent_dtype)
        self.delete = np.full((h, w), NONE, intent_dtype)
        self.gone = 0
        self.families = active_families(cfg.forces)
        #: the static HxWx4 fields the families read, in their order (FieldFamily: one per field force)
        self.fields = [layer for family, members in self.families
                       for layer in family.field_layers(members, w, h, cfg.seed)]

    # -- state in and out ------------------------------------------------
    def load(self, rgba: np.ndarray, speed: np.ndarray) -> None:
        self.color = np.array(rgba, np.uint8, order="C")
        self.prev_filled = self.color[..., 3] > 0     # occupancy sliding looks at (see _slide)
        self.prev_rest[:] = False
        self.vel = self.arith.from_speed(speed)
        self.move = self.arith.empty_state(*rgba.shape[:2])
        self.intent.fill(NONE)
        self.delete.fill(NONE)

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
        data = {"image": self.read_color, "speed": self.read_speed,
                "speed_color": lambda: speed_color(self.read_speed(), self.cfg.max_speed)}[what]()
        np.copyto(np.frombuffer(buffer, data.dtype).reshape(data.shape), data)

    def memory_bytes(self) -> int:
        return sum(a.nbytes for a in (self.color, self.vel, self.move, self.intent, self.delete))

    def sync(self) -> None:
        """Steps run when called: nothing to wait for."""

    def active_fraction(self) -> float:
        return 1.0   # every step covers the whole canvas

    def close(self) -> None:
        pass


class NumpyBackend(ArrayCanvas):
    """The reference: one vectorised :meth:`step` per simulation step."""

    name = "numpy"

    def __init__(self, cfg: SimConfig):
        super().__init__(cfg)
        h, w = cfg.height, cfg.width
        self.ys, self.xs = np.mgrid[0:h, 0:w]     # pixel indices, made once (regions, sliding)
        # pixel centres, float32, as the shaders compute them
        self.xc = (np.arange(w, dtype=np.float32) + F32(0.5))[None, :]
        self.yc = (np.arange(h, dtype=np.float32) + F32(0.5))[:, None]

    # -- the step ----------------------------------------------------------
    def run(self, steps: list[StepParams]) -> None:
        for p in steps:
            self.step(p)

    def step(self, p: StepParams) -> None:
        # NaN/inf appear only in lanes that np.where then discards
        with np.errstate(divide="ignore", invalid="ignore"):
            self._step(p)

    def _step(self, p: StepParams) -> None:
        filled = self.color[..., 3] > 0
        vx, vy, rest = self._forces(p, filled)
        mx, my, intent = self._intent(p, filled, vx, vy, rest)
        nvx, nvy, src = self._move(p, filled, intent, vx, vy)
        self._delete(filled, intent, src, nvx, nvy, mx, my)
        self.prev_filled = filled
        self.prev_rest = rest

    def _forces(self, p: StepParams, filled):
        a = self.arith
        vx, vy = self.vel[..., 0].copy(), self.vel[..., 1].copy()
        for e in p.explosions:
            self._explode(e, filled, vx, vy)
        for family, _ in self.families:       # set, then multiply, then add (the original's order)
            vx, vy = family.cpu_set(self, p.forces[family.name], vx, vy, p.salt)
        for family, _ in self.families:
            vx, vy = family.cpu_multiply(self, p.forces[family.name], vx, vy, p.salt)
        vx = vx + p.gravity[0]
        vy = vy + p.gravity[1]
        for family, _ in self.families:
            vx, vy = family.cpu_add(self, p.forces[family.name], vx, vy, p.salt)
        pushed = np.zeros(filled.shape, bool)     # a speed component taken by a wall or a resting particle
        left, right, top, bottom = p.borders
        for kind, axis, edge, outward in ((left, vx, (slice(None), 0), -1),
                                          (right, vx, (slice(None), -1), 1),
                                          (top, vy, (0, slice(None)), -1),
                                          (bottom, vy, (-1, slice(None)), 1)):
            if kind == OPEN:    # nothing
                continue
            strip = axis[edge]
            out = strip * outward > 0
            factor = 0.0 if kind == CLOSED else p.bounce
            axis[edge] = np.where(out, a.reflect(strip, factor), strip)
            if kind == CLOSED:
                pushed[edge] |= out
        if self.cfg.resting:
            vx, vy = self._support(vx, vy, pushed)
        vx, vy = a.clamp(vx, vy)
        held = None
        for family, _ in self.families:
            mask = family.cpu_hold(self, p.forces[family.name])
            if mask is not None:
                held = mask if held is None else held | mask
        if held is not None:    # after every force, and the move too: a pinned particle never steps
            vx, vy = np.where(held, a.zero, vx), np.where(held, a.zero, vy)
            self.move = np.where(held[..., None], a.zero, self.move).astype(self.move.dtype)
        rest = np.zeros(filled.shape, bool) if held is None else held
        if self.cfg.resting:    # mirrors next_intent in intent_rule.glsl
            still = (vx == 0) & (vy == 0)
            rest = filled & (rest | (pushed & a.slow(vx, vy)) | (self.prev_rest & still))
            vx, vy = np.where(rest, a.zero, vx), np.where(rest, a.zero, vy)
        return np.where(filled, vx, a.zero), np.where(filled, vy, a.zero), rest

    def _support(self, vx, vy, pushed):
        """The rest rule's support: a speed component into a particle that rested
        in the previous step is taken away (vertically only where sliding would
        find no free diagonal either). Marks ``pushed`` where it acts."""
        zero, solid = self.arith.zero, self.prev_rest
        sup_y = np.zeros_like(pushed)
        for dy, moving in ((1, vy > 0), (-1, vy < 0)):
            held = moving & neighbour(solid, 0, dy, False)
            if self.cfg.sliding:    # off the canvas counts as occupied, as in _slide
                held &= neighbour(self.prev_filled, 1, dy, True) & neighbour(self.prev_filled, -1, dy, True)
            sup_y |= held
        sup_x = ((vx > 0) & neighbour(solid, 1, 0, False)) | ((vx < 0) & neighbour(solid, -1, 0, False))
        pushed |= sup_y | sup_x
        return np.where(sup_x, zero, vx), np.where(sup_y, zero, vy)

    def in_region(self, region) -> np.ndarray:
        """The pixels of a region (x0, y0, x1, y1 px, end exclusive)."""
        x0, y0, x1, y1 = region
        return (self.xs >= x0) & (self.ys >= y0) & (self.xs < x1) & (self.ys < y1)

    def _explode(self, e: Explosion, filled, vx, vy) -> None:
        """Add one explosion to vx, vy in place, then clamp; inside its bounding box only."""
        x0, y0, x1, y1 = explosion_box(e, *filled.shape)
        if x0 >= x1 or y0 >= y1:
            return
        win = (slice(y0, y1), slice(x0, x1))
        dx = self.xc[:, x0:x1] - F32(e.x)
        dy = self.yc[y0:y1, :] - F32(e.y)
        d = np.sqrt(dx * dx + dy * dy)
        r = F32(e.radius)
        hit = filled[win] & (d < r) & (d > 0)
        f = (F32(1) - d / r) * F32(e.strength)
        px, py = self.arith.explosion_push(f, dx / d, dy / d)
        cx, cy = self.arith.clamp(vx[win] + px, vy[win] + py)
        vx[win] = np.where(hit, cx, vx[win])
        vy[win] = np.where(hit, cy, vy[win])
        self.prev_rest[win] &= ~hit     # what it pushes no longer rests, nor supports (explode.glsl)

    def _intent(self, p: StepParams, filled, vx, vy, rest):
        a = self.arith
        ix, mx = a.accumulate(self.move[..., 0], vx)
        iy, my = a.accumulate(self.move[..., 1], vy)
        # a resting (or pinned) particle keeps its move and does not step
        mx, my = np.where(rest, self.move[..., 0], mx), np.where(rest, self.move[..., 1], my)
        ix, iy = np.where(rest, 0, ix), np.where(rest, 0, iy)
        mx, my = np.where(filled, mx, a.zero), np.where(filled, my, a.zero)
        ix, iy = np.where(filled, ix, 0), np.where(filled, iy, 0)
        h, w = filled.shape
        tx = np.arange(w)[None, :] + ix
        ty = np.arange(h)[:, None] + iy
        left, right, top, bottom = (k != OPEN for k in p.borders)
        blocked = ((tx < 0) & left) | ((tx >= w) & right) | ((ty < 0) & top) | ((ty >= h) & bottom)
        outside = (tx < 0) | (tx >= w) | (ty < 0) | (ty >= h)
        intent = _MOVE_INDEX[(iy + 1) * 3 + (ix + 1)]
        intent = np.where(outside, np.where(blocked, NONE, LEAVE), intent)
        if self.cfg.sliding:
            intent = self._slide(p, self.prev_filled, intent, ix, iy)
        self.intent = intent
        return mx, my, intent

    def _slide(self, p: StepParams, filled, intent, ix, iy):
        """A vertical move blocked by a particle takes a free diagonal instead,
        the left or right one first by a per-pixel coin.

        ``filled`` is the occupancy at the start of the previous step (of this
        one right after a load): the GL step folds the intent phase into the
        previous step's last pass, where only that occupancy is complete. A
        slide into a pixel filled since is blocked like any move."""
        vertical = (ix == 0) & (iy != 0) & (intent < 8)
        ahead = np.zeros_like(filled)
        for dy in (-1, 1):
            ahead |= vertical & (iy == dy) & neighbour(filled, 0, dy, False)
        coin = pixel_coin(self.xs, self.ys, p.salt)
        result = intent.copy()
        decided = ~ahead
        for first in (True, False):
            side = np.where(coin == 1, 1, -1) * (1 if first else -1)
            for dx in (-1, 1):
                for dy in (-1, 1):
                    free = neighbour(~filled, dx, dy, False)
                    take = ~decided & (side == dx) & (iy == dy) & free
                    result = np.where(take, _MOVE_INDEX[(dy + 1) * 3 + (dx + 1)], result)
                    decided |= take
        return result

    def _move(self, p: StepParams, filled, intent, vx, vy):
        """Gather: empty pixels pick a source; filled ones take pushes."""
        a = self.arith
        nvx, nvy = vx.copy(), vy.copy()
        src = np.full(filled.shape, NONE, np.int32)
        for k, (dx, dy) in enumerate(RING):
            toward = neighbour(intent, dx, dy, NONE) == opposite(k)
            hit = filled & toward
            nvx = np.where(hit, nvx + a.transfer(p.transfer_ratio, neighbour(vx, dx, dy, a.zero)), nvx)
            nvy = np.where(hit, nvy + a.transfer(p.transfer_ratio, neighbour(vy, dx, dy, a.zero)), nvy)
        for j in range(8):
            k = scan_ring(j, p.scan_order)
            dx, dy = RING[k]
            toward = neighbour(intent, dx, dy, NONE) == opposite(k)
            src = np.where(~filled & (src == NONE) & toward, k, src)
        # a mover blocked by a particle gives up exactly what it pushed
        target_filled = np.zeros_like(filled)
        for k, (dx, dy) in enumerate(RING):
            target_filled |= (intent == k) & neighbour(filled, dx, dy, False)
        nvx = np.where(target_filled, nvx - a.transfer(p.transfer_ratio, vx), nvx)
        nvy = np.where(target_filled, nvy - a.transfer(p.transfer_ratio, vy), nvy)
        nvx, nvy = a.clamp(nvx, nvy)
        return np.where(filled, nvx, a.zero), np.where(filled, nvy, a.zero), src

    def _delete(self, filled, intent, src, nvx, nvy, mx, my) -> None:
        a = self.arith
        moved = np.zeros_like(filled)
        for k, (dx, dy) in enumerate(RING):
            moved |= (intent == k) & (neighbour(src, dx, dy, NONE) == opposite(k))
        leaving = intent == LEAVE
        self.gone += int(np.count_nonzero(leaving))
        stays = filled & ~moved & ~leaving
        color = np.where(stays[..., None], self.color, 0).astype(np.uint8)
        fvx, fvy = np.where(stays, nvx, a.zero), np.where(stays, nvy, a.zero)
        fmx, fmy = np.where(stays, mx, a.zero), np.where(stays, my, a.zero)
        for k, (dx, dy) in enumerate(RING):
            arrived = src == k
            if not arrived.any():
                continue
            color[arrived] = neighbour(self.color, dx, dy, 0)[arrived]
            fvx = np.where(arrived, neighbour(nvx, dx, dy, a.zero), fvx)
            fvy = np.where(arrived, neighbour(nvy, dx, dy, a.zero), fvy)
            fmx = np.where(arrived, neighbour(mx, dx, dy, a.zero), fmx)
            fmy = np.where(arrived, neighbour(my, dx, dy, a.zero), fmy)
        self.color = color
        self.vel = np.stack([fvx, fvy], axis=-1).astype(self.vel.dtype)
        self.move = np.stack([fmx, fmy], axis=-1).astype(self.move.dtype)
        self.delete = src
