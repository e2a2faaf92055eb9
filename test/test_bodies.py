"""Bodies (bodies.py): footprints that move over the canvas as walls do and push the sand in their
way. A blade driven through a heap at 1, 10 and 100 px/s keeps every particle (count and colours)
at every step, never has sand inside it, pushes the sand ahead, and runs bit for bit the same on
every backend; footprints are rasterised by the even-odd rule (concave ones too) and bad ones are
refused."""

import numpy as np
import pytest

from pixelsand_ros.bodies import MAX_BODIES, MAX_VERTICES, check_polygon, rasterise
from pixelsand_ros.display import WallPaint
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools.invariants import unique_colours

from .marks import fast_only

W, H = 80, 48
BLADE = np.array([[2.0, H - 14.0], [10.0, H - 14.0], [10.0, H - 1.0], [2.0, H - 1.0]])


def _heap(backend: str, precision: str = "float", **extra) -> Simulation:
    sim = Simulation(SimConfig(width=W, height=H, backend=backend, precision=precision, sliding=True, resting=True,
                               walls=True, seed=2, **extra))
    y, x = np.mgrid[0:H, 0:W]
    sim.load_image(unique_colours(y > H - 1 - (30 - np.abs(x - 45)) * 0.8))
    sim.step(200)
    return sim


def _colours(sim: Simulation) -> list:
    img = sim.read_image()
    return sorted(map(tuple, img[img[..., 3] > 0]))


