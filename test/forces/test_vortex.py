"""The vortex force (forces/vortex.py, shaders/forces/vortex.glsl): it swirls the way it says, only
inside its radius, region and lifetime, the three backends agree bit for bit, and a scene file
takes it."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS, PRECISIONS
from pixelsand_ros.forces import KINDS, Region
from pixelsand_ros.forces.vortex import Vortex
from pixelsand_ros.scenes import SceneError, parse_scene
from pixelsand_ros.simulation import SimConfig, Simulation

W, H = 96, 96


def _ring(width=W, height=H):
    """A ring of sand around the canvas's centre (radius 12-20 px), each grain its own colour."""
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    d = np.hypot(xs - width / 2, ys - height / 2)
    img = np.zeros((height, width, 4), np.uint8)
    inside = (d > 12) & (d < 20)
    n = int(inside.sum())
    img[inside, 0], img[inside, 1], img[inside, 2] = np.arange(n) % 251, np.arange(n) // 251, 200
    img[inside, 3] = 255
    return img


def _colours(sim):
    """The multiset of the particles' colours, sorted."""
    img = sim.read_image()
    return np.sort(img.view(np.uint32)[..., 0][img[..., 3] > 0])


def _sim(backend, precision="float", **vortex):
    cfg = SimConfig(width=W, height=H, gravity=(0.0, 0.0), backend=backend, precision=precision,
                    forces=(Vortex(**{"strength": 400.0, "radius": 0.4, **vortex}),))
    sim = Simulation(cfg)
    sim.load_image(_ring())
    return sim


def _assert_same(a, b, maps=("image", "speed", "move")):
    """The two simulations' states are the same bytes, map by map."""
    for name in maps:
        assert getattr(a, f"read_{name}")().tobytes() == getattr(b, f"read_{name}")().tobytes(), name


def _angular_momentum(sim):
    """Sum over particles of (r × v)_z on screen (y down: counter-clockwise is negative)."""
    ys, xs = np.nonzero(sim.read_image()[..., 3])
    v = sim.read_speed()[ys, xs]
    rx, ry = xs + 0.5 - W / 2, ys + 0.5 - H / 2
    return float((rx * v[:, 1] - ry * v[:, 0]).sum())


def test_vortex_is_a_registered_kind():
    assert KINDS["vortex"] is Vortex


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_it_turns_sand_counter_clockwise_and_keeps_every_grain(backend, precision, closing):
    sim = closing(_sim(backend, precision))
    before = _colours(sim)
    sim.step(60)
    assert _angular_momentum(sim) < 0            # counter-clockwise on screen, y down
    sim.step(120)
    assert np.array_equal(_colours(sim), before)


@pytest.mark.needs_numba
def test_a_negative_strength_turns_it_the_other_way(closing):
    sim = closing(_sim("cpu", strength=-400.0))
    sim.step(60)
    assert _angular_momentum(sim) > 0


@pytest.mark.needs_numba
def test_pull_draws_sand_toward_the_centre(closing):
    spread = []
    for pull in (0.0, 1.0):
        sim = closing(_sim("cpu", pull=pull))
        sim.step(240)
        ys, xs = np.nonzero(sim.read_image()[..., 3])
        spread.append(np.hypot(xs + 0.5 - W / 2, ys + 0.5 - H / 2).mean())
    assert spread[1] < spread[0] - 2.0


@pytest.mark.needs_numba
def test_nothing_outside_its_radius_region_or_lifetime_moves(closing):
    img = _ring()
    img[2, 2] = img[93, 93] = (9, 9, 9, 255)         # beyond the radius
    cfg = SimConfig(width=W, height=H, gravity=(0.0, 0.0), backend="cpu",
                    forces=(Vortex(400.0, radius=0.3, region=Region((0.0, 0.0, 0.5, 1.0)), duration=0.25),))
    sim = closing(Simulation(cfg))
    sim.load_image(img)
    sim.step(1)
    speed = sim.read_speed()
    assert (speed[2, 2] == 0).all() and (speed[93, 93] == 0).all()
    # (a step's pushes reach one pixel: column 48 may take one from column 47)
    assert (speed[:, 49:] == 0).all(), "the right half lies outside its region"
    assert (speed[:, :48] != 0).any()
    sim.step(29)
    sim.step(60)                                      # past its quarter second: no more gain
    moving = sim.read_speed().copy()
    sim.step(1)
    assert np.abs(sim.read_speed()).sum() <= np.abs(moving).sum()


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", ["gl", "cpu"])
def test_backends_agree_with_the_reference_bit_for_bit(backend, precision, closing):
    sims = [closing(_sim(b, precision, pull=0.3)) for b in (backend, "numpy")]
    for _ in range(3):
        for sim in sims:
            sim.step(40)
        _assert_same(*sims)


def test_a_scene_file_takes_it_and_refuses_bad_values():
    scene = parse_scene({"canvas": {"width": 64, "height": 48},
                         "forces": [{"kind": "vortex", "strength": 300, "center": [0.3, 0.6], "radius": 0.2,
                                     "pull": 0.5}]}, "test")
    (vortex,) = scene.config.forces
    assert vortex == Vortex(300.0, center=(0.3, 0.6), radius=0.2, pull=0.5)
    for bad, says in (({"radius": 0}, "radius must be > 0"), ({"pull": 2}, "pull"),
                      ({"center": [0.5]}, "center"), ({"strength": float("nan")}, "strength")):
        entry = {"kind": "vortex", "strength": 300, **bad}
        with pytest.raises(SceneError, match=says):
            parse_scene({"canvas": {"width": 64, "height": 48}, "forces": [entry]}, "test")


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", ["gl", "cpu"])
def test_leaving_out_settled_sand_never_changes_what_it_does(backend, precision, closing):
    """A vortex over a resting heap, with and without skipping: the same bytes (its record is
    what a settled region's fixed point depends on, settling.py)."""
    img = _ring()
    img[80:, :] = (120, 90, 40, 255)          # a floor of sand that rests under gravity
    sims = []
    for skip in (True, False):
        cfg = SimConfig(width=W, height=H, gravity=(0.0, 200.0), backend=backend, precision=precision,
                        sliding=True, resting=True, skip_idle=skip,
                        forces=(Vortex(300.0, center=(0.5, 0.35), radius=0.3, pull=0.5, start=0.2),))
        sims.append(closing(Simulation(cfg)))
        sims[-1].load_image(img)
    for _ in range(4):
        for sim in sims:
            sim.step(60)
        _assert_same(*sims, maps=("image", "speed"))
    if precision == "float":    # (in rgba8 it acts in kicks: its record changes, so every step runs)
        assert sims[0].active_fraction() < 1.0, "nothing was left out: the comparison is empty"
