"""Walls inside the canvas (walls.py, SimConfig.walls): they block exactly as a closed border
does, sand a new wall covers moves to the nearest free cells and none is lost, removed walls free
their cells, edits never put sand on a wall, and maps of the robot's world land on the right
pixels. (The three backends agree on walls in test/backends/test_agreement.py's walled cases.)"""

import math
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from pixelsand_ros.backends import State
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools.invariants import unique_colours
from pixelsand_ros import walls
from pixelsand_ros.walls import WALL_THRESHOLD, _nearest_cells, displace, grid, grid_mask, mask_from_image
from pixelsand_ros.world import World

from .scenes_for_tests import wall_cells


def _colours(sim: Simulation) -> list:
    img = sim.read_image()
    return sorted(map(tuple, img[img[..., 3] > 0]))


@pytest.mark.parametrize("resting", [False, True])
@pytest.mark.parametrize("backend", ["cpu", "numpy"])
def test_a_ring_of_walls_is_a_closed_border(backend, resting, closing):
    """A canvas whose outermost pixels are walls runs, inside them, exactly as the canvas one
    pixel smaller on each side with closed borders: the same bytes of colour, speed and move.
    (Without sliding: its coin depends on where a pixel is.)"""
    w, h = 30, 24
    rng = np.random.default_rng(2)
    sand = rng.random((h, w)) < 0.5
    sand[h // 2:] = False
    speed = np.zeros((h, w, 2), np.float32)
    speed[..., 0] = rng.uniform(-200, 200, (h, w)) * sand
    common = dict(backend=backend, resting=resting, seed=5)
    inner = closing(Simulation(SimConfig(width=w, height=h, **common)))
    inner.load_image(unique_colours(sand), speed)
    outer = closing(Simulation(SimConfig(width=w + 2, height=h + 2, walls=True, **common)))
    big = np.zeros((h + 2, w + 2, 4), np.uint8)
    big[1:-1, 1:-1] = inner.read_image()
    big_speed = np.zeros((h + 2, w + 2, 2), np.float32)
    big_speed[1:-1, 1:-1] = speed
    outer.load_image(big, big_speed)
    ring = np.ones((h + 2, w + 2), bool)
    ring[1:-1, 1:-1] = False
    assert outer.set_walls(ring) == 0
    for _ in range(6):
        inner.step(40)
        outer.step(40)
        inner.explode(15.0, 18.0, 400.0, 10.0)    # (centres whole numbers: the same float32 distances)
        outer.explode(16.0, 19.0, 400.0, 10.0)
        for read in (Simulation.read_image, Simulation.read_speed, Simulation.read_move):
            assert read(outer)[1:-1, 1:-1].tobytes() == read(inner).tobytes()
        assert not outer.read_image()[ring, 3].any()


@pytest.mark.parametrize("backend", ["gl", "cpu", "numpy"])
def test_sand_a_new_wall_covers_moves_to_the_nearest_free_cells(backend, closing):
    w, h = 40, 30
    sand = np.zeros((h, w), bool)
    sand[10:20, 5:35] = True
    sim = closing(Simulation(SimConfig(width=w, height=h, backend=backend, walls=True, gravity=(0.0, 0.0))))
    sim.load_image(unique_colours(sand))
    before = _colours(sim)
    block = np.zeros((h, w), bool)
    block[12:16, 15:22] = True    # 28 particles under it, every cell around it full
    assert sim.set_walls(block) == 28 and sim.displaced == 28
    img = sim.read_image()
    assert _colours(sim) == before, "a particle was lost or duplicated"
    assert not img[block, 3].any()
    moved = (img[..., 3] > 0) & ~sand
    assert moved.sum() == 28
    # nearest: every free cell closer to the block than the farthest one taken is taken
    ys, xs = np.nonzero(block)
    def distance(y, x):
        return np.sqrt(((ys - y) ** 2 + (xs - x) ** 2).min())
    taken = max(distance(y, x) for y, x in zip(*np.nonzero(moved)))
    free = ~sand & ~block & ~moved
    assert all(distance(y, x) >= taken for y, x in zip(*np.nonzero(free)))
    assert not sim.read_speed()[moved].any() and not sim.read_move()[moved].any()


def test_displacing_the_same_state_gives_the_same_bytes():
    """The move is the same for every backend: a function of the state and the mask alone."""
    h, w = 20, 20
    sand = np.random.default_rng(0).random((h, w)) < 0.6
    color = unique_colours(sand)
    state = State(color, np.ones((h, w, 2), np.float32), np.zeros((h, w, 2), np.float32), sand, sand,
                  np.full((h, w), 8, np.uint8), np.full((h, w), 8, np.uint8), 0)
    mask = wall_cells(w, h)
    (a, n), (b, m) = displace(state, mask), displace(state, mask)
    assert n == m == int((sand & mask).sum()) > 0
    assert a.color.tobytes() == b.color.tobytes()
    assert not a.rest_before[(a.color[..., 3] > 0) & ~sand].any()


def test_displace_leaves_the_state_it_was_given_as_it_was():
    h, w = 16, 16
    sand = np.random.default_rng(1).random((h, w)) < 0.5
    state = State(unique_colours(sand), np.ones((h, w, 2), np.float32), np.ones((h, w, 2), np.float32), sand, sand,
                  np.full((h, w), 8, np.uint8), np.full((h, w), 8, np.uint8), 0)
    kept = [a.copy() for a in (state.color, state.speed, state.move, state.filled_before, state.rest_before)]
    _, n = displace(state, wall_cells(w, h), (3.0, 0.0), ahead=(1.0, 0.0))
    assert n > 0
    assert all(np.array_equal(a, b) for a, b in zip(kept, (state.color, state.speed, state.move,
                                                           state.filled_before, state.rest_before)))


def _nearest_by_full_transform(on_wall, free, n, ahead):
    """The pairing as first written: scipy's distances of the whole window, read at the free cells."""
    distance, nearest = ndimage.distance_transform_edt(~on_wall, return_indices=True)
    candidates = np.flatnonzero(free)
    d = distance.reshape(-1)[candidates]
    if ahead is not None and np.any(ahead):
        ys, xs = np.unravel_index(candidates, on_wall.shape)
        behind = ((xs - nearest[1].reshape(-1)[candidates]) * ahead[0]
                  + (ys - nearest[0].reshape(-1)[candidates]) * ahead[1]) < 0
        d = d + behind * float(sum(on_wall.shape))
    chosen = candidates[np.lexsort((candidates, d))[:n]]
    owner = np.ravel_multi_index((nearest[0].reshape(-1)[chosen], nearest[1].reshape(-1)[chosen]), on_wall.shape)
    return np.flatnonzero(on_wall), chosen[np.lexsort((d[np.searchsorted(candidates, chosen)], owner))]


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 40), st.integers(2, 40), st.sampled_from([None, (0.0, 0.0), (1.0, 0.0),
                                                                                         (-0.6, 0.8), (0.3, -2.5)]),
       st.sampled_from([0, 2**62]))
