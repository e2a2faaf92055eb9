"""The colour sort (forces/color_sort.py): it brings each grain to its colour's place, only in its
region and lifetime; its jitter lets head-on grains slip past; the backends agree."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS, PRECISIONS
from pixelsand_ros.forces import ColorSort, Region
from pixelsand_ros.simulation import SimConfig, Simulation
from .common import agree_with_invariants, one_grain
from ..marks import fast_only


def _position(sim):
    ys, xs = np.nonzero(sim.read_image()[..., 3])
    return xs[0] + 0.5 + sim.read_move()[ys[0], xs[0], 0], ys[0] + 0.5 + sim.read_move()[ys[0], xs[0], 1]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_color_sort_brings_a_grain_to_its_colours_place(backend, precision):
    w, h = 100, 80
    rgb = (51, 204, 0)                       # target ((1 - 0.2)·W, (1 - 0.8)·H) = (80, 16)
    cfg = SimConfig(width=w, height=h, gravity=(0.0, 0.0), backend=backend, precision=precision,
                    forces=(ColorSort(120.0),))
    with Simulation(cfg) as sim:
        sim.load_image(one_grain(w, h, 10, 70, rgb))
        sim.step(240)                # 1 s: 88 px off, under strength: speed = distance, 1 - 1/e of the way
        x1, y1 = _position(sim)
        sim.step(5 * 240)            # it slows as it arrives
        x, y = _position(sim)
    assert np.hypot(x1 - 10.5, y1 - 70.5) >= 0.9 * 88.0 * (1 - np.exp(-1.0))
    assert abs(x - 80.0) <= 1.5 and abs(y - 16.0) <= 1.5


@pytest.mark.parametrize("backend", BACKENDS)
def test_color_sort_acts_only_in_its_region_and_lifetime(backend):
    w, h = 100, 80
    region = Region((0.0, 0.0, 0.5, 1.0))
    cfg = SimConfig(width=w, height=h, gravity=(0.0, 0.0), backend=backend,
                    forces=(ColorSort(120.0, region, start=0.0, duration=0.25),))
    with Simulation(cfg) as sim:
        img = one_grain(w, h, 10, 40, (0, 128, 0))
        img[40, 70] = (0, 128, 0, 255)         # outside the region: never pulled
        sim.load_image(img)
        sim.step(240)
        speed = sim.read_speed()
        ys, xs = np.nonzero(sim.read_image()[..., 3])
        assert 70 in xs and (speed[40, 70] == 0).all()
        moved = [(x, y) for x, y in zip(xs, ys) if x != 70]
        assert moved and moved[0][0] > 10 + 20       # pulled right for a quarter second...
        x_then = moved[0][0]
        sim.step(240)
        ys, xs = np.nonzero(sim.read_image()[..., 3])
        # ...then coasting at the speed it had (no force, no gravity): still moving right
        assert max(x for x in xs if x != 70) >= x_then


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("jitter", fast_only([0.0, 2.0], {2.0}))
@pytest.mark.parametrize("precision", PRECISIONS)
def test_color_sort_backends_agree_and_invariants_hold(precision, jitter, closing):
    mask = np.random.default_rng(4).random((48, 64)) < 0.2
    agree_with_invariants(closing, mask, precision, (0.0, 50.0),
                           ColorSort(90.0, Region((0.1, 0.0, 0.9, 1.0), (0.0, 0.02, 0.0, -0.02)), jitter=jitter))


@pytest.mark.slow
def test_color_sort_jitter_lets_head_on_grains_slip_past():
    """Without jitter most of the confetti jams where grains bound for opposite
    places meet; with a random sideways component twice the pull, nearly all of it arrives."""
    from pixelsand_ros.images import builtin
    far = {}
    for jitter in (0.0, 2.0):
        cfg = SimConfig(width=96, height=72, gravity=(0.0, 0.0), seed=5, forces=(ColorSort(60.0, jitter=jitter),))
        with Simulation(cfg) as sim:
            sim.load_image(builtin("confetti", 96, 72, 5))
            sim.step(8 * 240)
            img = sim.read_image()
        ys, xs = np.nonzero(img[..., 3])
        tx, ty = (1 - img[ys, xs, 0] / 255) * 96, (1 - img[ys, xs, 1] / 255) * 72
        far[jitter] = float(np.mean(np.hypot(xs + 0.5 - tx, ys + 0.5 - ty) > 4))
    assert far[2.0] < 0.1 and far[0.0] > 3 * far[2.0], far
