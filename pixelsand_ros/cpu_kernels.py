"""The step compiled for the CPU (numba): numpy_backend.py's rules, per pixel.

A step is three sweeps over the canvas, each parallel over rows:

``forces_pass``
    forces, walls, the rest rule, the move accumulator and the intent (with
    sliding) of every particle: numpy_backend's ``_forces`` and ``_intent``;
``gather_pass``
    each particle's speed after the pushes it takes and gives, and each empty
    pixel's source (the scan): ``_move``;
``move_pass``
    the new state, written to the other buffer of a ping-pong pair:
    ``_delete``.

Every rule uses the reference's float32 (or integer code) operations in the
same order, so the result is bit for bit the reference's. What a
configuration does not use is not compiled in: :func:`step_kernels` makes
one variant per (precision, sliding, rest rule, force families), with those
as compile-time constants, cached on disk.
"""

from __future__ import annotations

import functools

import numba as nb
import numpy as np

from .model import (BORDER_CODES, COIN_MIX, COIN_SHIFTS, COIN_X, COIN_Y, LEAVE, MOVE_CODES_PER_PX, NONE, RING,
                    SCAN_BACKWARDS, SPEED_CODE_MAX)

F32 = np.float32
CLOSED, OPEN = BORDER_CODES["closed"], BORDER_CODES["open"]
RX = np.array([d[0] for d in RING], np.int64)
RY = np.array([d[1] for d in RING], np.int64)
#: ring index of the unit move (ix, iy), looked up at (iy + 1) * 3 + (ix + 1)
MOVE_INDEX = np.full(9, NONE, np.int64)
for _i, (_dx, _dy) in enumerate(RING):
    MOVE_INDEX[(_dy + 1) * 3 + (_dx + 1)] = _i
HALF_MOVE = MOVE_CODES_PER_PX // 2
CODE_MAX2 = F32(SPEED_CODE_MAX * SPEED_CODE_MAX)
MASK32 = 0xFFFFFFFF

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


