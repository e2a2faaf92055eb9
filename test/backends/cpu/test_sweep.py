"""The sweep (backends/cpu/sweep.py) in bands of rows: each band recomputes its neighbours' edge
rows, so any number of threads gives the same state bit for bit."""

import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

import numpy as np  # noqa: E402

from pixelsand_ros.backends.cpu import sweep  # noqa: E402
from pixelsand_ros.config import PRECISIONS, SimConfig  # noqa: E402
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


@pytest.mark.parametrize("precision", PRECISIONS)
def test_a_canvas_whose_rows_are_fetched_ahead_steps_as_one_whose_rows_are_not(precision):
    """The sweep fetches rows ahead only on canvases of sweep.FETCH_PIXELS or more: the same sand
    (a block blasted apart with a stream above it, sliding and the rest rule) in the top-left corner
    of a canvas above that size and of one below it, far from the small one's other sides, steps to
    the same bytes there, on two threads."""
    small, large = (80, 100), (160, 200)
    assert small[0] * small[1] < sweep.FETCH_PIXELS <= large[0] * large[1]
    states = []
    for w, h in (large, small):
        image = np.zeros((h, w, 4), np.uint8)
        image[30:50, 10:50] = (200, 160, 90, 255)
        image[3:25:2, 30:33] = (90, 120, 200, 255)
        cfg = SimConfig(width=w, height=h, seed=3, backend="cpu", precision=precision, sliding=True, resting=True,
                        threads=2)
        with Simulation(cfg) as sim:
            sim.load_image(image)
            for k in range(30):
                if k == 10:
                    sim.explode(30.0, 40.0, 2000.0, 10.0)
                sim.step()
            states.append([np.ascontiguousarray(a[:small[1], :small[0]]).tobytes()
                           for a in (sim.read_image(), sim.read_speed(), sim.read_move())])
            moved = np.count_nonzero((sim.read_image()[..., 3] > 0) != (image[..., 3] > 0))
    assert moved > 200    # (the sand fell, and the blast threw it apart)
    assert states[0] == states[1]


#: compiles the float sweep in a process with an empty cache (numba shows no code it loaded) and
#: prints its machine code
SWEEP_CODE = ("from pixelsand_ros.config import SimConfig\nfrom pixelsand_ros.backends.cpu import sweep\n"
              "from pixelsand_ros.backends.cpu.warm import warm\nfrom pixelsand_ros.simulation import Simulation\n"
              "cfg = SimConfig(width=24, height=16, backend='cpu', sliding=True, resting=True)\nwarm(cfg, 'sweep')\n"
              "print(sweep.sweep_band.inspect_asm(sweep.sweep_band.signatures[0]))\n")


@pytest.fixture(scope="module")
def sweep_code(tmp_path_factory) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path_factory.mktemp("numba"))}
    return subprocess.run([sys.executable, "-c", SWEEP_CODE], env=env, capture_output=True, text=True, check=True,
                          timeout=600).stdout


@pytest.mark.slow
def test_the_sweep_takes_a_square_root_only_for_a_speed_it_clamps(sweep_code):
    """In the sweep LLVM computed the clamp's square root and division for every particle and picked
    the result after the comparison (twice a particle, seldom needed): ``compiled.unlikely`` keeps
    them behind the branch. Each square root's block holds no comparison."""
    blocks = re.split(r"\n\.?\w+:", sweep_code)
    roots = [b for b in blocks if "sqrtss" in b]
    assert len(roots) >= 2    # the finish's clamp and the gather's
    assert not [b for b in roots if "ucomiss" in b.split("sqrtss")[0]]


@pytest.mark.slow
def test_the_sweep_fetches_the_rows_ahead_of_it(sweep_code):
    """A row of a few cells waited on each array's cache line in turn (sweep.fetch_row): the sweep asks
    for them rows ahead, with prefetch instructions for the ten arrays of the state and the two maps."""
    assert len(re.findall(r"\bprefetcht0\b", sweep_code)) >= 12
