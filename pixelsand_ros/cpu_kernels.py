"""The step compiled for the CPU (numba): numpy_backend.py's rules, per pixel.

A step is one pipelined sweep over the canvas (:func:`step_kernel`), in
bands of rows run in parallel, with three stages per row:

forces
    forces, walls, the rest rule, the move accumulator and the intent (with
    sliding) of every particle: numpy_backend's ``_forces`` and ``_intent``;
gather
    each particle's speed after the pushes it takes and gives, and each empty
    pixel's source (the scan): ``_move``;
move
    the new state, written to the other buffer of a ping-pong pair:
    ``_delete``.

Every rule uses the reference's float32 (or integer code) operations in the
same order, so the result is bit for bit the reference's. What a
configuration does not use is not compiled in: :func:`step_kernel` makes
one variant per (precision, sliding, rest rule, force families), with those
as compile-time constants, cached on disk.
"""

from __future__ import annotations

import functools
import sys

import numba as nb
import numpy as np

from .model import (BORDER_CODES, COIN_MIX, COIN_SHIFTS, COIN_X, COIN_Y, LEAVE, MOVE_CODES_PER_PX, NONE, RING,
                    SPEED_CODE_MAX, scan_ring)

F32 = np.float32
CLOSED, OPEN = BORDER_CODES["closed"], BORDER_CODES["open"]
RX = np.array([d[0] for d in RING], np.int64)
RY = np.array([d[1] for d in RING], np.int64)
#: ring index of the unit move (ix, iy), looked up at (iy + 1) * 3 + (ix + 1)
MOVE_INDEX = np.full(9, NONE, np.int64)
for _i, (_dx, _dy) in enumerate(RING):
    MOVE_INDEX[(_dy + 1) * 3 + (_dx + 1)] = _i
#: SOURCE[order, movers]: the ring index the gather scan of ``order`` picks among ``movers``
#: (bit i: the neighbour at RING[i] moves here), NONE if there are none
SOURCE = np.full((16, 256), NONE, np.uint8)
for _order in range(16):
    for _movers in range(1, 256):
        SOURCE[_order, _movers] = next(i for i in (scan_ring(j, _order) for j in range(8)) if _movers >> i & 1)
HALF_MOVE = MOVE_CODES_PER_PX // 2
CODE_MAX2 = F32(SPEED_CODE_MAX * SPEED_CODE_MAX)
MASK32 = 0xFFFFFFFF
#: what a step does with a row (CompiledBackend.row_modes): nothing (it and its neighbours are
#: settled or empty, and were last step too), copy it to the other buffer (as nothing but the first
#: such step), or run it
SKIP, COPY, RUN = 0, 1, 2
#: where alpha sits in an RGBA8 pixel read as one uint32
ALPHA_SHIFT = 24 if sys.byteorder == "little" else 0

jit = functools.partial(nb.njit, cache=True, nogil=True, error_model="numpy")


# -- arithmetic of the two precisions (numpy_backend.FloatArith / CodeArith) --------------------------
@jit
def round_half_away(x):
    """float32 rounded to nearest, halves away from zero."""
    return F32(np.sign(x)) * np.floor(np.abs(x) + F32(0.5))


@jit
def to_code(x):
    """A float32 px/s (already scaled to codes) as an integer speed code."""
    return np.int32(round_half_away(x))


@jit
def clamp_float(vx, vy, max2, target):
    m2 = vx * vx + vy * vy
    if m2 > max2:
        s = target / np.sqrt(m2)
        return vx * s, vy * s
    return vx, vy


@jit
def clamp_codes(vx, vy):
    fx, fy = F32(vx), F32(vy)
    m2 = fx * fx + fy * fy
    if m2 > CODE_MAX2:
        s = F32(SPEED_CODE_MAX) / np.sqrt(m2)
        return np.int32(np.trunc(fx * s)), np.int32(np.trunc(fy * s))
    return np.int32(vx), np.int32(vy)


@jit
def accumulate_float(m, v, dt):
    m = m + v * dt
    step = np.int64(m >= F32(0.5)) - np.int64(m <= F32(-0.5))
    return step, m - F32(step)


@jit
def accumulate_codes(m, v):
    m = m + 2 * v
    step = np.int64(m >= HALF_MOVE) - np.int64(m <= -HALF_MOVE)
    return step, np.int32(m - step * MOVE_CODES_PER_PX)


@jit
def pixel_coin(x, y, salt):
    """model.pixel_coin for one pixel (uint32 arithmetic, wrapped by masking)."""
    h = (x * COIN_X + y * COIN_Y + salt) & MASK32
    h = h ^ (h >> COIN_SHIFTS[0])
    h = (h * COIN_MIX) & MASK32
    h = h ^ (h >> COIN_SHIFTS[1])
    return (h >> COIN_SHIFTS[2]) & 1


