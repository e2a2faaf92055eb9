"""The memory check before a canvas is allocated (#30 item 8): the estimate from a small copy of
the backend, the refusal that comes before any canvas-sized allocation, and a cold start that
runs one backend where two would not fit at once."""

from __future__ import annotations

import tracemalloc

import pytest

from pixelsand_ros import backends, handover
from pixelsand_ros.backends import memory
from pixelsand_ros.forces.vortex import Vortex
from pixelsand_ros.simulation import SimConfig, Simulation

BACKENDS = ["numpy", pytest.param("cpu", marks=pytest.mark.needs_numba), pytest.param("gl", marks=pytest.mark.needs_gl)]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("precision", ["float", "rgba8"])
def test_the_estimate_is_what_the_backend_takes_or_a_little_more(backend, precision):
    cfg = SimConfig(width=1280, height=600, backend=backend, precision=precision, resting=True, sliding=True, walls=True,
                    forces=(Vortex(strength=100.0),))
    choice = backends.choose(cfg)
    guess = memory.estimate(cfg, lambda small: backends.make(small, choice))
    sim = Simulation(cfg)
    try:
        real = sim.memory_bytes()
    finally:
        sim.close()
    assert real <= guess <= 1.08 * real, (guess, real)


def test_a_canvas_over_max_memory_is_refused_before_it_is_allocated():
    cfg = SimConfig(width=16384, height=16384, backend="numpy", max_memory=2.0)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"16384x16384 float canvas needs about 7\.\d GiB .*max_memory is 2 GiB"):
            Simulation(cfg)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 64 * 2**20, peak      # (the canvas itself would be 7 GiB)


def test_a_canvas_over_what_the_machine_has_is_refused_with_both_figures(monkeypatch):
    monkeypatch.setattr(memory, "available", lambda: 3 * 2**30)
    with pytest.raises(ValueError, match=r"needs about .* GiB \(numpy .*\) and this machine has 3\.0 GiB available"):
        Simulation(SimConfig(width=16384, height=16384, backend="numpy"))


def test_small_canvases_are_not_probed(monkeypatch):
    monkeypatch.setattr(memory, "estimate", lambda *_: pytest.fail("a 256x256 canvas was probed"))
    Simulation(SimConfig(width=256, height=256, backend="numpy")).close()


def test_no_room_for_two_backends_means_one_runs_while_it_compiles_first(monkeypatch):
    """A cold start runs a ready backend while the CPU step compiles: where the pair does not fit
    but the CPU backend alone does, that one is made directly (compiled before its first step)."""
    monkeypatch.setattr(backends, "choose", lambda cfg: backends.Choice("cpu", "test"))
    monkeypatch.setattr(backends, "compiled_ready", lambda cfg: False)
    monkeypatch.setattr(backends, "fallback", lambda cfg: backends.Choice("numpy", "ready at once"))
    monkeypatch.setattr(backends, "compile_in_background", lambda cfg: pytest.fail("compiled beside a second backend"))
    monkeypatch.setattr(backends, "make", lambda cfg, choice: choice)
    sizes = {"cpu": 5 * 2**30, "numpy": 3 * 2**30}
    monkeypatch.setattr(memory, "estimate", lambda cfg, make: sizes[make(cfg).name])
    cfg = SimConfig(width=8192, height=8192, max_memory=6.0)
    chosen = handover.Handover(cfg, background_compile=True)
    assert chosen.backend.name == "cpu" and not chosen.compiling
    with pytest.raises(ValueError, match=r"cpu 5\.0 GiB\) and max_memory is 4 GiB"):
        handover.Handover(SimConfig(width=8192, height=8192, max_memory=4.0), background_compile=True)
