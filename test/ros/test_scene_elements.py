"""A scene's emitters and timed explosions as node parameters: listed and described, set live
with the scene file's checks (a bad value refused with the reason, an atomic request with one
bad value changing nothing), taking effect without a reset, and given at start-up too."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from rcl_interfaces.msg import Parameter as ParamMsg  # noqa: E402
from rcl_interfaces.srv import DescribeParameters, ListParameters, SetParametersAtomically  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from ..ros_harness import (first_frame, get_parameter, image_array, parameter_value, set_parameter,  # noqa: E402
                           start_node, wait_exit)

SCENE = ("canvas: {width: 64, height: 48}\nimage: builtin:empty\ngravity: [0, 300]\n"
         "emitters:\n  - {name: pour, rect: [0.4, 0.0, 0.6, 0.2], rate: 300}\n"
         "explosions:\n  - {name: boom, at: 100.0, x: 0.5, y: 0.9, strength: 600, radius: 0.2}\n")


@pytest.fixture
def scene_file(tmp_path):
    (tmp_path / "elements.yaml").write_text(SCENE)
    return tmp_path / "elements.yaml"


def _particles_after_steps(c, node: str, frames: int) -> int:
    """Sand in the frame published after ``frames`` frames stepped by hand (paused)."""
    for _ in range(frames):
        c.received["image"].clear()
        assert c.call(Trigger, f"{node}/step", Trigger.Request()).success
    c.wait_for(lambda: c.received["image"], 10, "the stepped frame")
    return int((image_array(c.received["image"][-1][1])[..., 3] > 0).sum())


def test_element_parameters_are_listed_set_live_and_refused_with_the_reason(scene_file):
    with first_frame(f"scene:={scene_file}", name="elements") as (_, c, _):
        names = c.call(ListParameters, "/elements/list_parameters", ListParameters.Request()).result.names
        assert {"emitters.pour.rate", "emitters.pour.rect", "emitters.pour.enabled", "explosions.boom.every",
                "explosions.boom.strength"} <= set(names)
        (described,) = c.call(DescribeParameters, "/elements/describe_parameters",
                              DescribeParameters.Request(names=["emitters.pour.rect"])).descriptors
        assert "0 <= x0 < x1 <= 1" in described.additional_constraints and not described.read_only
        assert c.call(SetBool, "/elements/pause", SetBool.Request(data=True)).success
        ok, reason = set_parameter(c, "/elements", "emitters.pour.rect", [0.5, 0.0, 0.4, 1.0])
        assert not ok and "emitters.pour.rect" in reason and "0 <= x0 < x1 <= 1" in reason, reason
        atomic = c.call(SetParametersAtomically, "/elements/set_parameters_atomically",
                        SetParametersAtomically.Request(parameters=[
                            ParamMsg(name="emitters.pour.rate", value=parameter_value(10.0)),
                            ParamMsg(name="explosions.boom.radius", value=parameter_value(-1.0))])).result
        assert not atomic.successful and get_parameter(c, "/elements", "emitters.pour.rate") == 300.0
        assert set_parameter(c, "/elements", "emitters.pour.enabled", False) == (True, "")
        assert set_parameter(c, "/elements", "emitters.pour.rate", 500) == (True, "")    # (an integer: taken)
        assert get_parameter(c, "/elements", "emitters.pour.rate") == 500.0
        before = _particles_after_steps(c, "/elements", 1)
        assert _particles_after_steps(c, "/elements", 5) == before   # disabled: nothing placed
        assert set_parameter(c, "/elements", "emitters.pour.enabled", True) == (True, "")
        assert _particles_after_steps(c, "/elements", 5) > before    # on again, without a reset


def test_element_parameters_given_at_start_are_taken_and_checked(scene_file):
    with first_frame(f"scene:={scene_file}", "emitters.pour.rate:=100", "explosions.boom.every:=2",
                     name="given") as (_, c, _):
        assert get_parameter(c, "/given", "emitters.pour.rate") == 100.0
        assert get_parameter(c, "/given", "explosions.boom.every") == 2.0
    status, out = wait_exit(start_node(f"scene:={scene_file}", "emitters.pour.rect:=[0.5, 0.0, 0.4, 1.0]",
                                       name="badstart"))
    errors = [line for line in out.splitlines() if line.startswith("pixelsand_node: error:")]
    assert status == 1 and len(errors) == 1 and "emitters.pour.rect" in errors[0], out


def test_an_emitter_follows_a_pose_topic_set_live(scene_file):
    """emitters.pour.follow names a PoseStamped topic: the node subscribes, the emitter waits for a
    pose, then emits around it; a pose in another frame is refused and counted."""
    import math
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import PoseStamped
    from ..ros_harness import stats
    with first_frame(f"scene:={scene_file}", "gravity:=[0.0, 0.0]", name="follower") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/follower/stats", "stats")
        assert c.call(SetBool, "/follower/pause", SetBool.Request(data=True)).success
        assert c.call(Trigger, "/follower/reset", Trigger.Request()).success
        assert set_parameter(c, "/follower", "emitters.pour.follow", "/pour_pose") == (True, "")
        pub = c.node.create_publisher(PoseStamped, "/pour_pose", 10)
        c.wait_for(lambda: pub.get_subscription_count() > 0, 10, "the node's pose subscription")
        assert _particles_after_steps(c, "/follower", 3) == 0          # following, no pose yet: nothing
        pose = PoseStamped()
        pose.pose.position.x, pose.pose.position.y = 50.0, 30.0
        pose.pose.orientation.z, pose.pose.orientation.w = math.sin(0.3), math.cos(0.3)    # yaw 0.6
        pub.publish(pose)
        c.wait_for(lambda: c.received["stats"] and stats(c.received["stats"][-1][1])["poses_received"] >= 1, 10,
                   "the pose")
        assert _particles_after_steps(c, "/follower", 3) > 0
        frame = image_array(c.received["image"][-1][1])
        ys, xs = (frame[..., 3] > 0).nonzero()
        assert abs(xs.mean() + 0.5 - 50.0) < 3 and abs(ys.mean() + 0.5 - 30.0) < 3     # around the pose
        pose.header.frame_id = "odom"
        pub.publish(pose)
        c.wait_for(lambda: stats(c.received["stats"][-1][1])["refused"] >= 1, 10, "the pose in odom refused")


def test_a_dump_of_the_parameters_restores_the_elements_at_a_new_start(scene_file, tmp_path):
    """What `ros2 param dump` writes (every parameter, dotted names nested) given to a new start
    with --params-file gives it the same element values, forces' too."""
    import yaml
    from rcl_interfaces.srv import GetParameters
    from rclpy.parameter import parameter_value_to_python
    forced = tmp_path / "forced.yaml"
    forced.write_text(SCENE + "forces:\n  - {name: wind, kind: accelerate, vector: [40, 0]}\n")
    changes = {"emitters.pour.rate": 123.0, "explosions.boom.enabled": False, "forces.wind.vector": [0.0, -80.0],
               "forces.wind.region": [0.0, 0.0, 0.5, 0.5]}
    with first_frame(f"scene:={forced}", name="dumped") as (_, c, _):
        for name, value in changes.items():
            assert set_parameter(c, "/dumped", name, value) == (True, ""), name
        names = list(c.call(ListParameters, "/dumped/list_parameters", ListParameters.Request()).result.names)
        values = c.call(GetParameters, "/dumped/get_parameters", GetParameters.Request(names=names)).values
        assert len(values) == len(names)    # (one parameter with no value failed them all: bodies did)
    tree: dict = {}
    for name, value in zip(names, values):    # (as ros2 param dump nests them)
        *path, leaf = name.split(".")
        node = tree
        for part in path:
            node = node.setdefault(part, {})
        value = parameter_value_to_python(value)
        node[leaf] = list(value) if not isinstance(value, (str, bool, int, float)) else value
    dump = tmp_path / "dump.yaml"
    dump.write_text(yaml.safe_dump({"/restored": {"ros__parameters": tree}}))
    with first_frame(name="restored", extra_args=("--params-file", str(dump))) as (_, c, _):
        for name, value in changes.items():
            got = get_parameter(c, "/restored", name)
            assert (list(got) if isinstance(value, list) else got) == value, name
