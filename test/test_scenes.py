"""Scene files: every built-in one loads and runs; bad ones are refused with
the file, the key path and what is accepted."""

import numpy as np
import pytest

from pixelsand_ros.scenes import SceneError, SceneRunner, builtin_scenes, load_scene, load_scene_file
from pixelsand_ros.simulation import Simulation


def test_builtin_scenes_are_shipped():
    assert {"default", "fireworks"} <= set(builtin_scenes())


@pytest.mark.parametrize("name", builtin_scenes())
def test_builtin_scene_runs_and_keeps_its_sand(name):
    scene = load_scene(name).with_config(width=96, height=72)
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        start = sim.read_image()
        runner = SceneRunner(scene, sim)
        for _ in range(60):
            runner.advance(1 / 30)
        assert sim.particle_count() == int((start[..., 3] > 0).sum())   # closed scenes keep every grain
        assert not np.array_equal(sim.read_image(), start)


def _write(tmp_path, text):
    path = tmp_path / "scene.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text,words", [
    ("gravty: [0, 1]\n", ["scene.yaml", "gravty", "accepted:", "gravity"]),
    ("canvas: {width: 10, hieght: 5}\n", ["scene.yaml", "canvas", "hieght", "accepted: width, height"]),
    ("max_speed: fast\n", ["scene.yaml", "max_speed", "must be a number"]),
    ("max_speed: 0.5\n", ["scene.yaml", "max_speed must be in [1, 100000]"]),
    ("gravity: [1, 2, 3]\n", ["scene.yaml", "gravity", "two numbers"]),
    ("borders: [closed, lava, open, open]\n", ["scene.yaml", "borders", "closed, open, bounce"]),
    ("explosions: [{at: 1, x: 0.5, y: 0.5, strength: 10}]\n", ["scene.yaml", "explosions[0]", "missing radius"]),
    ("explosions: [{at: 1, x: 0.5, y: 0.5, strength: 10, radius: 0.1, size: 3}]\n",
     ["scene.yaml", "explosions[0]", "unknown key 'size'"]),
    ("explosions: [{at: 1, x: 0.5, y: 0.5, strength: 10, radius: -1}]\n", ["explosions[0]", "radius"]),
    ("- just a list\n", ["scene.yaml", "mapping"]),
    ("canvas: {width: 10\n", ["scene.yaml", "not valid YAML"]),
])
def test_bad_scene_file_says_where_and_what(tmp_path, text, words):
    with pytest.raises(SceneError) as err:
        load_scene_file(_write(tmp_path, text))
    for word in words:
        assert word in str(err.value), str(err.value)


def test_scene_file_with_its_own_png(tmp_path):
    from pixelsand_ros.images import write_png
    img = np.zeros((20, 30, 4), np.uint8)
    img[5:10, 5:25] = (10, 200, 30, 255)
    write_png(tmp_path / "logo.png", img)
    scene = load_scene(str(_write(tmp_path, "canvas: {width: 30, height: 20}\nimage: logo.png\nsliding: true\n")))
    np.testing.assert_array_equal(scene.initial_image(), img)
    assert scene.config.sliding and scene.name == "scene"


def test_unknown_scene_name():
    with pytest.raises(SceneError, match="built-in: default, fireworks"):
        load_scene("nope")
