"""Forces beyond gravity and explosions: each does what it says, measured on
the state, on both backends, and the backends agree."""

import numpy as np
import pytest

from pixelsand_ros.config import BACKENDS, PRECISIONS
from pixelsand_ros.forces import Accelerate, ColorSort, Pin, Region
from pixelsand_ros.tools.invariants import InvariantMonitor, unique_colours
from pixelsand_ros.scenes import SceneError, load_scene_file
from pixelsand_ros.simulation import SimConfig, Simulation


def _one(w, h, x, y, rgb):
    img = np.zeros((h, w, 4), np.uint8)
    img[y, x] = (*rgb, 255)
    return img


def _position(sim):
    ys, xs = np.nonzero(sim.read_image()[..., 3])
    return xs[0] + 0.5 + sim.read_move()[ys[0], xs[0], 0], ys[0] + 0.5 + sim.read_move()[ys[0], xs[0], 1]


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_color_sort_brings_a_grain_to_its_colours_place(backend, precision):
    w, h = 100, 80
    rgb = (51, 204, 0)                       # target ((1 - 0.2)·W, (1 - 0.8)·H) = (80, 16)
    cfg = SimConfig(width=w, height=h, gravity=(0.0, 0.0), backend=backend, precision=precision,
                    forces=(ColorSort(120.0),))
    with Simulation(cfg) as sim:
        sim.load_image(_one(w, h, 10, 70, rgb))
        sim.step(240)                # 1 s: 88 px off, under strength: speed = distance, 1 - 1/e of the way
        x1, y1 = _position(sim)
        sim.step(5 * 240)            # it slows as it arrives
        x, y = _position(sim)
    assert np.hypot(x1 - 10.5, y1 - 70.5) >= 0.9 * 88.0 * (1 - np.exp(-1.0))
    assert abs(x - 80.0) <= 1.5 and abs(y - 16.0) <= 1.5


@pytest.mark.parametrize("backend", BACKENDS)
def test_color_sort_acts_only_in_its_region_and_lifetime(backend):
    w, h = 100, 80
    region = Region((0.0, 0.0, 0.5, 1.0))
    cfg = SimConfig(width=w, height=h, gravity=(0.0, 0.0), backend=backend,
                    forces=(ColorSort(120.0, region, start=0.0, duration=0.25),))
    with Simulation(cfg) as sim:
        img = _one(w, h, 10, 40, (0, 128, 0))
        img[40, 70] = (0, 128, 0, 255)         # outside the region: never pulled
        sim.load_image(img)
        sim.step(240)
        speed = sim.read_speed()
        ys, xs = np.nonzero(sim.read_image()[..., 3])
        assert 70 in xs and (speed[40, 70] == 0).all()
        moved = [(x, y) for x, y in zip(xs, ys) if x != 70]
        assert moved and moved[0][0] > 10 + 20       # pulled right for a quarter second...
        x_then = moved[0][0]
        sim.step(240)
        ys, xs = np.nonzero(sim.read_image()[..., 3])
        # ...then coasting at the speed it had (no force, no gravity): still moving right
        assert max(x for x in xs if x != 70) >= x_then


def _agree_with_invariants(closing, mask, precision, gravity, force, steps=150):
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


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("jitter", [0.0, 2.0])
@pytest.mark.parametrize("precision", PRECISIONS)
def test_color_sort_backends_agree_and_invariants_hold(precision, jitter, closing):
    mask = np.random.default_rng(4).random((48, 64)) < 0.2
    _agree_with_invariants(closing, mask, precision, (0.0, 50.0),
                           ColorSort(90.0, Region((0.1, 0.0, 0.9, 1.0), (0.0, 0.02, 0.0, -0.02)), jitter=jitter))


