"""Simulation (simulation.py) as the library's user has it: live settings, frames and their carried
fractions, deadlines, read-backs into buffers, shifts and stamps, on every backend."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS
from pixelsand_ros.simulation import SimConfig, Simulation
from .scenes_for_tests import dense_pile


def test_live_setters_apply(sim):
    sim.set_gravity((10.0, -20.0))
    sim.set_transfer_ratio(0.25)
    sim.set_borders("open")
    sim.set_bounce(0.9)
    assert sim.config.gravity == (10.0, -20.0)
    assert sim.config.transfer_ratio == 0.25
    assert sim.config.borders == ("open",) * 4
    assert sim.config.bounce == 0.9


def test_advance_carries_fractions_and_caps():
    with Simulation(SimConfig(width=8, height=8, max_speed=100.0, backend="numpy")) as sim:
        steps = [sim.advance(1 / 30).steps for _ in range(30)]
        assert sum(steps) == 100 and set(steps) <= {3, 4}
        capped = sim.advance(1.0, max_substeps=10)
        assert capped.steps == 10 and capped.dropped_s == pytest.approx(0.9)
        assert sim.advance(0.1, time_scale=2.0).steps == 20


@pytest.mark.parametrize("what,dtype,read", [("image", np.uint8, "read_image"), ("speed", np.float32, "read_speed"),
                                             ("speed_color", np.uint8, "read_speed_color")])
def test_read_into_fills_a_buffer_with_what_read_gives(sim, what, dtype, read):
    sim.explode(12, 10, 300, 8)
    sim.step(3)
    ref = getattr(sim, read)()
    buf = bytearray(ref.nbytes)
    sim.read_into(what, buf)
    np.testing.assert_array_equal(np.frombuffer(buf, dtype).reshape(ref.shape), ref)


@pytest.mark.parametrize("backend", BACKENDS)
def test_shift_wraps_the_whole_state(backend):
    case = dense_pile(24, 20)
    with case.build(backend, "float") as s:
        s.step(4)
        img, speed, move = s.read_image(), s.read_speed(), s.read_move()
        s.shift(5, -3)
        np.testing.assert_array_equal(s.read_image(), np.roll(img, (-3, 5), axis=(0, 1)))
        np.testing.assert_array_equal(s.read_speed(), np.roll(speed, (-3, 5), axis=(0, 1)))
        np.testing.assert_array_equal(s.read_move(), np.roll(move, (-3, 5), axis=(0, 1)))


@pytest.mark.parametrize("backend", BACKENDS)
def test_stamp_fills_only_empty_pixels(backend):
    with Simulation(SimConfig(width=20, height=10, backend=backend)) as s:
        base = np.zeros((10, 20, 4), np.uint8)
        base[5, :] = (1, 2, 3, 255)
        s.load_image(base)
        stamp = np.zeros((4, 6, 4), np.uint8)
        stamp[:, :] = (200, 100, 50, 255)
        stamp[0, 0, 3] = 0                       # a transparent pixel places nothing
        placed = s.stamp(stamp, 17, 3)            # half of it off the right side
        img = s.read_image()
        assert placed == 3 * 4 - 1 - 3            # 3 columns on canvas, one transparent, row 5 taken
        assert (img[5] == (1, 2, 3, 255)).all()   # filled pixels keep their particle
        assert ((img[..., :3] == (200, 100, 50)).all(-1)).sum() == placed == s.particle_count() - 20
        assert not s.read_speed().any()
