"""The GL path and the CPU reference agree: occupancy and colours exactly,
speeds to float tolerance (in practice, bit for bit)."""

import numpy as np
import pytest

from conftest import PRECISIONS
from scenes_for_tests import dense_pile, exploded_box, run_case, streams, wall_at_max_speed, borders_case

CASES = [dense_pile(64, 48), streams(64, 32), exploded_box(48, 40), wall_at_max_speed(),
         borders_case("bounce"), borders_case("open")]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_gl_matches_reference(case, precision):
    sims = [case.build(b, precision) for b in ("gl", "numpy")]
    try:
        for chunk in range(4):              # 4 × 60 = 240 steps, compared along the way
            for sim in sims:
                explosions = {k - chunk * 60: v for k, v in case.explosions.items()}
                run_case(type(case)(case.name, case.mask, explosions=explosions), sim, 60)
            gl, ref = sims
            np.testing.assert_array_equal(gl.read_image(), ref.read_image())
            np.testing.assert_allclose(gl.read_speed(), ref.read_speed(), rtol=1e-6, atol=1e-4)
            np.testing.assert_allclose(gl.read_move(), ref.read_move(), atol=1e-6)
            np.testing.assert_array_equal(gl.read_intent(), ref.read_intent())
            np.testing.assert_array_equal(gl.read_delete(), ref.read_delete())
            assert gl.particles_gone() == ref.particles_gone()
        moved = (sims[0].read_image() != case.build("numpy", precision).read_image()).any()
        assert moved, "nothing happened: the comparison would be empty"
    finally:
        for sim in sims:
            sim.close()


def test_explosion_flood_chunks_agree():
    """More explosions in one step than one GL dispatch takes (16): same result."""
    case = exploded_box(48, 40)
    sims = [case.build(b, "float") for b in ("gl", "numpy")]
    rng = np.random.default_rng(5)
    for x, y in rng.uniform(0, 40, (50, 2)):
        for sim in sims:
            sim.explode(float(x), float(y), 300.0, 8.0)
    for sim in sims:
        sim.step(30)
    np.testing.assert_array_equal(sims[0].read_image(), sims[1].read_image())
    np.testing.assert_allclose(sims[0].read_speed(), sims[1].read_speed(), atol=1e-4)
