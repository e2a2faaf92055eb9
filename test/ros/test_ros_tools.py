"""What the usual ROS tools see: /diagnostics, parameter descriptors, the
params file on any node name, `ros2 param load`-style re-sets, rqt_image_view
clicks, the compressed image topic, and the launch files."""

from __future__ import annotations

import ast
import io
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import Point  # noqa: E402
from PIL import Image as PILImage  # noqa: E402
from rcl_interfaces.srv import DescribeParameters  # noqa: E402
from sensor_msgs.msg import CompressedImage, Image  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ..ros_harness import (ROOT_PARAMS, Client, first_frame, get_parameter, image_array, set_parameter, start_node,  # noqa: E402
                         stats, stop_node)
from pixelsand_ros.ros.parameters import PARAMS  # noqa: E402

W, H, RATE = 96, 64, 15.0
NODE = "/pixelsand"
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def client():
    proc = start_node(f"width:={W}", f"height:={H}", f"rate:={RATE}", "seed:=1")
    c = Client("ros_tools_client")
    c.subscribe(Image, f"{NODE}/image", "image")
    c.subscribe(DiagnosticStatus, f"{NODE}/stats", "stats", depth=10)
    c.wait_for(lambda: c.received["image"], 30, "the first frame")
    yield c
    c.close()
    status, _, out = stop_node(proc)
    assert status == 0, out


def latest_stats(c: Client) -> dict:
    c.received["stats"].clear()
    c.wait_for(lambda: c.received["stats"], 5, "stats")
    return stats(c.received["stats"][-1][1])


def pause(c: Client, on: bool = True) -> None:
    assert c.call(SetBool, f"{NODE}/pause", SetBool.Request(data=on)).success


def next_frame(c: Client, key: str = "image"):
    c.received[key].clear()
    c.wait_for(lambda: c.received[key], 10, f"a frame on {key}")
    return c.received[key][-1][1]


def ours(c: Client, key: str = "diag"):
    """The node's statuses on /diagnostics (other nodes may publish there too)."""
    return [s for _, m in c.received[key] for s in m.status if s.name == NODE]


def test_diagnostics_array_names_the_node_and_warns_while_paused(client):
    client.subscribe(DiagnosticArray, "/diagnostics", "diag", depth=10)
    client.wait_for(lambda: ours(client), 10, "a status on /diagnostics")
    status = ours(client)[-1]
    values = {kv.key: kv.value for kv in status.values}
    assert {"backend", "real_time_factor", "fps", "particles", "dropped_s", "paused"} <= set(values)
    assert status.hardware_id == values["backend"]
    pause(client)
    client.received["diag"].clear()
    client.wait_for(lambda: any("paused" in s.message for s in ours(client)), 10, "a paused status")
    assert ours(client)[-1].level == DiagnosticStatus.WARN
    pause(client, False)
    client.received["diag"].clear()
    client.wait_for(lambda: any("paused" not in s.message for s in ours(client)), 10, "a running status")
    client.unsubscribe("diag")


def test_every_descriptor_carries_its_range_or_accepted_values(client):
    names = sorted(PARAMS)
    reply = client.call(DescribeParameters, f"{NODE}/describe_parameters", DescribeParameters.Request(names=names))
    for name, d in zip(names, reply.descriptors):
        param = PARAMS[name]
        assert d.additional_constraints == param.constraints(), name
        assert d.read_only == (not param.live), name
        if param.bounds is not None:
            shown = (d.floating_point_range or d.integer_range)[0]
            assert (shown.from_value, shown.to_value) == pytest.approx(param.bounds), name
    scene = reply.descriptors[names.index("scene")]
    assert all(s in scene.additional_constraints for s in ("fireworks", "hourglass", "logo", "dune"))


def test_setting_the_current_value_changes_nothing(client):
    pause(client)
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())
    for _ in range(3):
        assert client.call(Trigger, f"{NODE}/step", Trigger.Request()).success
    moved = image_array(next_frame(client)).copy()
    loaded = latest_stats(client)["images_loaded"]
    assert set_parameter(client, NODE, "image", "builtin:pour") == (True, "")   # as `ros2 param load` does
    assert set_parameter(client, NODE, "width", W) == (True, "")                # read-only, same value
    client.spin_for(0.5)
    np.testing.assert_array_equal(image_array(next_frame(client)), moved)        # no reset
    assert latest_stats(client)["images_loaded"] == loaded
    pause(client, False)


def test_refusals_by_rclpy_are_counted_and_integers_taken_for_doubles(client):
    before = latest_stats(client)["refused"]
    ok, reason = set_parameter(client, NODE, "width", W + 1)                     # read-only: rclpy refuses
    assert not ok and "read-only" in reason
    ok, reason = set_parameter(client, NODE, "rate", 1000.0)                     # out of range: rclpy refuses
    assert not ok
    client.wait_for(lambda: latest_stats(client)["refused"] >= before + 2, 5, "both refusals counted")
    assert set_parameter(client, NODE, "rate", 15) == (True, "")                # `ros2 param set ... rate 15`
    value = get_parameter(client, NODE, "rate")
    assert value == 15.0 and isinstance(value, float)


