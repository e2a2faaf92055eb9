"""Numbers and image paths in scene files: refused at load with the key path, YAML 1.2 numbers,
periods bounded per frame."""

from __future__ import annotations

import os

import pytest

from pixelsand_ros.images import builtin, read_png, write_png
from pixelsand_ros.scenes import SceneError, SceneRunner, load_scene_file, parse_scene
from pixelsand_ros.yaml12 import read_yaml
from pixelsand_ros.simulation import Simulation


# -- scene files -----------------------------------------------------------------------
BASE = "canvas: {width: 32, height: 24}\n"


BAD_SCENES = [
    ("explosions: [{at: 1.0, x: 0.5, y: 0.5, strength: 100.0, radius: .nan}]", "explosions[0].radius"),
    ("explosions: [{at: 1.0, x: .inf, y: 0.5, strength: 100.0, radius: 0.1}]", "explosions[0].x"),
    ("explosions: [{at: 1.0, x: 5.0, y: 0.5, strength: 100.0, radius: 0.1}]", "explosions[0].x"),
    ("explosions: [{at: 1.0, x: 0.5, y: 0.5, strength: 1.0e30, radius: 0.1}]", "explosions[0].strength"),
    ("explosions: [{at: 1.0, x: 0.5, y: 0.5, strength: 100, radius: 0.1, every: 1.0e-9}]", "at least one step"),
    ("explosions: [{at: -1, x: 0.5, y: 0.5, strength: 100, radius: 0.1}]", "explosions[0].at"),
    ("emitters: [{rect: [0, 0, 0.5, 0.5], rate: 10, speed: [.nan, 0.0]}]", "emitters[0].speed"),
    ("emitters: [{rect: [0, 0, 0.5, 0.5], rate: 10, speed: [1.0e30, 0.0]}]", "emitters[0].speed"),
    ("emitters: [{rect: [0, 0, 0.5, 0.5], rate: 10, start: .nan}]", "emitters[0].start"),
    ("emitters: [{rect: [0, 0, 0.5, 0.5], rate: .inf}]", "emitters[0].rate"),
    ("emitters: [{rect: [0, 0, 0.5, 0.5], rate: 10, start: 2, stop: 1}]", "stop must come after start"),
    ("explosions: [" + ", ".join(["{at: 1, x: 0.5, y: 0.5, strength: 1, radius: 0.1}"] * 65) + "]",
     "at most 64 entries"),
    ("sliding: true\nresting: true\nrepose_angle: .nan", "repose_angle"),
    ("sliding: true\nresting: true\nrepose_angle: 30\nmaterials: [{name: g, repose_angle: .inf, colors: [[0, 0, 0], [9, 9, 9]]}]",
     "materials[0]: material 'g': repose_angle"),
    ("sliding: true\nresting: true\nrepose_angle: 30\nmaterials: [{name: g, repose_angle: 40, region: [0.5, 0, .nan, 1]}]",
     "materials[0].region"),
    ("sliding: true\nresting: true\nrepose_angle: 30\nmaterials: [{name: g, repose_angle: 40, colors: [[0, 0, 0], [9, 9, 1.0e30]]}]",
     "materials[0].colors"),
    ("sliding: true\nresting: true\nrepose_angle: 30\nmaterials: [" + ", ".join(
        f"{{name: m{i}, repose_angle: 40, region: [0, 0, 1, 1]}}" for i in range(4)) + "]", "at most 3 materials"),
]


@pytest.mark.parametrize("text,where", BAD_SCENES, ids=[w for _, w in BAD_SCENES])
def test_bad_scene_numbers_are_refused_at_load(text, where):
    with pytest.raises(SceneError) as err:
        parse_scene(read_yaml(BASE + text), "scene.yaml")
    assert str(err.value).startswith("scene.yaml: ") and where in str(err.value)


def test_scene_numbers_follow_yaml_1_2():
    scene = parse_scene(read_yaml(BASE + "max_speed: 2.4e2\nexplosions: [{at: 1e0, x: 0.5, y: 0.5, "
                                         "strength: 1e3, radius: 0.1}]\n"), "scene.yaml")
    assert scene.config.max_speed == 240.0 and scene.explosions[0].strength == 1000.0
    assert read_yaml("a: yes\nb: 1.0e30")["a"] == "yes" and read_yaml("b: 1.0e30")["b"] == 1e30


def test_a_tiny_period_is_bounded_per_frame():
    scene = parse_scene(read_yaml(BASE + "max_speed: 240.0\nexplosions: [{at: 0.0, x: 0.5, y: 0.5, strength: 50, "
                                         "radius: 0.1, every: 0.0042}]\n"), "scene.yaml")
    with Simulation(scene.config) as s:
        s.load_image(builtin("pour", 32, 24))
        runner = SceneRunner(scene, s)
        runner.advance(1.0, max_substeps=240)   # a second stepped in one stretch: 238 firings; 8 are kept
        assert (runner.exploded, runner.explosions_dropped) == (8, 238 - 8)
        runner.restart()
        runner.advance(1.0, max_substeps=4)     # 4 steps of the second: the time dropped fires nothing
        assert (runner.exploded - 8, runner.explosions_dropped) == (scene.explosions[0].fires_in(0.0, 4 / 240),
                                                                    238 - 8)


# -- image files -------------------------------------------------------------------------
def test_image_paths_say_what_they_are(tmp_path):
    (tmp_path / "dir").mkdir()
    os.mkfifo(tmp_path / "fifo")
    os.symlink(tmp_path / "loop_a", tmp_path / "loop_b")
    os.symlink(tmp_path / "loop_b", tmp_path / "loop_a")
    os.symlink(tmp_path / "missing", tmp_path / "broken")
    cases = {"dir": "is a directory", "fifo": "is not a regular file", "loop_a": "symbolic link loop",
             "broken": "broken symbolic link", "none": "does not exist"}
    for name, words in cases.items():
        with pytest.raises(ValueError) as err:
            read_png(tmp_path / name)
        assert words in str(err.value), (name, str(err.value))
    write_png(tmp_path / "ok.png", builtin("heap", 8, 6))
    assert read_png(tmp_path / "ok.png").shape == (6, 8, 4)


@pytest.mark.parametrize("text,first,again", [
    ("canvas: {width: 64, width: 80}", 1, 1), ("seed: 1\nsliding: true\n\"seed\": 2\n", 1, 3),
    ("canvas: {width: 64}\ncanvas: {height: 48}\n", 1, 2)])
def test_a_key_given_twice_is_refused_with_both_lines(tmp_path, text, first, again):
    """(YAML would keep the last silently: `{width: 64, width: 80}` gave 80)"""
    path = tmp_path / "twice.yaml"
    path.write_text(text)
    with pytest.raises(SceneError, match=f"twice.yaml.*line {again}: .*duplicate key .*first on line {first}"):
        load_scene_file(path)


def test_merge_keys_still_override_what_they_merge():
    assert read_yaml("a: &base {x: 1, y: 2}\nb:\n  <<: *base\n  x: 3\n")["b"] == {"x": 3, "y": 2}
