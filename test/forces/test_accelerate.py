"""Accelerate (forces/accelerate.py): a uniform acceleration inside its region, not lost in 8 bits;
with pins, the backends agree."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS, PRECISIONS
from pixelsand_ros.forces import Accelerate, Pin, Region
from pixelsand_ros.simulation import SimConfig, Simulation
from .common import agree_with_invariants, one_grain
from ..marks import fast_only


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", fast_only(PRECISIONS, {"rgba8"}))
def test_accelerate_and_pin_backends_agree_and_invariants_hold(precision, closing):
    mask = np.random.default_rng(8).random((48, 64)) < 0.25
    forces = (Accelerate(vector=(150.0, -40.0), region=Region((0.0, 0.0, 0.5, 1.0), (0.0, 0.0, 0.3, 0.0))),
              Accelerate(angle=2.5, magnitude=90.0, start=0.2, duration=0.3),
              Pin(region=Region((0.4, 0.7, 0.6, 1.0))),
              Pin(color=(0, 0, 0), start=0.1))     # unique_colours gives no pixel this colour: pins nothing
    agree_with_invariants(closing, mask, precision, (0.0, 120.0), forces, steps=200)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_accelerate_is_uniform_acceleration_inside_its_region(backend, precision):
    """A grain inside the region falls as ½·a·t², one outside stays; the polar
    form gives the same state as the vector form."""
    w, h, a = 64, 200, 80.0
    img = one_grain(w, h, 10, 2, (200, 10, 10))
    img[2, 50] = (10, 200, 10, 255)
    states = []
    for form in ({"vector": (0.0, a)}, {"angle": np.pi / 2, "magnitude": a}):
        region = Region((0.0, 0.0, 0.5, 1.0))
        cfg = SimConfig(width=w, height=h, gravity=(0.0, 0.0), backend=backend, precision=precision,
                        forces=(Accelerate(region=region, **form),))
        with Simulation(cfg) as sim:
            sim.load_image(img)
            sim.step(int(2 * sim.config.max_speed))        # 2 s
            out = sim.read_image()
            states.append((out, sim.read_speed()))
    ys, xs = np.nonzero(out[..., 3])
    fell = dict(zip(xs, ys))
    assert fell[50] == 2                                   # outside the region: untouched
    assert abs(fell[10] - (2 + 0.5 * a * 2.0 ** 2)) <= (3 if precision == "float" else 8)
    speed = states[0][1][fell[10], 10, 1]
    assert abs(speed - a * 2.0) <= (0.5 if precision == "float" else 240 / 127 * 2)
    np.testing.assert_allclose(states[0][0], states[1][0], atol=0)
    np.testing.assert_allclose(states[0][1], states[1][1], atol=1e-3)


def test_small_accelerate_is_not_lost_in_8_bit():
    """3 px/s² is 0.0066 speed codes a step at max_speed 240: carried, not rounded away."""
    cfg = SimConfig(width=64, height=16, gravity=(0.0, 0.0), precision="rgba8",
                    forces=(Accelerate(vector=(3.0, 0.0)),))
    with Simulation(cfg) as sim:
        sim.load_image(one_grain(64, 16, 2, 8, (9, 9, 9)))      # 24 px to travel, 61 to the wall
        sim.step(4 * 240)                                  # 4 s: 12 px/s
        v = sim.read_speed()[np.nonzero(sim.read_image()[..., 3])][0]
    assert abs(v[0] - 12.0) <= 240 / 127 and v[1] == 0
