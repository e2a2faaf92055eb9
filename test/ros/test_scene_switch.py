"""The live ``scene`` parameter: a running node switches to another scene between two ticks, and
the new scene's frames are bit for bit those of a fresh start of it; a bad scene is refused with
the reason a start gives and the old one runs on; the parameters the scene gives follow it (the
command line's values kept); while the new scene's CPU step compiles, the old one goes on."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rcl_interfaces.msg import Parameter as ParamMsg  # noqa: E402
from rcl_interfaces.srv import ListParameters, SetParametersAtomically  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from pixelsand_ros.images import resolve_image  # noqa: E402
from pixelsand_ros.scenes import SceneRunner, load_scene  # noqa: E402
from pixelsand_ros.simulation import Simulation  # noqa: E402
from ..ros_harness import (first_frame, get_parameter, image_array, parameter_value, set_parameter,  # noqa: E402
                           stats)

#: three shipped scenes of different canvases, features and timelines
SCENES = ("colorsort", "hourglass", "fireworks")
#: a walk through every ordered pair of SCENES, starting at the first
WALK = ("hourglass", "fireworks", "colorsort", "fireworks", "hourglass", "colorsort")
FRAMES = 4
RATE = 30.0


def fresh_start(name: str, frames: int, blocked: bool = False) -> np.ndarray:
    """The canvas of a fresh start of scene ``name`` after ``frames`` frames stepped by hand
    (~/step: a frame of 1/rate s, every step of it), made with the library; with ``blocked``, its
    walls and bodies' pixels instead."""
    scene = load_scene(name)
    cfg = scene.config
    with Simulation(cfg) as sim:
        sim.load_image(resolve_image(scene.image, cfg.width, cfg.height, cfg.seed, 8192 * 8192))
        runner = SceneRunner(scene, sim)
        for _ in range(frames):
            runner.advance(1.0 / RATE, 1.0, 16)
        return sim.blocked if blocked else sim.read_image()


def _wait_running(c, node: str, scene: str, timeout: float = 60.0) -> dict:
    """The first ~/stats that says ``scene`` runs and no switch is under way."""
    def running():
        return c.received["stats"] and (lambda v: v["scene"] == scene and v["scene_next"] == "")(
            stats(c.received["stats"][-1][1]))
    c.wait_for(running, timeout, f"scene {scene} to run")
    return stats(c.received["stats"][-1][1])


def _stepped(c, node: str, frames: int) -> np.ndarray:
    """The frame published after ``frames`` frames stepped by hand (the node is paused)."""
    for _ in range(frames):
        c.received["image"].clear()
        assert c.call(Trigger, f"{node}/step", Trigger.Request()).success
        c.wait_for(lambda: c.received["image"], 10, "the stepped frame")
    return image_array(c.received["image"][-1][1])


def test_a_switch_between_shipped_scenes_is_a_fresh_start_of_the_new_one():
    """Every ordered pair of three scenes: after the switch the node runs the new scene on its own
    canvas, and its frames are byte for byte a fresh start's of that scene with the same seed."""
    with first_frame(f"scene:={SCENES[0]}", f"rate:={RATE}", name="switcher") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/switcher/stats", "stats")
        assert c.call(SetBool, "/switcher/pause", SetBool.Request(data=True)).success
        for changes, scene in enumerate(WALK, start=1):
            assert set_parameter(c, "/switcher", "scene", scene) == (True, "")
            assert get_parameter(c, "/switcher", "scene") == scene
            figures = _wait_running(c, "/switcher", scene)
            assert figures["scene_changes"] == changes and figures["paused"] == 1
            cfg = load_scene(scene).config
            assert (get_parameter(c, "/switcher", "width"), get_parameter(c, "/switcher", "height")) == \
                (cfg.width, cfg.height)
            frame = _stepped(c, "/switcher", FRAMES)
            assert frame.shape == (cfg.height, cfg.width, 4)
            assert np.array_equal(frame, fresh_start(scene, FRAMES)), f"{scene} after the switch"
        assert stats(c.received["stats"][-1][1])["errors"] == 0


