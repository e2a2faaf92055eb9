"""The reference: DESIGN.md §2 in vectorised numpy.

It is the oracle of the tests, so it is written for clarity and mirrors the
GL shaders operation by operation (same float32 operations in the same order),
which is what lets the other backends agree with it exactly.
"""

from __future__ import annotations

import numpy as np

from ..config import SimConfig
from ..materials import depth_table, indices as material_indices, leaning
from ..model import BORDER_CODES, LEAVE, NONE, RING, SLIDE_TURN, opposite, pixel_coin, scan_ring
from .canvas import ArrayCanvas, explosion_box
from .interface import Explosion, StepBatch, StepParams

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
    if abs(dx) >= w or abs(dy) >= h:    # (a tilted threshold may look that far)
        return out
    ys, yd = (slice(dy, h), slice(0, h - dy)) if dy >= 0 else (slice(0, h + dy), slice(-dy, h))
    xs, xd = (slice(dx, w), slice(0, w - dx)) if dx >= 0 else (slice(0, w + dx), slice(-dx, w))
    out[yd, xd] = a[ys, xs]
    return out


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
        self.depths = depth_table(cfg.repose_angle, cfg.materials)    # a row per material

    # -- the step ----------------------------------------------------------
    def run(self, steps: StepBatch) -> None:
        for p in steps:
            self.step(p)

    def step(self, p: StepParams) -> None:
        # NaN/inf appear only in lanes that np.where then discards
        with np.errstate(divide="ignore", invalid="ignore"):
            self._step(p)

    def _step(self, p: StepParams) -> None:
        self._shed = {}    # _sheds (by k, side) and _climbs of this step: the walls, the supports and the slide ask alike
        self._lean(p.gravity)
        filled = self.color[..., 3] > 0
        (v0x, v0y), (vx, vy), rest = self._forces(p, filled)
        mx, my, intent = self._intent(p, filled, v0x, v0y, vx, vy, rest)
        nvx, nvy, src = self._move(p, filled, intent, vx, vy)
        self._delete(filled, intent, src, nvx, nvy, mx, my)
        self.prev_filled = filled
        self.prev_rest = rest

    def _forces(self, p: StepParams, filled):
        a = self.arith
        vx, vy = self.vel[..., 0].copy(), self.vel[..., 1].copy()
        for e in p.explosions:
            self._explode(e, filled, vx, vy)
        before = vx.copy(), vy.copy()    # the speed before the forces (the move's integrator reads it)
        for family, _ in self.families:       # set, then multiply, then add (the original's order)
            vx, vy = family.reference_set(self, p.forces[family.name], vx, vy, p.salt)
        for family, _ in self.families:
            vx, vy = family.reference_multiply(self, p.forces[family.name], vx, vy, p.salt)
        vx = vx + p.gravity[0]
        vy = vy + p.gravity[1]
        for family, _ in self.families:
            vx, vy = family.reference_add(self, p.forces[family.name], vx, vy, p.salt)
        fx, fy = vx.copy(), vy.copy()    # (what a support along gravity's major axis takes: landed, below)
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
        if self.walls is not None:
            vx, vy = self._wall_cells(vx, vy, pushed)
        if self.cfg.resting:
            vx, vy = self._support(vx, vy, pushed)
        landed = np.zeros(filled.shape, bool)
        if self._leaning:    # gravity off the axes: only a support along its major axis rests a grain, and
            # one that takes the grain's speed that way lands it (its lateral speed is gravity's own)
            was, now = (fy, vy) if self._major == 1 else (fx, vx)
            landed, pushed = (was != now) & (now == 0), np.zeros_like(pushed)
        vx, vy = a.clamp(vx, vy)
        held = None
        for family, _ in self.families:
            mask = family.reference_hold(self, p.forces[family.name])
            if mask is not None:
                held = mask if held is None else held | mask
        if held is not None:    # after every force, and the move too: a held particle never steps
            vx, vy = np.where(held, a.zero, vx), np.where(held, a.zero, vy)
            self.move = np.where(held[..., None], a.zero, self.move).astype(self.move.dtype)
        rest = np.zeros(filled.shape, bool) if held is None else held
        if self.cfg.resting:    # mirrors next_intent in intent_rule.glsl
            still = (vx == 0) & (vy == 0)
            rest = filled & (rest | landed | (pushed & a.slow(vx, vy)) | (self.prev_rest & still))
            vx, vy = np.where(rest, a.zero, vx), np.where(rest, a.zero, vy)
        return before, (np.where(filled, vx, a.zero), np.where(filled, vy, a.zero)), rest

    def _squeezed(self, dx: int, dy: int):
        """Where a diagonal move (dx, dy) would pass between two wall cells (the pixels beside it
        on both axes): it is blocked, so nothing slips through a wall one pixel thick drawn on the
        diagonal. False for an axis move, or without walls."""
        if self.walls is None or dx == 0 or dy == 0:
            return np.False_
        return neighbour(self.walls, dx, 0, False) & neighbour(self.walls, 0, dy, False)

    def _open(self, dx: int, dy: int) -> np.ndarray:
        """Where a move (dx, dy) finds its pixel free for sliding and the supports: on the canvas,
        empty at the start of the previous step, no wall, and not squeezed between two walls."""
        return neighbour(self._free(), dx, dy, False) & ~self._squeezed(dx, dy)

    def _free(self) -> np.ndarray:
        """The pixels empty at the start of the previous step and no wall (what sliding reads)."""
        return ~self.prev_filled if self.walls is None else ~(self.prev_filled | self.walls)

    def _lean(self, gravity) -> None:
        """This step's gravity as the angle of repose reads it off the grid's axes (materials.leaning):
        the sign it leans with (0: along an axis), its major direction's ring index and axis, and the
        tilted thresholds of a move that way."""
        self._g = (float(gravity[0]), float(gravity[1]))
        lean, tilted, first = leaning(self.cfg.repose_angle, self.cfg.materials, np.asarray(gravity)[None, :])
        (self._leaning, self._down, self._major), self._tilted, self._first = lean[0].tolist(), tilted[0], first[0]

    def _against(self, k: int, t: int) -> bool:
        """Whether a blocked move RING[k] goes with gravity and its turn RING[t] against it: not taken
        (sand does not climb the heap; only where gravity leans, so that along an axis nothing changes)."""
        if not self._leaning:
            return False
        gx, gy = self._g
        (mx, my), (tx, ty) = RING[k], RING[t]
        return gx * mx + gy * my > 0 and gx * tx + gy * ty < 0

    def _side(self, t_side) -> int:
        """Which tilted threshold a side direction of the major move takes: 0 toward where gravity leans."""
        return 0 if RING[t_side][1 - self._major] == self._leaning else 1

    def _deep_enough(self, k: int, t: int) -> np.ndarray:
        """Where the 45° turn RING[t] of the blocked move RING[k] may be taken as the angle of repose has
        it: always, but for the major move under leaning gravity toward a side whose threshold is steeper
        than 45° (its depth d_1 > 1), where the pixel d_1 deeper beside it is free too."""
        if not self._leaning or k != self._down:
            return np.True_
        (dx, dy), (tx, ty) = RING[k], RING[t]
        sx, sy, side = tx - dx, ty - dy, self._side(RING.index((tx - dx, ty - dy)))
        material = material_indices(self.color[..., 3], len(self.depths))
        ok = np.ones(material.shape, bool)
        for m, first in enumerate(self._first[side]):
            if first > 1:
                ok &= (material != m) | neighbour(self._free(), sx + first * dx, sy + first * dy, False)
        return ok

    def _sheds(self, k: int, side: int) -> np.ndarray:
        """The angle of repose (model.repose_depths, a row per material): where a particle whose move
        along the axis RING[k] is blocked steps sideways to RING[k + 2·side] (side ±1): its pixel
        and the row beyond it free up to some j, and the pixel d_j (of the particle's material)
        deeper along the move free too. False without the rule, or for a diagonal move. Where gravity
        leans (_lean): a move along its major axis takes the tilted depths of that side, and another
        move that goes with gravity does not step against it (_against)."""
        if not len(self.depths) or k % 2:
            return np.False_
        if (k, side) not in self._shed:
            self._shed[k, side] = self._sheds_now(k, side)
        return self._shed[k, side]

    def _sheds_now(self, k: int, side: int) -> np.ndarray:
        """:meth:`_sheds`, worked out."""
        free = self._free()
        c = (k + 2 * side) % 8
        (dx, dy), (sx, sy) = RING[k], RING[c]
        if self._against(k, c) and k != self._down:
            return np.zeros(free.shape, bool)
        tables = self._tilted[self._side(c)] if self._leaning and k == self._down else self.depths
        material = material_indices(self.color[..., 3], len(self.depths))
        sheds = np.zeros(free.shape, bool)
        for m, depths in enumerate(tables):
            path = neighbour(free, sx, sy, False)
            mine = np.zeros_like(path)
            for j, depth in enumerate(depths, start=2):
                path &= neighbour(free, j * sx, j * sy, False)
                mine |= path & neighbour(free, j * sx + depth * dx, j * sy + depth * dy, False)
            sheds |= mine & (material == m)
        return sheds

    def _climbs(self, k: int, side: int) -> np.ndarray:
        """Where gravity leans past a material's angle (the tilted threshold toward RING[k + 2·side] below
        the grid's axis: its d_2 <= 0), where a particle whose major move RING[k] is blocked climbs the
        grid's step toward that side, to RING[k + 3·side]: a surface that rises in the grid more slowly
        than the tilt less the angle falls in gravity's frame more steeply than the angle. That pixel
        free (not between two walls), and the pixel above d_j (d_j - 1 along the move from j beside) free
        up to some j whose d_j lies above the row (d_j < 0) and is free too. False elsewhere."""
        if not self._leaning or k != self._down or not len(self.depths):
            return np.False_
        if ("climbs", k, side) not in self._shed:
            self._shed["climbs", k, side] = self._climbs_now(k, side)
        return self._shed["climbs", k, side]

    def _climbs_now(self, k: int, side: int) -> np.ndarray:
        """:meth:`_climbs`, worked out."""
        free = self._free()
        c = (k + 2 * side) % 8
        (dx, dy), (sx, sy) = RING[k], RING[c]
        material = material_indices(self.color[..., 3], len(self.depths))
        climbs = np.zeros(free.shape, bool)
        for m, depths in enumerate(self._tilted[self._side(c)]):
            if depths[0] > 0:
                continue
            path = self._open(sx - dx, sy - dy)
            mine = np.zeros_like(path)
            for j, depth in enumerate(depths, start=2):
                path &= neighbour(free, j * sx + (depth - 1) * dx, j * sy + (depth - 1) * dy, False)
                if depth < 0:
                    mine |= path & neighbour(free, j * sx + depth * dx, j * sy + depth * dy, False)
            climbs |= mine & (material == m)
        return climbs

    def _unheld(self, dx: int, dy: int) -> np.ndarray:
        """Where the pixel of a move (dx, dy) would not hold a particle (the angle of repose): on the
        canvas, no wall, not between two, and no particle that rested in the previous step there
        (empty, or sand that flows)."""
        solid = self.prev_rest if self.walls is None else self.prev_rest | self.walls
        return neighbour(~solid, dx, dy, False) & ~self._squeezed(dx, dy)

    def _slides_off(self, dx: int, dy: int) -> np.ndarray:
        """Where a particle moving along the unit axis step (dx, dy) would slide if the pixel there
        blocked it: a move 45° off it is open (with the angle of repose: would not hold it), or it
        sheds sideways. A wall or a resting particle there does not take the speed component into
        it."""
        if not len(self.depths):
            return self._open(dx + dy, dy + dx) | self._open(dx - dy, dy - dx)
        k = RING.index((dx, dy))
        a, b = RING.index((dx + dy, dy + dx)), RING.index((dx - dy, dy - dx))
        return (self._turn(k, a, self._unheld(*RING[a])) | self._turn(k, b, self._unheld(*RING[b]))
                | self._sheds(k, 1) | self._sheds(k, -1) | self._climbs(k, 1) | self._climbs(k, -1))

    def _turn(self, k: int, t: int, free: np.ndarray) -> np.ndarray:
        """Where the blocked move RING[k] may turn 45° to RING[t], ``free`` its pixel: not against
        gravity where that leans (_against), and deep enough (_deep_enough)."""
        if not self._leaning:
            return free
        return np.False_ if self._against(k, t) else free & self._deep_enough(k, t)

    def _wall_cells(self, vx, vy, pushed):
        """Walls inside the canvas: a speed component into a wall cell next to the particle is
        taken as a closed border takes it (reflected with factor 0: the same signed zero), except that with sliding, where a move 45° off it is
        open, the move is left to be blocked and slide (a slope sheds sand as a heap does). Marks
        ``pushed`` where it acts."""
        taken = []
        for v, axis in ((vx, (1, 0)), (vy, (0, 1))):
            hit_any = np.zeros_like(pushed)
            for sign, moving in ((1, v > 0), (-1, v < 0)):
                dx, dy = axis[0] * sign, axis[1] * sign
                hit = moving & neighbour(self.walls, dx, dy, False)
                if self.cfg.sliding:
                    hit &= ~self._slides_off(dx, dy)
                hit_any |= hit
            taken.append(hit_any)
        wall_x, wall_y = taken
        pushed |= wall_x | wall_y
        return np.where(wall_x, self.arith.reflect(vx, 0.0), vx), np.where(wall_y, self.arith.reflect(vy, 0.0), vy)

    def _support(self, vx, vy, pushed):
        """The rest rule's support: a speed component into a particle that rested
        in the previous step is taken away, where sliding would find neither of
        the two directions 45° off it free either. Marks ``pushed`` where it acts."""
        zero, solid = self.arith.zero, self.prev_rest
        supported = []
        for v, axis in ((vx, (1, 0)), (vy, (0, 1))):
            held_any = np.zeros_like(pushed)
            for sign, moving in ((1, v > 0), (-1, v < 0)):
                dx, dy = axis[0] * sign, axis[1] * sign
                held = moving & neighbour(solid, dx, dy, False)
                if self.cfg.sliding:    # (off the canvas is not open, as in _slide)
                    held &= ~self._slides_off(dx, dy)
                held_any |= held
            supported.append(held_any)
        sup_x, sup_y = supported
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

    def _intent(self, p: StepParams, filled, v0x, v0y, vx, vy, rest):
        """The move accumulators (from the speeds before, v0, and after the forces) and the intents."""
        a = self.arith
        ix, mx = a.accumulate(self.move[..., 0], v0x, vx)
        iy, my = a.accumulate(self.move[..., 1], v0y, vy)
        # a resting (or held) particle keeps its move and does not step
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
            intent = self._slide(p, intent)
        if self.walls is not None:    # a move into a wall or between two (that did not slide) is blocked
            for k, (dx, dy) in enumerate(RING):
                into = neighbour(self.walls, dx, dy, False) | self._squeezed(dx, dy)
                intent = np.where((intent == k) & into, NONE, intent)
        self.intent = intent
        return mx, my, intent

    def _slide(self, p: StepParams, intent):
        """A unit move that is not open (:meth:`_open`: blocked by a particle or a wall) turns by
        45° to an open neighbouring direction of the ring: k + SLIDE_TURN first where the
        per-pixel coin is 1, k - SLIDE_TURN first where it is 0 (model.SLIDE_TURN).

        The occupancy it looks at is the one at the start of the previous step (of this one right
        after a load): the GL step folds the intent phase into the previous step's last pass,
        where only that occupancy is complete. A slide into a pixel filled since is blocked like
        any move."""
        turn = np.where(pixel_coin(self.xs, self.ys, p.salt) == 1, SLIDE_TURN, -SLIDE_TURN)
        free = [self._open(dx, dy) for dx, dy in RING]
        result = intent.copy()
        for k in range(8):
            blocked = (intent == k) & ~free[k]
            first, second = (k + turn) % 8, (k - turn) % 8
            ahead = self._turn(k, (k + 1) % 8, free[(k + 1) % 8])
            behind = self._turn(k, (k - 1) % 8, free[(k - 1) % 8])
            free_first = np.where(turn == 1, ahead, behind)
            free_second = np.where(turn == 1, behind, ahead)
            result = np.where(blocked & free_first, first, np.where(blocked & free_second, second, result))
            move = k if k % 2 == 0 else self._diagonal_major(k)
            if move is not None and len(self.depths):    # neither: the angle of repose may step it sideways
                result = self._sideways(move, blocked & ~free_first & ~free_second, turn, result)
        return result

    def _sideways(self, k: int, stuck: np.ndarray, turn: np.ndarray, result: np.ndarray) -> np.ndarray:
        """``result`` where a ``stuck`` particle (its move and both 45° turns blocked) steps sideways off
        the axis move RING[k] (_sheds), or else climbs the grid's step (_climbs), each side in the order
        the turns were tried."""
        for rule, step in ((self._sheds, 2), (self._climbs, 3)):
            ahead, behind = rule(k, 1), rule(k, -1)
            first, second = np.where(turn == 1, ahead, behind), np.where(turn == 1, behind, ahead)
            result = np.where(stuck & first, (k + step * turn) % 8,
                              np.where(stuck & second, (k - step * turn) % 8, result))
            stuck = stuck & ~first & ~second
        return result

    def _diagonal_major(self, k: int) -> int | None:
        """Gravity's major move where gravity points exactly along the diagonal RING[k] (|gx| = |gy|):
        every move it makes is then diagonal, and a blocked one takes that move's rules. None elsewhere."""
        (gx, gy), (dx, dy) = self._g, RING[k]
        if self._leaning and abs(gx) == abs(gy) and dx * gx > 0 and dy * gy > 0:
            return self._down
        return None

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
