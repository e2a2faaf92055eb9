"""The sweep (backends/cpu/sweep.py) in bands of rows: each band recomputes its neighbours' edge
rows, so any number of threads gives the same state bit for bit."""

import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

from pixelsand_ros.config import PRECISIONS  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402
from ...scenes_for_tests import exploded_box, run_case  # noqa: E402


def _state(sim: Simulation) -> tuple:
    return (sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes(),
            sim.read_intent().tobytes(), sim.read_delete().tobytes(), sim.particles_gone())


@pytest.mark.parametrize("precision", PRECISIONS)
def test_threads_never_change_the_result(precision):
    """Bands of rows on 1, 2 and 3 threads (each band recomputes its neighbours' edge rows):
    the same state bit for bit, explosions and the rest rule included."""
    case = exploded_box(256, 192)
    states, bands = [], []
    for threads in (1, 2, 3):
        with case.build("cpu", precision, threads=threads, sliding=True, resting=True) as sim:
            run_case(case, sim, 90)
            states.append(_state(sim))
            bands.append(sim._backend.bands)
    assert bands == [1, 2, 3]
    assert states[0] == states[1] == states[2]
