"""A refused library call changes nothing: the state, the step count, the carried fraction, the
configuration and the queued explosions are as they were, on every backend."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pixelsand_ros.images import builtin
from pixelsand_ros.simulation import SimConfig, Simulation

W, H = 48, 32


def _state(sim: Simulation) -> tuple:
    return (sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes(), sim.steps,
            sim._timeline.carry, sim.config, len(sim._timeline.pending), sim._timeline.gravity_carry.tobytes())


@pytest.fixture(params=["gl", "cpu", "numpy"])
def sim(request):
    s = Simulation(SimConfig(width=W, height=H, backend=request.param, precision="rgba8", gravity=(0.0, 7.0)))
    s.load_image(builtin("pour", W, H, 1))
    s.advance(0.0123)            # a fraction of a step carried, a gravity carry
    yield s
    s.close()


BAD_CALLS = {
    "load_image shape": lambda s: s.load_image(np.zeros((2, 2, 4), np.uint8)),
    "load_image speed": lambda s: s.load_image(builtin("pour", W, H), np.full((H, W, 2), np.nan, np.float32)),
    "explode nan": lambda s: s.explode(math.nan, 1.0, 10.0, 5.0),
    "explode radius": lambda s: s.explode(1.0, 1.0, 10.0, 0.0),
    "shift float": lambda s: s.shift(1.5, 0),
    "stamp dtype": lambda s: s.stamp(np.zeros((2, 2, 4), np.float32)),
    "stamp speed": lambda s: s.stamp(np.zeros((2, 2, 4), np.uint8), 0, 0, (1e9, 0.0)),
    "step negative": lambda s: s.step(-1),
    "advance nan": lambda s: s.advance(math.nan),
    "advance time_scale": lambda s: s.advance(0.1, 1e9),
    "advance too many steps": lambda s: s.advance(1e6, 1e3),
    "advance substeps": lambda s: s.advance(0.1, 1.0, -3),
    "advance deadline": lambda s: s.advance(0.1, 1.0, 10, math.inf),
    "set_gravity": lambda s: s.set_gravity((0.0, math.inf)),
    "set_transfer_ratio": lambda s: s.set_transfer_ratio(2.0),
    "set_borders": lambda s: s.set_borders(("lava",)),
    "set_bounce": lambda s: s.set_bounce(-0.1),
    "read_into": lambda s: s.read_into("image", bytearray(3)),
}


@pytest.mark.parametrize("call", sorted(BAD_CALLS))
def test_a_refused_call_changes_nothing(sim, call):
    before = _state(sim)
    with pytest.raises(ValueError):
        BAD_CALLS[call](sim)
    assert _state(sim) == before
    sim.advance(0.05)      # and it still runs
    assert sim.particle_count() == np.count_nonzero(builtin("pour", W, H, 1)[..., 3])
