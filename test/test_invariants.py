"""Every invariant of DESIGN.md §2 on both backends and both precisions."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS, PRECISIONS
from .scenes_for_tests import INVARIANT_CASES, InvariantChecker, borders_case, exploded_box, run_case, unique_colours
from pixelsand_ros.simulation import SimConfig, Simulation
from .marks import fast_only

STEPS = 200


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
@pytest.mark.parametrize("case", INVARIANT_CASES, ids=lambda c: c.name)
def test_invariants_hold_every_step(case, backend, precision):
    with case.build(backend, precision) as sim:
        run_case(case, sim, STEPS, InvariantChecker(sim, case.closed))


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_open_sides_let_particles_go(backend, precision):
    case = borders_case("open")
    with case.build(backend, precision) as sim:
        start = sim.particle_count()
        run_case(case, sim, STEPS)
        assert sim.particles_gone() > 0
        assert sim.particle_count() + sim.particles_gone() == start


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_same_seed_same_state(backend, precision):
    case = INVARIANT_CASES[0]
    states = []
    for _ in range(2):
        with case.build(backend, precision) as sim:
            sim.explode(20, 30, 800, 15)
            sim.step(150)
            states.append((sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes()))
    assert states[0] == states[1]


@pytest.mark.parametrize("backend", BACKENDS)
def test_different_seed_different_tie_breaks(backend):
    case = exploded_box()
    images = []
    for seed in (1, 2):
        with case.build(backend, "float", seed=seed) as sim:
            run_case(case, sim, 120)
            images.append(sim.read_image())
    assert not np.array_equal(images[0], images[1])


def _momentum_scene(w=128, h=40):
    """Head-on pairs with dyadic speeds, ratio 1/2: every product and sum is exact."""
    mask = np.zeros((h, w), bool)
    speed = np.zeros((h, w, 2), np.float32)
    for row in range(6, h - 6, 3):
        mask[row, 50:56] = True
        mask[row, 64:70] = True
        speed[row, 50:56, 0] = 64.0
        speed[row, 64:70, 0] = -32.0
        speed[row, 64:70, 1] = 8.0 * ((row // 3) % 3 - 1)
    return mask, speed


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_momentum_conserved_exactly(backend, precision):
    mask, speed = _momentum_scene()
    h, w = mask.shape
    cfg = SimConfig(width=w, height=h, max_speed=128.0 if precision == "float" else 127.0,
                    gravity=(0.0, 0.0), transfer_ratio=0.5, backend=backend, precision=precision, seed=3)
    with Simulation(cfg) as sim:
        sim.load_image(unique_colours(mask), speed)
        start = sim.read_speed().astype(np.float64).sum(axis=(0, 1))
        collided = False
        for _ in range(45):
            sim.step()
            v = sim.read_speed()
            filled = sim.read_image()[..., 3] > 0
            # still clear of the walls: momentum must be exactly what it was
            assert not (filled[:, 0].any() or filled[:, -1].any() or filled[0].any() or filled[-1].any())
            np.testing.assert_array_equal(v.astype(np.float64).sum(axis=(0, 1)), start)
            vx = np.abs(v[filled][:, 0])
            collided |= bool(((vx != 64) & (vx != 32)).any())   # a transfer changed a speed
        assert collided, "the pairs never met: the scene tests nothing"


@pytest.mark.parametrize("backend", BACKENDS)
def test_rgba8_small_gravity_still_falls(backend):
    """10 px/s² at max_speed 500 is ~0.005 speed codes per step: it must add up."""
    cfg = SimConfig(width=8, height=64, max_speed=500.0, precision="rgba8", gravity=(0.0, 10.0),
                    backend=backend)
    mask = np.zeros((64, 8), bool)
    mask[2, 4] = True
    with Simulation(cfg) as sim:
        sim.load_image(unique_colours(mask))
        sim.step(int(2.0 * 500))          # 2 simulated seconds: y = g t²/2 = 20 px
        ys, _ = np.nonzero(sim.read_image()[..., 3])
        assert 2 + 15 <= ys[0] <= 2 + 25, ys[0]
        assert sim.read_speed()[ys[0]].max() > 0


@pytest.mark.parametrize("precision", PRECISIONS)
def test_free_fall_matches_kinematics(precision):
    """A single particle from rest: y = g t²/2 to within a pixel or two."""
    cfg = SimConfig(width=4, height=200, max_speed=400.0, precision=precision, gravity=(0.0, 200.0))
    mask = np.zeros((200, 4), bool)
    mask[0, 1] = True
    with Simulation(cfg) as sim:
        sim.load_image(unique_colours(mask))
        sim.step(400)   # 1 s: 100 px
        y = np.nonzero(sim.read_image()[..., 3])[0][0]
        assert abs((y + 0.5) - (0.5 + 100.0)) <= 2.5
        assert abs(sim.read_speed()[y, 1, 1] - 200.0) <= 4.0


@pytest.mark.parametrize("resting", [False, True])
@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_sliding_column_settles_no_steeper_than_45_degrees(backend, resting):
    w, h = 120, 70
    mask = np.zeros((h, w), bool)
    mask[5:65, 55:65] = True              # a column 10 wide, 60 tall
    with Simulation(SimConfig(width=w, height=h, sliding=True, resting=resting, backend=backend)) as sim:
        sim.load_image(unique_colours(mask))
        sim.step(1500 if resting else 900)        # the rest rule takes longer: resting grains slide no more
        heights = (sim.read_image()[..., 3] > 0).sum(axis=0)
    assert heights.max() < 30                      # it spread out instead of standing
    assert np.abs(np.diff(heights)).max() <= 1     # one pixel up per pixel across: 45° at most


def test_without_sliding_a_column_stands():
    mask = np.zeros((70, 40), bool)
    mask[5:65, 15:25] = True
    with Simulation(SimConfig(width=40, height=70, sliding=False)) as sim:
        sim.load_image(unique_colours(mask))
        sim.step(900)
        heights = (sim.read_image()[..., 3] > 0).sum(axis=0)
    assert heights.max() == 60 and (heights > 0).sum() == 10