@jit
def alpha_at(color32, x, y):
    """Whether the pixel (x, y) on the canvas holds a particle."""
    return color32[y, x] >> ALPHA_SHIFT != 0


@jit
def in_region(x, y, r):
    return r[0] <= x < r[2] and r[1] <= y < r[3]


@jit
def filled_at(alpha, x, y, fill):
    """Whether (x, y) holds a particle by ``alpha`` (bool or alpha bytes); ``fill`` off the canvas."""
    h, w = alpha.shape
    if 0 <= x < w and 0 <= y < h:
        return alpha[y, x] > 0
    return fill


# -- the force families' rules (pixelsand_ros.forces; the same operations as their cpu_* methods) -----
@jit
def color_sort_speed(c0, c1, x, y, w, h, strength, jitter, salt):
    """ColorSortFamily.cpu_set for one pixel: its speed toward its colour's place, float32 px/s,
    and whether it has one (not where it already is)."""
    tx = (F32(1) - F32(c0) / F32(255)) * F32(w)
    ty = (F32(1) - F32(c1) / F32(255)) * F32(h)
    dx, dy = tx - (F32(x) + F32(0.5)), ty - (F32(y) + F32(0.5))
    dist = np.sqrt(dx * dx + dy * dy)
    if dist == 0:
        return F32(0), F32(0), False
    pull = min(strength, dist)
    sx, sy = dx / dist * pull, dy / dist * pull
    if jitter != 0:
        side = F32(pixel_coin(x, y, salt) * 2 - 1) * jitter
        sx, sy = sx + -sy * side, sy + sx * side
    return sx, sy, True


@jit
def pinned(color, x, y, pin_color, pin_region):
    """PinFamily.cpu_hold for one pixel."""
    for i in range(pin_region.shape[0]):
        if in_region(x, y, pin_region[i]):
            if pin_color[i, 3] == 0 or (color[y, x, 0] == pin_color[i, 0] and color[y, x, 1] == pin_color[i, 1]
                                        and color[y, x, 2] == pin_color[i, 2]):
                return True
    return False


@nb.njit(cache=True, nogil=True)
def explode(color, vel, prev_rest, e, k, codes):
    """numpy_backend._explode: one explosion (x, y, strength, radius) into ``vel`` in place, inside
    the box (x0, y0, x1, y1) = e[4:8]; ``k`` the step constants (see CompiledBackend)."""
    ex, ey, r, strength = F32(e[0]), F32(e[1]), F32(e[3]), F32(e[2])
    for y in range(int(e[5]), int(e[7])):
        for x in range(int(e[4]), int(e[6])):
            if color[y, x, 3] == 0:
                continue
            dx, dy = (F32(x) + F32(0.5)) - ex, (F32(y) + F32(0.5)) - ey
            d = np.sqrt(dx * dx + dy * dy)
            if not (d < r and d > 0):
                continue
            f = (F32(1) - d / r) * strength
            ux, uy = dx / d, dy / d
            if codes:
                cap = F32(2) * k[0]
                f = min(max(f, -cap), cap)
                cx, cy = clamp_codes(vel[y, x, 0] + to_code(f * ux * k[5]), vel[y, x, 1] + to_code(f * uy * k[5]))
            else:
                cx, cy = clamp_float(vel[y, x, 0] + f * ux, vel[y, x, 1] + f * uy, k[1], k[2])
            vel[y, x, 0], vel[y, x, 1] = cx, cy
            prev_rest[y, x] = False


@jit
def triad_part(a, b, c, scale, lo, hi):
    """a = b + scale·c over [lo, hi): the bandwidth benchmark (bench.triad)."""
    for i in range(lo, hi):
        a[i] = b[i] + scale * c[i]


