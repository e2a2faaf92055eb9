"""Static fields together (forces/field.py): several compose in the order given, the backends agree,
and too many are refused."""

import numpy as np
import pytest

from pixelsand_ros.config import PRECISIONS
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools.invariants import unique_colours
from .common import agree_with_invariants


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_several_field_forces_compose_in_order_and_backends_agree(precision, closing):
    from pixelsand_ros.forces import Collect, NoiseWind, Region
    mask = np.random.default_rng(5).random((40, 56)) < 0.2
    forces = (NoiseWind(150.0, cell=12, angle=0.3, seed=1),
              Collect("builtin:heap", 120.0, brake=10.0, region=Region((0.0, 0.0, 0.7, 1.0)), start=0.05),
              NoiseWind(90.0, cell=20, point=(0.5, 0.5), seed=2, duration=0.3))
    agree_with_invariants(closing, mask, precision, (0.0, 40.0), forces)


def test_the_order_of_field_forces_is_the_order_given():
    """A brake then a pull differs from a pull then a brake... but fields compose as multiply
    (brakes, in order) then add (pulls, in order): the same set gives the same result."""
    from pixelsand_ros.forces import Collect, NoiseWind
    mask = np.random.default_rng(2).random((30, 40)) < 0.2
    a, b = NoiseWind(150.0, cell=10, seed=3), Collect("builtin:heap", 100.0, brake=20.0)
    out = []
    for forces in ((a, b), (b, a), (a,)):
        with Simulation(SimConfig(width=40, height=30, gravity=(0.0, 0.0), forces=forces)) as sim:
            sim.load_image(unique_colours(mask))
            sim.step(60)
            out.append(sim.read_speed())
    assert not np.array_equal(out[0], out[2])                       # the second field acts
    np.testing.assert_allclose(out[0], out[1], atol=1e-3)           # sums of pulls: order only rounds


def test_too_many_field_forces_are_refused():
    from pixelsand_ros.forces import NoiseWind
    with pytest.raises(ValueError, match="noise_wind and collect up to 8 together"):
        SimConfig(forces=tuple(NoiseWind(1.0, seed=i) for i in range(9)))
