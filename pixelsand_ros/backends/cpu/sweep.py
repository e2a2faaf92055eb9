"""The step compiled for the CPU (numba): the reference's rules, per pixel.

A step is :func:`sweep_band` over each band of rows (bands run in
parallel: batch.py), after the force phase (``forcing.force_phase``, the only part
that depends on which forces a configuration has) where it has force
families; with gravity alone the sweep adds gravity itself. The sweep is
pipelined, with three stages per row:

finish
    gravity (without a force phase), the borders, wall cells, the rest rule, the clamp,
    holding, the move accumulator (from the speeds before and after the
    forces) and the intent (with sliding) of every particle: the rest of the
    reference's ``_forces``, its ``_support``, ``_intent`` and ``_slide``. In a row dense with sand
    the common case (a particle that touches no side and no wall, holds no hold and has no sand that
    rested beside it) runs over whole spans of pixels without a branch, on vectors (:func:`easy_span`),
    and a loop over the particles that are not finishes those;
gather
    each particle's speed after the pushes it takes and gives, and each empty
    pixel's source (the scan): ``_move``;
move
    the new state, written to the other buffer of a ping-pong pair:
    ``_delete``.

Row f's finish, row f − 1's gather and row f − 2's move run one after the
other, each reading the one before it from small ring buffers of 4 rows that
stay in cache (:class:`Rings`). A band starts two rows above its own and ends
two below (its halo, computed by its neighbour too), so bands never read each
other's rings; each writes only its own rows of the new state.

Every rule uses the reference's float32 (or integer code) operations in the
same order, so the result is bit for bit the reference's. Everything comes
in by name, in records: the state (:class:`Buffers`), what the force phase
held still, what else a step writes (:class:`Maps`), a band's rings, the
steps' inputs (:class:`Steps`), the precision with its constants
(``compiled.Floats``/``Rgba8``) and the rules (:class:`Rules`). The sweep
does not depend on the forces, so numba compiles it once per precision and
caches it on disk; and once more for the rules with an angle of repose
(:class:`ReposingRules`), whose functions are picked by that type, so a
sweep without that rule does not compile them.

The three stages are functions of their own (:func:`finish_row`,
:func:`gather_row`, :func:`move_row`), inlined into :func:`sweep_band` when
numba compiles it, which runs without numba's reference counting: a compiled
call or a view that takes an array would otherwise count the array's
references (atomically, on memory the other band shares), which per row or
per particle would cost more than the work.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba.cpython.unsafe.numbers import leading_zeros, trailing_zeros

from ...compiled import (ALPHA_SHIFT, F32, accumulate, additive_identity, by_record, clamp, jit, pixel_coin, prefetch,
                         push, reflect, slow, transfer, zero)
from ...model import BORDER_CODES, LEAVE, NONE, RING, SLIDE_TURN, scan_ring
from .cells import CHUNK, row_spans
from .kernels import unpack

CLOSED, OPEN = BORDER_CODES["closed"], BORDER_CODES["open"]
U0, U1, U3, U_CHUNK, U6, U63 = np.uint64(0), np.uint64(1), np.uint64(3), np.uint64(CHUNK), np.uint64(6), np.uint64(63)
U8_NONE = np.uint8(NONE)
#: a particle's cost in a step against an empty pixel's (the rows' cost, for balancing the bands)
PARTICLE_COST = 5
RX = np.array([d[0] for d in RING], np.int64)
RY = np.array([d[1] for d in RING], np.int64)
#: ring index of the unit move (ix, iy), looked up at (iy + 1) * 3 + (ix + 1)
MOVE_INDEX = np.full(9, NONE, np.int64)
for _i, (_dx, _dy) in enumerate(RING):
    MOVE_INDEX[(_dy + 1) * 3 + (_dx + 1)] = _i
#: the gather's movers: bit i of a pixel's movers is BIT[i], set where the neighbour at RING[i] intends
#: TOWARD[i] (back along RING[i]); bytes, so that their sweep compares bytes
BIT = np.array([1 << i for i in range(8)], np.uint8)
TOWARD = np.array([(i + 4) & 7 for i in range(8)], np.uint8)
#: the row of the intent ring that no row writes (it holds NONE): the rows off the canvas
OFF_CANVAS = 4
#: SOURCE[order, movers]: the ring index the gather scan of ``order`` picks among ``movers``
#: (bit i: the neighbour at RING[i] moves here), NONE if there are none
SOURCE = np.full((16, 256), NONE, np.uint8)
for _order in range(16):
    for _movers in range(1, 256):
        SOURCE[_order, _movers] = next(i for i in (scan_ring(j, _order) for j in range(8)) if _movers >> i & 1)


class Buffers(NamedTuple):
    """One side of the ping-pong pair: the state a step reads, or the one it writes.

    ``filled`` and ``rest`` are one step behind the rest: the occupancy at
    the start of the step before (sliding reads it) and that step's rest
    flags (the rest rule's supports)."""

    color: np.ndarray         # HxWx4 uint8
    color32: np.ndarray       # the same memory, a uint32 a pixel
    speed: np.ndarray         # HxWx2 float32 px/s, or int32 speed codes
    speed_words: np.ndarray   # the same memory, a uint64 a pixel
    move: np.ndarray          # HxWx2 float32 px, or int32 move codes
    move_words: np.ndarray
    filled: np.ndarray        # HxW bool
    rest: np.ndarray          # HxW bool


class Maps(NamedTuple):
    """What a step writes besides the new state."""

    intent: np.ndarray        # HxW uint8: each particle's intent (model.RING index, NONE, LEAVE)
    source: np.ndarray        # HxW uint8: each arrival's source (the delete signals)
    cost: np.ndarray          # H int64: what a row cost (pixels run, PARTICLE_COST a particle), for balancing


class Rings(NamedTuple):
    """Each band's rows in flight, four of each (row y at y & 3): every array has the band first."""

    speed: np.ndarray         # 4xWx2: speed after the force phase
    speed_words: np.ndarray
    move: np.ndarray          # 4xWx2: the move accumulator after the intent
    move_words: np.ndarray
    intent: np.ndarray        # 5xW uint8, and row OFF_CANVAS, which holds NONE: the rows off the canvas
    pushed: np.ndarray        # 4xWx2: speed after the pushes taken and given (the gather)
    pushed_words: np.ndarray
    source: np.ndarray        # 4xW uint8: each empty pixel's source
    moved: np.ndarray         # 4xW uint8: the particle here has moved away
    grains: np.ndarray        # 4xW int64: columns of a row's particles
    arrivals: np.ndarray      # 4xW int64: columns of a row's arrivals
    counts: np.ndarray        # 2x4 int64: how many grains, how many arrivals
    movers: np.ndarray        # W uint8: bit i, the neighbour at RING[i] moves onto the pixel
    picked: np.ndarray        # W int64: columns of the particles the gather visits
    hard: np.ndarray          # W uint8: the particles the finish's loop over spans leaves to its loop over particles
    todo: np.ndarray          # W int64: their columns
    spans: np.ndarray         # 4x2xKx2 uint64: each ring row's spans of cells that run, and that copy (cells.row_spans)
    nspans: np.ndarray        # 4x2 int64: how many of each
    dirty: np.ndarray         # 4xN uint64: the cells whose intents each ring row holds (the rest: none)
    either: np.ndarray        # N uint64: scratch


class Steps(NamedTuple):
    """The inputs of a batch of steps besides the forces, one entry per step."""

    gravity: np.ndarray       # Nx2: gravity's speed increment (float32 px/s or speed codes; Rules.gravity_in_sweep)
    scan: np.ndarray          # int64: the gather scan's order (model.scan_order)
    salt: np.ndarray          # int64: the per-pixel coin's salt (model.step_salt)
    borders: np.ndarray       # Nx4 int64: border codes, left, right, top, bottom
    ratio: np.ndarray         # float32 transfer ratio
    bounce: np.ndarray        # float32 bounce factor
    #: gravity off the grid's axes, as the angle of repose reads it (model.lean; all 0 where it does not
    #: lean or there is no angle of repose): Nx3 int64, the sign it leans with, the ring index of its
    #: major axis's direction, that axis (0: x, 1: y)
    lean: np.ndarray
    tilted: np.ndarray        # Nx2xMxK int64: model.tilted_depths of each step and material, j from 2 (as Rules.depths)
    first: np.ndarray         # Nx2xM int64: the same for j = 1 (the 45° turn's depth)


class Rules(NamedTuple):
    """The configuration's rules that are not forces, and what the force phase leaves to the sweep."""

    sliding: bool
    resting: bool
    gravity_in_sweep: bool    # there is no force phase: the sweep adds gravity (Steps.gravity) itself
    holding: bool             # a force may hold particles: the force phase marked them in ``held``
    walled: bool              # the wall rule (SimConfig.walls)
    walls: np.ndarray         # HxW bool: the wall cells (1x1, never read, without the wall rule)
    depths: np.ndarray        # MxK int64: model.repose_depths of each material (materials.depth_table)


class ReposingRules(Rules):
    """The rules of a configuration with an angle of repose (SimConfig.repose_angle). A type of its own:
    numba compiles a function for each type of its arguments, and the functions that differ with the angle
    of repose are picked by this type (``compiled.by_record``), so the sweep of a configuration without one
    is compiled without that rule's code."""

    __slots__ = ()


@jit(inner=True)
def borders(x, y, w, h, vx, vy, prec, left, right, top, bottom, bounce):
    """The speed after the canvas's sides the particle touches (their kinds: left, right, top, bottom), and
    whether a closed one took some of it."""
    pushed = False
    for side in range(4):
        kind = left if side == 0 else right if side == 1 else top if side == 2 else bottom
        at = x == 0 if side == 0 else x == w - 1 if side == 1 else y == 0 if side == 2 else y == h - 1
        if kind == OPEN or not at:
            continue
        a = vx if side < 2 else vy
        if (a < 0) if side % 2 == 0 else (a > 0):
            a = reflect(prec, F32(0) if kind == CLOSED else bounce, a)
            if side < 2:
                vx = a
            else:
                vy = a
            pushed = pushed or kind == CLOSED
    return vx, vy, pushed


@jit(inline=True, counted=False)
def free_at(filled, walls, walled, tx, ty):
    """Whether pixel (tx, ty) is on the canvas, empty at the start of the previous step and no
    wall: the reference's ``_free``."""
    h, w = filled.shape
    if tx < 0 or tx >= w or ty < 0 or ty >= h or filled[ty, tx]:
        return False
    return not (walled and walls[ty, tx])


@jit(inline=True, counted=False)
def open_step(filled, walls, walled, x, y, dx, dy):
    """Whether the move (dx, dy) from (x, y) finds its pixel free for sliding and the supports: free
    (:func:`free_at`) and not between two wall cells (a diagonal whose pixels beside it on both
    axes are walls): the reference's ``_open``."""
    if not free_at(filled, walls, walled, x + dx, y + dy):
        return False
    return not (walled and dx != 0 and dy != 0 and walls[y, x + dx] and walls[y + dy, x])


@jit(inline=True, counted=False)
def sheds(filled, walls, walled, depths, m, x, y, k, side):
    """The angle of repose: whether a particle of material m at (x, y) whose move along the axis
    RING[k] is blocked steps sideways to RING[k + 2·side]: the reference's ``_sheds``."""
    c = (k + 2 * side) & 7
    dx, dy, sx, sy = RX[k], RY[k], RX[c], RY[c]
    if not free_at(filled, walls, walled, x + sx, y + sy):
        return False
    for i in range(depths.shape[1]):
        j, depth = i + 2, depths[m, i]
        if not free_at(filled, walls, walled, x + j * sx, y + j * sy):
            return False
        if free_at(filled, walls, walled, x + j * sx + depth * dx, y + j * sy + depth * dy):
            return True
    return False


@jit(inline=True, counted=False)
def climbs(filled, walls, walled, depths, m, x, y, k, side):
    """Under gravity leaning past the angle (``depths``: a tilted side whose threshold lies below the
    grid's axis, d_2 <= 0): whether a particle of material m at (x, y) whose move along the axis RING[k]
    is blocked climbs the grid's step toward RING[k + 2·side], to RING[k + 3·side]: the reference's
    ``_climbs``."""
    if depths[m, 0] > 0:
        return False
    c = (k + 2 * side) & 7
    dx, dy, sx, sy = RX[k], RY[k], RX[c], RY[c]
    if not open_step(filled, walls, walled, x, y, sx - dx, sy - dy):
        return False
    for i in range(depths.shape[1]):
        j, depth = i + 2, depths[m, i]
        if not free_at(filled, walls, walled, x + j * sx + (depth - 1) * dx, y + j * sy + (depth - 1) * dy):
            return False
        if depth < 0 and free_at(filled, walls, walled, x + j * sx + depth * dx, y + j * sy + depth * dy):
            return True
    return False


@jit(inline=True, counted=False)
def against(steps, k, move, turn):
    """Whether, in step k, a blocked move RING[move] goes with gravity and its turn RING[turn] against
    it, where gravity leans (then not taken): the reference's ``_against``."""
    if steps.lean[k, 0] == 0:
        return False
    gx, gy = steps.gravity[k, 0], steps.gravity[k, 1]
    return gx * RX[move] + gy * RY[move] > 0 and gx * RX[turn] + gy * RY[turn] < 0


@jit(inline=True, counted=False)
def tilted_side(steps, k, c):
    """Which tilted threshold the side RING[c] of step k's major move takes (0: toward the lean)."""
    minor = RY[c] if steps.lean[k, 2] == 0 else RX[c]
    return 0 if minor == steps.lean[k, 0] else 1


@jit(inline=True, counted=False)
def turns(rules, filled, walls, walled, steps, k, m, x, y, move, turn):
    """Whether the blocked move RING[move] of a particle of material m at (x, y) may turn 45° to
    RING[turn] (its pixel free) as the angle of repose has it in step k: the reference's ``_turn``
    (:data:`may_turn`'s body with the angle of repose, hence its ``rules``)."""
    if steps.lean[k, 0] == 0:
        return True
    if against(steps, k, move, turn):
        return False
    if move != steps.lean[k, 1]:
        return True
    dx, dy = RX[move], RY[move]
    sx, sy = RX[turn] - dx, RY[turn] - dy
    first = steps.first[k, tilted_side(steps, k, MOVE_INDEX[(sy + 1) * 3 + (sx + 1)]), m]
    return first <= 1 or free_at(filled, walls, walled, x + sx + first * dx, y + sy + first * dy)


@jit(inline=True, counted=False)
def sheds_in(filled, walls, walled, rules, steps, k, m, x, y, move, side):
    """:func:`sheds` in step k: toward a side of gravity's major move with its tilted threshold where
    gravity leans, not at all against gravity from another move that goes with it (the reference's
    ``_sheds``)."""
    depths = rules.depths
    if steps.lean[k, 0] != 0:
        c = (move + 2 * side) & 7
        if move == steps.lean[k, 1]:
            depths = steps.tilted[k, tilted_side(steps, k, c)]
        elif against(steps, k, move, c):
            return False
    return sheds(filled, walls, walled, depths, m, x, y, move, side)    # (one call: it is inlined where it is)


@jit(inline=True, counted=False)
def climbs_in(filled, walls, walled, rules, steps, k, m, x, y, move, side):
    """:func:`climbs` in step k: only from gravity's major move, with the tilted threshold of that side
    (the reference's ``_climbs``)."""
    if steps.lean[k, 0] == 0 or move != steps.lean[k, 1]:
        return False
    c = (move + 2 * side) & 7
    return climbs(filled, walls, walled, steps.tilted[k, tilted_side(steps, k, c)], m, x, y, move, side)


@jit(inline=True, counted=False)
def _slides_off_plain(rules, filled, rest, walls, walled, steps, k, m, x, y, dx, dy):
    return open_step(filled, walls, walled, x, y, dx + dy, dy + dx) or open_step(filled, walls, walled, x, y,
                                                                                 dx - dy, dy - dx)


@jit(inline=True, counted=False)
def _slides_off_reposing(rules, filled, rest, walls, walled, steps, k, m, x, y, dx, dy):
    move = MOVE_INDEX[(dy + 1) * 3 + (dx + 1)]
    for tx, ty in ((dx + dy, dy + dx), (dx - dy, dy - dx)):
        if open_step(rest, walls, walled, x, y, tx, ty) and turns(rules, filled, walls, walled, steps, k, m, x, y,
                                                                  move, MOVE_INDEX[(ty + 1) * 3 + (tx + 1)]):
            return True
    return (sheds_in(filled, walls, walled, rules, steps, k, m, x, y, move, np.int64(1))
            or sheds_in(filled, walls, walled, rules, steps, k, m, x, y, move, np.int64(-1))
            or climbs_in(filled, walls, walled, rules, steps, k, m, x, y, move, np.int64(1))
            or climbs_in(filled, walls, walled, rules, steps, k, m, x, y, move, np.int64(-1)))


#: Whether a particle (of material m) moving along the unit axis step (dx, dy) would slide if the pixel
#: there blocked it, so that a wall or a resting particle there leaves the speed component into it: a move
#: 45° off it is open; with the angle of repose, a pixel 45° off would not hold it (no wall and no particle
#: that rested in the previous step, ``rest``; :func:`turns` lets it turn there), or it sheds sideways
#: (:func:`sheds_in`). The reference's ``_slides_off`` (and ``_unheld``).
slides_off = by_record("slides_off", {Rules: _slides_off_plain, ReposingRules: _slides_off_reposing})


@jit(inline=True, counted=False)
def _material_plain(rules, word):
    return np.int64(0)


@jit(inline=True, counted=False)
def _material_reposing(rules, word):
    m = 255 - np.int64((word >> ALPHA_SHIFT) & np.uint32(255))
    return m if m < rules.depths.shape[0] else 0


#: The material (materials.indices: a row of rules.depths) of the particle whose RGBA8 pixel is ``word``:
#: 0 where there is no angle of repose (every material's rules are the same then).
material = by_record("material", {Rules: _material_plain, ReposingRules: _material_reposing})


@jit(inline=True, counted=False)
def _may_turn_plain(rules, filled, walls, walled, steps, k, m, x, y, move, turn):
    return True


#: Whether a blocked move RING[move] may slide 45° to RING[turn] (its pixel free): always, but with the angle
#: of repose where :func:`turns` says so.
may_turn = by_record("may_turn", {Rules: _may_turn_plain, ReposingRules: turns})


@jit(inline=True, counted=False)
def _shed_plain(rules, filled, walls, walled, steps, k, m, x, y, blocked, turn):
    return blocked


@jit(inline=True, counted=False)
def along_diagonal(steps, k, move):
    """Whether step k's gravity points exactly along the diagonal RING[move] (|gx| = |gy|): every move it
    makes is then diagonal, and one that is blocked takes the rules of gravity's major move (the
    reference's ``_diagonal_major``)."""
    gx, gy = steps.gravity[k, 0], steps.gravity[k, 1]
    return steps.lean[k, 0] != 0 and abs(gx) == abs(gy) and RX[move] * gx > 0 and RY[move] * gy > 0


@jit(inline=True, counted=False)
def _shed_reposing(rules, filled, walls, walled, steps, k, m, x, y, blocked, turn):
    move = blocked
    if blocked % 2 == 1 and along_diagonal(steps, k, blocked):
        move = steps.lean[k, 1]
    if move % 2 == 0:    # sideways, in the order the 45° turns were tried
        for t in (turn, -turn):
            if sheds_in(filled, walls, walled, rules, steps, k, m, x, y, move, t):
                return (move + 2 * t) & 7
        for t in (turn, -turn):    # neither: up the grid's step, where gravity leans past the angle
            if climbs_in(filled, walls, walled, rules, steps, k, m, x, y, move, t):
                return (move + 3 * t) & 7
    return blocked


#: The move a particle whose move RING[blocked] and both its 45° turns are blocked takes instead: sideways
#: where the angle of repose sheds it there (:func:`sheds_in`), else up the grid's step where it climbs
#: (:func:`climbs_in`), else ``blocked``; a diagonal move along gravity itself as its major move would.
shed = by_record("shed", {Rules: _shed_plain, ReposingRules: _shed_reposing})


@jit(inline=True, counted=False)
def _landing_plain(rules, steps, k, fx, fy, vx, vy, pushed):
    return False, pushed


@jit(inline=True, counted=False)
def _landing_reposing(rules, steps, k, fx, fy, vx, vy, pushed):
    if steps.lean[k, 0] == 0:
        return False, pushed
    was, now = (fy, vy) if steps.lean[k, 2] == 1 else (fx, vx)
    return was != now and now == 0, False


#: Whether a particle whose speed after the forces was (fx, fy) and after its supports is (vx, vy) has
#: landed, and whether it was pushed (the rest rule's test): where gravity is off the grid's axes with an
#: angle of repose only a support along gravity's major axis rests a grain, and one that takes the grain's
#: speed that way lands it (its lateral speed is gravity's own); elsewhere it has not landed and ``pushed``
#: stands.
landing = by_record("landing", {Rules: _landing_plain, ReposingRules: _landing_reposing})


@jit(inline=True, counted=False)
def wall_takes(filled, rest, rules, steps, k, m, x, y, dx, dy):
    """Whether a wall cell at (x + dx, y + dy) (d a unit axis step) takes the speed component into
    it: the reference's ``_wall_cells``. With sliding, not where the particle slides off it."""
    walls = rules.walls
    h, w = walls.shape
    qx, qy = x + dx, y + dy
    if qx < 0 or qx >= w or qy < 0 or qy >= h or not walls[qy, qx]:
        return False
    return not (rules.sliding and slides_off(rules, filled, rest, walls, rules.walled, steps, k, m, x, y, dx, dy))


#: 3 bits a neighbourhood cell (dy + 1)·3 + dx + 1 of (dx, dy) but the centre (4, no move): its ring index
#: (model.RING), so that a vector loop looks it up with a shift (a table would take a gather a lane)
MOVE_CODES = sum(int(MOVE_INDEX[c]) << (3 * c) for c in range(9) if c != 4)
#: 4 bits a ring index i: the neighbourhood cell of RING[i]
RING_CELLS = sum(((RY[i] + 1) * 3 + RX[i] + 1) << (4 * i) for i in range(8))


#: a row's spans go through easy_span where at least one pixel in this many holds a particle (a pixel
#: there costs about what a particle does in finish_row's loop over particles) and they hold at least
#: EASY_PIXELS pixels (on shorter ones the vector loops' set-up costs more than they save)
EASY_DENSITY, EASY_PIXELS = 2, 64


@jit(inline=True, counted=False)
def easy_span(lo, hi, y, here, speed, forced, move, filled_in, rest_in, r_speed, r_move, intent, hard, gravity,
              gx, gy, salt, resting, sliding, prec):
    """The finish of pixels [lo, hi) of row y (none at the canvas's sides, nor in its top or bottom row), in
    the common case: a particle that touches no side and no wall, holds no force's hold, and did not rest
    last step, nor did any of its four neighbours on the axes (the rest rule's supports). Then the finish
    is the forces, the clamp, the move accumulator, the intent and sliding of :func:`finish_row`'s loop,
    the same operations in the same order, and it runs here over every pixel of the span without a
    branch, on vectors; ``hard[x]`` marks the particles that are not the common case, which that loop
    then finishes. An empty pixel's intent is NONE (its rings' speed and move are never read)."""
    # the pairs (speed, move) as runs of 2·(hi - lo) values: indexed so, their addresses step by a constant,
    # which a vector loop needs (a 2-D index scales by the row's shape, read at run time)
    w, lo2, hi2 = here.shape[0], 2 * lo, 2 * hi
    col = here[lo:hi]
    v0, mv = speed[y].reshape(2 * w)[lo2:hi2], move[y].reshape(2 * w)[lo2:hi2]
    # after the forces: gravity added (where there was no force phase), or the force phase's speeds plus
    # nothing (one expression for both: a branch in the loop keeps it off vectors)
    f = forced[y].reshape(2 * w)[lo2:hi2] if not gravity else v0
    add_x, add_y = (gx, gy) if gravity else (additive_identity(prec), additive_identity(prec))
    a_l, a_c, a_r = filled_in[y - 1, lo - 1:hi - 1], filled_in[y - 1, lo:hi], filled_in[y - 1, lo + 1:hi + 1]
    m_l, m_r = filled_in[y, lo - 1:hi - 1], filled_in[y, lo + 1:hi + 1]    # (the centre: never a move's pixel)
    b_l, b_c, b_r = filled_in[y + 1, lo - 1:hi - 1], filled_in[y + 1, lo:hi], filled_in[y + 1, lo + 1:hi + 1]
    rest_a, rest_b = rest_in[y - 1, lo:hi], rest_in[y + 1, lo:hi]
    rest_l, rest_c, rest_r = rest_in[y, lo - 1:hi - 1], rest_in[y, lo:hi], rest_in[y, lo + 1:hi + 1]
    rs, rm = r_speed.reshape(2 * w)[lo2:hi2], r_move.reshape(2 * w)[lo2:hi2]
    out, marks = intent[lo:hi], hard[lo:hi]
    for i in range(hi - lo):    # the speeds, and the neighbourhood cell each moves to (for now in ``out``)
        v0x, v0y = v0[2 * i], v0[2 * i + 1]
        vx, vy = f[2 * i] + add_x, f[2 * i + 1] + add_y
        vx, vy = clamp(prec, vx, vy)
        ix, mvx = accumulate(prec, mv[2 * i], v0x, vx)
        iy, mvy = accumulate(prec, mv[2 * i + 1], v0y, vy)
        rs[2 * i], rs[2 * i + 1], rm[2 * i], rm[2 * i + 1] = vx, vy, mvx, mvy
        out[i] = np.uint8((iy + 1) * 3 + (ix + 1))
    for i in range(hi - lo):    # the intents
        filled = col[i] >> ALPHA_SHIFT != 0
        near_rest = resting & (rest_a[i] | rest_b[i] | rest_l[i] | rest_c[i] | rest_r[i])
        cell = np.uint32(out[i])
        code = np.uint32(8) if cell == 4 else np.uint32(MOVE_CODES) >> (cell * np.uint32(3)) & np.uint32(7)
        if sliding:    # blocked (its pixel full last step): 45° off by a coin, else blocked (``_slide``)
            full = (np.uint32(a_l[i]) | np.uint32(a_c[i]) << np.uint32(1) | np.uint32(a_r[i]) << np.uint32(2)
                    | np.uint32(m_l[i]) << np.uint32(3) | np.uint32(m_r[i]) << np.uint32(5)
                    | np.uint32(b_l[i]) << np.uint32(6) | np.uint32(b_c[i]) << np.uint32(7)
                    | np.uint32(b_r[i]) << np.uint32(8))
            turn = np.uint32(SLIDE_TURN & 7) if pixel_coin(lo + i, y, salt) == 1 else np.uint32(-SLIDE_TURN & 7)
            first, second = (code + turn) & np.uint32(7), (code - turn) & np.uint32(7)
            first_full = full >> (np.uint32(RING_CELLS) >> (first * np.uint32(4)) & np.uint32(15)) & np.uint32(1)
            second_full = full >> (np.uint32(RING_CELLS) >> (second * np.uint32(4)) & np.uint32(15)) & np.uint32(1)
            blocked = (cell != 4) & (full >> cell & np.uint32(1) != np.uint32(0))
            slid = first if first_full == np.uint32(0) else second if second_full == np.uint32(0) else code
            code = slid if blocked else code
        out[i] = np.uint8(code) if filled and not near_rest else U8_NONE
        marks[i] = filled & near_rest


@jit(inline=True, counted=False)
def _finish_spans_plain(rules, y, runs, run_spans, src, forced, rings, b, s, steps, k, prec, grains, n):
    h, w = src.color32.shape
    if rules.walled or rules.holding or y == 0 or y == h - 1:
        return grains, n
    pixels = 0
    for j in range(runs):
        pixels += np.int64(run_spans[j, 1] - run_spans[j, 0])
    if pixels < EASY_PIXELS or np.int64(n) * EASY_DENSITY < pixels:    # a loop over its particles costs less
        return grains, n
    here, hard, todo = src.color32[y], rings.hard[b], rings.todo[b]
    gravity, gx, gy, salt = rules.gravity_in_sweep, steps.gravity[k, 0], steps.gravity[k, 1], steps.salt[k]
    listed = U0
    for j in range(runs):
        x0, x1 = np.int64(run_spans[j, 0]), np.int64(run_spans[j, 1])
        lo, hi = max(x0, 1), min(x1, w - 1)
        if lo < hi:
            easy_span(lo, hi, y, here, src.speed, forced, src.move, src.filled, src.rest, rings.speed[b, s],
                      rings.move[b, s], rings.intent[b, s], hard, gravity, gx, gy, salt, rules.resting, rules.sliding,
                      prec)
        for x in (x0, x1 - 1):    # the canvas's sides
            if x == 0 or x == w - 1:
                hard[x] = here[x] >> ALPHA_SHIFT != 0
        for x in range(x0, x1):    # (listed without a branch)
            todo[listed] = x
            listed += np.uint64(hard[x])
    return todo, listed


@jit(inline=True, counted=False)
def _finish_spans_reposing(rules, y, runs, run_spans, src, forced, rings, b, s, steps, k, prec, grains, n):
    return grains, n


#: The particles of row y that :func:`finish_row`'s loop over particles finishes, and how many: those that
#: are not the common case, after :func:`easy_span` has finished the rest, or all of them (``grains``,
#: ``n``) where it does not run: walls, holding forces, the canvas's top or bottom row, a row of sparse sand
#: or of few pixels (EASY_DENSITY), or an angle of repose (whose sliding has more rules).
finish_spans = by_record("finish_spans", {Rules: _finish_spans_plain, ReposingRules: _finish_spans_reposing})


@jit(addressed=True, counted=False)
def sweep_band(r0, r1, b, k, packed):
    """Step k of the batch for rows [r0, r1) of the canvas (band b, with its rings), after its
    force phase:
    ``forced``, the speed after the forces (read where there was a force phase: not
    ``rules.gravity_in_sweep``), and ``held``, what they held still (read where ``rules.holding``). Runs
    the cells ``cells.run`` holds, copies those ``cells.copy`` holds (cells.py), and writes which
    cells hold an unsettled particle after it into ``busy``. Returns how many particles left
    through open sides from the band.

    The pipeline: row f's finish, row f − 1's gather and row f − 2's move, for f from two rows
    above the band to two below it (its halo, which the neighbouring band computes too).

    Its arguments after ``k`` come packed (kernels.pack: ``src``, ``dst``, ``forced``, ``held``, ``maps``,
    ``rings``, ``steps``, ``prec``, ``rules``, ``cells``, ``busy``), so that what calls it through its
    address, the parallel loop over bands, is compiled once for every configuration."""
    src, dst, forced, held, maps, rings, steps, prec, rules, cells, busy = unpack(packed)
    h, w = src.color32.shape
    fetching = h * w >= FETCH_PIXELS
    gone = 0
    for f in range(r0 - 2, r1 + 2):
        if fetching and f + AHEAD < h:
            fetch_row(f + AHEAD, w, src, dst, maps, cells)
        if 0 <= f < h:
            finish_row(f, r0 <= f < r1, b, k, src, dst, forced, held, maps, rings, steps, prec, rules, cells)
        if max(r0 - 1, 0) <= f - 1 < min(r1 + 1, h):
            gather_row(f - 1, r0 <= f - 1 < r1, b, k, src, maps, rings, steps, prec)
        if r0 <= f - 2 < r1:
            gone += move_row(f - 2, b, src, dst, maps, rings, busy)
    return gone


#: rows ahead of the finish whose cells' state is fetched into the cache (fetch_row)
AHEAD = 6
#: the smallest canvas whose rows are fetched ahead: a smaller one's whole state (about 50 B a pixel) stays in
#: a core's 512 KB L2, where fetching only costs instructions (32×32 and 64×64 steps 0.9 of their time without)
FETCH_PIXELS = 8192


@jit(inline=True, counted=False)
def fetch_span(row, x0, x1, per_line):
    """Ask for every cache line of row[x0:x1] (``per_line`` elements a line)."""
    for x in range(x0, x1, per_line):
        prefetch(row, x)
    prefetch(row, x1 - 1)


@jit(inline=True, counted=False)
def fetch_row(y, w, src, dst, maps, cells):
    """Ask for the cache lines of row y's cells that run (of a canvas w wide), in the state a step
    reads and the one it writes and in the maps: a row of a few cells is otherwise left waiting on each
    of its arrays in turn, since no prefetcher foresees the jump from one row to the next. Each word of
    the row's cells, from its first cell that runs to its last."""
    run = cells.run[y]
    for i in range(run.shape[0]):
        t = run[i]
        if t == 0:
            continue
        x0 = (i * 64 + np.int64(trailing_zeros(t))) * CHUNK
        x1 = min((i * 64 + np.int64(64) - np.int64(leading_zeros(t))) * CHUNK, w)
        for state in (src, dst):    # 8 words, 16 colours, 64 flags a line
            fetch_span(state.speed_words[y], x0, x1, 8)
            fetch_span(state.move_words[y], x0, x1, 8)
            fetch_span(state.color32[y], x0, x1, 16)
            fetch_span(state.filled[y], x0, x1, 64)
            fetch_span(state.rest[y], x0, x1, 64)
        fetch_span(maps.intent[y], x0, x1, 64)
        fetch_span(maps.source[y], x0, x1, 64)


# Spans are unsigned, so that indexing with them needs no check for a negative index (numba wraps
# those around: a branch per access that also keeps the loop off vectors). The stages are inlined
# into sweep_band: a call per row that passes arrays would count their references.
@jit(inline=True, counted=False)
def finish_row(y, own, b, k, src, dst, forced, held, maps, rings, steps, prec, rules, cells):
    """The finish of row y (``own``: one of the band's rows, not its halo): borders, wall cells, the rest rule,
    the clamp, holding, the move accumulator and the intent (with sliding) of every particle that
    runs; the row's spans of cells found once for its three stages."""
    color32, speed, move, filled_in, rest_in = src.color32, src.speed, src.move, src.filled, src.rest
    h, w = color32.shape
    run_cells, copy_cells = cells.run, cells.copy
    dirty, either, spans, nspans, counts = rings.dirty[b], rings.either[b], rings.spans[b], rings.nspans[b], \
        rings.counts[b]
    s = y & 3
    # the ring's row was row y - 4's: what it set is reset, with what row y sets now
    anything = False
    for i in range(either.shape[0]):
        either[i] = dirty[s, i] | run_cells[y, i]
        dirty[s, i] = run_cells[y, i]
        anything = anything or either[i] != 0 or (own and copy_cells[y, i] != 0)
    nspans[s, 0], nspans[s, 1], counts[0, s] = 0, 0, 0
    if not anything:
        return
    run_spans, copy_spans = spans[s, 0], spans[s, 1]
    intent, here, row_grains, moved = rings.intent[b, s], color32[y], rings.grains[b, s], rings.moved[b, s]
    r_speed, r_move = rings.speed[b], rings.move[b]
    for j in range(row_spans(either, w, run_spans)):
        for x in range(run_spans[j, 0], run_spans[j, 1]):
            intent[x] = NONE
    runs = nspans[s, 0] = row_spans(run_cells[y], w, run_spans)
    nspans[s, 1] = row_spans(copy_cells[y], w, copy_spans) if own else 0
    n = U0    # (unsigned, as the lists' other counts: an index that cannot be negative is not checked for it)
    for j in range(runs):    # the row's particles, listed without a branch (sand lies at random)
        for x in range(run_spans[j, 0], run_spans[j, 1]):
            row_grains[n] = x
            n += np.uint64(here[x] >> ALPHA_SHIFT != 0)
            moved[x] = 0    # set by the gathers of rows y - 1 to y + 1, read by its move
    counts[0, s] = n
    rest_out = dst.rest
    if own:    # a cell's first settled step (copy) copies its flags
        filled, rest_row, intent_row = dst.filled[y], rest_out[y], maps.intent[y]
        for j in range(runs):
            for x in range(run_spans[j, 0], run_spans[j, 1]):
                filled[x] = here[x] >> ALPHA_SHIFT != 0
                rest_row[x] = False
        for j in range(nspans[s, 1]):
            for x in range(copy_spans[j, 0], copy_spans[j, 1]):
                filled[x] = here[x] >> ALPHA_SHIFT != 0
                rest_row[x] = rest_in[y, x]
                intent_row[x] = NONE
    sliding, resting, gravity, holding = rules.sliding, rules.resting, rules.gravity_in_sweep, rules.holding
    walled, walls = rules.walled, rules.walls
    gx, gy = steps.gravity[k, 0], steps.gravity[k, 1]
    left, right, top, bottom = steps.borders[k, 0], steps.borders[k, 1], steps.borders[k, 2], steps.borders[k, 3]
    salt, bounce = steps.salt[k], steps.bounce[k]
    z = zero(prec)
    zero_i = np.int64(0)    # (not a literal 0: each helper it is passed to is compiled once)
    # the particles that need more than the common case (finish_spans), or all of them
    todo, pending = finish_spans(rules, y, runs, run_spans, src, forced, rings, b, s, steps, k, prec, row_grains, n)
    for j in range(pending):    # (the rings' speed and move are read at particles only)
        x = todo[j]
        ux = np.uint64(x)    # (to index with: a signed index is checked for being negative at each access)
        v0x, v0y = speed[y, ux, 0], speed[y, ux, 1]    # before the forces (the integrator's)
        if gravity:
            vx, vy = v0x + gx, v0y + gy
        else:
            vx, vy = forced[y, ux, 0], forced[y, ux, 1]
        mvx, mvy = move[y, ux, 0], move[y, ux, 1]
        fx, fy = vx, vy    # (after the forces: what a support along gravity's major axis takes)
        m = material(rules, here[ux])
        pushed = False
        if x == 0 or x == w - 1 or y == 0 or y == h - 1:
            vx, vy, pushed = borders(x, y, w, h, vx, vy, prec, left, right, top, bottom, bounce)
        if walled:
            wall_x = vx != 0 and wall_takes(filled_in, rest_in, rules, steps, k, m, x, y, 1 if vx > 0 else -1,
                                            zero_i)
            wall_y = vy != 0 and wall_takes(filled_in, rest_in, rules, steps, k, m, x, y, zero_i,
                                            1 if vy > 0 else -1)
            pushed = pushed or wall_x or wall_y
            if wall_x:    # as a closed border takes it (the same signed zero)
                vx = reflect(prec, F32(0), vx)
            if wall_y:
                vy = reflect(prec, F32(0), vy)
        if resting:    # the support: what points into a particle that rested last step is taken,
            # where sliding would not slide off it (off the canvas counts as full)
            sup_y = False
            for dy in (1, -1):
                if (vy > 0 if dy == 1 else vy < 0) and 0 <= y + dy < h and rest_in[y + dy, x]:
                    sup_y = sup_y or not sliding or not slides_off(rules, filled_in, rest_in, walls, walled, steps, k,
                                                                   m, x, y, zero_i, dy)
            sup_x = False
            for dx in (1, -1):
                if (vx > 0 if dx == 1 else vx < 0) and 0 <= x + dx < w and rest_in[y, x + dx]:
                    sup_x = sup_x or not sliding or not slides_off(rules, filled_in, rest_in, walls, walled, steps, k,
                                                                   m, x, y, dx, zero_i)
            pushed = pushed or sup_y or sup_x
            if sup_x:
                vx = z
            if sup_y:
                vy = z
        landed, pushed = landing(rules, steps, k, fx, fy, vx, vy, pushed)
        vx, vy = clamp(prec, vx, vy)
        rest = holding and held[y, ux]
        if rest:    # after every other force: it never moves, and still blocks
            vx, vy, mvx, mvy = z, z, z, z
        if resting:
            if rest or landed or (pushed and slow(prec, vx, vy)) or (rest_in[y, ux] and vx == 0 and vy == 0):
                rest = True
                vx, vy = z, z
        if own:
            rest_out[y, ux] = rest
        r_speed[s, ux, 0], r_speed[s, ux, 1] = vx, vy
        ix, iy = 0, 0
        if not rest:
            ix, mvx = accumulate(prec, mvx, v0x, vx)
            iy, mvy = accumulate(prec, mvy, v0y, vy)
        r_move[s, ux, 0], r_move[s, ux, 1] = mvx, mvy
        tx, ty = x + ix, y + iy
        if tx < 0 or tx >= w or ty < 0 or ty >= h:    # out: through an open side, or blocked
            blocked = ((tx < 0 and left != OPEN) or (tx >= w and right != OPEN)
                       or (ty < 0 and top != OPEN) or (ty >= h and bottom != OPEN))
            intent[ux] = NONE if blocked else LEAVE
            continue
        code = MOVE_INDEX[(iy + 1) * 3 + (ix + 1)]
        if sliding and code < 8 and not open_step(filled_in, walls, walled, x, y, ix, iy):
            turn = SLIDE_TURN if pixel_coin(x, y, salt) == 1 else -SLIDE_TURN    # blocked: 45° off, by a coin
            blocked = code
            for t in (turn, -turn):
                c = (blocked + t) & 7
                if open_step(filled_in, walls, walled, x, y, RX[c], RY[c]) and may_turn(
                        rules, filled_in, walls, walled, steps, k, m, x, y, blocked, c):
                    code = c
                    break
            if code == blocked:
                code = shed(rules, filled_in, walls, walled, steps, k, m, x, y, blocked, turn)
        if walled and code < 8:    # into a wall, or between two: blocked
            dx, dy = RX[code], RY[code]
            if walls[y + dy, x + dx] or (dx != 0 and dy != 0 and walls[y, x + dx] and walls[y + dy, x]):
                code = NONE
        intent[ux] = code
    if own:
        row_map = maps.intent[y]
        for j in range(runs):
            for x in range(run_spans[j, 0], run_spans[j, 1]):
                row_map[x] = intent[x]


@jit(inline=True, counted=False)
def movers_within(line, above, middle, below, lo, hi):
    """line[x] for lo <= x < hi (not a row's end): bit i set where the neighbour at RING[i] intends to
    move onto (x, y), read from the rows above, of and below it. One sweep for all eight, indices from 0
    up (so that it runs on vectors of bytes, each intent compared with a byte)."""
    out = line[lo:hi]
    a_l, a_c, a_r = above[lo - 1:hi - 1], above[lo:hi], above[lo + 1:hi + 1]
    m_l, m_r = middle[lo - 1:hi - 1], middle[lo + 1:hi + 1]
    b_l, b_c, b_r = below[lo - 1:hi - 1], below[lo:hi], below[lo + 1:hi + 1]
    for x in range(hi - lo):
        out[x] = ((BIT[0] * (m_r[x] == TOWARD[0])) | (BIT[1] * (b_r[x] == TOWARD[1]))
                  | (BIT[2] * (b_c[x] == TOWARD[2])) | (BIT[3] * (b_l[x] == TOWARD[3]))
                  | (BIT[4] * (m_l[x] == TOWARD[4])) | (BIT[5] * (a_l[x] == TOWARD[5]))
                  | (BIT[6] * (a_c[x] == TOWARD[6])) | (BIT[7] * (a_r[x] == TOWARD[7])))


@jit(inline=True, counted=False)
def movers_at(above, middle, below, x, w):
    """line[x] at a row's end (x is 0 or w - 1): movers_within's bits, the neighbours off the canvas left out."""
    m = np.uint8(0)
    for i in range(8):
        nx = x + RX[i]
        if 0 <= nx < w:
            row = above if RY[i] < 0 else below if RY[i] > 0 else middle
            m |= BIT[i] * (row[nx] == TOWARD[i])
    return m


@jit(inline=True, counted=False)
def gather_row(y, own, b, k, src, maps, rings, steps, prec):
    """The gather of row y: each empty pixel's source (the scan) and each particle's speed after
    the pushes it takes and gives. Which pixels hold sand is random, so a branch on it is often
    mispredicted: the spans are swept without one, and what only some pixels need runs over a list
    of them."""
    color32 = src.color32
    h, w = color32.shape
    s = y & 3
    run_spans, copy_spans = rings.spans[b, s, 0], rings.spans[b, s, 1]
    runs, counts = rings.nspans[b, s, 0], rings.counts[b]
    counts[1, s] = 0
    if own:
        source_row = maps.source[y]
        for j in range(rings.nspans[b, s, 1]):
            for x in range(copy_spans[j, 0], copy_spans[j, 1]):
                source_row[x] = NONE
    if not runs:
        return
    r_intent, r_speed, r_moved = rings.intent[b], rings.speed[b], rings.moved[b]
    source, here_arrivals, line = rings.source[b, s], rings.arrivals[b, s], rings.movers[b]
    # bit i of line[x]: the neighbour at RING[i] moves onto (x, y), from the three rows at once (rows off
    # the canvas read the ring's row of no intents; a neighbour outside the cells that run holds none either:
    # settled, or reset in the ring)
    above, middle = r_intent[(y - 1) & 3 if y > 0 else OFF_CANVAS], r_intent[s]
    below = r_intent[(y + 1) & 3 if y + 1 < h else OFF_CANVAS]
    for j in range(runs):
        x0, x1 = np.int64(run_spans[j, 0]), np.int64(run_spans[j, 1])
        lo, hi = max(x0, 1), min(x1, w - 1)
        if lo < hi:
            movers_within(line, above, middle, below, lo, hi)
        for x in (x0, x1 - 1):    # the row's ends, whose neighbours off the canvas do not move
            if x == 0 or x == w - 1:
                line[x] = movers_at(above, middle, below, x, w)
    # an empty pixel's source: the first mover in scan order; its particle has moved
    alpha, table = color32[y], SOURCE[steps.scan[k]]
    n = U0
    for j in range(runs):
        for x in range(run_spans[j, 0], run_spans[j, 1]):
            first = table[line[x]]    # (read for every pixel: a branch on sand here mispredicts)
            code = U8_NONE if alpha[x] >> ALPHA_SHIFT else first
            source[x] = code
            here_arrivals[n] = x
            n += np.uint64(code < 8)
    counts[1, s] = n
    for j in range(n):
        x = here_arrivals[j]
        code = source[x]
        r_moved[(y + RY[code]) & 3, x + RX[code]] = 1
    if own:
        row_map = maps.source[y]
        for j in range(runs):
            for x in range(run_spans[j, 0], run_spans[j, 1]):
                row_map[x] = source[x]
    # a particle's speed after the pushes it takes (in ring order) and the one it gives when it is
    # blocked: only particles with a mover next to them or moving themselves
    pushed_row, speed_row = rings.pushed_words[b, s], rings.speed_words[b, s]
    for j in range(runs):
        for x in range(run_spans[j, 0], run_spans[j, 1]):
            pushed_row[x] = speed_row[x]
    intent, picked, r_pushed, ratio = r_intent[s], rings.picked[b], rings.pushed[b], steps.ratio[k]
    n, row_grains = U0, rings.grains[b, s]
    for j in range(counts[0, s]):
        x = row_grains[j]
        picked[n] = x
        n += np.uint64((line[x] != 0) | (intent[x] < 8))
    for j in range(n):
        x = picked[j]
        vx, vy = r_speed[s, x, 0], r_speed[s, x, 1]
        movers = np.uint64(line[x])
        while movers:    # the movers in ring order, the lowest bit first (testing each bit mispredicts)
            i = trailing_zeros(movers)
            movers &= movers - U1
            nx, ns = x + RX[i], (y + RY[i]) & 3
            vx = vx + transfer(prec, ratio, r_speed[ns, nx, 0])
            vy = vy + transfer(prec, ratio, r_speed[ns, nx, 1])
        code = intent[x]
        # (an intent < 8 stays on the canvas)
        if code < 8 and color32[y + RY[code], x + RX[code]] >> ALPHA_SHIFT != 0:
            vx = vx - transfer(prec, ratio, r_speed[s, x, 0])
            vy = vy - transfer(prec, ratio, r_speed[s, x, 1])
        r_pushed[s, x, 0], r_pushed[s, x, 1] = clamp(prec, vx, vy)


@jit(inline=True, counted=False)
def unsettled(out_color, rest_row, x0, x1):
    """Whether pixels [x0, x1) of a new row hold a particle that is not resting, without a branch
    (sand lies at random)."""
    any_ = False
    for x in range(x0, x1):
        any_ |= (out_color[x] >> ALPHA_SHIFT != 0) & (rest_row[x] == 0)
    return any_


@jit(inline=True, counted=False)
def move_row(y, b, src, dst, maps, rings, busy):
    """The move of row y: what stays (one masked copy), then the arrivals, into the new state; the
    cells with an unsettled particle for the next step into ``busy``, and the row's cost. Returns
    the particles that left through an open side."""
    s = y & 3
    run_spans, copy_spans = rings.spans[b, s, 0], rings.spans[b, s, 1]
    runs, copies = rings.nspans[b, s, 0], rings.nspans[b, s, 1]
    rest_row, busy_row, cost = dst.rest[y], busy[y], maps.cost
    for i in range(busy_row.shape[0]):
        busy_row[i] = 0
    cost[y] = 0
    if not (runs or copies):
        return 0
    gone = 0
    here, out_color, out_v, out_m = src.color32[y], dst.color32[y], dst.speed_words[y], dst.move_words[y]
    speed_words, move_words = src.speed_words[y], src.move_words[y]
    for j in range(copies):
        for x in range(copy_spans[j, 0], copy_spans[j, 1]):
            out_color[x] = here[x]
            out_v[x] = speed_words[x]
            out_m[x] = move_words[x]
    r_pushed_words, r_move_words = rings.pushed_words[b], rings.move_words[b]
    here_v, here_m, codes_here, moved_here = r_pushed_words[s], r_move_words[s], rings.intent[b, s], \
        rings.moved[b, s]
    for j in range(runs):
        for x in range(run_spans[j, 0], run_spans[j, 1]):
            filled = here[x] >> ALPHA_SHIFT != 0
            gone += filled & (codes_here[x] == LEAVE)
            keep = filled & (moved_here[x] == 0) & (codes_here[x] != LEAVE)
            out_color[x] = here[x] & (np.uint32(0) - np.uint32(keep))
            out_v[x] = here_v[x] & (np.uint64(0) - np.uint64(keep))
            out_m[x] = here_m[x] & (np.uint64(0) - np.uint64(keep))
    color32, arrivals, sources = src.color32, rings.arrivals[b, s], rings.source[b, s]
    for j in range(rings.counts[b, 1, s]):
        x = arrivals[j]
        ux = np.uint64(x)    # (unsigned indices, as in the finish)
        code = sources[ux]
        fx, fy = np.uint64(x + RX[code]), np.uint64(y + RY[code])
        out_color[ux] = color32[fy, fx]
        out_v[ux] = r_pushed_words[fy & U3, fx]
        out_m[ux] = r_move_words[fy & U3, fx]
    # the cells with an unsettled particle (filled and not resting) for the next step, and the row's
    # cost for balancing the bands (its particles as the step found them)
    pixels = 0
    for j in range(runs):
        x0, x1 = run_spans[j, 0], run_spans[j, 1]    # (x0 starts a cell)
        pixels += np.int64(x1 - x0)
        whole = x1 // U_CHUNK    # (only the row's last cell can be cut short, by the canvas's width)
        for c in range(x0 // U_CHUNK, whole):    # CHUNK pixels: unrolled (a loop of any length ran on gathers)
            busy_row[c >> U6] |= np.uint64(unsettled(out_color, rest_row, c * U_CHUNK, c * U_CHUNK + U_CHUNK)) \
                << (c & U63)
        if whole * U_CHUNK < x1:
            busy_row[whole >> U6] |= np.uint64(unsettled(out_color, rest_row, whole * U_CHUNK, x1)) << (whole & U63)
    cost[y] = pixels + PARTICLE_COST * rings.counts[b, 0, s]
    return gone


class Blasts(NamedTuple):
    """A batch's explosions, one entry each (``backends.interface.Explosion``), with the step they
    act before and the box each can reach."""

    step: np.ndarray          # M int64: the step of the batch it acts before
    x: np.ndarray             # M float64: centre, px
    y: np.ndarray
    strength: np.ndarray      # M float64: px/s at the centre
    radius: np.ndarray        # M float64: px
    box: np.ndarray           # Mx4 int64: x0, y0, x1, y1, end exclusive (canvas.explosion_box)


@jit
def explode(color, speed, rest, blasts, i, prec):
    """The reference's ``_explode``: explosion i of ``blasts`` into ``speed`` in place, inside its
    box; what it pushes no longer rests."""
    ex, ey, r, strength = F32(blasts.x[i]), F32(blasts.y[i]), F32(blasts.radius[i]), F32(blasts.strength[i])
    for y in range(blasts.box[i, 1], blasts.box[i, 3]):
        for x in range(blasts.box[i, 0], blasts.box[i, 2]):
            if color[y, x, 3] == 0:
                continue
            dx, dy = (F32(x) + F32(0.5)) - ex, (F32(y) + F32(0.5)) - ey
            d = np.sqrt(dx * dx + dy * dy)
            if not (d < r and d > 0):
                continue
            f = (F32(1) - d / r) * strength
            vx, vy = push(prec, speed[y, x, 0], speed[y, x, 1], f, dx / d, dy / d)
            speed[y, x, 0], speed[y, x, 1] = clamp(prec, vx, vy)
            rest[y, x] = False
