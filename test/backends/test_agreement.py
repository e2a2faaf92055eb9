"""The GL path and the compiled CPU backend agree with the reference: the
compiled one bit for bit in everything, GL in occupancy and colours exactly
and in speeds to float tolerance (in practice, bit for bit too)."""

from dataclasses import replace

import numpy as np
import pytest

from pixelsand_ros import model
from pixelsand_ros.backends.settling import reach
from pixelsand_ros.config import PRECISIONS
from ..scenes_for_tests import (INVARIANT_CASES, Case, borders_case, climbing_pile, dense_pile,
                              diagonal_climbing_pile, exploded_box, mixed_materials_pile, reposing_pile,
                              resting_pile, run_case, streams, wall_at_max_speed, walled_climbing_heap, walled_heap,
                              walled_reposing_heap)
from pixelsand_ros.scenes import SceneRunner, builtin_scenes, load_scene
from pixelsand_ros.config import SimConfig
from pixelsand_ros.simulation import Simulation
from ..marks import fast_only

# (a test parametrized over backends needs what its backend needs, conftest.py; the others say so)
CASES = [dense_pile(64, 48), resting_pile(), streams(64, 32), exploded_box(48, 40), wall_at_max_speed(),
         borders_case("bounce"), borders_case("open"), walled_heap(),
         replace(walled_heap(sliding=False), name="walled_heap_unsliding"), reposing_pile(), walled_reposing_heap(),
         mixed_materials_pile(), climbing_pile(), diagonal_climbing_pile(), walled_climbing_heap()]


def assert_same_state(sim: Simulation, ref: Simulation, exact: bool = True) -> None:
    """Image, debug maps and count of ``sim`` the reference's; speeds and moves bit for bit
    (``exact``) or to float tolerance."""
    np.testing.assert_array_equal(sim.read_image(), ref.read_image())
    np.testing.assert_array_equal(sim.read_intent(), ref.read_intent())
    np.testing.assert_array_equal(sim.read_delete(), ref.read_delete())
    assert sim.particles_gone() == ref.particles_gone()
    if exact:
        assert sim.read_speed().tobytes() == ref.read_speed().tobytes()
        assert sim.read_move().tobytes() == ref.read_move().tobytes()
    else:
        np.testing.assert_allclose(sim.read_speed(), ref.read_speed(), rtol=1e-6, atol=1e-4)
        np.testing.assert_allclose(sim.read_move(), ref.read_move(), atol=1e-6)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("case", fast_only(CASES, {"dense_pile", "exploded_box", "borders_bounce", "walled_heap",
                                                  "reposing_pile", "walled_reposing_heap", "mixed_materials_pile",
                                                  "climbing_pile", "diagonal_climbing_pile", "walled_climbing_heap"},
                                           key=lambda c: c.name),
                         ids=lambda c: c.name)
@pytest.mark.parametrize("backend", ["gl", "cpu"])
def test_backend_matches_reference(case, precision, backend, closing):
    sims = [closing(case.build(b, precision)) for b in (backend, "numpy")]
    for chunk in range(4):              # 4 × 60 = 240 steps, compared along the way
        for sim in sims:
            run_case(case.shifted(chunk * 60), sim, 60)
        assert_same_state(*sims, exact=backend == "cpu")
    moved = (sims[0].read_image() != closing(case.build("numpy", precision)).read_image()).any()
    assert moved, "nothing happened: the comparison would be empty"


@pytest.mark.needs_gl
@pytest.mark.needs_numba
def test_explosion_flood_chunks_agree(closing):
    """More explosions in one step than one GL dispatch takes (16): same result."""
    case = exploded_box(48, 40)
    sims = [closing(case.build(b, "float")) for b in ("gl", "cpu", "numpy")]
    rng = np.random.default_rng(5)
    for x, y in rng.uniform(0, 40, (50, 2)):
        for sim in sims:
            sim.explode(float(x), float(y), 300.0, 8.0)
    for sim in sims:
        sim.step(30)
    assert_same_state(sims[0], sims[2], exact=False)
    assert_same_state(sims[1], sims[2])


#: the backends that leave out what cannot change (GL: tiles; CPU: rows)
SKIPPING = ["gl", "cpu"]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("case", fast_only(INVARIANT_CASES, {"resting_pile", "exploded_box", "reposing_pile",
                                                            "walled_climbing_heap"},
                                           key=lambda c: c.name),
                         ids=lambda c: c.name)
