"""A scene's emitters and timed explosions by name (scene_elements.py): names given or made by
place, unique; every setting of each a parameter, checked as the scene file's entry is; a change
takes effect on the running scene, and a value set and set back leaves the frames unchanged."""

from dataclasses import replace

import numpy as np
import pytest

from pixelsand_ros import scene_elements
from pixelsand_ros.scenes import SceneError, SceneRunner, load_scene_file
from pixelsand_ros.simulation import Simulation

SCENE = ("canvas: {width: 64, height: 48}\nimage: builtin:empty\nseed: 3\n"
         "emitters:\n  - {name: pour, rect: [0.4, 0.0, 0.6, 0.1], rate: 400, speed: [0, 50]}\n"
         "  - {rect: [0.0, 0.0, 0.1, 0.1], rate: 50}\n"
         "explosions:\n  - {name: boom, at: 0.5, x: 0.5, y: 0.9, strength: 600, radius: 0.2, every: 0.5}\n")


def _loaded(folder, text: str, name: str = "s.yaml"):
    """The scene of ``text``, read from a file, on the numpy reference."""
    (folder / name).write_text(text)
    return load_scene_file(folder / name).with_config(backend="numpy")


@pytest.fixture
def scene(tmp_path):
    return _loaded(tmp_path, SCENE)


def _run(scene, frames: int, change=None) -> tuple[bytes, int, int]:
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        for k in range(frames):
            if change is not None and k == frames // 2:
                change(runner)
            runner.advance(1 / 30)
        return sim.read_image().tobytes(), runner.emitted, runner.exploded


def test_elements_are_named_as_given_or_by_their_place(scene):
    assert [e.name for e in scene.emitters] == ["pour", "emitter1"] and scene.explosions[0].name == "boom"
    names = scene_elements.parameters(scene)
    assert names["emitters.pour.rate"][1] == 400.0 and names["emitters.emitter1.colors"][1] == [237, 201, 150,
                                                                                                 168, 116, 70]
    assert names["explosions.boom.every"][1] == 0.5 and names["explosions.boom.enabled"][1] is True
    assert names["emitters.pour.rect"][0].name == "emitters.pour.rect"


@pytest.mark.parametrize("entries, says", [
    ("emitters: [{name: a, rect: [0, 0, 1, 1], rate: 1}, {name: a, rect: [0, 0, 1, 1], rate: 1}]", "unique"),
    ("emitters: [{name: 2fast, rect: [0, 0, 1, 1], rate: 1}]", "not starting with a digit"),
    ("emitters: [{name: a.b, rect: [0, 0, 1, 1], rate: 1}]", "letters, digits and _"),
    ("explosions: [{at: 1, x: 0, y: 0, strength: 1, radius: 1, enabled: maybe}]", "true or false"),
])
def test_bad_names_and_flags_are_refused(tmp_path, entries, says):
    (tmp_path / "bad.yaml").write_text(f"canvas: {{width: 32, height: 32}}\n{entries}\n")
    with pytest.raises(SceneError, match=says):
        load_scene_file(tmp_path / "bad.yaml")


@pytest.mark.parametrize("name, value, says", [
    ("emitters.pour.rate", -1.0, "rate must be in [0, 1000000]"),
    ("emitters.pour.rect", [0.5, 0.0, 0.4, 1.0], "0 <= x0 < x1 <= 1"),
    ("emitters.pour.speed", [0.0, 1e3], "at most max_speed"),
    ("emitters.pour.colors", [1, 2, 3], "two RGB ends"),
    ("emitters.pour.enabled", "no", "true or false"),
    ("explosions.boom.radius", 0.0, "must be > 0"),
    ("explosions.boom.every", 1e-9, "at least one step"),
    ("explosions.nope.radius", 1.0, "no explosion 'nope'; its explosions: boom"),
    ("emitters.pour.size", 1.0, "no such scene element parameter"),
])
def test_a_bad_value_is_refused_with_the_reason_and_nothing_changes(scene, name, value, says):
    with pytest.raises(ValueError) as err:
        scene_elements.with_parameter(scene, name, value)
    assert says in str(err.value) and str(err.value).startswith(name), err.value


def test_a_change_takes_effect_and_set_back_leaves_the_frames_as_they_were(scene):
    base = _run(scene, 60)
    pour = scene_elements.with_parameter(scene, "emitters.pour.rate", 0.0)
    there_and_back = scene_elements.with_parameter(pour, "emitters.pour.rate", 400.0)
    assert there_and_back == scene
    assert _run(scene, 60, lambda r: (setattr(r, "scene", pour), setattr(r, "scene", there_and_back))) == base
    stopped = _run(scene, 60, lambda r: setattr(r, "scene", pour))
    assert stopped[1] < base[1] and stopped[0] != base[0]
    quiet = scene_elements.with_parameter(scene, "explosions.boom.enabled", False)
    assert _run(quiet, 60)[2] == 0 and base[2] >= 3
    once = scene_elements.with_parameter(scene, "explosions.boom.every", 0.0)
    assert once.explosions[0].every is None and _run(once, 60)[2] == 1
    off = scene_elements.with_parameter(scene, "emitters.emitter1.enabled", False)
    assert _run(off, 60)[1] < base[1]
    assert _run(replace(scene, emitters=()), 60)[1] == 0