def test_the_free_cells_taken_are_those_the_whole_distance_transform_gives(seed, h, w, ahead, pairs_per_cell):
    """Distances are worked out at the free cells only (an integer's root: the same float as scipy's),
    from the transform of the window or from the distances of every pair (with PAIRS_PER_CELL 0: never;
    2**62: wherever no tie that matters leaves it to the transform)."""
    rng = np.random.default_rng(seed)
    filled = rng.random((h, w)) < rng.random()
    on_wall = filled & (rng.random((h, w)) < rng.random())
    free = ~filled
    n = min(int(on_wall.sum()), int(free.sum()))
    if n == 0:
        return
    with mock.patch.object(walls, "PAIRS_PER_CELL", pairs_per_cell):
        got = _nearest_cells(on_wall, free, n, ahead)
    want = _nearest_by_full_transform(on_wall, free, n, ahead)
    assert all(np.array_equal(a, b) for a, b in zip(got, want))


def test_pairwise_distances_leave_a_tie_that_matters_to_the_transform():
    """Two covered cells either side of a free one: without a direction either may own it (the
    pairwise nearest is kept, and said to be tied); moving right, it lies behind one and ahead of
    the other, so its distance depends on which: the transform decides."""
    on_wall = np.array([[True, False, True]])
    candidates, covered = np.flatnonzero(~on_wall), np.flatnonzero(on_wall)
    at = np.divmod(candidates, 3)
    ny, nx, tied = walls._nearest_pairwise(at, covered, 3, None)
    assert ny.tolist() == [0] and nx.tolist() in ([0], [2]) and tied.tolist() == [True]
    assert walls._nearest_pairwise(at, covered, 3, np.array([1.0, 0.0])) is None
    # a free cell taken while tied goes to the transform as well; one with a single nearest does not
    assert walls._pair(candidates, at, 3, 4.0, 1, None, ny, nx, tied) is None
    assert walls._pair(candidates, at, 3, 4.0, 1, None, ny, nx, ~tied).tolist() == [1]


