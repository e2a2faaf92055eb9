"""Pin (forces/pin.py): it holds its colour still, and sand piles on it."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS
from pixelsand_ros.forces import Pin
from pixelsand_ros.simulation import SimConfig, Simulation
from ..marks import fast_only


@pytest.mark.parametrize("backend", fast_only(BACKENDS, {"gl", "cpu"}))
def test_pin_holds_its_colour_and_sand_piles_on_it(backend):
    """A pinned shelf in mid-air never moves; sand dropped on it stays above it;
    a pin that expires lets its particles fall."""
    w, h = 48, 64
    shelf = (90, 90, 250)
    img = np.zeros((h, w, 4), np.uint8)
    img[30, 8:40] = (*shelf, 255)                         # the shelf
    img[10:20, 16:32] = (230, 190, 120, 255)             # sand above it
    img[5, 2:6] = (250, 10, 10, 255)                     # held by a timed pin, then free
    forces = (Pin(color=shelf), Pin(color=(250, 10, 10), duration=0.5))
    cfg = SimConfig(width=w, height=h, gravity=(0.0, 400.0), sliding=True, backend=backend, forces=forces)
    with Simulation(cfg) as sim:
        sim.load_image(img)
        sim.step(96)                                       # 0.4 s: the red row is still held
        assert (sim.read_image()[5, 2:6, 0] == 250).all()
        sim.step(3 * 240)
        out = sim.read_image()
        move = sim.read_move()
    is_shelf = (out[..., :3] == shelf).all(-1) & (out[..., 3] > 0)
    assert is_shelf[30, 8:40].all() and is_shelf.sum() == 32
    assert not move[is_shelf].any()                        # held: not even a sub-pixel move
    sand = (out[..., 0] == 230) & (out[..., 3] > 0)
    assert sand.sum() == 160 and np.nonzero(sand)[0].max() < 30    # all of it resting on the shelf
    red = out[..., 0] == 250
    assert red.sum() == 4 and np.nonzero(red)[0].min() == h - 1    # released: on the floor