@functools.lru_cache(maxsize=None)
def step_kernels(codes: bool, sliding: bool, resting: bool, sort: bool, accel: bool, field: bool, pin: bool):
    """The three passes of a step, compiled with these features and no others.

    ``codes``: 8-bit precision (int32 speed and move codes) instead of float32.
    The others say which rules and force families the configuration uses."""

    @nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
    def forces_pass(color, vel, move, prev_filled, prev_rest, k, g, borders, ratio_bounce, salt,
                    sort_f, sort_region, accel_inc, accel_region, fields, field_f, field_region,
                    pin_color, pin_region, zero, v1, m1, intent, rest_out, filled_out):
        h, w = color.shape[0], color.shape[1]
        max2, target, dt, rest2, scale = k[1], k[2], k[3], k[4], k[5]
        for row in nb.prange(h):
            y = np.int64(row)    # (prange's index is unsigned: y + a negative offset would be a float)
            for x in range(w):
                filled = color[y, x, 3] > 0
                filled_out[y, x] = filled
                if not filled:
                    v1[y, x, 0], v1[y, x, 1] = zero, zero
                    m1[y, x, 0], m1[y, x, 1] = zero, zero
                    intent[y, x] = NONE
                    rest_out[y, x] = False
                    continue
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
                for side in range(4):
                    kind = borders[side]
                    if kind == OPEN:
                        continue
                    at = x == 0 if side == 0 else x == w - 1 if side == 1 else y == 0 if side == 2 else y == h - 1
                    if not at:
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
                rest_out[y, x] = rest
                v1[y, x, 0], v1[y, x, 1] = vx, vy
                # the move accumulator and the intent (numpy_backend._intent)
                if rest:
                    ix, iy = 0, 0
                elif codes:
                    ix, mvx = accumulate_codes(mvx, vx)
                    iy, mvy = accumulate_codes(mvy, vy)
                else:
                    ix, mvx = accumulate_float(mvx, vx, dt)
                    iy, mvy = accumulate_float(mvy, vy, dt)
                m1[y, x, 0], m1[y, x, 1] = mvx, mvy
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
                intent[y, x] = code

    @nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
    def gather_pass(color, v1, intent, k, ratio_bounce, scan, zero, nv, src):
        h, w = color.shape[0], color.shape[1]
        ratio = ratio_bounce[0]
        for row in nb.prange(h):
            y = np.int64(row)    # (prange's index is unsigned: y + a negative offset would be a float)
            for x in range(w):
                if color[y, x, 3] > 0:
                    vx, vy = v1[y, x, 0], v1[y, x, 1]
                    for i in range(8):    # pushes taken, in ring order
                        nx, ny = x + RX[i], y + RY[i]
                        if 0 <= nx < w and 0 <= ny < h and intent[ny, nx] == (i + 4) & 7:
                            if codes:
                                vx = vx + to_code(ratio * F32(v1[ny, nx, 0]))
                                vy = vy + to_code(ratio * F32(v1[ny, nx, 1]))
                            else:
                                vx = vx + ratio * v1[ny, nx, 0]
                                vy = vy + ratio * v1[ny, nx, 1]
                    code = intent[y, x]
                    if code < 8 and color[y + RY[code], x + RX[code], 3] > 0:    # (an intent < 8 stays on the canvas)
                        if codes:    # a mover blocked by a particle gives up what it pushed
                            vx = vx - to_code(ratio * F32(v1[y, x, 0]))
                            vy = vy - to_code(ratio * F32(v1[y, x, 1]))
                        else:
                            vx = vx - ratio * v1[y, x, 0]
                            vy = vy - ratio * v1[y, x, 1]
                    if codes:
                        vx, vy = clamp_codes(vx, vy)
                    else:
                        vx, vy = clamp_float(vx, vy, k[1], k[2])
                    nv[y, x, 0], nv[y, x, 1] = vx, vy
                    src[y, x] = NONE
                else:
                    nv[y, x, 0], nv[y, x, 1] = zero, zero
                    found = NONE
                    for j in range(8):    # the scan: the first neighbour moving here wins
                        i = ((scan - j) if scan & SCAN_BACKWARDS else (scan + j)) & 7
                        nx, ny = x + RX[i], y + RY[i]
                        if 0 <= nx < w and 0 <= ny < h and intent[ny, nx] == (i + 4) & 7:
                            found = i
                            break
                    src[y, x] = found

    @nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
    def move_pass(color, nv, m1, intent, src, zero, color_out, vel_out, move_out, gone_rows):
        h, w = color.shape[0], color.shape[1]
        for row in nb.prange(h):
            y = np.int64(row)    # (prange's index is unsigned: y + a negative offset would be a float)
            gone = 0
            for x in range(w):
                fx, fy = -1, -1     # where this pixel's particle comes from (-1: none)
                if color[y, x, 3] > 0:
                    code = intent[y, x]
                    if code == LEAVE:
                        gone += 1
                    elif code >= 8 or src[y + RY[code], x + RX[code]] != (code + 4) & 7:
                        fx, fy = x, y
                elif src[y, x] < 8:
                    fx, fy = x + RX[src[y, x]], y + RY[src[y, x]]
                if fx < 0:
                    for c in range(4):
                        color_out[y, x, c] = 0
                    vel_out[y, x, 0], vel_out[y, x, 1] = zero, zero
                    move_out[y, x, 0], move_out[y, x, 1] = zero, zero
                else:
                    for c in range(4):
                        color_out[y, x, c] = color[fy, fx, c]
                    vel_out[y, x, 0], vel_out[y, x, 1] = nv[fy, fx, 0], nv[fy, fx, 1]
                    move_out[y, x, 0], move_out[y, x, 1] = m1[fy, fx, 0], m1[fy, fx, 1]
            gone_rows[y] = gone

    return forces_pass, gather_pass, move_pass
