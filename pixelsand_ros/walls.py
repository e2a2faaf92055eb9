"""Walls inside the canvas (SimConfig.walls): cells that block sand as a closed border does, that
never move and are no particles.

Where a mask of them comes from (an image: opaque = wall; an occupancy grid of the robot's
world, resampled onto the canvas), and what setting them does to the sand: sand on a cell that
becomes a wall moves to the nearest free cells, at rest, and is counted; none is lost. The rule
itself is each backend's (``_wall_cells`` in the reference, ``wall_takes`` in the CPU sweep,
``wall_takes`` in ``intent_rule.glsl``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .backends import Backend, State
from .backends.interface import Box, window
from .validate import COORD_LIMIT, check_int, check_range, shown
from .world import RESOLUTION_RANGE, World

#: map_server's occupied threshold: cells at or above it are walls (unknown, -1, is free)
WALL_THRESHOLD = 65
#: how far from level (the sine of its tilt) a map may lie and still be read as lying on the canvas
LEVEL_TOLERANCE = 1e-3
#: the most pairs (free cells × covered cells) a cell of the window for which :func:`_nearest_cells` works
#: out the distances pair by pair rather than by scipy's transform of the window: on 400 recorded pose
#: updates 1, 2, 4 and 8 took 71, 66, 67 and 69 ms, the faster of the two ways for each 65
PAIRS_PER_CELL = 2


def mask_from_image(rgba: np.ndarray) -> np.ndarray:
    """Wall cells of an HxWx4 image: its opaque (alpha > 0) pixels."""
    return np.ascontiguousarray(rgba[..., 3] > 0)


@dataclass(frozen=True)
class Grid:
    """An occupancy grid as nav_msgs/OccupancyGrid carries it: ``data`` int8, row-major from the
    cell at ``origin`` (x, y, yaw: the pose in the frame of cell (0, 0)'s outer corner), rows along
    the grid's y axis; values 0-100 (occupancy), -1 unknown."""

    data: np.ndarray
    width: int
    height: int
    resolution: float
    origin: tuple[float, float, float]


def grid(data, width: int, height: int, resolution: float, position, orientation) -> Grid:
    """A checked :class:`Grid` from a map message's fields (``position`` x, y, z; ``orientation``
    a quaternion x, y, z, w); ValueError, saying what is wrong and what is accepted, otherwise."""
    width, height = check_int("map width", width, 1, 2**32 - 1), check_int("map height", height, 1, 2**32 - 1)
    cells = np.frombuffer(data, np.int8) if isinstance(data, (bytes, bytearray, memoryview)) else \
        np.asarray(data, np.int8).reshape(-1)
    if cells.size != width * height:
        raise ValueError(f"map data has {cells.size} cells, but width·height = {width}·{height} = "
                         f"{width * height}: accepted: exactly width·height cells")
    resolution = check_range("map resolution", resolution, *RESOLUTION_RANGE)
    x, y = (check_range(f"map origin.position.{axis}", v, -COORD_LIMIT, COORD_LIMIT)
            for axis, v in zip("xy", list(position)[:2]))
    return Grid(cells, width, height, resolution, (x, y, _yaw(orientation)))


def _yaw(orientation) -> float:
    """The yaw of a level quaternion (x, y, z, w); ValueError for one that is not finite, not a
    rotation or not level."""
    q = np.asarray(list(orientation), np.float64)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise ValueError(f"map origin.orientation must be 4 finite numbers (a quaternion), got {shown(list(q))}")
    norm = float(np.linalg.norm(q))
    if norm < 1e-9:
        raise ValueError("map origin.orientation is a zero quaternion: accepted: a rotation about z")
    qx, qy, qz, qw = q / norm
    if math.hypot(qx, qy) > LEVEL_TOLERANCE:
        raise ValueError(f"map origin.orientation tilts the map out of the canvas's plane (x {qx:.4g}, y "
                         f"{qy:.4g}): accepted: a rotation about z only")
    return 2.0 * math.atan2(qz, qw)


def grid_mask(g: Grid, world: World, threshold: int = WALL_THRESHOLD) -> np.ndarray:
    """The wall cells of the canvas that ``world`` places: a pixel is a wall where the map cell
    under its centre holds ``threshold`` or more; unknown (-1) cells and pixels off the map are free."""
    h, w = world.height, world.width
    mask = np.zeros((h, w), bool)
    c, s = math.cos(g.origin[2]), math.sin(g.origin[2])
    cells = g.data.reshape(g.height, g.width) >= np.int8(threshold)
    cols = np.arange(w) + 0.5
    for y0 in range(0, h, 256):    # rows at a time: the temporaries stay small on a 2000² canvas
        rows = np.arange(y0, min(h, y0 + 256))[:, None] + 0.5
        x, y = world.to_world(cols[None, :], rows)
        dx, dy = x - g.origin[0], y - g.origin[1]
        i = np.floor((c * dx + s * dy) / g.resolution)
        j = np.floor((-s * dx + c * dy) / g.resolution)
        on = (i >= 0) & (i < g.width) & (j >= 0) & (j < g.height)
        mask[y0:y0 + len(rows)][on] = cells[j[on].astype(np.int64), i[on].astype(np.int64)]
    return mask


def check_room(filled: np.ndarray, mask: np.ndarray) -> None:
    """ValueError unless the cells of ``mask`` leave a free cell for every particle of ``filled``
    (HxW bool) they cover."""
    _check_counts(int(np.count_nonzero(filled & mask)), int(np.count_nonzero(~filled & ~mask)))


def _check_counts(n: int, free: int) -> None:
    if free < n:
        raise ValueError(f"the walls cover {n} particles and leave {free} free cells: there is nowhere to move "
                         "the sand to; accepted: walls that leave room for the sand they cover")


def place(backend: Backend, mask: np.ndarray, box: Box | None = None, speed=(0, 0), ahead=None) -> int:
    """Make ``mask`` the backend's walls, the sand on them moved off first (:func:`displace`, at
    ``speed``: the state's units, to cells ``ahead`` where it can); how many particles moved. With ``box``, the walls changed in
    that box only, and only the state around it is read and written. The room for the sand was
    checked (:func:`check_room`)."""
    if box is None:
        if not np.count_nonzero((backend.read_color()[..., 3] > 0) & mask):
            backend.set_walls(mask)
            return 0
        state, moved = displace(backend.export_state(), mask, speed)
        backend.import_state(replace(state, walls=mask))
        return moved
    region, state = _around(backend, mask, box)
    walls = mask[window(region)]
    state, moved, changed = _displaced(state, walls, speed, ahead, copy=False)    # (an export: ours to change)
    if moved:    # the sand moved and the cells cleared; the walls, which changed in the box only, below
        backend.import_state(replace(state, walls=None), region, changed)
    backend.set_walls(mask, box)
    return moved


def _around(backend: Backend, mask: np.ndarray, box: Box) -> tuple[Box, State]:
    """A box around ``box`` holding free cells for twice the sand ``mask`` covers in it, or the
    whole canvas, and the backend's state there. The margins tried grow fourfold from 8 px; the
    first state exported holds the boxes of the first two (most updates take the second: one
    export, not two)."""
    h, w = mask.shape
    margin, exported_margin = 8, 0
    while True:
        region = _grown(box, margin, w, h)
        if margin > exported_margin:
            exported_margin = max(margin, 32)
            outer = _grown(box, exported_margin, w, h)
            exported = backend.export_state(outer)
        state = _cropped(exported, outer, region)
        filled, walls = state.color[..., 3] > 0, mask[window(region)]
        if (np.count_nonzero(~filled & ~walls) >= 2 * np.count_nonzero(filled & walls)
                or region == (0, 0, w, h)):
            return region, state
        margin *= 4


def _grown(box: Box, margin: int, w: int, h: int) -> Box:
    return max(0, box[0] - margin), max(0, box[1] - margin), min(w, box[2] + margin), min(h, box[3] + margin)


def _cropped(state: State, outer: Box, region: Box) -> State:
    """The part of ``state`` (of the box ``outer``) in ``region``, a box inside it (views)."""
    if region == outer:
        return state
    x0, y0 = region[0] - outer[0], region[1] - outer[1]
    win = (slice(y0, y0 + region[3] - region[1]), slice(x0, x0 + region[2] - region[0]))
    return replace(state, **{f.name: getattr(state, f.name)[win] for f in fields(state)
                             if isinstance(getattr(state, f.name), np.ndarray)})


def off_walls(rgba: np.ndarray, x: int, y: int, mask: np.ndarray) -> np.ndarray:
    """A stamp (HxWx4) to land with its top-left pixel at (x, y), with no particle on a wall cell."""
    h, w = mask.shape
    sh, sw = rgba.shape[:2]
    x0, y0, x1, y1 = max(0, x), max(0, y), min(w, x + sw), min(h, y + sh)
    if x0 >= x1 or y0 >= y1 or not mask[y0:y1, x0:x1].any():
        return rgba
    out = rgba.copy()
    out[y0 - y:y1 - y, x0 - x:x1 - x, 3][mask[y0:y1, x0:x1]] = 0
    return out


def displace(state: State, mask: np.ndarray, speed=(0, 0), ahead=None) -> tuple[State, int]:
    """``state`` with the sand on wall cells of ``mask`` moved to the nearest free cells (at
    ``speed``, in the state's units, at rest by default; move zero, not resting, in the previous
    occupancy as a stamped particle is), and how many moved. With ``ahead`` (a direction x, y:
    a moving wall's), cells behind the sand they take are taken only where there are too few
    others: a moving body pushes sand ahead and aside, never leaves it in its track. The free cells taken are the ones nearest to the covered sand; each particle goes
    to one near it. ValueError, and nothing changes, where there are fewer free cells than
    particles to move."""
    state, moved, _ = _displaced(state, mask, speed, ahead)
    return state, moved


def _displaced(state: State, mask: np.ndarray, speed, ahead, copy: bool = True) -> tuple[State, int, tuple | None]:
    """:func:`displace`, and the pixels where it changed the state (rows, columns; a pixel may come
    twice; None where it moved nothing); with ``copy`` False the state's own arrays are changed."""
    filled = state.color[..., 3] > 0
    on_wall = filled & mask
    n = int(np.count_nonzero(on_wall))
    if n == 0:
        return state, 0, None
    free = ~filled & ~mask
    _check_counts(n, int(np.count_nonzero(free)))
    window = _window(on_wall, free, n)
    shape, origin = on_wall[window].shape, (window[0].start, window[1].start)
    sources, targets = _nearest_cells(on_wall[window], free[window], n, ahead)
    src, dst = (tuple(a + o for a, o in zip(np.unravel_index(cells, shape), origin)) for cells in (sources, targets))
    moving = state.color[src]    # (a copy: the cells it leaves are cleared below)
    color, speed_now, move, filled_before, rest_before = (
        a.copy() if copy else a for a in (state.color, state.speed, state.move, state.filled_before, state.rest_before))
    # the wall cells cleared: those that hold anything (an empty cell is all zeros once a step has run;
    # by indices, which costs a fraction of a masked assignment over the whole state; flat ones, which
    # numpy finds several times as fast as a 2-D array's)
    held = np.unravel_index(np.flatnonzero(mask & (filled | filled_before | rest_before)), mask.shape)
    color[held], speed_now[held], move[held], filled_before[held], rest_before[held] = 0, 0, 0, False, False
    color[dst] = moving
    speed_now[dst], move[dst] = np.asarray(speed, speed_now.dtype), 0
    filled_before[dst], rest_before[dst] = True, False
    changed = (np.concatenate([held[0], dst[0]]), np.concatenate([held[1], dst[1]]))
    if not copy:    # (the arrays are the state's own)
        return state, n, changed
    return replace(state, color=color, speed=speed_now, move=move, filled_before=filled_before,
                   rest_before=rest_before), n, changed


def _window(on_wall: np.ndarray, free: np.ndarray, n: int) -> tuple[slice, slice]:
    """A box around the covered sand, grown until it holds at least twice as many free cells as
    there are particles to move, or the whole canvas (so a small change costs a small box)."""
    h, w = on_wall.shape
    rows, cols = np.flatnonzero(on_wall.any(axis=1)), np.flatnonzero(on_wall.any(axis=0))
    y0, y1, x0, x1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
    margin = 4
    while True:
        box = (slice(max(0, y0 - margin), min(h, y1 + margin)), slice(max(0, x0 - margin), min(w, x1 + margin)))
        whole = box[0].stop - box[0].start == h and box[1].stop - box[1].start == w
        if whole or np.count_nonzero(free[box]) >= 2 * n:
            return box
        margin *= 2


def _nearest_cells(on_wall: np.ndarray, free: np.ndarray, n: int, ahead=None) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the ``n`` covered cells and of the ``n`` free cells nearest to them, paired:
    each free cell goes to the covered cell it is nearest to, in raster order of those (ties
    broken by raster order, so the result is the same on every machine). With ``ahead``, a cell
    behind its covered cell counts as farther than any other. Where two covered cells are equally
    near a free cell, it is scipy's distance transform that says which is its nearest."""
    w, span = on_wall.shape[1], float(sum(on_wall.shape))
    candidates, covered = np.flatnonzero(free), np.flatnonzero(on_wall)
    at = np.divmod(candidates, w)    # (the free cells' rows and columns)
    if candidates.size * covered.size <= PAIRS_PER_CELL * on_wall.size:
        nearest = _nearest_pairwise(at, covered, w, ahead)
        targets = None if nearest is None else _pair(candidates, at, w, span, n, ahead, *nearest)
        if targets is not None:
            return covered, targets
    nearest = distance_transform()(~on_wall, return_distances=False, return_indices=True)
    return covered, _pair(candidates, at, w, span, n, ahead, nearest[0].reshape(-1)[candidates],
                          nearest[1].reshape(-1)[candidates])


def _pair(candidates: np.ndarray, at: tuple, w: int, span: float, n: int, ahead, ny: np.ndarray, nx: np.ndarray,
          tied: np.ndarray | None = None) -> np.ndarray | None:
    """The ``n`` free cells taken (flat indices, in the order of the covered cells they go to) of the
    ``candidates`` (at rows and columns ``at``), whose nearest covered cells are at rows ``ny``, columns
    ``nx``; None where one of those taken is ``tied`` (as near to another covered cell: which one it
    goes to is scipy's pick)."""
    dy, dx = at[0] - ny, at[1] - nx
    # distances only where they are needed, at the free cells (the squares' sum is an integer, so its root
    # is the one scipy's distances would give)
    d = np.sqrt((dy * dy + dx * dx).astype(np.float64))
    if _moving(ahead):
        d = d + _behind(dx, dy, ahead) * span
    picked = np.lexsort((candidates, d))[:n]
    if tied is not None and tied[picked].any():
        return None
    owner = ny[picked] * w + nx[picked]
    return candidates[picked[np.lexsort((d[picked], owner))]]


def distance_transform():
    """scipy's exact distance transform, imported on first use (scipy.ndimage takes ~0.1 s to import,
    and most scenes need none)."""
    from scipy import ndimage
    return ndimage.distance_transform_edt


def _moving(ahead) -> bool:
    return ahead is not None and bool(ahead[0] or ahead[1])


def _behind(dx: np.ndarray, dy: np.ndarray, ahead) -> np.ndarray:
    """Whether offsets (dx, dy) from a covered cell point behind a wall moving towards ``ahead``."""
    return (dx * ahead[0] + dy * ahead[1]) < 0


def _nearest_pairwise(at: tuple, covered: np.ndarray, w: int, ahead):
    """The nearest covered cell (rows, columns) of each free cell (at rows and columns ``at``), and whether
    another is as near, from the distances of every pair: for a few free cells beside a few covered
    ones, a fraction of what a distance transform of their window costs. None where a free cell's
    distance depends on which of its nearest it goes with (behind a moving wall from one, not from
    another)."""
    # (int32 halves the work: the squares' sum of offsets on a canvas of MAX_SIDE is under 2**31)
    ys, xs = (a.astype(np.int32) for a in at)
    cy, cx = (a.astype(np.int32) for a in np.divmod(covered, w))
    oy, ox = np.subtract.outer(ys, cy), np.subtract.outer(xs, cx)
    d2 = oy * oy
    d2 += ox * ox
    nearest = d2.argmin(axis=1)
    ties = d2 == d2[np.arange(ys.size), nearest][:, None]
    tied = ties.sum(axis=1, dtype=np.int32) > 1
    if tied.any() and _moving(ahead):
        ties, behind = ties[tied], _behind(ox[tied], oy[tied], ahead)
        if (np.any(ties & behind, axis=1) & np.any(ties & ~behind, axis=1)).any():
            return None
    return cy[nearest].astype(np.int64), cx[nearest].astype(np.int64), tied