def test_an_emitter_following_a_moving_pose_keeps_its_rate_and_places_inside_the_moved_rect(tmp_path):
    """At 100 px/s, poses 10 a second: the rate per simulated second holds (±2 %) and every particle
    lands inside the rect (turned by the pose's yaw) centred where the pose is at its step; a pose
    older than a second stops it; an explosion that follows fires at the pose."""
    from pixelsand_ros.scenes import Pose
    (tmp_path / "f.yaml").write_text(
        "canvas: {width: 400, height: 240}\nimage: builtin:empty\ngravity: [0, 0]\n"
        "emitters: [{name: jet, rect: [0.0, 0.0, 0.2, 0.25], rate: 300, speed: [0, 150], follow: /jet_pose}]\n"
        "explosions: [{name: pop, at: 0.5, x: 0.0, y: 0.0, strength: 300, radius: 0.02, every: 1.0, "
        "follow: /jet_pose}]\n")
    scene = load_scene_file(tmp_path / "f.yaml").with_config(backend="numpy")
    yaw, placed, blasts = 0.5, [], []
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        stamp, explode = sim.stamp, sim.explode

        def recording_stamp(patch, x, y, speed):
            ys, xs = np.nonzero(patch[..., 3])
            placed.append((runner.scene_time, xs + x, ys + y, speed))
            return stamp(patch, x, y, speed)
        sim.stamp = recording_stamp
        sim.explode = lambda *a: (blasts.append((runner.scene_time, a[:2])), explode(*a))
        for k in range(90):                            # 3 s
            if k % 3 == 0:                             # a pose every 0.1 s, moving right at 100 px/s
                t = runner.scene_time
                runner.follow("emitters", "jet", Pose(40 + 100 * t, 60, yaw, 100, 0, t))
                runner.follow("explosions", "pop", Pose(40 + 100 * t, 60, yaw, 100, 0, t))
            runner.advance(1 / 30)
        emitted = runner.emitted
        for _ in range(60):                            # no pose for 2 s: it stops once its pose is a second old
            runner.advance(1 / 30)
        assert runner.emitted - emitted <= 300 * 1.05
        emitted_late = runner.emitted
        for _ in range(15):
            runner.advance(1 / 30)
        assert runner.emitted == emitted_late
    assert abs(emitted - 300 * 3) <= 0.02 * 900, emitted
    c, s = np.cos(yaw), np.sin(yaw)
    for t, xs, ys, speed in placed[:90]:
        cx, cy = 40 + 100 * t, 60
        u, v = c * (xs + 0.5 - cx) + s * (ys + 0.5 - cy), -s * (xs + 0.5 - cx) + c * (ys + 0.5 - cy)
        assert np.all(np.abs(u) <= 40 + 1) and np.all(np.abs(v) <= 30 + 1), t       # 80×60 px, turned
        assert speed == pytest.approx((100 - 150 * s, 150 * c))
    assert [t < at <= t + 1 / 30 + 1e-9 for (t, _), at in zip(blasts, (0.5, 1.5, 2.5))] == [True] * 3
    assert all(x == pytest.approx(40 + 100 * t, abs=1e-6) for t, (x, _) in blasts[:3])


FORCES = ("canvas: {width: 48, height: 40}\nimage: builtin:pour\nseed: 2\n"
          "forces:\n  - {name: wind, kind: accelerate, vector: [90, 0], region: {rect: [0.0, 0.0, 0.5, 1.0]}}\n"
          "  - {kind: vortex, strength: 200, center: [0.5, 0.5], radius: 0.3}\n")


@pytest.fixture
def forced(tmp_path):
    return _loaded(tmp_path, FORCES)


def test_forces_are_named_and_each_field_is_a_parameter(forced):
    params = scene_elements.parameters(forced)
    assert [f.name for f in forced.named_forces] == ["wind", "force1"]
    assert params["forces.wind.vector"][1] == [90.0, 0.0] and params["forces.wind.region"][1] == [0.0, 0.0, 0.5, 1.0]
    assert params["forces.force1.radius"][1] == 0.3 and params["forces.force1.enabled"][1] is True
    assert "forces.wind.angle" not in params     # (a vector is given: no angle to set)
    changed = scene_elements.with_parameter(forced, "forces.force1.strength", 50.0)
    assert changed.config.forces[1].strength == 50.0 and changed.config.forces[0] == forced.config.forces[0]
    assert scene_elements.parameters(changed)["forces.force1.strength"][1] == 50.0
    for name, value, says in (("forces.force1.radius", -1.0, "radius"), ("forces.gust.strength", 1.0, "no force 'gust'"),
                              ("forces.wind.radius", 1.0, "accelerate force has no 'radius'"),
                              ("forces.wind.region", [0.5, 0.0, 0.5, 1.0], "x0 < x1")):
        with pytest.raises(ValueError, match=says):
            scene_elements.with_parameter(forced, name, value)


def test_a_disabled_force_is_built_in_but_never_acts(forced, tmp_path):
    off = scene_elements.with_parameter(forced, "forces.wind.enabled", False)
    assert [f.kind for f in off.config.forces] == ["accelerate", "vortex"]
    without = _loaded(tmp_path, FORCES.replace("  - {name: wind, kind: accelerate, vector: [90, 0], "
                                               "region: {rect: [0.0, 0.0, 0.5, 1.0]}}\n", ""), "none.yaml")
    assert _run(off, 20)[0] == _run(without, 20)[0] != _run(forced, 20)[0]
    on = scene_elements.with_parameter(off, "forces.wind.enabled", True)
    assert on.config.forces == forced.config.forces


def test_force_names_are_names_and_unique(tmp_path):
    for entry, says in (("{name: a, kind: pin}\n  - {name: a, kind: pin}", "forces\\[1\\].name"),
                        ("{name: 1x, kind: pin}", "letters, digits")):
        (tmp_path / "bad.yaml").write_text(f"canvas: {{width: 16, height: 16}}\nforces:\n  - {entry}\n")
        with pytest.raises(SceneError, match=says):
            load_scene_file(tmp_path / "bad.yaml")
