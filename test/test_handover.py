"""The hand-over (handover.py): a simulation that starts on another backend while the CPU step
compiles goes on on the CPU backend bit for bit."""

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
