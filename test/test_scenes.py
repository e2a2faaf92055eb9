"""Scene files: every built-in one loads and runs; bad ones are refused with
the file, the key path and what is accepted."""

from pathlib import Path

import numpy as np
import pytest

from pixelsand_ros.scenes import SceneError, SceneRunner, builtin_scenes, load_scene, load_scene_file, parse_scene
from pixelsand_ros.config import BACKENDS
from pixelsand_ros.simulation import Simulation
from .marks import fast_only


def test_builtin_scenes_are_shipped():
    assert {"default", "fireworks", "fountain", "colorsort", "dune", "logo", "hourglass"} <= set(builtin_scenes())


@pytest.mark.slow
def test_hourglass_runs_through_the_neck_and_back_when_turned():
    """The pinned glass never moves; all the sand (99 %) runs from the upper bulb to the lower one
    before the accelerate force turns the glass over (40-80 s), and back while it does: with the
    angle of repose none clings to the glass."""
    from pixelsand_ros.images import GLASS_RGB
    scene = load_scene("hourglass").with_config(width=90, height=135)
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)

        def glass_and_lower_share():
            img = sim.read_image()
            glass = (img[..., :3] == GLASS_RGB).all(-1) & (img[..., 3] > 0)
            sand = (img[..., 3] > 0) & ~glass
            return glass, sand[sim.height // 2:].sum() / sand.sum()

        glass0, lower0 = glass_and_lower_share()
        shares = []
        for until in (39.5, 79.5):
            while sim.sim_time < until:
                runner.advance(0.25)
            glass, lower = glass_and_lower_share()
            assert np.array_equal(glass, glass0)
            shares.append(lower)
    assert lower0 == 0 and shares[0] >= 0.99 and shares[1] <= 0.01, shares


@pytest.mark.parametrize("name", builtin_scenes())
def test_builtin_scene_runs_and_keeps_its_sand(name):
    scene = load_scene(name).with_config(width=96, height=72)
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        start = sim.read_image()
        runner = SceneRunner(scene, sim)
        for _ in range(60):
            runner.advance(1 / 30)
        # every grain is accounted for: what was there, plus what emitters placed, less what left
        assert sim.particle_count() == int((start[..., 3] > 0).sum()) + runner.emitted - sim.particles_gone()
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
    ("emitters: [{rate: 10}]\n", ["emitters[0]", "needs rect"]),
    ("forces: [{kind: collect, strength: 10}]\n", ["forces[0]", "needs a target"]),
    ("forces: [{kind: collect, strength: 10, target: builtin:logo, cell: 3}]\n", ["cell does not apply to collect"]),
    ("emitters: [{rect: [0.5, 0.1, 0.2, 0.3], rate: 10}]\n", ["emitters[0].rect", "x0 < x1"]),
    ("emitters: [{rect: [0, 0, 1, 1], rate: -1}]\n", ["emitters[0].rate"]),
    ("emitters: [{rect: [0, 0, 1, 1], rate: 5, colors: [[300, 0, 0], [0, 0, 0]]}]\n", ["emitters[0].colors"]),
    ("emitters: [{rect: [0, 0, 1, 1], rate: 5, speed: [1000.0, 0.0]}]\n", ["emitters[0].speed", "max_speed"]),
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
    with pytest.raises(SceneError, match="built-in: .*default.*fireworks"):
        load_scene("nope")


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("precision", fast_only(["float", "rgba8"], {"float"}))
def test_emitters_agree_between_backends_and_count_exactly(precision):
    scene = load_scene("fountain").with_config(width=80, height=60, precision=precision)
    results = []
    for backend in BACKENDS:
        with Simulation(scene.with_config(backend=backend).config) as sim:
            sim.load_image(scene.initial_image())
            runner = SceneRunner(scene, sim)
            for _ in range(45):
                runner.advance(1 / 30)
                assert sim.particle_count() == runner.emitted - sim.particles_gone()
            results.append((sim.read_image().tobytes(), runner.emitted, sim.particles_gone()))
    assert results[0] == results[1] == results[2]
    assert results[0][1] > 0 and results[0][2] > 0


def test_emitter_rate_and_window(tmp_path):
    path = _write(tmp_path, "canvas: {width: 64, height: 64}\nimage: builtin:empty\ngravity: [0, 0]\n"
                            "emitters: [{rect: [0, 0, 1, 1], rate: 300, start: 0.5, stop: 1.5}]\n")
    scene = load_scene_file(path)
    with Simulation(scene.config) as sim:
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        for _ in range(15):
            runner.advance(1 / 30)
        assert runner.emitted == 0                  # not started at 0.5 s
        for _ in range(60):
            runner.advance(1 / 30)
        # 300/s for one second; a few land on a pixel already taken
        assert 280 <= runner.emitted <= 300 and sim.particle_count() == runner.emitted


@pytest.mark.parametrize("name", fast_only(["fountain", "default"], {"fountain"}))
def test_emitters_and_timed_explosions_keep_to_the_simulated_time_stepped(name):
    """A frame capped so that half its time is dropped emits and explodes for the half it steps:
    at the same simulated time, a run that drops half of every frame has emitted as much and
    fired the same explosions as one that drops nothing."""
    scene = load_scene(name).with_config(width=160, height=120, backend="numpy" if name == "default" else "cpu")
    per_frame = round(scene.config.max_speed / 30)
    figures = []
    for cap, frames in ((None, 90), (per_frame // 2, 180)):
        with Simulation(scene.config) as sim:
            sim.load_image(scene.initial_image())
            runner = SceneRunner(scene, sim)
            dropped = sum(runner.advance(1 / 30, max_substeps=cap).dropped_s for _ in range(frames))
            figures.append((sim.steps, dropped, runner.emitted, runner.exploded))
    (steps, dropped_none, emitted, exploded), (capped_steps, dropped, capped_emitted, capped_exploded) = figures
    assert steps == capped_steps and dropped_none == 0 and dropped == pytest.approx(steps / scene.config.max_speed)
    assert abs(capped_emitted - emitted) <= 0.01 * emitted and capped_exploded == exploded
    assert (emitted > 500) if name == "fountain" else (exploded >= 1)


def test_a_scene_with_walls_puts_them_up_and_moves_the_sand_under_them(tmp_path, closing):
    """``walls:`` (a PNG beside the scene file, opaque = wall) compiles the wall rule in; the scene's
    runner sets them, and the sand of its image that lies on them moves off, counted."""
    from pixelsand_ros.images import write_png
    walls = np.zeros((30, 40, 4), np.uint8)
    walls[20, 5:35, 3] = 255           # a shelf
    walls[0:4, 0:40, 3] = 255          # over the top of the poured column
    write_png(tmp_path / "walls.png", walls)
    (tmp_path / "s.yaml").write_text("canvas: {width: 40, height: 30}\nimage: builtin:pour\nwalls: walls.png\n"
                                     "sliding: true\n")
    scene = load_scene_file(tmp_path / "s.yaml")
    assert scene.config.walls and scene.walls == str(tmp_path / "walls.png")
    sim = closing(Simulation(scene.with_config(backend="numpy").config))
    sim.load_image(scene.initial_image())
    count = sim.particle_count()
    runner = SceneRunner(scene, sim)
    assert (sim.walls == (walls[..., 3] > 0)).all()
    assert sim.displaced > 0 and sim.particle_count() == count
    for _ in range(30):
        runner.advance(1 / 30)
    img = sim.read_image()
    assert not img[sim.walls, 3].any() and sim.particle_count() == count
    assert img[:20, 5:35, 3].any(), "the shelf holds nothing"


def test_a_scene_whose_walls_file_is_missing_says_so(tmp_path):
    (tmp_path / "s.yaml").write_text("walls: nowhere.png\n")
    with pytest.raises(SceneError, match="walls: .*nowhere.png"):
        load_scene_file(tmp_path / "s.yaml")


def test_a_scene_drives_its_bodies_along_their_paths(closing):
    """The sandbox's rover starts where its path starts, is at each waypoint when the scene's time
    reaches it, and the sand is all there at every frame."""
    scene = load_scene("sandbox")
    assert scene.config.walls and [b.name for b in scene.bodies] == ["rover"]
    sim = closing(Simulation(scene.with_config(backend="numpy").config))
    sim.load_image(scene.initial_image())
    runner = SceneRunner(scene, sim)
    count = sim.particle_count()
    rover = scene.bodies[0]
    assert np.allclose(sim.bodies["rover"], rover.at(0, sim.width, sim.height))
    for _ in range(6 * 30):
        runner.advance(1 / 30)
        assert sim.particle_count() == count
    assert np.allclose(sim.bodies["rover"], rover.at(2, sim.width, sim.height), atol=1.0)    # at t = 6 s
    assert sim.displaced > 0 and not sim.read_image()[sim.blocked, 3].any()


@pytest.mark.parametrize("bodies, says", [
    ("[{name: a}]", "needs a name and a footprint"),
    ("[{name: a, footprint: [[0, 0], [1, 1]]}]", "3 to"),
    ("[{name: a, footprint: [[0, 0], [0.2, 0], [0.1, 0.2]], path: [[1.0, 0, 0], [0.5, 0, 0]]}]", "increasing"),
    ("[{name: a, footprint: [[0, 0], [0.2, 0], [0.1, 0.2]], path: [[0, 0]]}]", "waypoints"),
    ("[{name: a, footprint: [[0, 0], [0.2, 0], [0.1, 0.2]]}, {name: a, footprint: [[0, 0], [0.2, 0], [0.1, 0.2]]}]",
     "same name"),
    ("[{name: a, footprint: [[0, 0], [0.2, 0], [0.1, 0.2]], speed: 3}]", "unknown key 'speed'"),
])
def test_bad_bodies_in_a_scene_say_where_and_what(tmp_path, bodies, says):
    (tmp_path / "s.yaml").write_text(f"driven_bodies: {bodies}\n")
    with pytest.raises(SceneError, match=says):
        load_scene_file(tmp_path / "s.yaml")


@pytest.mark.parametrize("doc, opening", [("README.md", "# my_scene.yaml\n"), ("docs/SCENES.md", "name: my-scene\n")])
def test_the_docs_scene_examples_parse(doc, opening):
    """The scene files the README and docs/SCENES.md show are scenes the parser takes."""
    import re
    from pixelsand_ros.yaml12 import read_yaml
    text = (Path(__file__).resolve().parents[1] / doc).read_text()
    example = re.search("```yaml\n" + re.escape(opening) + "(.*?)```", text, re.S)
    assert example, f"no scene example in {doc}"
    scene = parse_scene(read_yaml(opening + example.group(1)), doc)
    assert scene.config.repose_angle == 32.0 and scene.config.sliding and scene.config.resting