def test_the_bodies_a_scene_drives_are_drawn_where_they_are():
    """The sandbox's rover drives through the sand: each stepped frame shows it (in wall_color)
    where the scene has driven it by then, as a fresh start of the scene does."""
    color = (200, 10, 20, 255)
    with first_frame("scene:=fireworks", f"rate:={RATE}", f"wall_color:=[{', '.join(map(str, color))}]",
                     name="driver") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/driver/stats", "stats")
        assert c.call(SetBool, "/driver/pause", SetBool.Request(data=True)).success
        assert set_parameter(c, "/driver", "scene", "sandbox") == (True, "")
        _wait_running(c, "/driver", "sandbox")
        shown = []
        for frames in (30, 30):
            drawn = (_stepped(c, "/driver", frames) == color).all(axis=2)
            shown.append(drawn)
            assert np.array_equal(drawn, fresh_start("sandbox", 30 * len(shown), blocked=True))
        assert not np.array_equal(*shown), "the rover did not move"


def test_a_bad_scene_is_refused_with_the_reason_a_start_gives_and_the_old_one_runs_on(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("canvas: {width: 64, height: 48}\nemitters:\n  - {rect: [0.5, 0.0, 0.4, 1.0], rate: 10}\n")
    with first_frame("scene:=fireworks", name="steady") as (_, c, first):
        c.subscribe(DiagnosticStatus, "/steady/stats", "stats")
        for scene, says in (("fireworx", "unknown scene 'fireworx'"), (str(tmp_path / "none.yaml"), "does not exist"),
                            (str(bad), "emitters[0]")):
            ok, reason = set_parameter(c, "/steady", "scene", scene)
            assert not ok and says in reason, reason
        atomic = c.call(SetParametersAtomically, "/steady/set_parameters_atomically",
                        SetParametersAtomically.Request(parameters=[
                            ParamMsg(name="scene", value=parameter_value("colorsort")),
                            ParamMsg(name="gravity", value=parameter_value([0.0, 10.0]))])).result
        assert not atomic.successful and "set it alone" in atomic.reason and "gravity" in atomic.reason
        assert get_parameter(c, "/steady", "scene") == "fireworks"
        c.received["image"].clear()
        c.wait_for(lambda: len(c.received["image"]) >= 3, 10, "frames of the old scene")
        assert (c.received["image"][-1][1].width, c.received["image"][-1][1].height) == (first.width, first.height)
        figures = _wait_running(c, "/steady", "fireworks")
        assert figures["scene_changes"] == 0 and figures["errors"] == 0


def test_a_scene_whose_image_will_not_decode_is_refused_when_it_would_be_taken(tmp_path):
    """A truncated PNG passes the header check before the reply; its decode on the making thread
    fails, and then the switch is refused with the reason (counted), `scene` goes back to the scene
    that runs, and that one runs on."""
    import io
    from PIL import Image
    buf = io.BytesIO()
    Image.fromarray(np.random.default_rng(1).integers(0, 255, (40, 60, 4), np.uint8)).save(buf, "PNG")
    (tmp_path / "broken.png").write_bytes(buf.getvalue()[:len(buf.getvalue()) // 2])
    (tmp_path / "broken.yaml").write_text("canvas: {width: 64, height: 48}\nimage: broken.png\n")
    with first_frame("scene:=fireworks", name="broken") as (_, c, first):
        c.subscribe(DiagnosticStatus, "/broken/stats", "stats")
        refused = _wait_running(c, "/broken", "fireworks")["refused"]
        assert set_parameter(c, "/broken", "scene", str(tmp_path / "broken.yaml")) == (True, "")
        c.wait_for(lambda: stats(c.received["stats"][-1][1])["refused"] > refused, 30, "the refusal")
        figures = _wait_running(c, "/broken", "fireworks")
        assert figures["scene_changes"] == 0 and figures["errors"] == 0
        assert get_parameter(c, "/broken", "scene") == "fireworks"
        c.received["image"].clear()
        c.wait_for(lambda: len(c.received["image"]) >= 3, 10, "frames of the old scene")
        assert (c.received["image"][-1][1].width, c.received["image"][-1][1].height) == (first.width, first.height)


def test_the_parameters_follow_the_scene_and_the_command_line_stays(tmp_path):
    """A switch sets what the new scene gives (its canvas, its settings, its elements' parameters);
    values given on the command line still apply, a value set live since goes back to the scene's."""
    pour = tmp_path / "pour.yaml"
    pour.write_text("canvas: {width: 80, height: 60}\nimage: builtin:empty\ngravity: [0, 200]\nseed: 11\n"
                    "emitters:\n  - {name: pour, rect: [0.4, 0.0, 0.6, 0.2], rate: 300}\n")
    with first_frame("scene:=fireworks", "seed:=5", "rate:=20.0", name="follows") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/follows/stats", "stats")
        assert set_parameter(c, "/follows", "gravity", [0.0, -50.0]) == (True, "")
        old_elements = {n for n in c.call(ListParameters, "/follows/list_parameters",
                                          ListParameters.Request()).result.names if n.startswith("explosions.")}
        assert old_elements
        assert set_parameter(c, "/follows", "scene", str(pour)) == (True, "")
        _wait_running(c, "/follows", str(pour))
        assert (get_parameter(c, "/follows", "width"), get_parameter(c, "/follows", "height")) == (80, 60)
        assert get_parameter(c, "/follows", "seed") == 5 and get_parameter(c, "/follows", "rate") == 20.0
        assert list(get_parameter(c, "/follows", "gravity")) == [0.0, 200.0]
        names = set(c.call(ListParameters, "/follows/list_parameters", ListParameters.Request()).result.names)
        assert "emitters.pour.rate" in names and not names & old_elements
        assert get_parameter(c, "/follows", "emitters.pour.rate") == 300.0
        assert set_parameter(c, "/follows", "emitters.pour.rate", 50.0) == (True, "")
        c.received["image"].clear()
        c.wait_for(lambda: c.received["image"], 10, "a frame of the new scene")
        assert (c.received["image"][-1][1].width, c.received["image"][-1][1].height) == (80, 60)


@pytest.mark.slow
def test_the_old_scene_runs_on_while_the_new_one_compiles(tmp_path, monkeypatch):
    """No compiled code cached: after the request the old scene's frames go on coming (the node
    says which scene it is making ready) until the new scene's CPU step is compiled; then the
    node runs the new scene, on the CPU backend. Nothing here depends on how long that takes."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    with first_frame("scene:=hourglass", name="coldswitch") as (_, c, first):
        c.subscribe(DiagnosticStatus, "/coldswitch/stats", "stats")
        assert set_parameter(c, "/coldswitch", "scene", "fireworks") == (True, "")
        c.wait_for(lambda: c.received["stats"] and stats(c.received["stats"][-1][1])["scene_next"] == "fireworks",
                   15, "the switch under way")
        c.received["image"].clear()
        c.wait_for(lambda: len(c.received["image"]) >= 5 or stats(c.received["stats"][-1][1])["scene_next"] == "",
                   60, "frames while the new scene compiles")
        pending = [m for _, m in c.received["image"]]
        figures = _wait_running(c, "/coldswitch", "fireworks", timeout=400)
        assert len(pending) >= 5 and all((m.width, m.height) == (first.width, first.height) for m in pending)
        assert figures["scene_changes"] == 1 and c.received["stats"][-1][1].hardware_id == "cpu"
        c.received["image"].clear()
        c.wait_for(lambda: c.received["image"], 10, "a frame of the new scene")
        assert (c.received["image"][-1][1].width, c.received["image"][-1][1].height) == (320, 240)


def test_the_walls_of_the_map_and_the_bodies_stand_on_the_new_canvas(tmp_path):
    """In the robot's world a switch keeps the world: the ~/walls map is resampled onto the new
    canvas before its first step, and the bodies stand where they stood."""
    from geometry_msgs.msg import Point32, PolygonStamped
    from nav_msgs.msg import OccupancyGrid
    from pixelsand_ros.ros.world_topics import LATCHED
    from pixelsand_ros.walls import grid, grid_mask
    from pixelsand_ros.world import World
    from ..ros_harness import Client, start_node, stop_node
    from sensor_msgs.msg import Image
    color = (200, 10, 20, 255)
    for name, (w, h) in (("small", (64, 48)), ("big", (80, 60))):
        (tmp_path / f"{name}.yaml").write_text(f"canvas: {{width: {w}, height: {h}}}\nimage: builtin:empty\n")
    proc = start_node(f"scene:={tmp_path / 'small.yaml'}", "world_frame:=map", "resolution:=0.1", "bodies:=[rover]",
                      "body_timeout:=3600.0", f"wall_color:=[{', '.join(map(str, color))}]", name="worldly")
    c = Client()
    try:
        c.subscribe(Image, "/worldly/image", "image")
        c.subscribe(DiagnosticStatus, "/worldly/stats", "stats")
        c.wait_for(lambda: c.received["image"], 30, "a frame")
        cells = np.zeros((30, 40), np.int8)    # 0.2 m cells over 8 × 6 m
        cells[4, 2:38] = 100
        msg = OccupancyGrid()
        msg.header.frame_id = "map"
        msg.info.height, msg.info.width = cells.shape
        msg.info.resolution, msg.info.origin.orientation.w = 0.2, 1.0
        msg.data = cells.reshape(-1).tolist()
        walls = c.node.create_publisher(OccupancyGrid, "/worldly/walls", LATCHED)
        walls.publish(msg)
        c.wait_for(lambda: c.received["stats"] and stats(c.received["stats"][-1][1])["walls_applied"] >= 1, 20,
                   "the walls")
        rover = PolygonStamped()    # (pixels: an empty frame_id)
        rover.polygon.points = [Point32(x=x, y=y) for x, y in ((10.0, 10.0), (20.0, 10.0), (20.0, 18.0), (10.0, 18.0))]
        c.node.create_publisher(PolygonStamped, "/worldly/bodies/rover", 10).publish(rover)
        c.wait_for(lambda: stats(c.received["stats"][-1][1])["bodies"] == 1, 20, "the rover")
        assert set_parameter(c, "/worldly", "scene", str(tmp_path / "big.yaml")) == (True, "")
        _wait_running(c, "/worldly", str(tmp_path / "big.yaml"))
        c.received["image"].clear()
        c.wait_for(lambda: c.received["image"], 10, "a frame of the new scene")
        frame = image_array(c.received["image"][-1][1])
        g = grid(msg.data, 40, 30, 0.2, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        expected = grid_mask(g, World("map", 0.1, (0.0, 0.0, 0.0), 80, 60))
        rows, cols = np.mgrid[0:60, 0:80]
        body = (cols + 0.5 > 10) & (cols + 0.5 < 20) & (rows + 0.5 > 10) & (rows + 0.5 < 18)
        drawn = (frame == color).all(axis=2)
        assert frame.shape == (60, 80, 4) and expected.any()
        assert np.array_equal(drawn, expected | body)
        assert stats(c.received["stats"][-1][1])["bodies"] == 1
    finally:
        c.close()
        status, _, out = stop_node(proc)
        assert status == 0, out



def _fresh_retuned(name: str, before: int, forces: tuple, after: int) -> np.ndarray:
    """fresh_start for ``before`` frames, then ``after`` more with the scene's forces set to ``forces``."""
    scene = load_scene(name)
    cfg = scene.config
    with Simulation(cfg) as sim:
        sim.load_image(resolve_image(scene.image, cfg.width, cfg.height, cfg.seed, 8192 * 8192))
        runner = SceneRunner(scene, sim)
        for frame in range(before + after):
            if frame == before:
                sim.set_forces(forces)
            runner.advance(1.0 / RATE, 1.0, 16)
        return sim.read_image()


def test_a_scenes_forces_are_parameters_by_name_set_live():
    """forces.NAME.FIELD: listed with the scene's forces, refused with the scene file's reason, set
    live (one that changes what the backend is built with waits for a backend built for it, the
    old forces acting until then), and set back before a step, as if never changed."""
    from pixelsand_ros import scene_elements
    with first_frame("scene:=fireworks", f"rate:={RATE}", name="forceful") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/forceful/stats", "stats")
        assert c.call(SetBool, "/forceful/pause", SetBool.Request(data=True)).success
        assert set_parameter(c, "/forceful", "scene", "colorsort") == (True, "")
        _wait_running(c, "/forceful", "colorsort")
        names = set(c.call(ListParameters, "/forceful/list_parameters", ListParameters.Request()).result.names)
        assert {"forces.force0.strength", "forces.force0.jitter", "forces.force0.enabled",
                "forces.force0.region"} <= names
        ok, reason = set_parameter(c, "/forceful", "forces.force0.jitter", -1.0)
        assert not ok and "jitter must be in [0, 10]" in reason, reason
        assert set_parameter(c, "/forceful", "forces.force0.strength", 5.0) == (True, "")
        assert set_parameter(c, "/forceful", "forces.force0.strength", 60.0) == (True, "")   # back: unchanged
        assert np.array_equal(_stepped(c, "/forceful", 2), fresh_start("colorsort", 2))
        assert set_parameter(c, "/forceful", "forces.force0.jitter", 0.0) == (True, "")     # another build
        assert set_parameter(c, "/forceful", "forces.force0.strength", 90) == (True, "")    # (an integer: taken)
        c.wait_for(lambda: c.received["stats"] and stats(c.received["stats"][-1][1])["forces_rebuilt"] == 1, 300,
                   "the backend built for the new forces")
        assert stats(c.received["stats"][-1][1])["forces_pending"] == 0
        frame = _stepped(c, "/forceful", 3)
    scene = load_scene("colorsort")
    for name, value in (("forces.force0.jitter", 0.0), ("forces.force0.strength", 90.0)):
        scene = scene_elements.with_parameter(scene, name, value)
    assert np.array_equal(frame, _fresh_retuned("colorsort", 2, scene.config.forces, 3))