def test_color_sort_jitter_lets_head_on_grains_slip_past():
    """Without jitter most of the confetti jams where grains bound for opposite
    places meet; with a random sideways component twice the pull, nearly all of it arrives."""
    from pixelsand_ros.images import builtin
    far = {}
    for jitter in (0.0, 2.0):
        cfg = SimConfig(width=96, height=72, gravity=(0.0, 0.0), seed=5, forces=(ColorSort(60.0, jitter=jitter),))
        with Simulation(cfg) as sim:
            sim.load_image(builtin("confetti", 96, 72, 5))
            sim.step(8 * 240)
            img = sim.read_image()
        ys, xs = np.nonzero(img[..., 3])
        tx, ty = (1 - img[ys, xs, 0] / 255) * 96, (1 - img[ys, xs, 1] / 255) * 72
        far[jitter] = float(np.mean(np.hypot(xs + 0.5 - tx, ys + 0.5 - ty) > 4))
    assert far[2.0] < 0.1 and far[0.0] > 3 * far[2.0], far


@pytest.mark.parametrize("text,word", [
    ("forces: [{kind: gust, strength: 1}]\n", "must be one of color_sort"),
    ("forces: [{kind: color_sort}]\n", "needs strength"),
    ("forces: [{kind: color_sort, strength: 10, region: {rect: [0.5, 0, 0.2, 1]}}]\n", "x0 < x1"),
    ("forces: [{kind: color_sort, strength: 10, region: {size: 3}}]\n", "unknown key 'size'"),
    ("forces: [{kind: color_sort, strength: -5}]\n", "strength"),
    ("forces: [{kind: color_sort, strength: 5, jitter: 20.0}]\n", "jitter"),
    ("forces: [{kind: noise_wind, strength: 5, jitter: 0.5}]\n", "jitter does not apply to noise_wind"),
    ("forces: [{kind: accelerate}]\n", "either vector"),
    ("forces: [{kind: accelerate, vector: [0, 1], angle: 1.0, magnitude: 3}]\n", "either vector"),
    ("forces: [{kind: accelerate, angle: 1.0}]\n", "either vector"),
    ("forces: [{kind: accelerate, strength: 3, vector: [0, 1]}]\n", "strength does not apply to accelerate"),
    ("forces: [{kind: pin, color: [1, 2]}]\n", "three integers"),
    ("forces: [{kind: pin, color: [0, 0, 300]}]\n", "three integers"),
    ("forces: [{kind: pin, cell: 4}]\n", "cell does not apply to pin"),
])
def test_bad_force_in_scene_file(tmp_path, text, word):
    path = tmp_path / "f.yaml"
    path.write_text(text)
    with pytest.raises(SceneError, match=word) as err:
        load_scene_file(path)
    assert "forces[0]" in str(err.value)


def test_bad_force_in_config():
    with pytest.raises(ValueError, match="forces"):
        SimConfig(forces=("wind",))
    with pytest.raises(ValueError, match="color_sort up to 1"):
        SimConfig(forces=(ColorSort(1.0), ColorSort(2.0)))
    with pytest.raises(ValueError, match="accelerate up to 4"):
        SimConfig(forces=tuple(Accelerate(vector=(0.0, 1.0)) for _ in range(5)))


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_noise_wind_backends_agree_and_invariants_hold(precision, closing):
    from pixelsand_ros.forces import NoiseWind
    mask = np.random.default_rng(6).random((48, 64)) < 0.3
    _agree_with_invariants(closing, mask, precision, (0.0, 60.0),
                           NoiseWind(200.0, cell=12, angle=0.3,
                                     region=Region((0.0, 0.2, 1.0, 1.0), (0.0, -0.05, 0.0, 0.0))))


def test_noise_wind_gathers_sand_in_its_tracks_and_blows_along():
    from pixelsand_ros.forces import NoiseWind
    w, h = 128, 96
    wind = NoiseWind(300.0, cell=32, angle=0.0)
    tracks = wind.noise(w, h) == 0
    rng = np.random.default_rng(1)
    mask = rng.random((h, w)) < 0.05
    with Simulation(SimConfig(width=w, height=h, gravity=(0.0, 0.0), forces=(wind,))) as sim:
        sim.load_image(unique_colours(mask))
        before = tracks[mask].mean()
        sim.step(200)
        filled = sim.read_image()[..., 3] > 0
        speed = sim.read_speed()[filled]
    assert tracks[filled].mean() > 1.4 * before          # sand collects in the carved tracks (0.25 -> 0.41)
    assert speed[:, 0].mean() > 20                        # and the wind (angle 0: +x) blows it along


