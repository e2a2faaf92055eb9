"""What the force tests share: a canvas with one grain, and every backend run side by side with the
invariants checked after every step."""

import numpy as np

from pixelsand_ros.config import BACKENDS
from pixelsand_ros.simulation import SimConfig, Simulation
from pixelsand_ros.tools.invariants import InvariantMonitor, unique_colours


def one_grain(w, h, x, y, rgb):
    """A canvas with one grain of colour ``rgb`` at (x, y)."""
    img = np.zeros((h, w, 4), np.uint8)
    img[y, x] = (*rgb, 255)
    return img


def agree_with_invariants(closing, mask, precision, gravity, force, steps=150):
    """Every backend on one canvas with a force (or a tuple of them): invariants
    after every step, identical state at the end (bit for bit)."""
    h, w = mask.shape
    forces = force if isinstance(force, tuple) else (force,)
    sims = [closing(Simulation(SimConfig(width=w, height=h, backend=b, precision=precision, gravity=gravity,
                                         sliding=True, forces=forces))) for b in BACKENDS]
    for sim in sims:
        sim.load_image(unique_colours(mask))
    monitor = InvariantMonitor(sims[0])
    for _ in range(steps):
        for sim in sims:
            sim.step()
        monitor.check()
    assert not monitor.failures
    ref = sims[BACKENDS.index("numpy")]
    for sim in sims:
        assert sim.read_image().tobytes() == ref.read_image().tobytes(), sim.backend_name
        assert sim.read_speed().tobytes() == ref.read_speed().tobytes(), sim.backend_name
        assert sim.read_move().tobytes() == ref.read_move().tobytes(), sim.backend_name
