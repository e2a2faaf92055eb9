"""Collect to image (forces/collect.py): scattered sand gathers into the target; the nearest target
pixel is the Euclidean one; the backends agree."""

import numpy as np
import pytest

from pixelsand_ros.config import PRECISIONS
from pixelsand_ros.simulation import SimConfig, Simulation
from .common import agree_with_invariants


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_collect_backends_agree_and_invariants_hold(precision, closing):
    from pixelsand_ros.forces import Collect
    mask = np.random.default_rng(8).random((48, 64)) < 0.15
    agree_with_invariants(closing, mask, precision, (0.0, 0.0), Collect("builtin:heap", 200.0, brake=20.0))


def test_collect_gathers_scattered_sand_into_the_target():
    from pixelsand_ros.forces import Collect
    from pixelsand_ros.images import scatter
    force = Collect("builtin:logo", 220.0, brake=25.0)
    inside = force.inside(160, 120)
    img = scatter(160, 120, seed=2)
    before = inside[img[..., 3] > 0].mean()
    with Simulation(SimConfig(width=160, height=120, gravity=(0.0, 0.0), forces=(force,))) as sim:
        sim.load_image(img)
        sim.step(3 * 240)
        filled = sim.read_image()[..., 3] > 0
        speed = np.hypot(*sim.read_speed()[filled & inside].T)
    assert inside[filled].mean() > 2 * before          # most sand now sits in the picture
    assert np.median(speed) <= 1.1 * 220.0 / 25.0        # and creeps inward at most strength/brake there


def test_nearest_target_is_the_euclidean_one():
    from pixelsand_ros.forces import nearest_target
    inside = np.zeros((40, 50), bool)
    inside[10:14, 30:36] = True
    inside[30, 5] = True
    near = nearest_target(inside)
    ty, tx = np.nonzero(inside)
    for y, x in ((0, 0), (39, 49), (20, 20), (25, 10)):
        d = np.hypot(tx - x, ty - y)
        assert np.hypot(near[y, x, 0] - x, near[y, x, 1] - y) <= d.min() + 1.0
