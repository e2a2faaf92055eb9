"""The invariant monitor catches each kind of violation (so a passing
invariant test means something)."""

import numpy as np
import pytest

from pixelsand_ros.tools.invariants import InvariantMonitor, unique_colours
from pixelsand_ros.simulation import SimConfig


class FakeSim:
    """Serves a scripted sequence of states."""

    def __init__(self, images, speeds=None, moves=None, gone=0):
        self.images = list(images)
        h, w = self.images[0].shape[:2]
        self.speeds = speeds or [np.zeros((h, w, 2), np.float32)] * len(self.images)
        self.moves = moves or [np.zeros((h, w, 2), np.float32)] * len(self.images)
        self.i, self.gone = 0, gone
        self.config = SimConfig(width=w, height=h, max_speed=100.0, backend="numpy")

    def advance(self):
        self.i += 1

    def read_image(self):
        return self.images[self.i]

    def read_speed(self):
        return self.speeds[self.i]

    def read_move(self):
        return self.moves[self.i]

    def particles_gone(self):
        return self.gone


def _two_frames(first_mask, second):
    a = unique_colours(first_mask)
    return a, second(a.copy())


def _mask(*points, shape=(6, 8)):
    m = np.zeros(shape, bool)
    for x, y in points:
        m[y, x] = True
    return m


def _move(img, src, dst):
    img[dst[1], dst[0]] = img[src[1], src[0]]
    img[src[1], src[0]] = 0
    return img


@pytest.mark.parametrize("name,mask,change", [
    ("count", _mask((1, 1), (3, 3)), lambda img: (img.__setitem__((3, 3), 0), img)[1]),
    ("colours", _mask((1, 1), (3, 3)), lambda img: (img.__setitem__((3, 3), img[1, 1]), img)[1]),
    ("one_pixel", _mask((1, 1)), lambda img: _move(img, (1, 1), (3, 1))),
    ("no_tunnelling", _mask((1, 1), (2, 1)), lambda img: _move(_move(img, (2, 1), (2, 2)), (1, 1), (2, 1))),
])
def test_monitor_catches(name, mask, change):
    a, b = _two_frames(mask, change)
    sim = FakeSim([a, b])
    monitor = InvariantMonitor(sim)
    sim.advance()
    monitor.check()
    assert name in monitor.failures, monitor.failures


def test_monitor_catches_speed_and_nan():
    img = unique_colours(_mask((1, 1)))
    fast = np.zeros((6, 8, 2), np.float32)
    fast[1, 1] = (90.0, 90.0)
    nan = np.zeros((6, 8, 2), np.float32)
    nan[1, 1, 0] = np.nan
    for speed, name in ((fast, "speed_bound"), (nan, "finite")):
        sim = FakeSim([img, img], speeds=[np.zeros_like(speed), speed])
        monitor = InvariantMonitor(sim)
        sim.advance()
        monitor.check()
        assert name in monitor.failures


def test_monitor_passes_a_legal_move_and_open_side_loss():
    a = unique_colours(_mask((1, 1), (7, 2)))
    b = _move(a.copy(), (1, 1), (2, 2))
    b[2, 7] = 0                           # left through the right side
    sim = FakeSim([a, b], gone=1)
    monitor = InvariantMonitor(sim, closed=False)
    sim.advance()
    monitor.check()
    assert monitor.failures == {} and monitor.worst_jump == 1