@functools.lru_cache(maxsize=None)
def step_kernel(codes: bool, sliding: bool, resting: bool, sort: bool, accel: bool, field: bool, pin: bool):
    """One step, compiled with these features and no others.

    ``codes``: 8-bit precision (int32 speed and move codes) instead of float32.
    The others say which rules and force families the configuration uses.

    The canvas is cut into bands of rows, one per thread. A band sweeps its
    rows once, pipelined: the forces and intent of row f, then the gather of
    row f − 1, then the move of row f − 2, each reading the one before it
    from small ring buffers of 4 rows that stay in cache. A band starts two
    rows above its own and ends two below (its halo, computed by its
    neighbour too), so bands never read each other's buffers; each writes
    only its own rows of the new state."""

    @jit
    def step_band(b, band_rows, modes, color, color32, vel, vel_words, move, move_words, prev_filled, prev_rest, k, g,
                  borders, ratio_bounce, salt, scan, sort_f, sort_region, accel_inc, accel_region, fields, field_f,
                  field_region, pin_color, pin_region, zero, ring_v, ring_v_words, ring_m, ring_m_words, ring_i,
                  ring_nv, ring_nv_words, ring_src, ring_moved, ring_toward, ring_picked, ring_grains, ring_arrivals,
                  ring_counts, color32_out, vel_out_words, move_out_words, filled_out, rest_out, intent_out, src_out,
                  busy_out, row_grains, gone_bands):
        h, w = color.shape[0], color.shape[1]
        max2, target, dt, rest2, scale = k[1], k[2], k[3], k[4], k[5]
        ratio = ratio_bounce[0]
        table = SOURCE[scan]
        r0, r1 = band_rows[b], band_rows[b + 1]
        v1, m1, it, nv, sr = ring_v[b], ring_m[b], ring_i[b], ring_nv[b], ring_src[b]
        v1_words, m1_words, nv_words = ring_v_words[b], ring_m_words[b], ring_nv_words[b]
        moved, line, picked = ring_moved[b], ring_toward[b], ring_picked[b]
        # per row: its particles' columns, its arrivals' columns, and how many of each
        grains, arrivals = ring_grains[b], ring_arrivals[b]
        grain_count, arrival_count = ring_counts[b, 0], ring_counts[b, 1]
        gone = 0
        for f in range(r0 - 2, r1 + 2):
            moved[f & 3] = 0    # row f's flags: set by the gathers of rows f - 1 to f + 1, read by its move
            # -- forces and intent of row f (numpy_backend._forces, _intent) --------------------------
            y = f
            if 0 <= y < h:
                s = y & 3
                own = r0 <= y < r1
                if modes[y] != RUN:    # settled or empty: no intent; a first such step copies the row
                    it[s] = NONE
                    grain_count[s] = 0
                    if own and modes[y] == COPY:
                        for x in range(w):
                            filled_out[y, x] = color32[y, x] >> ALPHA_SHIFT != 0
                        rest_out[y] = prev_rest[y]
                        intent_out[y] = NONE
                else:
                    here = color32[y]
                    n = 0
                    for x in range(w):    # the row's particles, listed without a branch
                        it[s, x] = NONE
                        grains[s, n] = x
                        n += here[x] >> ALPHA_SHIFT != 0
                    grain_count[s] = n
                    if own:
                        for x in range(w):
                            filled_out[y, x] = here[x] >> ALPHA_SHIFT != 0
                            rest_out[y, x] = False
                    for j in range(n):    # (v1 and m1 are read at particles only)
                        x = grains[s, j]
                        vx, vy = vel[y, x, 0], vel[y, x, 1]
                        mvx, mvy = move[y, x, 0], move[y, x, 1]
                        # set, multiply, gravity, add: the original's order (forces.FAMILIES)
                        if sort:
                            if in_region(x, y, sort_region):
                                sx, sy, some = color_sort_speed(color[y, x, 0], color[y, x, 1], x, y, w, h,
                                                                sort_f[0], sort_f[1], salt)
                                if codes:
                                    vx, vy = to_code(sx * scale), to_code(sy * scale)
                                else:
                                    vx, vy = sx, sy
                                if not some:
                                    vx, vy = zero, zero
                        if field:
                            for i in range(field_region.shape[0]):
                                if in_region(x, y, field_region[i]) and fields[i, y, x, 2] > F32(0.5):
                                    if codes:
                                        vx, vy = to_code(F32(vx) * field_f[i, 1]), to_code(F32(vy) * field_f[i, 1])
                                    else:
                                        vx, vy = vx * field_f[i, 1], vy * field_f[i, 1]
                        vx, vy = vx + g[0], vy + g[1]
                        if accel:
                            for i in range(accel_region.shape[0]):
                                if in_region(x, y, accel_region[i]):
                                    vx, vy = vx + accel_inc[i, 0], vy + accel_inc[i, 1]
                        if field:
                            for i in range(field_region.shape[0]):
                                inside = in_region(x, y, field_region[i])
                                px, py = fields[i, y, x, 0] * field_f[i, 0], fields[i, y, x, 1] * field_f[i, 0]
                                if codes:
                                    vx = vx + (to_code(px * scale) if inside else 0)
                                    vy = vy + (to_code(py * scale) if inside else 0)
                                else:
                                    vx = vx + (px if inside else zero)
                                    vy = vy + (py if inside else zero)
                        # walls: left, right, top, bottom (a closed one takes what goes into it)
                        pushed = False
                        if x == 0 or x == w - 1 or y == 0 or y == h - 1:
                            for side in range(4):
                                kind = borders[side]
                                at = (x == 0 if side == 0 else x == w - 1 if side == 1 else
                                      y == 0 if side == 2 else y == h - 1)
                                if kind == OPEN or not at:
                                    continue
                                a = vx if side < 2 else vy
                                if (a < 0) if side % 2 == 0 else (a > 0):
                                    factor = F32(0) if kind == CLOSED else ratio_bounce[1]
                                    a = -to_code(factor * F32(a)) if codes else -(factor * a)
                                    if side < 2:
                                        vx = a
                                    else:
                                        vy = a
                                    pushed = pushed or kind == CLOSED
                        if resting:    # numpy_backend._support
                            sup_y = False
                            for dy in (1, -1):
                                if (vy > 0 if dy == 1 else vy < 0) and filled_at(prev_rest, x, y + dy, False):
                                    held = True
                                    if sliding:
                                        held = (filled_at(prev_filled, x + 1, y + dy, True)
                                                and filled_at(prev_filled, x - 1, y + dy, True))
                                    sup_y = sup_y or held
                            sup_x = ((vx > 0 and filled_at(prev_rest, x + 1, y, False))
                                     or (vx < 0 and filled_at(prev_rest, x - 1, y, False)))
                            pushed = pushed or sup_y or sup_x
                            if sup_x:
                                vx = zero
                            if sup_y:
                                vy = zero
                        if codes:
                            vx, vy = clamp_codes(vx, vy)
                        else:
                            vx, vy = clamp_float(vx, vy, max2, target)
                        rest = False
                        if pin:
                            if pinned(color, x, y, pin_color, pin_region):
                                vx, vy, mvx, mvy, rest = zero, zero, zero, zero, True
                        if resting:
                            slow = max(abs(vx), abs(vy)) <= 1 if codes else vx * vx + vy * vy <= rest2
                            if rest or (pushed and slow) or (prev_rest[y, x] and vx == 0 and vy == 0):
                                rest = True
                                vx, vy = zero, zero
                        if own:
                            rest_out[y, x] = rest
                        v1[s, x, 0], v1[s, x, 1] = vx, vy
                        # the move accumulator and the intent
                        if rest:
                            ix, iy = 0, 0
                        elif codes:
                            ix, mvx = accumulate_codes(mvx, vx)
                            iy, mvy = accumulate_codes(mvy, vy)
                        else:
                            ix, mvx = accumulate_float(mvx, vx, dt)
                            iy, mvy = accumulate_float(mvy, vy, dt)
                        m1[s, x, 0], m1[s, x, 1] = mvx, mvy
                        tx, ty = x + ix, y + iy
                        if tx < 0 or tx >= w or ty < 0 or ty >= h:
                            blocked = ((tx < 0 and borders[0] != OPEN) or (tx >= w and borders[1] != OPEN)
                                       or (ty < 0 and borders[2] != OPEN) or (ty >= h and borders[3] != OPEN))
                            code = NONE if blocked else LEAVE
                        else:
                            code = MOVE_INDEX[(iy + 1) * 3 + (ix + 1)]
                            if sliding and ix == 0 and iy != 0 and filled_at(prev_filled, x, ty, False):
                                # numpy_backend._slide: a free diagonal, the side first by a coin
                                side = 1 if pixel_coin(x, y, salt) == 1 else -1
                                for dx in (side, -side):
                                    if not filled_at(prev_filled, x + dx, ty, True):
                                        code = MOVE_INDEX[(iy + 1) * 3 + (dx + 1)]
                                        break
                        it[s, x] = code
                    if own:
                        intent_out[y] = it[s]
            # -- gather of row f - 1 (numpy_backend._move) ---------------------------------------------
            # Which pixels hold sand is random, so a branch on it is often mispredicted: rows are
            # swept without one, and what only some pixels need runs over a list of them.
            y = f - 1
            if max(r0 - 1, 0) <= y < min(r1 + 1, h):
                s = y & 3
                if modes[y] != RUN:
                    sr[s] = NONE
                    arrival_count[s] = 0
                    if modes[y] == COPY and r0 <= y < r1:
                        src_out[y] = NONE
                else:
                    alpha = color32[y]
                    # bit i of line[x]: the neighbour at RING[i] moves onto (x, y). One sweep of the row
                    # per neighbour, indices from 0 up, so that it runs on vectors.
                    line[:] = 0
                    for i in range(8):
                        ny = y + RY[i]
                        if 0 <= ny < h:
                            dx, opposite, bit = RX[i], (i + 4) & 7, np.uint8(1 << i)
                            lo, hi = max(0, -dx), min(w, w - dx)
                            here, there = line[lo:hi], it[ny & 3, lo + dx:hi + dx]
                            for x in range(hi - lo):
                                here[x] |= bit * (there[x] == opposite)
                    # an empty pixel's source: the first mover in scan order; its particle has moved
                    n = 0
                    for x in range(w):
                        code = NONE if alpha[x] >> ALPHA_SHIFT else table[line[x]]
                        sr[s, x] = code
                        arrivals[s, n] = x
                        n += code < 8
                    arrival_count[s] = n
                    for j in range(n):
                        x = arrivals[s, j]
                        code = sr[s, x]
                        moved[(y + RY[code]) & 3, x + RX[code]] = 1
                    if r0 <= y < r1:
                        src_out[y] = sr[s]
                    # a particle's speed after the pushes it takes (in ring order) and the one it gives
                    # when it is blocked: only particles with a mover next to them or moving themselves
                    nv_words[s] = v1_words[s]
                    n = 0
                    for j in range(grain_count[s]):
                        x = grains[s, j]
                        picked[n] = x
                        n += (line[x] != 0) | (it[s, x] < 8)
                    for j in range(n):
                        x = picked[j]
                        vx, vy = v1[s, x, 0], v1[s, x, 1]
                        movers = line[x]
                        i = 0
                        while movers:
                            if movers & 1:
                                nx, ns = x + RX[i], (y + RY[i]) & 3
                                if codes:
                                    vx = vx + to_code(ratio * F32(v1[ns, nx, 0]))
                                    vy = vy + to_code(ratio * F32(v1[ns, nx, 1]))
                                else:
                                    vx = vx + ratio * v1[ns, nx, 0]
                                    vy = vy + ratio * v1[ns, nx, 1]
                            movers >>= 1
                            i += 1
                        code = it[s, x]
                        if code < 8 and alpha_at(color32, x + RX[code], y + RY[code]):
                            if codes:    # (an intent < 8 stays on the canvas)
                                vx = vx - to_code(ratio * F32(v1[s, x, 0]))
                                vy = vy - to_code(ratio * F32(v1[s, x, 1]))
                            else:
                                vx = vx - ratio * v1[s, x, 0]
                                vy = vy - ratio * v1[s, x, 1]
                        if codes:
                            vx, vy = clamp_codes(vx, vy)
                        else:
                            vx, vy = clamp_float(vx, vy, max2, target)
                        nv[s, x, 0], nv[s, x, 1] = vx, vy
            # -- move of row f - 2 (numpy_backend._delete) ---------------------------------------------
            # What stays is one masked copy of the row; then the arrivals, from the list of them.
            y = f - 2
            if r0 <= y < r1 and modes[y] != RUN:
                busy_out[y] = 0    # (nothing unsettled within two rows)
                row_grains[y] = 0
                if modes[y] == COPY:
                    color32_out[y], vel_out_words[y], move_out_words[y] = color32[y], vel_words[y], move_words[y]
            elif r0 <= y < r1:
                s = y & 3
                here, out_color, out_v, out_m = color32[y], color32_out[y], vel_out_words[y], move_out_words[y]
                here_v, here_m, codes_here, moved_here = nv_words[s], m1_words[s], it[s], moved[s]
                for x in range(w):
                    filled = here[x] >> ALPHA_SHIFT != 0
                    gone += filled & (codes_here[x] == LEAVE)
                    keep = filled & (moved_here[x] == 0) & (codes_here[x] != LEAVE)
                    out_color[x] = here[x] & (np.uint32(0) - np.uint32(keep))
                    out_v[x] = here_v[x] & (np.uint64(0) - np.uint64(keep))
                    out_m[x] = here_m[x] & (np.uint64(0) - np.uint64(keep))
                for j in range(arrival_count[s]):
                    x = arrivals[s, j]
                    code = sr[s, x]
                    fx, fy = x + RX[code], y + RY[code]
                    out_color[x] = color32[fy, fx]
                    out_v[x] = nv_words[fy & 3, fx]
                    out_m[x] = m1_words[fy & 3, fx]
                n, grains_out = 0, 0    # the next step's unsettled particles: filled and not resting
                for x in range(w):
                    filled = out_color[x] >> ALPHA_SHIFT != 0
                    n += filled & (rest_out[y, x] == 0)
                    grains_out += filled
                busy_out[y] = n > 0
                row_grains[y] = grains_out
        gone_bands[b] = gone

    return step_band
