"""The compiled CPU backend beyond agreeing with the reference (test_agreement):
its threads, its compiled variants and their disk cache, and how ``auto``
picks a backend."""

import inspect
import json
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

from pixelsand_ros import backends  # noqa: E402
from pixelsand_ros.backends.cpu import batch, forcing  # noqa: E402
from pixelsand_ros.forces.pin import PinPack
from pixelsand_ros.config import PRECISIONS, SimConfig
from pixelsand_ros.forces import Accelerate, Pin, Region
from pixelsand_ros.simulation import GLUnavailableError
from pixelsand_ros.simulation import Simulation
from .scenes_for_tests import INVARIANT_CASES, dense_pile, exploded_box, run_case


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


def test_threads_are_the_cores_it_may_use_unless_given():
    with Simulation(SimConfig(width=256, height=128, backend="cpu")) as sim:
        assert sim.threads == len(os.sched_getaffinity(0))
    with Simulation(SimConfig(width=256, height=128, backend="cpu", threads=1)) as sim:
        assert sim.threads == 1
    with pytest.raises(ValueError, match="threads must be in \\[0, 256\\]"):
        SimConfig(threads=-1)


#: where the forces are among run_batch's arguments
FORCES_ARGUMENT = list(inspect.signature(batch.run_batch.py_func).parameters).index("forces")


def test_a_configuration_compiles_its_forces_only_and_shares_the_sweep(closing):
    """The batch is compiled for the forces a configuration has (the uniform acceleration's pack and
    one per family it uses, nothing else); nothing else in its arguments depends on the forces, so
    the sweep it calls is the same for configurations of one precision."""
    plain = closing(Simulation(SimConfig(width=32, height=24, backend="cpu")))
    pinned = closing(Simulation(SimConfig(width=32, height=24, backend="cpu", sliding=True, resting=True,
                                  forces=(Pin(region=Region((0.0, 0.5, 1.0, 1.0))),))))
    signatures = []
    for sim in (plain, pinned):
        sim.step(2)
        (signature,) = [sig for _, sig in sim._backend.entry_points() if sig in batch.run_batch.overloads]
        signatures.append(signature)
    assert plain._backend.pack_types == [forcing.Uniform]
    assert pinned._backend.pack_types == [forcing.Uniform, PinPack]
    forces = FORCES_ARGUMENT
    assert "PinPack" in str(signatures[1][forces]) and "AccelPack" not in str(signatures[1][forces])
    assert signatures[0][:forces] + signatures[0][forces + 1:] == signatures[1][:forces] + signatures[1][forces + 1:]


@pytest.mark.slow
def test_a_second_start_loads_the_compiled_step_from_disk(tmp_path):
    code = ("import json\nfrom pixelsand_ros.simulation import Simulation, SimConfig\n"
            "from pixelsand_ros.forces import Accelerate\n"
            "sim = Simulation(SimConfig(width=24, height=16, backend='cpu', seed=3, "
            "forces=(Accelerate(vector=(5.0, 0.0)),)))\nsim.step(2)\n"
            "from pixelsand_ros.backends.cpu import batch\n"
            "stats = [batch.run_batch.stats]\n"
            "print(json.dumps([sum(sum(s.cache_hits.values()) for s in stats), "
            "sum(sum(s.cache_misses.values()) for s in stats)]))\n")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    runs = [json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout) for _ in range(2)]
    assert runs[0] == [0, 1]      # the batch (with the passes it calls) compiled, and written to the cache
    assert runs[1] == [1, 0]      # loaded


class _Context:
    def __init__(self, renderer: str):
        self.info = {"GL_RENDERER": renderer}


@pytest.mark.parametrize("renderer,name", [("llvmpipe (LLVM 15.0.6, 256 bits)", "cpu"), ("softpipe", "cpu"),
                                           ("NVIDIA H100 PCIe/PCIe/SSE2", "gl"),
                                           ("AMD Radeon RX 7900 (radeonsi, navi31)", "gl")])
def test_auto_takes_gl_on_hardware_and_the_cpu_backend_on_software(monkeypatch, renderer, name):
    from pixelsand_ros.backends import gl as gl_backend
    monkeypatch.setattr(gl_backend, "shared_context", lambda: _Context(renderer))
    monkeypatch.setattr(gl_backend, "release_shared_context", lambda: None)
    backends.automatic.cache_clear()
    try:
        choice = backends.automatic()
        assert choice.name == name and renderer in choice.reason
        assert ("software" if name == "cpu" else "hardware") in choice.reason
    finally:
        backends.automatic.cache_clear()


def test_auto_without_gl_takes_the_cpu_backend(monkeypatch):
    from pixelsand_ros.backends import gl as gl_backend

    def no_context():
        raise GLUnavailableError("cannot create an OpenGL 4.3 context through EGL (no display). Install ...")
    monkeypatch.setattr(gl_backend, "shared_context", no_context)
    backends.automatic.cache_clear()
    try:
        choice = backends.automatic()
        assert choice.name == "cpu" and "no OpenGL context" in choice.reason
    finally:
        backends.automatic.cache_clear()


def test_auto_here_names_the_renderer():
    with Simulation(SimConfig(width=16, height=12)) as sim:
        assert sim.config.backend == "auto"
        assert sim.backend_name in ("gl", "cpu") and sim.backend_reason.startswith("auto: ")
        assert "GL renderer" in sim.backend_reason or "no OpenGL context" in sim.backend_reason


