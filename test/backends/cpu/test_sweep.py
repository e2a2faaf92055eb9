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
from pixelsand_ros.forces import Accelerate  # noqa: E402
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


@pytest.mark.parametrize("forced", [False, True], ids=["gravity", "force_phase"])
@pytest.mark.parametrize("precision", PRECISIONS)
def test_the_finish_of_the_common_case_and_of_the_rest_agree_with_the_reference(precision, forced, closing):
    """The finish runs the particles of rows dense with sand over whole spans of pixels (sweep.easy_span)
    and leaves the rest (at the canvas's sides, in its top and bottom rows, beside or on sand that rested
    last step, in sparse rows) to its loop over particles. A solid block and sand thrown at random, moving,
    over a heap that rests, against every side, with
    sliding and the rest rule, under gravity alone (the sweep adds it) and under a force phase (a
    wind beside gravity): the same state as the reference's bit for bit every 10 steps,
    with particles of both kinds in every comparison."""
    w, h = 96, 64
    rng = np.random.default_rng(7)
    image = np.zeros((h, w, 4), np.uint8)
    heap = np.arange(h)[:, None] >= h - 12 - (np.abs(np.arange(w) - w // 2)[None, :] // 6)
    loose = rng.random((h, w)) < 0.3
    loose[4:30, 20:60] = True    # a solid block, whose rows are dense enough for easy_span (EASY_DENSITY)
    image[heap | loose] = (200, 160, 90, 255)
    speed = np.where(loose[..., None] & ~heap[..., None], rng.uniform(-150, 150, (h, w, 2)), 0).astype(np.float32)
    forces = (Accelerate(vector=(40.0, 0.0)),) if forced else ()
    sims = []
    for backend in ("cpu", "numpy"):
        cfg = SimConfig(width=w, height=h, seed=5, backend=backend, precision=precision, sliding=True, resting=True,
                        forces=forces)
        sim = closing(Simulation(cfg))
        sim.load_image(image, speed)
        sims.append(sim)
    assert bool(sims[0]._backend.families) == forced
    for _ in range(6):
        for sim in sims:
            sim.step(10)
        cpu, ref = sims
        assert _state(cpu) == _state(ref)
        rest = cpu._backend.prev_rest & (cpu.read_image()[..., 3] > 0)
        moving = (cpu.read_image()[..., 3] > 0) & np.any(cpu.read_speed() != 0, axis=-1)
        assert rest[1:-1, 1:-1].sum() > 100 and moving[1:-1, 1:-1].sum() > 100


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