@pytest.mark.parametrize("backend", SKIPPING)
def test_skipping_never_changes_the_result(case, precision, backend, closing):
    sims = [closing(case.build(backend, precision, skip_idle=skip)) for skip in (True, False)]
    for chunk in range(3):
        for sim in sims:
            run_case(case.shifted(chunk * 70), sim, 70)
        on, off = sims
        assert on.read_image().tobytes() == off.read_image().tobytes()
        assert on.read_speed().tobytes() == off.read_speed().tobytes()
        assert on.read_move().tobytes() == off.read_move().tobytes()
        assert on.particles_gone() == off.particles_gone()


def _ledge(backend: str, skip: bool) -> Simulation:
    """A grain G resting on a wall ledge at the angle of repose's 40° under gravity turned 30° toward -x,
    so that beside it (+x) the threshold is 70°: with the row beside it free, it sheds there where the
    pixel j px along it and depth(j, 70°) deeper is free. Every such pixel is wall, but the first more
    than twice the skipping reach deeper (18 rows; j = 14, 39 rows down: beyond GL's tiles of it too),
    which a body covers and leaves."""
    angle, tilt = 40.0, np.radians(30.0)
    depths = [model.depth(j, angle + 30.0) for j in range(1, model.REPOSE_WINDOW + 1)]
    rows = reach(SimConfig(sliding=True, resting=True, repose_angle=angle))
    j = next(j for j in range(2, model.REPOSE_WINDOW + 1) if depths[j - 1] > 2 * rows)
    gx, gy, hx = 20, 6, 20 + j
    hy = gy + depths[j - 1]
    walls = np.ones((64, 64), bool)
    walls[gy, gx:gx + model.REPOSE_WINDOW + 1] = False    # G and the row beside it
    walls[hy, hx:hx + 8] = False                          # the deep pixel, and room beside it
    image = np.zeros((64, 64, 4), np.uint8)
    image[gy, gx] = (255, 0, 0, 255)
    image[hy, hx] = (0, 0, 255, 255)
    sim = Simulation(SimConfig(width=64, height=64, seed=1, sliding=True, resting=True, repose_angle=angle,
                               walls=True, gravity=(-300 * np.sin(tilt), 300 * np.cos(tilt)), backend=backend,
                               skip_idle=skip))
    sim.set_walls(walls)
    sim.load_image(image)
    sim.step(60)                                   # everything settles
    sim.set_body("lid", [(hx, hy), (hx + 1, hy), (hx + 1, hy + 1), (hx, hy + 1)])    # H moves aside, far below G
    sim.step(20)
    sim.remove_body("lid")                         # the deep pixel is free: G sheds
    sim.step(40)
    return sim


@pytest.mark.parametrize("backend", SKIPPING)
def test_skipping_wakes_sand_whose_angle_of_repose_reads_deeper_than_the_reach(backend):
    """Under gravity off the grid's axes the angle of repose's threshold on one side is the setting plus
    the tilt, and may read deeper than the skipping reach: a step of that gravity reaches as deep
    (settling.reach_along), so a grain on a ledge sheds when the pixel far below it is freed, as the
    reference has it."""
    with _ledge("numpy", False) as ref, _ledge(backend, True) as sim:
        assert ref.read_image()[6, 20, 3] == 0, "the grain on the ledge did not shed: the test compares nothing"
        assert_same_state(sim, ref, exact=backend == "cpu")


@pytest.mark.parametrize("backend", SKIPPING)
def test_under_gravity_that_reads_deeper_a_step_still_leaves_out_what_is_out_of_reach(backend):
    """A step whose angle of repose reads deeper than the reach (40° under gravity turned 30°: 45 rows,
    settling.reach_along) runs that far around unsettled sand, not the whole canvas, and agrees with the
    reference."""
    mask = np.zeros((192, 256), bool)
    mask[150:, :] = True       # a floor of sand
    mask[20:24, 60:64] = True  # a speck falling onto it
    case = Case("tilted speck", mask)
    tilt = np.radians(30.0)
    config = dict(sliding=True, resting=True, repose_angle=40.0, gravity=(-300 * np.sin(tilt), 300 * np.cos(tilt)))
    with case.build(backend, "float", **config) as sim, case.build("numpy", "float", **config) as ref:
        fractions = []
        for _ in range(12):
            sim.step(10)
            ref.step(10)
            fractions.append(sim.active_fraction())
        assert min(fractions) < 0.6
        assert_same_state(sim, ref, exact=backend == "cpu")


#: scenes whose sand covers every tile (GL) or cell (CPU), so the skipping path runs but skips nothing
EVERY_TILE_BUSY = {"gl": {"colorsort"}, "cpu": {"colorsort"}}