def test_rows_of_a_settled_pile_are_left_out_and_woken_by_a_blast():
    case = dense_pile(96, 64)
    with case.build("cpu", "float", sliding=True, resting=True) as sim:
        for _ in range(40):
            sim.step(60)
            if sim.idle:
                break
        assert sim.idle and sim.active_fraction() == 0.0
        settled = sim.read_image()
        sim.explode(48.0, 60.0, 400.0, 6.0)
        sim.step(1)
        assert not sim.idle and 0.0 < sim.active_fraction() < 0.5
        assert np.array_equal(sim.read_image()[:40], settled[:40])    # far from the blast: untouched


@pytest.mark.parametrize("running", ["numpy", "gl"])
@pytest.mark.parametrize("precision", PRECISIONS)
def test_background_compile_hands_over_bit_for_bit(monkeypatch, running, precision, closing):
    """With background_compile, a configuration whose CPU step is not cached starts on a ready
    backend while a child process compiles, and goes over to the CPU backend between two calls: the
    state is bit for bit what the CPU backend alone makes."""
    if running == "gl":
        from .conftest import missing
        if missing("gl"):
            pytest.skip(missing("gl"))
    from pixelsand_ros import simulation
    monkeypatch.setattr(simulation.backends, "compiled_ready", lambda cfg: False)
    monkeypatch.setattr(simulation.backends, "fallback", lambda cfg: backends.Choice(running, "ready at once"))
    case = exploded_box(64, 40)
    cfg = SimConfig(width=64, height=40, backend="cpu", precision=precision, seed=7, sliding=True, resting=True,
                    gravity=(0.0, 120.0))
    handed = closing(Simulation(cfg, background_compile=True))
    alone = closing(Simulation(cfg))
    assert handed.compiling and handed.backend_name == running and "compiling the CPU step" in handed.backend_reason
    for sim in (handed, alone):
        sim.load_image(case.build("numpy", precision).read_image())
    chunks, on_running = 0, 0
    while handed.compiling or chunks < 3:    # (chunks on the running backend, then on the CPU one)
        on_running += handed.backend_name == running
        for sim in (handed, alone):
            run_case(case.shifted(chunks * 10), sim, 10)
        chunks += not handed.compiling
    assert on_running >= 1 and handed.steps == alone.steps
    assert handed.backend_name == "cpu" and "on cpu after" in handed.backend_reason
    assert _state(handed) == _state(alone)


def _steps_in_batches(case, sim: Simulation, steps: int, rng: np.random.Generator) -> None:
    """run_case's steps and explosions, the steps between two explosions in batches of random sizes."""
    i = 0
    while i < steps:
        for e in case.explosions.get(i, []):
            sim.explode(*e)
        upto = min([steps] + [k for k in case.explosions if k > i])
        n = int(rng.integers(1, upto - i + 1))
        sim.step(n)
        i += n


#: forces whose records change within a batch: a moving region, a start and an end mid-batch
TIMED_FORCES = (Accelerate(vector=(180.0, -60.0), start=0.05, duration=0.15,
                           region=Region((0.0, 0.0, 0.4, 1.0), (0.9, 0.0, 0.0, 0.0))),
                Pin(region=Region((0.0, 0.7, 0.3, 1.0), (0.0, 0.0, 0.5, 0.0)), start=0.1))


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("case", INVARIANT_CASES + [replace(dense_pile(), name="timed forces",
                                                              config={"forces": TIMED_FORCES})], ids=lambda c: c.name)
def test_a_batch_of_steps_is_those_steps_one_by_one(case, precision, closing):
    """sim.step(n) runs n steps in one compiled call; the state is byte for byte that of n calls of
    one step (explosions, timed forces and regions that move within the batch, the rest rule)."""
    one, batched = (closing(case.build("cpu", precision, sliding=True, resting=True)) for _ in range(2))
    rng = np.random.default_rng(4)
    for chunk in range(3):
        run_case(case.shifted(chunk * 70), one, 70)
        _steps_in_batches(case.shifted(chunk * 70), batched, 70, rng)
        assert _state(one) == _state(batched)
        assert one.steps == batched.steps and one.idle == batched.idle


def test_a_falling_column_runs_the_cells_near_it_not_its_rows():
    """Skipping is finer than rows: a column 5 % of the width falling through most rows onto a
    settled floor runs about the pixels within reach of unsettled sand (and a cell either side),
    not the rows it crosses, and leaves the floor far from it alone."""
    from pixelsand_ros.backends.cpu.cells import CHUNK
    from pixelsand_ros.tools.bench import falling_stream, unsettled_share
    w, h = 320, 160
    with Simulation(SimConfig(width=w, height=h, backend="cpu", seed=1, sliding=True, resting=True)) as sim:
        sim.load_image(falling_stream(w, h, share=0.05, ground=0.2))
        sim.step(int(h * 0.2) + 40)      # the floor settles a row a step
        floor_far = sim.read_image()[-20:, :80].copy()
        for _ in range(10):
            sim.step(4)
            rows = sim._backend.cells.run.any(axis=1).mean()
            assert rows > 0.6                                                  # it crosses most rows ...
            assert sim.active_fraction() <= 1.5 * unsettled_share(sim) + 2 * CHUNK / w    # ... runs its pixels
        assert np.array_equal(sim.read_image()[-20:, :80], floor_far)