def test_the_state_around_a_change_is_exported_once_where_the_first_two_margins_do():
    """_around tries boxes 8, 32, 128… px around the change and takes the first with room for twice
    the covered sand; the state it gives is the backend's there, and one export holds the first two."""
    h, w = 300, 300
    sand = np.zeros((h, w), bool)
    sand[100:200, 100:200] = True           # a block of sand: a change inside it needs a wide margin
    with Simulation(SimConfig(width=w, height=h, backend="numpy", walls=True)) as sim:
        sim.load_image(unique_colours(sand))
        backend = sim._backend
        exports = []
        real = backend.export_state
        with mock.patch.object(backend, "export_state", lambda box=None: exports.append(box) or real(box)):
            for box, margin, count in (((140, 97, 150, 103), 8, 1),      # across the block's top: room at 8 px
                                       ((140, 120, 150, 125), 32, 1),    # 20 px deep: room at 32
                                       ((145, 145, 155, 155), 128, 2)):  # in the middle: 128, a second export
                mask = np.zeros((h, w), bool)
                mask[box[1]:box[3], box[0]:box[2]] = True
                exports.clear()
                region, state = walls._around(backend, mask, box)
                assert region == (max(0, box[0] - margin), max(0, box[1] - margin),
                                  min(w, box[2] + margin), min(h, box[3] + margin))
                assert len(exports) == count
                want = real(region)
                assert all(np.array_equal(getattr(state, f), getattr(want, f)) for f in
                           ("color", "speed", "move", "filled_before", "rest_before", "intent", "delete"))


@pytest.mark.parametrize("backend", ["gl", "cpu", "numpy"])
def test_a_removed_wall_frees_its_cells(backend, closing):
    w, h = 24, 24
    sand = np.zeros((h, w), bool)
    sand[2:8, 8:16] = True
    sim = closing(Simulation(SimConfig(width=w, height=h, backend=backend, walls=True, sliding=True,
                                       resting=True)))
    sim.load_image(unique_colours(sand))
    shelf = np.zeros((h, w), bool)
    shelf[10, :] = True
    sim.set_walls(shelf)
    sim.step(400)
    img = sim.read_image()
    assert img[:10, :, 3].any() and not img[11:, :, 3].any(), "the shelf let sand through"
    sim.set_walls(np.zeros((h, w), bool))
    sim.step(400)
    img = sim.read_image()
    assert not img[:10, :, 3].any() and img[11:, :, 3].sum() // 255 == 48
    assert sim.particle_count() == 48


@pytest.mark.parametrize("backend", ["cpu", "numpy"])
def test_edits_never_put_sand_on_a_wall(backend, closing):
    w, h = 20, 16
    walls = np.zeros((h, w), bool)
    walls[4:8, 4:8] = True
    sim = closing(Simulation(SimConfig(width=w, height=h, backend=backend, walls=True, gravity=(0.0, 0.0))))
    sim.set_walls(walls)
    full = np.zeros((h, w, 4), np.uint8)
    full[..., :] = (200, 100, 50, 255)
    assert sim.stamp(full[:6, :6], 3, 3) == 36 - 16    # the stamp's pixels over the walls are dropped
    assert not sim.read_image()[walls, 3].any()
    image = np.zeros((h, w, 4), np.uint8)
    image[2:10, 2:10] = (10, 20, 30, 255)
    sim.load_image(image)                              # a load onto walls moves that sand off
    assert sim.particle_count() == 64 and not sim.read_image()[walls, 3].any()
    assert sim.displaced == 16
    sim.shift(3, 0)                                    # the walls stay; sand shifted onto them moves off
    assert sim.particle_count() == 64 and not sim.read_image()[walls, 3].any()
    assert (sim.walls == walls).all()


def test_walls_that_leave_no_room_are_refused_and_change_nothing(closing):
    sim = closing(Simulation(SimConfig(width=8, height=8, backend="numpy", walls=True)))
    image = np.zeros((8, 8, 4), np.uint8)
    image[:6] = (1, 2, 3, 255)
    sim.load_image(image)
    before = sim.read_image()
    with pytest.raises(ValueError, match="nowhere to move the sand"):
        sim.set_walls(np.ones((8, 8), bool))
    assert (sim.read_image() == before).all() and not sim.walls.any()
    wall_rows = np.zeros((8, 8), bool)
    wall_rows[:2] = True
    sim.set_walls(wall_rows)
    with pytest.raises(ValueError, match="nowhere to move the sand"):
        sim.load_image(np.full((8, 8, 4), 255, np.uint8))
    assert sim.particle_count() == 48


@pytest.mark.parametrize("mask, needs", [
    (np.zeros((8, 8), bool), "SimConfig\\(walls=True\\)"),
])
def test_set_walls_needs_the_wall_rule(mask, needs, closing):
    sim = closing(Simulation(SimConfig(width=8, height=8, backend="numpy")))
    with pytest.raises(ValueError, match=needs):
        sim.set_walls(mask)
    assert sim.walls is None


