"""Bad arguments to every public function of the library: a ValueError that says what is accepted,
and the state unchanged."""

import math

import numpy as np
import pytest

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


@pytest.mark.parametrize("what,buffer,word", [("depth", bytearray(10), "what"),
                                              ("image", bytearray(10), "exactly"),
                                              ("image", bytes(20 * 24 * 4), "writable")])
def test_read_into_refuses_bad_buffers(sim, what, buffer, word):
    _call_bad(sim, lambda s: s.read_into(what, buffer), word)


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
