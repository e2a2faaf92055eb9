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
from dataclasses import dataclass, replace

import numpy as np

from .backends import Backend, State
from .backends.interface import Box, window
from .validate import COORD_LIMIT, check_int, check_range, shown
from .world import RESOLUTION_RANGE, World

#: map_server's occupied threshold: cells at or above it are walls (unknown, -1, is free)
WALL_THRESHOLD = 65
#: how far from level (the sine of its tilt) a map may lie and still be read as lying on the canvas
LEVEL_TOLERANCE = 1e-3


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
    n = int(np.count_nonzero(filled & mask))
    free = int(np.count_nonzero(~filled & ~mask))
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
    whole canvas, and the backend's state there."""
    h, w = mask.shape
    margin = 8
    while True:
        region = (max(0, box[0] - margin), max(0, box[1] - margin), min(w, box[2] + margin), min(h, box[3] + margin))
        state = backend.export_state(region)
        filled, walls = state.color[..., 3] > 0, mask[window(region)]
        if (np.count_nonzero(~filled & ~walls) >= 2 * np.count_nonzero(filled & walls)
                or region == (0, 0, w, h)):
            return region, state
        margin *= 4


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
    check_room(filled, mask)
    free = ~filled & ~mask
    window = _window(on_wall, free, n)
    sources, targets = _nearest_cells(on_wall[window], free[window], n, ahead)
    y0, x0 = window[0].start, window[1].start
    src = tuple(a + o for a, o in zip(np.unravel_index(sources, on_wall[window].shape), (y0, x0)))
    dst = tuple(a + o for a, o in zip(np.unravel_index(targets, on_wall[window].shape), (y0, x0)))
    moving = state.color[src]    # (a copy: the cells it leaves are cleared below)
    color, speed_now, move, filled_before, rest_before = (
        a.copy() if copy else a for a in (state.color, state.speed, state.move, state.filled_before, state.rest_before))
    # the wall cells cleared: those that hold anything (an empty cell is all zeros once a step has run;
    # by indices, which costs a fraction of a masked assignment over the whole state)
    held = np.nonzero(mask & (filled | filled_before | rest_before))
    color[held], speed_now[held], move[held], filled_before[held], rest_before[held] = 0, 0, 0, False, False
    color[dst] = moving
    speed_now[dst], move[dst] = np.asarray(speed, speed_now.dtype), 0
    filled_before[dst], rest_before[dst] = True, False
    changed = (np.concatenate([held[0], dst[0]]), np.concatenate([held[1], dst[1]]))
    return replace(state, color=color, speed=speed_now, move=move, filled_before=filled_before,
                   rest_before=rest_before), n, changed


def _window(on_wall: np.ndarray, free: np.ndarray, n: int) -> tuple[slice, slice]:
    """A box around the covered sand, grown until it holds at least twice as many free cells as
    there are particles to move, or the whole canvas (so a small change costs a small box)."""
    h, w = on_wall.shape
    ys, xs = np.nonzero(on_wall)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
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
    behind its covered cell counts as farther than any other."""
    # the nearest covered cell of each cell; distances only where they are needed, at the free cells (the
    # squares' sum is an integer, so its root is the one scipy's distances would give)
    from scipy import ndimage    # (here: scipy.ndimage takes a start ~0.1 s to import, and most scenes need none)
    nearest = ndimage.distance_transform_edt(~on_wall, return_distances=False, return_indices=True)
    candidates = np.flatnonzero(free)
    ny, nx = nearest[0].reshape(-1)[candidates], nearest[1].reshape(-1)[candidates]
    dy, dx = np.divmod(candidates, on_wall.shape[1])
    dy -= ny
    dx -= nx
    d = np.sqrt((dy * dy + dx * dx).astype(np.float64))
    if ahead is not None and np.any(ahead):
        d = d + ((dx * ahead[0] + dy * ahead[1]) < 0) * float(sum(on_wall.shape))
    picked = np.lexsort((candidates, d))[:n]
    owner = ny[picked] * on_wall.shape[1] + nx[picked]
    targets = candidates[picked[np.lexsort((d[picked], owner))]]
    return np.flatnonzero(on_wall), targets
