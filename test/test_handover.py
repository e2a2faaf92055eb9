"""The hand-over (handover.py): a simulation that starts on another backend while the CPU step
compiles goes on on the CPU backend bit for bit."""

import json
import os
import subprocess
import sys

import pytest

pytest.importorskip("numba", reason="numba is not installed: no compiled CPU backend to test")

from pixelsand_ros import backends  # noqa: E402
from pixelsand_ros.config import PRECISIONS, SimConfig  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402
from .scenes_for_tests import exploded_box, run_case  # noqa: E402
from .marks import fast_only


def _state(sim: Simulation) -> tuple:
    return (sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes(),
            sim.read_intent().tobytes(), sim.read_delete().tobytes(), sim.particles_gone())


@pytest.mark.parametrize("running", fast_only(["numpy", "gl"], {"numpy"}))
@pytest.mark.parametrize("precision", fast_only(PRECISIONS, {"rgba8"}))
def test_background_compile_hands_over_bit_for_bit(monkeypatch, running, precision, closing):
    """With background_compile, a configuration whose CPU step is not cached starts on a ready
    backend while a child process compiles, and goes over to the CPU backend between two calls: the
    state is bit for bit what the CPU backend alone makes."""
    if running == "gl":
        from .conftest import missing
        if missing("gl"):
            pytest.skip(missing("gl"))
    from pixelsand_ros import handover
    monkeypatch.setattr(handover.backends, "compiled_ready", lambda cfg: False)
    monkeypatch.setattr(handover.backends, "fallback", lambda cfg: backends.Choice(running, "ready at once"))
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


@pytest.mark.parametrize("cached", [True, False])
def test_a_prepared_simulation_starts_on_the_cpu_backend_as_a_fresh_one(monkeypatch, cached, closing):
    """A Preparation (a scene switch) makes the CPU backend ready while another simulation steps,
    compiling in a child only where the step is not cached; the simulation made from it runs on
    the CPU backend from its first step, bit for bit as one made directly."""
    from pixelsand_ros import handover
    from pixelsand_ros.backends.cpu import warm
    if not cached:
        monkeypatch.setattr(handover.backends, "compiled_ready", lambda cfg: False)
    children = []
    compile_in_children = warm.Compilation._compile_in_children
    monkeypatch.setattr(warm.Compilation, "_compile_in_children",
                        lambda self: children.append(1) or compile_in_children(self))
    case = exploded_box(48, 32)
    cfg = SimConfig(width=48, height=32, backend="cpu", seed=3, gravity=(0.0, 90.0))
    running = closing(Simulation(SimConfig(width=16, height=16, backend="numpy")))
    prep = handover.Preparation(cfg)
    while not prep.done():
        running.step(1)
    prepared = closing(Simulation(cfg, prepared=prep))
    alone = closing(Simulation(cfg))
    assert prepared.backend_name == "cpu" and not prepared.compiling and len(children) == (0 if cached else 1)
    for sim in (prepared, alone):
        sim.load_image(case.build("numpy", "float").read_image())
        run_case(case, sim, 12)
    assert _state(prepared) == _state(alone)
    other = handover.Preparation(cfg)
    with pytest.raises(ValueError, match="another configuration"):
        Simulation(SimConfig(width=48, height=30, backend="cpu"), prepared=other)
    other.cancel()


def test_a_preparation_whose_compile_fails_gives_the_ready_backend_and_says_why(monkeypatch, closing):
    from pixelsand_ros import handover
    from pixelsand_ros.backends.cpu import warm
    monkeypatch.setattr(handover.backends, "compiled_ready", lambda cfg: False)
    monkeypatch.setattr(handover.backends, "fallback", lambda cfg: backends.Choice("numpy", "ready at once"))
    monkeypatch.setattr(warm.Compilation, "_compile_in_children", lambda self: (_ for _ in ()).throw(
        RuntimeError("compiling in a child process failed: no compiler")))
    cfg = SimConfig(width=24, height=16, backend="cpu")
    sim = closing(Simulation(cfg, prepared=handover.Preparation(cfg)))
    assert sim.backend_name == "numpy" and "did not compile" in sim.backend_reason and "no compiler" in sim.backend_reason
    sim.step(3)
    assert sim.steps == 3


#: a cold compile's two children started, then cancelled: are both ended, and no backend given?
CANCELLED = ("import json, time\nfrom pixelsand_ros.config import SimConfig\n"
             "from pixelsand_ros.backends.cpu.warm import Compilation, PARTS\n"
             "compilation = Compilation(SimConfig(width=24, height=16, backend='cpu'))\n"
             "while len(compilation._children) < len(PARTS):\n    time.sleep(0.05)\n"
             "running = [child.process.poll() is None for child in compilation._children]\n"
             "compilation.cancel()\n"
             "print(json.dumps([running, [child.process.poll() is not None for child in compilation._children], "
             "compilation.backend is None]))\n")


def test_a_cancelled_compile_ends_every_child_it_started(tmp_path):
    """The background compile runs the step's parts (the sweep, its parallel loop, the batch) in a
    child each at once; cancelling it (a scene switch, a node that stops) ends them all, and gives no backend."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}     # cold: the children are compiling
    done = subprocess.run([sys.executable, "-c", CANCELLED], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    running, ended, no_backend = json.loads(done.stdout)
    assert len(running) == 3 and all(running) and all(ended) and no_backend
