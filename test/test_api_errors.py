"""Bad input to every public function: a ValueError that says what is
accepted, and the state unchanged."""

import math

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS
from .scenes_for_tests import dense_pile
from pixelsand_ros.backends.gl import context as gl_context
from pixelsand_ros.simulation import SimConfig, Simulation

BAD_CONFIGS = [
    ({"width": 0}, "width"), ({"height": -3}, "height"), ({"width": 2.5}, "width"),
    ({"width": 20000}, "width"), ({"max_speed": 0.0}, "max_speed"), ({"max_speed": math.nan}, "max_speed"),
    ({"max_speed": math.inf}, "max_speed"), ({"precision": "half"}, "precision"),
    ({"gravity": (0.0, math.nan)}, "gravity"), ({"gravity": (1.0,)}, "gravity"),
    ({"transfer_ratio": 1.5}, "transfer_ratio"), ({"borders": ("closed", "wall")}, "borders"),
    ({"borders": ("closed", "sticky", "open", "open")}, "borders"), ({"bounce": -0.1}, "bounce"),
    ({"seed": -1}, "seed"), ({"backend": "cuda"}, "backend"), ({"sliding": "yes"}, "sliding"),
]


@pytest.mark.parametrize("changes,word", BAD_CONFIGS, ids=[str(c[0]) for c in BAD_CONFIGS])
def test_bad_config_is_refused(changes, word):
    with pytest.raises(ValueError, match=word):
        SimConfig(**changes)


@pytest.mark.needs_gl
def test_gl_side_limit_names_the_context_limit(monkeypatch):
    from pixelsand_ros.backends import gl as gl_backend
    monkeypatch.setattr(gl_backend, "max_texture_size", lambda: 64)
    with pytest.raises(ValueError, match="GL_MAX_TEXTURE_SIZE"):
        Simulation(SimConfig(width=65, height=8, backend="gl"))


@pytest.fixture(params=BACKENDS)
def sim(request):
    case = dense_pile(24, 20)
    s = case.build(request.param, "float")
    s.step(5)
    yield s
    s.close()


def snapshot(sim):
    return sim.read_image().tobytes(), sim.read_speed().tobytes(), sim.read_move().tobytes()


def _call_bad(sim, call, word):
    before = snapshot(sim)
    with pytest.raises(ValueError, match=word):
        call(sim)
    assert snapshot(sim) == before
    sim.step(1)   # still works afterwards


@pytest.mark.parametrize("call,word", [
    (lambda s: s.load_image(np.zeros((20, 24, 3), np.uint8)), "shape"),
    (lambda s: s.load_image(np.zeros((20, 25, 4), np.uint8)), "shape"),
    (lambda s: s.load_image(np.zeros((20, 24, 4), np.float32)), "uint8"),
    (lambda s: s.load_image([[0, 0, 0, 0]]), "numpy array"),
    (lambda s: s.load_image(np.zeros((20, 24, 4), np.uint8), np.full((20, 24, 2), np.nan, np.float32)), "finite"),
    (lambda s: s.load_image(np.zeros((20, 24, 4), np.uint8), np.full((20, 24, 2), 1e5, np.float32)), "max_speed"),
    (lambda s: s.load_image(np.zeros((20, 24, 4), np.uint8), np.zeros((20, 24), np.float32)), "speed"),
    (lambda s: s.explode(math.nan, 1, 100, 5), "x"),
    (lambda s: s.explode(1, math.inf, 100, 5), "y"),
    (lambda s: s.explode(1, 1, math.nan, 5), "strength"),
    (lambda s: s.explode(1, 1, 100, 0), "radius"),
    (lambda s: s.explode(1, 1, 100, -2), "radius"),
    (lambda s: s.explode(1e12, 1, 100, 2), "x"),
    (lambda s: s.explode("a", 1, 100, 2), "x"),
    (lambda s: s.step(-1), "n"),
    (lambda s: s.step(1.5), "n"),
    (lambda s: s.advance(math.nan), "seconds"),
    (lambda s: s.advance(0.1, time_scale=-1), "time_scale"),
    (lambda s: s.set_gravity((math.inf, 0)), "gravity"),
    (lambda s: s.set_transfer_ratio(2), "transfer_ratio"),
    (lambda s: s.set_borders(("open", "lava", "closed", "closed")), "borders"),
    (lambda s: s.set_bounce(math.nan), "bounce"),
])
def test_bad_call_changes_nothing(sim, call, word):
    _call_bad(sim, call, word)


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


def test_no_gl_gives_install_hint(monkeypatch):
    def fail(**_):
        raise Exception("eglGetDisplay failed")
    monkeypatch.setattr(gl_context.moderngl, "create_standalone_context", fail)
    with pytest.raises(gl_context.GLUnavailableError, match="libegl1 libgl1-mesa-dri"):
        gl_context.create_context()


@pytest.mark.parametrize("what,dtype,read", [("image", np.uint8, "read_image"), ("speed", np.float32, "read_speed"),
                                             ("speed_color", np.uint8, "read_speed_color")])
def test_read_into_fills_a_buffer_with_what_read_gives(sim, what, dtype, read):
    sim.explode(12, 10, 300, 8)
    sim.step(3)
    ref = getattr(sim, read)()
    buf = bytearray(ref.nbytes)
    sim.read_into(what, buf)
    np.testing.assert_array_equal(np.frombuffer(buf, dtype).reshape(ref.shape), ref)


@pytest.mark.parametrize("what,buffer,word", [("depth", bytearray(10), "what"),
                                              ("image", bytearray(10), "exactly"),
                                              ("image", bytes(20 * 24 * 4), "writable")])
def test_read_into_refuses_bad_buffers(sim, what, buffer, word):
    _call_bad(sim, lambda s: s.read_into(what, buffer), word)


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


@pytest.mark.parametrize("call,word", [
    (lambda s: s.shift(1.5, 0), "dx"),
    (lambda s: s.shift(0, "2"), "dy"),
    (lambda s: s.stamp(np.zeros((4, 4, 3), np.uint8)), "shape"),
    (lambda s: s.stamp(np.zeros((4, 4, 4), np.float32)), "uint8"),
    (lambda s: s.stamp(np.zeros((0, 4, 4), np.uint8)), "shape"),
    (lambda s: s.stamp(np.zeros((4, 4, 4), np.uint8), 1.5, 0), "x"),
])
def test_bad_edit_changes_nothing(sim, call, word):
    _call_bad(sim, call, word)