@pytest.mark.parametrize("name", fast_only(builtin_scenes(), {"default"}))
@pytest.mark.parametrize("backend", SKIPPING)
def test_shipped_scene_identical_with_and_without_skipping(name, backend):
    scene = load_scene(name).with_config(width=160, height=120, backend=backend)
    images = []
    for skip in (True, False):
        with Simulation(replace(scene.config, skip_idle=skip)) as sim:
            sim.load_image(scene.initial_image())
            runner = SceneRunner(scene, sim)
            fractions = []
            for _ in range(120):       # 4 s: pours, blasts, jets
                runner.advance(1 / 30)
                fractions.append(sim.active_fraction())
            images.append((sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes(),
                           runner.emitted, sim.particles_gone()))
            if skip and name not in EVERY_TILE_BUSY[backend]:
                assert min(fractions) < 0.9, "nothing was skipped: the test compares nothing"
    assert images[0] == images[1]


@pytest.mark.parametrize("backend,share", [("gl", 0.05), ("cpu", 0.02)])
def test_sparse_canvas_runs_little_of_it(backend, share):
    mask = np.zeros((128, 256), bool)
    mask[10:14, 100:104] = True
    with Case("speck", mask).build(backend, "float") as sim:
        sim.step(4)     # (after a load everything runs: GL for two steps, the CPU backend for three)
        assert sim.active_fraction() < share


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_shift_and_stamp_agree_and_keep_going(precision, closing):
    case = dense_pile(64, 48)
    stamp = np.zeros((10, 12, 4), np.uint8)
    stamp[2:8, 1:11] = (250, 10, 10, 255)
    sims = [closing(case.build(b, precision)) for b in ("gl", "cpu", "numpy")]
    placed = []
    for sim in sims:
        sim.step(30)
        sim.shift(7, -3)
        placed.append(sim.stamp(stamp, 40, 2))
        sim.step(40)
    assert placed[0] == placed[1] == placed[2] > 0
    gl, cpu, ref = sims
    assert_same_state(gl, ref)
    assert_same_state(cpu, ref)


@pytest.mark.needs_gl
@pytest.mark.parametrize("first_read", ["read_into", "read_image"])
def test_pixels_a_particle_left_read_as_empty(first_read, closing):
    """GL keeps one colour texture, updated in place (the gatherer zeroes the
    pixel it empties): no colour a particle left behind may reach a reader,
    whichever read comes first after the steps, nor survive a shift or a stamp."""
    image = np.zeros((12, 16, 4), np.uint8)
    image[2:5, 1:4] = (200, 90, 30, 255)
    speed = np.zeros((12, 16, 2), np.float32)
    speed[2:5, 1:4] = (200.0, 100.0)
    sims = [closing(Simulation(SimConfig(width=16, height=12, backend=b, gravity=(0.0, 0.0))))
            for b in ("gl", "numpy")]
    for sim in sims:
        sim.load_image(image, speed)
        sim.step(5)
    gl, ref = sims
    if first_read == "read_into":
        buf = bytearray(image.nbytes)
        gl.read_into("image", buf)
        got = np.frombuffer(buf, np.uint8).reshape(image.shape)
    else:
        got = gl.read_image()
    np.testing.assert_array_equal(got, ref.read_image())
    assert not np.array_equal(got, image), "nothing moved: no pixel was left behind"
    for sim in sims:
        sim.step(3)
        sim.shift(5, -2)
        sim.stamp(np.full((2, 2, 4), 255, np.uint8), 0, 0)
        sim.step(2)
    np.testing.assert_array_equal(gl.read_image(), ref.read_image())
    assert gl.particle_count() == ref.particle_count()


@pytest.mark.needs_gl
def test_gl_tiles_wake_sand_a_zero_increment_left_resting_unheld(closing):
    """In rgba8 gravity comes in carried codes, so some steps add none; sand that rests through
    such a step although no support holds it any more (its support's diagonal emptied a step
    before) wakes at the next step with gravity. GL's tile list must run its tile then: it once
    skipped it (first seen 745 steps into this heap, blasted every 100 steps)."""
    h, w = 48, 80
    y, x = np.mgrid[0:h, 0:w]
    heap = Case("heap", y > h - 1 - (30 - np.abs(x - 45)) * 0.8, {"sliding": True, "resting": True, "seed": 2},
                explosions={k: [(40.0, 40.0, 300.0, 15.0)] for k in range(51, 900, 100)})
    sims = [closing(heap.build(b, "rgba8")) for b in ("gl", "numpy")]
    for chunk in range(3):
        for sim in sims:
            run_case(heap.shifted(chunk * 300), sim, 300)
        assert_same_state(*sims)
