"""The numpy reference (backends/reference.py), the oracle the other backends are held to, checked
by hand on cases small enough to work out: a neighbour shift, a blocked mover's transfer, a contested
pixel going to one mover only."""

import numpy as np

from pixelsand_ros.backends.reference import neighbour
from pixelsand_ros.config import SimConfig
from pixelsand_ros.simulation import Simulation


def test_neighbour_reads_the_pixel_at_the_offset_and_fills_beyond_the_edge():
    a = np.arange(12).reshape(3, 4)
    right = neighbour(a, 1, 0, -1)
    assert right[0].tolist() == [1, 2, 3, -1]
    up = neighbour(a, 0, -1, -1)
    assert up[:, 0].tolist() == [-1, 0, 4]


def _two_grains(speed_x: float):
    """A grain at (2, 2) moving right at speed_x into a grain at rest at (3, 2); no gravity."""
    image = np.zeros((5, 6, 4), np.uint8)
    image[2, 2] = (200, 0, 0, 255)
    image[2, 3] = (0, 200, 0, 255)
    speed = np.zeros((5, 6, 2), np.float32)
    speed[2, 2, 0] = speed_x
    sim = Simulation(SimConfig(width=6, height=5, gravity=(0.0, 0.0), backend="numpy", transfer_ratio=0.4))
    sim.load_image(image, speed)
    return sim


def test_a_blocked_mover_passes_its_share_on_and_keeps_the_rest():
    with _two_grains(240.0) as sim:          # max_speed 240: half a pixel in the first step
        sim.step(1)
        speed = sim.read_speed()
        assert sim.read_image()[2, 2, 3] and sim.read_image()[2, 3, 3]     # blocked: nobody moved
        assert speed[2, 3, 0] == np.float32(0.4) * np.float32(240.0)      # the pushed one took 0.4 v
        assert speed[2, 2, 0] == np.float32(240.0) - np.float32(0.4) * np.float32(240.0)
        assert speed[:, :, 0].sum() == np.float32(240.0)                  # momentum kept


def test_a_contested_pixel_takes_exactly_one_of_its_movers():
    image = np.zeros((3, 5, 4), np.uint8)
    image[1, 0] = (255, 0, 0, 255)
    image[1, 4] = (0, 0, 255, 255)
    speed = np.zeros((3, 5, 2), np.float32)
    speed[1, 0, 0], speed[1, 4, 0] = 240.0, -240.0    # both reach pixel 2 together
    for seed in range(8):
        with Simulation(SimConfig(width=5, height=3, gravity=(0.0, 0.0), backend="numpy", seed=seed)) as sim:
            sim.load_image(image, speed)
            sim.step(4)
            assert sim.particle_count() == 2
            assert sorted(map(tuple, sim.read_image()[sim.read_image()[..., 3] > 0][:, :3].tolist())) == \
                [(0, 0, 255), (255, 0, 0)]