@pytest.mark.parametrize("mask, says", [
    (np.zeros((8, 9), bool), "shape \\(8, 8\\)"),
    ([[0] * 8] * 8, "numpy array"),
    (np.full((8, 8), 0.5), "bool"),
    (np.full((8, 8), 2), "bool"),
])
def test_bad_wall_masks_are_refused(mask, says, closing):
    sim = closing(Simulation(SimConfig(width=8, height=8, backend="numpy", walls=True)))
    with pytest.raises(ValueError, match=says):
        sim.set_walls(mask)


def test_a_wall_image_is_its_opaque_pixels():
    rgba = np.zeros((3, 4, 4), np.uint8)
    rgba[1, 2, 3] = 1
    assert mask_from_image(rgba).tolist() == [[False] * 4, [False, False, True, False], [False] * 4]


# -- maps of the robot's world --------------------------------------------------------------------
def _quaternion(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


@pytest.mark.parametrize("canvas_yaw, map_yaw", [(0.0, 0.0), (0.4, 0.4), (0.0, math.pi / 2), (-1.0, 2.5)])
def test_a_map_lands_on_the_pixels_under_its_cells(canvas_yaw, map_yaw):
    """Each pixel takes the map cell under its centre, wherever canvas and map are turned: checked
    pixel by pixel against the cell found by turning the pixel's centre into the map's frame."""
    world = World("map", 0.1, (1.0, -0.5, canvas_yaw), 40, 30)
    rng = np.random.default_rng(3)
    cells = rng.choice(np.array([-1, 0, 30, 64, 65, 100], np.int8), size=(50, 60))
    cx, cy = world.to_world(20.0, 15.0)    # the map's centre on the canvas's
    c, s = math.cos(map_yaw), math.sin(map_yaw)
    ox, oy = cx - (c * 2.1 - s * 1.75), cy - (s * 2.1 + c * 1.75)
    g = grid(cells.tobytes(), 60, 50, 0.07, (ox, oy, 0.0), _quaternion(map_yaw))
    mask = grid_mask(g, world)
    hits = 0
    for row in range(0, 30, 3):
        for col in range(0, 40, 3):
            x, y = world.to_world(col + 0.5, row + 0.5)
            dx, dy = x - ox, y - oy
            u = math.cos(map_yaw) * dx + math.sin(map_yaw) * dy
            v = -math.sin(map_yaw) * dx + math.cos(map_yaw) * dy
            i, j = math.floor(u / 0.07), math.floor(v / 0.07)
            want = 0 <= i < 60 and 0 <= j < 50 and cells[j, i] >= WALL_THRESHOLD
            assert mask[row, col] == want, (row, col)
            hits += want
    assert hits > 10


def test_a_map_cell_covers_the_pixels_it_lies_over():
    """A level map of 1 m cells under a canvas of 0.5 m pixels at the same origin: each cell is
    2×2 pixels, the map's bottom row the canvas's bottom rows; unknown cells are free."""
    cells = np.array([[100, 0, -1], [0, 65, 64]], np.int8)    # row 0 is the bottom row
    mask = grid_mask(grid(cells.tobytes(), 3, 2, 1.0, (0.0, 0.0, 0.0), _quaternion(0.0)),
                     World("map", 0.5, (0.0, 0.0, 0.0), 6, 4))
    want = np.kron(np.array([[0, 1, 0], [1, 0, 0]], bool), np.ones((2, 2), bool))
    assert (mask == want).all()
    assert (grid_mask(grid(cells.tobytes(), 3, 2, 1.0, (0.0, 0.0, 0.0), _quaternion(0.0)),
                      World("map", 0.5, (0.0, 0.0, 0.0), 6, 4), threshold=64)
            == np.kron(np.array([[0, 1, 1], [1, 0, 0]], bool), np.ones((2, 2), bool))).all()


@pytest.mark.parametrize("fields, says", [
    (dict(data=bytes(5)), "5 cells, but width·height"),
    (dict(width=100_000, height=100_000), "but width·height = 100000·100000"),
    (dict(width=0), "map width"),
    (dict(resolution=0.0), "map resolution"),
    (dict(resolution=float("nan")), "map resolution"),
    (dict(resolution=-1.0), "map resolution"),
    (dict(position=(float("inf"), 0.0, 0.0)), "origin.position.x"),
    (dict(position=(0.0, float("nan"), 0.0)), "origin.position.y"),
    (dict(orientation=(0.0, 0.0, 0.0, 0.0)), "zero quaternion"),
    (dict(orientation=(0.0, 0.0, float("nan"), 1.0)), "4 finite numbers"),
    (dict(orientation=(0.5, 0.0, 0.0, 0.866)), "out of the canvas's plane"),
])
def test_bad_maps_are_refused_with_the_reason(fields, says):
    good = dict(data=bytes(12), width=4, height=3, resolution=0.05, position=(0.0, 0.0, 0.0),
                orientation=(0.0, 0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match=says):
        grid(**{**good, **fields})