def test_noise_wind_from_a_point_blows_outward():
    """In the tracks (n = 0) the field is the wind alone: strength away from the point."""
    from pixelsand_ros.forces import NoiseWind
    wind = NoiseWind(100.0, cell=8, point=(0.5, 0.5))
    field, tracks = wind.field(64, 64), wind.noise(64, 64) == 0
    ys, xs = np.nonzero(tracks)
    away = np.stack([xs + 0.5 - 32.0, ys + 0.5 - 32.0], -1)
    away /= np.linalg.norm(away, axis=-1, keepdims=True)
    np.testing.assert_allclose(field[ys, xs], 100.0 * away, atol=1e-3)
    assert len(xs) > 100


def test_noise_wind_in_a_scene_file(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text("forces: [{kind: noise_wind, strength: 100, cell: 8, point: [0.5, 0.5]}]\n")
    wind = load_scene_file(path).config.forces[0]
    assert wind.kind == "noise_wind" and wind.point == (0.5, 0.5) and wind.cell == 8
    path.write_text("forces: [{kind: color_sort, strength: 100, cell: 8}]\n")
    with pytest.raises(SceneError, match="cell does not apply to color_sort"):
        load_scene_file(path)


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_collect_backends_agree_and_invariants_hold(precision, closing):
    from pixelsand_ros.forces import Collect
    mask = np.random.default_rng(8).random((48, 64)) < 0.15
    _agree_with_invariants(closing, mask, precision, (0.0, 0.0), Collect("builtin:heap", 200.0, brake=20.0))


def test_collect_gathers_scattered_sand_into_the_target():
    from pixelsand_ros.forces import Collect
    from pixelsand_ros.images import scatter
    force = Collect("builtin:logo", 220.0, brake=25.0)
    inside = force.inside(160, 120)
    img = scatter(160, 120, seed=2)
    before = inside[img[..., 3] > 0].mean()
    with Simulation(SimConfig(width=160, height=120, gravity=(0.0, 0.0), forces=(force,))) as sim:
        sim.load_image(img)
        sim.step(3 * 240)
        filled = sim.read_image()[..., 3] > 0
        speed = np.hypot(*sim.read_speed()[filled & inside].T)
    assert inside[filled].mean() > 2 * before          # most sand now sits in the picture
    assert np.median(speed) <= 1.1 * 220.0 / 25.0        # and creeps inward at most strength/brake there


def test_nearest_target_is_the_euclidean_one():
    from pixelsand_ros.forces import nearest_target
    inside = np.zeros((40, 50), bool)
    inside[10:14, 30:36] = True
    inside[30, 5] = True
    near = nearest_target(inside)
    ty, tx = np.nonzero(inside)
    for y, x in ((0, 0), (39, 49), (20, 20), (25, 10)):
        d = np.hypot(tx - x, ty - y)
        assert np.hypot(near[y, x, 0] - x, near[y, x, 1] - y) <= d.min() + 1.0


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", PRECISIONS)
def test_several_field_forces_compose_in_order_and_backends_agree(precision, closing):
    from pixelsand_ros.forces import Collect, NoiseWind, Region
    mask = np.random.default_rng(5).random((40, 56)) < 0.2
    forces = (NoiseWind(150.0, cell=12, angle=0.3, seed=1),
              Collect("builtin:heap", 120.0, brake=10.0, region=Region((0.0, 0.0, 0.7, 1.0)), start=0.05),
              NoiseWind(90.0, cell=20, point=(0.5, 0.5), seed=2, duration=0.3))
    _agree_with_invariants(closing, mask, precision, (0.0, 40.0), forces)


def test_the_order_of_field_forces_is_the_order_given():
    """A brake then a pull differs from a pull then a brake... but fields compose as multiply
    (brakes, in order) then add (pulls, in order): the same set gives the same result."""
    from pixelsand_ros.forces import Collect, NoiseWind
    mask = np.random.default_rng(2).random((30, 40)) < 0.2
    a, b = NoiseWind(150.0, cell=10, seed=3), Collect("builtin:heap", 100.0, brake=20.0)
    out = []
    for forces in ((a, b), (b, a), (a,)):
        with Simulation(SimConfig(width=40, height=30, gravity=(0.0, 0.0), forces=forces)) as sim:
            sim.load_image(unique_colours(mask))
            sim.step(60)
            out.append(sim.read_speed())
    assert not np.array_equal(out[0], out[2])                       # the second field acts
    np.testing.assert_allclose(out[0], out[1], atol=1e-3)           # sums of pulls: order only rounds


def test_too_many_field_forces_are_refused():
    from pixelsand_ros.forces import NoiseWind
    with pytest.raises(ValueError, match="noise_wind and collect up to 8 together"):
        SimConfig(forces=tuple(NoiseWind(1.0, seed=i) for i in range(9)))


@pytest.mark.needs_gl
@pytest.mark.needs_numba
# -- accelerate and pin ---------------------------------------------------------------
@pytest.mark.parametrize("precision", PRECISIONS)
def test_accelerate_and_pin_backends_agree_and_invariants_hold(precision, closing):
    mask = np.random.default_rng(8).random((48, 64)) < 0.25
    forces = (Accelerate(vector=(150.0, -40.0), region=Region((0.0, 0.0, 0.5, 1.0), (0.0, 0.0, 0.3, 0.0))),
              Accelerate(angle=2.5, magnitude=90.0, start=0.2, duration=0.3),
              Pin(region=Region((0.4, 0.7, 0.6, 1.0))),
              Pin(color=(0, 0, 0), start=0.1))     # unique_colours gives no pixel this colour: pins nothing
    _agree_with_invariants(closing, mask, precision, (0.0, 120.0), forces, steps=200)


@pytest.mark.parametrize("precision", PRECISIONS)
@pytest.mark.parametrize("backend", BACKENDS)
def test_accelerate_is_uniform_acceleration_inside_its_region(backend, precision):
    """A grain inside the region falls as ½·a·t², one outside stays; the polar
    form gives the same state as the vector form."""
    w, h, a = 64, 200, 80.0
    img = _one(w, h, 10, 2, (200, 10, 10))
    img[2, 50] = (10, 200, 10, 255)
    states = []
    for form in ({"vector": (0.0, a)}, {"angle": np.pi / 2, "magnitude": a}):
        region = Region((0.0, 0.0, 0.5, 1.0))
        cfg = SimConfig(width=w, height=h, gravity=(0.0, 0.0), backend=backend, precision=precision,
                        forces=(Accelerate(region=region, **form),))
        with Simulation(cfg) as sim:
            sim.load_image(img)
            sim.step(int(2 * sim.config.max_speed))        # 2 s
            out = sim.read_image()
            states.append((out, sim.read_speed()))
    ys, xs = np.nonzero(out[..., 3])
    fell = dict(zip(xs, ys))
    assert fell[50] == 2                                   # outside the region: untouched
    assert abs(fell[10] - (2 + 0.5 * a * 2.0 ** 2)) <= (3 if precision == "float" else 8)
    speed = states[0][1][fell[10], 10, 1]
    assert abs(speed - a * 2.0) <= (0.5 if precision == "float" else 240 / 127 * 2)
    np.testing.assert_allclose(states[0][0], states[1][0], atol=0)
    np.testing.assert_allclose(states[0][1], states[1][1], atol=1e-3)


def test_small_accelerate_is_not_lost_in_8_bit():
    """3 px/s² is 0.0066 speed codes a step at max_speed 240: carried, not rounded away."""
    cfg = SimConfig(width=64, height=16, gravity=(0.0, 0.0), precision="rgba8",
                    forces=(Accelerate(vector=(3.0, 0.0)),))
    with Simulation(cfg) as sim:
        sim.load_image(_one(64, 16, 2, 8, (9, 9, 9)))      # 24 px to travel, 61 to the wall
        sim.step(4 * 240)                                  # 4 s: 12 px/s
        v = sim.read_speed()[np.nonzero(sim.read_image()[..., 3])][0]
    assert abs(v[0] - 12.0) <= 240 / 127 and v[1] == 0


@pytest.mark.parametrize("backend", BACKENDS)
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
