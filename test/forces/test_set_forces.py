"""Forces retuned while running (Simulation.set_forces): a change of per-step records applies in
place, one that changes what a backend is built with (GLSL defines, the CPU variant, the static
field layers) builds the backend anew and hands the state over; either way the three backends
agree bit for bit, and setting a value and setting it back with no step between changes nothing."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS
from pixelsand_ros.forces import Accelerate, ColorSort, NoiseWind, Region
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools.invariants import unique_colours

W, H = 48, 36
WIND = Accelerate(vector=(80.0, 0.0), region=Region((0.0, 0.0, 0.5, 1.0)))
SORT = ColorSort(strength=40.0, jitter=0.0)
NOISE = NoiseWind(strength=150.0, cell=12, seed=3)


def _state(sim: Simulation) -> tuple:
    return sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes()


def _sims(closing, forces, precision="float"):
    mask = np.zeros((H, W), bool)
    mask[8:30, 10:38] = True
    sims = [closing(Simulation(SimConfig(width=W, height=H, backend=b, precision=precision, gravity=(0.0, 120.0),
                                         sliding=True, forces=forces))) for b in BACKENDS]
    for sim in sims:
        sim.load_image(unique_colours(mask))
    return sims


@pytest.mark.parametrize("precision", ["float", "rgba8"])
@pytest.mark.parametrize("change, rebuilt", [
    ((Accelerate(vector=(-60.0, 20.0), region=Region((0.2, 0.0, 1.0, 1.0))), SORT, NOISE), False),
    ((WIND, ColorSort(strength=90.0, jitter=0.0), NOISE), False),
    ((WIND, ColorSort(strength=40.0, jitter=2.0), NOISE), True),     # the jitter's coin: another build
    ((WIND, SORT, NoiseWind(strength=300.0, cell=8, seed=3)), True),  # other field layers
])
def test_forces_retuned_while_running_agree_on_every_backend(closing, precision, change, rebuilt):
    sims = _sims(closing, (WIND, SORT, NOISE), precision)
    for sim in sims:
        sim.step(25)
        assert sim.builds_anew(change) == rebuilt, sim.backend_name
        sim.set_forces(change)
        assert sim.config.forces == change
        sim.step(25)
    ref = sims[BACKENDS.index("numpy")]
    assert all(_state(sim) == _state(ref) for sim in sims), [s.backend_name for s in sims]
    unchanged = _sims(closing, (WIND, SORT, NOISE), precision)[BACKENDS.index("numpy")]
    unchanged.step(50)
    assert _state(unchanged) != _state(ref), "the change had no effect"


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_change_set_back_before_a_step_changes_nothing(closing, backend):
    changed, kept = (closing(Simulation(SimConfig(width=W, height=H, backend=backend, gravity=(0.0, 120.0),
                                                  forces=(WIND, SORT, NOISE)))) for _ in range(2))
    mask = np.zeros((H, W), bool)
    mask[8:28, 8:28] = True
    for sim in (changed, kept):
        sim.load_image(unique_colours(mask))
        sim.step(10)
    changed.set_forces((WIND, ColorSort(strength=40.0, jitter=2.0), NOISE))
    changed.set_forces((WIND, SORT, NOISE))
    for sim in (changed, kept):
        sim.step(20)
    assert _state(changed) == _state(kept)


def test_forces_of_other_kinds_are_refused_and_change_nothing(closing):
    sim = closing(Simulation(SimConfig(width=W, height=H, backend="numpy", forces=(WIND, SORT))))
    for forces, says in (((SORT, WIND), "kinds"), ((WIND,), "kinds"), ((WIND, SORT, SORT), "color_sort"),
                         ("wind", "forces")):
        with pytest.raises(ValueError, match=says):
            sim.set_forces(forces)
    assert sim.config.forces == (WIND, SORT)