def _drive(sim: Simulation, speed: float, steps: int = 480, check=lambda sim: None) -> None:
    """The blade from the left through the heap at ``speed`` px/s, a new target every 60 steps
    (as a node's footprints would come), ``check`` after every step."""
    sim.set_body("blade", BLADE)
    for k in range(steps // 60):
        target = BLADE + [min(speed * 60 * (k + 1) / sim.config.max_speed, 60.0), 0.0]
        sim.set_body("blade", target, seconds=60 / sim.config.max_speed)
        for _ in range(60):
            sim.step()
            check(sim)


@pytest.mark.parametrize("speed", fast_only([1.0, 10.0, 100.0], {100.0}))
@pytest.mark.parametrize("backend", ["gl", "cpu", "numpy"])
def test_a_body_driven_through_a_heap_keeps_every_grain_and_none_inside_it(backend, speed, closing):
    sim = closing(_heap(backend))
    count, colours = sim.particle_count(), _colours(sim)

    def check(sim):
        assert sim.particle_count() == count
        assert not sim.read_image()[sim.blocked, 3].any(), "sand inside the body"
    _drive(sim, speed, check=check)
    assert _colours(sim) == colours
    if speed == 100.0:
        assert sim.displaced > 100, "the blade pushed nothing"


@pytest.mark.parametrize("precision", ["float", "rgba8"])
@pytest.mark.parametrize("backend", ["gl", "cpu"])
def test_bodies_run_bit_for_bit_as_the_reference(backend, precision, closing):
    sims = [closing(_heap(b, precision)) for b in (backend, "numpy")]
    for sim in sims:
        _drive(sim, 100.0)
    a, b = sims
    assert a.read_image().tobytes() == b.read_image().tobytes()
    assert a.read_speed().tobytes() == b.read_speed().tobytes()
    assert a.read_move().tobytes() == b.read_move().tobytes()
    assert a.displaced == b.displaced > 0


def test_a_pose_update_wakes_only_what_it_changed_on_the_cpu_backend(closing):
    """walls.place hands the backend the pixels it changed (Backend.import_state's ``changed``): the
    compiled step then runs the cells of those pixels and of the body's box, not every cell of the
    state it read around the body, and the result is still the reference's (the test above)."""
    from pixelsand_ros.backends.cpu.cells import CHUNK
    sim = closing(_heap("cpu"))
    sim.set_body("box", [[40, 30], [50, 30], [50, 40], [40, 40]])
    for _ in range(20):
        sim.step(30)
    cells = sim._backend.cells
    moved = sim.set_body("box", [[41, 30], [51, 30], [51, 40], [41, 40]])    # at once: into the sand
    woken = int(np.unpackbits(cells.busy[0].view(np.uint8)).sum())
    box_cells = 12 * (-(-12 // CHUNK) + 1)    # its box (41-52 x 30-41), a cell either side at most
    assert moved > 0 and 0 < woken <= box_cells + moved


@pytest.mark.parametrize("backend", ["cpu", "numpy", "gl"])
def test_an_import_with_its_changed_pixels_is_an_import_of_the_whole_box(backend, closing):
    """Backend.import_state's ``changed`` lists the pixels of the box whose state differs from the
    backend's: writing only those (the array backends do) gives what writing the whole box gives."""
    box = (30, 20, 60, 45)
    ours, whole = closing(_heap(backend)), closing(_heap(backend))
    for sim in (ours, whole):
        sim.step(40)
    state = ours._backend.export_state(box)
    changed = (np.array([0, 3, 3, 24]), np.array([0, 7, 8, 29]))
    state.color[changed] = (9, 8, 7, 255)
    state.speed[changed] = 0
    state.move[changed] = 0
    state.filled_before[changed], state.rest_before[changed] = True, False
    ours._backend.import_state(state, box, changed)
    whole._backend.import_state(state, box)
    for sim in (ours, whole):
        sim.step(10)
    for read in ("read_image", "read_speed", "read_move"):
        assert np.array_equal(getattr(ours, read)(), getattr(whole, read)()), read


def test_the_blade_pushes_the_sand_ahead(closing):
    """Driven to x = 70 through a heap centred at 45, the blade ends with a pile in front of it:
    the sand it covered went ahead and aside (up), not into its track."""
    sim = closing(_heap("numpy"))
    before = sim.read_image()[..., 3] > 0
    _drive(sim, 100.0)
    after = sim.read_image()[..., 3] > 0
    front = int(sim.bodies["blade"][:, 0].max())
    assert front == 70
    assert after[:, front:].sum() > 5 * before[:, front:].sum(), "no pile in front of the blade"
    assert after[:, :front - 8].sum() < before[:, :front - 8].sum()


def test_a_body_that_appears_over_sand_moves_it_off_at_rest(closing):
    sim = closing(_heap("numpy"))
    count = sim.particle_count()
    moved = sim.set_body("box", [[40, 30], [50, 30], [50, 40], [40, 40]])
    assert moved > 0 and sim.displaced == moved and sim.particle_count() == count
    assert not sim.read_image()[sim.blocked, 3].any()
    assert set(sim.bodies) == {"box"}
    sim.remove_body("box")
    assert not sim.blocked.any() and sim.bodies == {}
    sim.step(200)
    assert sim.particle_count() == count


def test_the_shown_walls_follow_the_bodies_and_only_they_are_found_again_as_they_move(closing):
    """display.WallPaint draws what Simulation.blocked holds, every step a body moves; the walls' cells
    are found again only when the walls are set (a moving body costs its own pixels, not the canvas's)."""
    sim = closing(_heap("numpy"))
    walls = np.zeros((H, W), bool)
    walls[H - 20:, W - 3:] = True
    sim.set_walls(walls)
    paint, color = WallPaint(), (7, 8, 9, 255)

    def drawn() -> np.ndarray:
        frame = np.zeros((H, W, 4), np.uint8)
        paint.apply(frame)
        return (frame == color).all(axis=-1)
    assert paint.follow(sim, color) and (drawn() == sim.blocked).all()
    wall_cells = paint.walls
    moved = 0
    for _ in range(4):
        _drive(sim, 40.0, steps=60)
        moved += paint.follow(sim, color)
        assert (drawn() == sim.blocked).all() and paint.walls is wall_cells
    assert moved == 4 and not paint.follow(sim, color), "redrawn though nothing changed"
    sim.set_walls(np.zeros((H, W), bool))
    assert paint.follow(sim, color) and (drawn() == sim.blocked).all() and paint.walls.size == 0
    assert paint.follow(sim, (0, 0, 0, 0)) and not drawn().any()


def test_bodies_are_refused_without_the_wall_rule_beyond_the_limit_and_by_unknown_name(closing):
    plain = closing(Simulation(SimConfig(width=16, height=16, backend="numpy")))
    with pytest.raises(ValueError, match="SimConfig\\(walls=True\\)"):
        plain.set_body("a", [[1, 1], [4, 1], [4, 4]])
    sim = closing(Simulation(SimConfig(width=64, height=16, backend="numpy", walls=True)))
    for i in range(MAX_BODIES):
        sim.set_body(f"b{i}", [[i * 6, 1], [i * 6 + 4, 1], [i * 6 + 4, 4]])
    with pytest.raises(ValueError, match=f"at most {MAX_BODIES} bodies"):
        sim.set_body("one_more", [[1, 10], [4, 10], [4, 14]])
    with pytest.raises(ValueError, match="no body 'nobody'"):
        sim.remove_body("nobody")
    with pytest.raises(ValueError, match="non-empty string"):
        sim.set_body("", [[1, 10], [4, 10], [4, 14]])
    with pytest.raises(ValueError, match="seconds"):
        sim.set_body("b0", [[1, 10], [4, 10], [4, 14]], seconds=float("nan"))


@pytest.mark.parametrize("points, says", [
    ([[0, 0], [1, 1]], "3 to"),
    ([[0, 0], [1, float("nan")], [2, 0]], "finite"),
    ([[0, 0], [1, float("inf")], [2, 0]], "finite"),
    (np.zeros((10**6, 2)), "3 to"),
    ([[0, 0], [1, 1], [2, 2]], "no area"),
    ([[0, 0], [4, 4], [4, 0], [0, 4]], "crosses itself"),    # a bow tie
    ([[0, 0], [4, 0], [2, 0], [2, 3]], "crosses itself"),    # an edge doubling back on another
    ("square", "points"),
    ([], "3 to"),
])
def test_bad_footprints_are_refused_with_the_reason(points, says):
    with pytest.raises(ValueError, match=says):
        check_polygon("body 'x'", points)
    assert MAX_VERTICES < 10**6


def test_a_concave_footprint_covers_the_pixel_centres_inside_it():
    ell = np.array([[1, 1], [9, 1], [9, 3], [3, 3], [3, 9], [1, 9]], float)    # an L: concave
    cover, box = rasterise(check_polygon("ell", ell), 12, 12)
    mask = np.zeros((12, 12), bool)
    mask[box[1]:box[3], box[0]:box[2]] = cover
    want = np.zeros((12, 12), bool)
    want[1:3, 1:9] = True     # rows of centres 1.5, 2.5 between y 1 and 3, columns 1..8
    want[1:9, 1:3] = True
    assert (mask == want).all()
    assert rasterise(ell + 100, 12, 12)[1] == (0, 0, 0, 0)    # off the canvas: nothing
