"""The rest rule (SimConfig.resting): settled sand is a fixed point that
costs nothing, and whatever pushes it wakes it; measured on the state."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS, PRECISIONS
from pixelsand_ros.tools.invariants import unique_colours
from pixelsand_ros.simulation import SimConfig, Simulation
from ..marks import fast_only


def _state(sim):
    return sim.read_image().tobytes() + sim.read_speed().tobytes() + sim.read_move().tobytes()


def _heap(w=96, h=64, seed=2):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    return unique_colours((rng.random((h, w)) < 0.7) & (y > h // 3) & (np.abs(x - w // 2) < w // 5))


def _settle(sim, limit=40):
    """Step until a whole call is left out (GL, CPU) or the state stops changing (numpy)."""
    before = _state(sim)
    for _ in range(limit):
        sim.step(60)
        now = _state(sim)
        if sim.idle or now == before:
            return
        before = now
    raise AssertionError("never settled")


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_a_settled_pile_is_a_fixed_point(backend, precision):
    cfg = SimConfig(width=96, height=64, sliding=True, resting=True, backend=backend, precision=precision)
    with Simulation(cfg) as sim:
        sim.load_image(_heap())
        count = sim.particle_count()
        _settle(sim)
        settled = _state(sim)
        sim.step(240)
        assert _state(sim) == settled
        assert sim.particle_count() == count
        assert not sim.read_speed().any()
        if backend != "numpy":
            assert sim.idle and sim.active_fraction() == 0.0      # a settled pile costs no tile, no row


def test_without_the_rest_rule_a_pile_never_stops():
    cfg = SimConfig(width=96, height=64, sliding=True, resting=False)
    with Simulation(cfg) as sim:
        sim.load_image(_heap())
        sim.step(2400)
        before = _state(sim)
        sim.step(60)
        assert _state(sim) != before and not sim.idle and sim.active_fraction() > 0


@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_what_pushes_a_settled_pile_wakes_it(backend):
    cfg = SimConfig(width=96, height=64, sliding=True, resting=True, backend=backend)
    with Simulation(cfg) as sim:
        sim.load_image(_heap())
        _settle(sim)
        settled = sim.read_image()
        sim.explode(48.0, 60.0, 900.0, 30.0)               # an explosion reaching the surface
        sim.step(30)
        blown = sim.read_image()
        assert not np.array_equal(blown, settled) and not sim.idle
        _settle(sim)
        resettled = sim.read_image()
        sim.set_gravity((0.0, -300.0))                      # gravity turned over
        sim.step(120)
        assert not np.array_equal(sim.read_image(), resettled)
        sim.set_gravity((0.0, 300.0))
        _settle(sim)
        top = sim.read_image().copy()
        stamped = sim.stamp(np.full((3, 3, 4), 200, np.uint8), 10, 2)   # new sand, dropped in
        sim.step(120)
        assert stamped == 9
        ys = np.nonzero((sim.read_image()[..., :3] == 200).all(-1))[0]
        assert ys.min() > 20 and not np.array_equal(sim.read_image(), top)


@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_a_still_particle_in_mid_air_is_not_a_support(backend):
    """With no gravity nothing rests on nothing: a grain thrown at a still one
    passes on part of its speed, exactly as without the rest rule. (The canvas is wide enough
    that neither reaches a wall, where the rest rule does act.)"""
    img = np.zeros((8, 64, 4), np.uint8)
    img[4, 5] = (255, 0, 0, 255)
    img[4, 20] = (0, 255, 0, 255)
    speed = np.zeros((8, 64, 2), np.float32)
    speed[4, 5] = (100.0, 0.0)
    results = []
    for resting in (False, True):
        cfg = SimConfig(width=64, height=8, gravity=(0.0, 0.0), resting=resting, backend=backend)
        with Simulation(cfg) as sim:
            sim.load_image(img, speed)
            sim.step(120)
            results.append(_state(sim))
            green = sim.read_image()[..., 1] == 255
            assert 20 < np.nonzero(green)[1][0] < 63               # the still grain was pushed, not to the wall
    assert results[0] == results[1]


@pytest.mark.parametrize("x,y", [(7.5, 50.0), (31.9, 50.0), (38.0, 54.0), (58.0, 46.0)])
@pytest.mark.parametrize("backend", ["gl", "cpu"])
def test_a_blast_on_settled_sand_gives_the_same_state_with_and_without_skipping(x, y, backend):
    """Only the tiles a blast reaches (and their neighbours) are woken: the
    result must still match the unskipped run exactly, wherever the blast
    sits against the 16×8 tile grid (38 − 6 and 58 + 6 are tile edges)."""
    states = []
    for skip in (True, False):
        cfg = SimConfig(width=96, height=64, sliding=True, resting=True, skip_idle=skip, seed=3, backend=backend)
        with Simulation(cfg) as sim:
            sim.load_image(_heap())
            sim.step(900)
            sim.explode(x, y, 500.0, 6.0)
            sim.step(200)
            states.append(_state(sim))
    assert states[0] == states[1]


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.slow
@pytest.mark.parametrize("precision", PRECISIONS)
def test_stamping_beside_a_settled_pile_leaves_it_settled(precision, closing):
    """An emitter's stamps touch only their rectangle: the pile elsewhere keeps
    resting (its tiles stay skipped), and both backends still agree."""
    sims = [closing(Simulation(SimConfig(width=96, height=64, sliding=True, resting=True, backend=b,
                                         precision=precision))) for b in BACKENDS]
    for sim in sims:
        sim.load_image(_heap())
        sim.step(1500)
    settled = sims[0].read_image()
    grain = np.full((1, 1, 4), 255, np.uint8)
    for k in range(40):
        for sim in sims:
            sim.stamp(grain, 4 + (k % 3), 2)
            sim.step(6)
    gl, cpu, ref = sims
    for sim in (gl, cpu):
        np.testing.assert_array_equal(sim.read_image(), ref.read_image())
        np.testing.assert_array_equal(sim.read_speed(), ref.read_speed())
    assert gl.active_fraction() < 0.3                           # only the stamped corner runs
    pile = settled[..., 3] > 0
    assert np.array_equal(gl.read_image()[pile], settled[pile])  # the pile itself never moved