def test_a_click_in_rqt_image_view_is_an_explosion(client):
    pause(client)
    client.call(Trigger, f"{NODE}/reset", Trigger.Request())
    before = latest_stats(client)
    pub = client.node.create_publisher(Point, f"{NODE}/image_mouse_left", 10)
    client.wait_for(lambda: pub.get_subscription_count() > 0, 10, "click subscriber")
    pub.publish(Point(x=float(W // 2), y=float(H * 0.4), z=0.0))   # pixel indices, as rqt_image_view sends
    client.wait_for(lambda: latest_stats(client)["clicks"] > before["clicks"], 5, "the click")
    after = latest_stats(client)
    assert after["explosions_received"] == before["explosions_received"] + 1
    client.subscribe(Image, f"{NODE}/speed", "speed")
    client.call(Trigger, f"{NODE}/step", Trigger.Request())
    v = image_array(next_frame(client, "speed"))
    near = v[int(H * 0.4) - 10:int(H * 0.4) + 10, W // 2 - 10:W // 2 + 10]
    assert np.abs(near[..., 0]).max() > 100        # pushed sideways, away from the click
    client.unsubscribe("speed")
    client.node.destroy_publisher(pub)
    pause(client, False)


@pytest.mark.parametrize("encoding,fmt,mode", [("rgba8", "rgba8; png compressed bgra8", "RGBA"),
                                               ("mono8", "mono8; png compressed ", "L")])
def test_compressed_frames_are_lossless_png_only_while_subscribed(client, encoding, fmt, mode):
    pause(client)
    assert set_parameter(client, NODE, "encoding", encoding)[0]
    idle = latest_stats(client)["compressed_frames"]
    client.spin_for(0.5)
    assert latest_stats(client)["compressed_frames"] == idle            # nobody listens: nothing encoded
    client.subscribe(CompressedImage, f"{NODE}/image/compressed", "png")
    client.wait_for(lambda: client.received["png"], 10, "a compressed frame")
    raw = image_array(next_frame(client))
    client.received["png"].clear()
    client.wait_for(lambda: client.received["png"], 10, "a compressed frame")
    msg = client.received["png"][-1][1]
    assert msg.format == fmt and msg.header.frame_id == "pixelsand"
    picture = PILImage.open(io.BytesIO(bytes(msg.data)))
    assert picture.format == "PNG" and picture.mode == mode
    np.testing.assert_array_equal(np.asarray(picture).reshape(raw.shape), raw)
    client.unsubscribe("png")
    assert set_parameter(client, NODE, "encoding", "rgba8")[0]
    pause(client, False)


@pytest.mark.slow
def test_params_file_applies_to_a_renamed_namespaced_node(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(ROOT_PARAMS.read_text().replace("rate: 30.0", "rate: 7.0"))
    args = ("--params-file", str(params), "-r", "__ns:=/robot1", "-p", "width:=48", "-p", "height:=32")
    with first_frame(name="sand2", topic="/robot1/sand2/image", extra_args=args) as (_, c, frame):
        assert (frame.width, frame.height) == (48, 32)
        assert get_parameter(c, "/robot1/sand2", "rate") == 7.0
        c.subscribe(DiagnosticArray, "/diagnostics", "diag")
        c.wait_for(lambda: any(s.name == "/robot1/sand2" for _, m in c.received["diag"] for s in m.status), 10,
                   "the status of /robot1/sand2")


@pytest.mark.slow
def test_an_integer_for_a_double_at_start_is_taken():
    with first_frame("width:=32", "height:=24", "rate:=20", "gravity:=[0, 100]", name="ints") as (_, c, _):
        assert get_parameter(c, "/ints", "rate") == 20.0
        assert list(get_parameter(c, "/ints", "gravity")) == [0.0, 100.0]


# -- launch files (launch and launch_ros are not on PyPI: their structure is checked here) ---------
def test_launch_files_are_installed_and_declare_their_arguments():
    setup = (ROOT / "setup.py").read_text()
    assert 'f"share/{PACKAGE}/launch", glob("launch/*.launch.*")' in setup
    tree = ast.parse((ROOT / "launch" / "pixelsand.launch.py").read_text())
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    source = ast.unparse(tree)
    assert "package='pixelsand_ros'" in source and "executable='pixelsand_node'" in source
    xml = ET.parse(ROOT / "launch" / "pixelsand.launch.xml").getroot()
    args = {a.get("name") for a in xml.findall("arg")}
    assert args == {"scene", "namespace", "name", "params_file", "show"}
    assert "ARGUMENTS = {" in source and all(f"'{a}'" in source for a in args)
    for node in xml.findall("node"):
        assert node.get("pkg") == "pixelsand_ros" and node.get("exec") in ("pixelsand_node", "pixelsand")
