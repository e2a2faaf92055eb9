"""``pixelsand show`` against a running node: a show's parameter changes, inputs, pause and reset
take effect in the order and at the times it gives; a value the node refuses stops the show with
the node's reason and status 1; no node, status 1 and one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402

from ..ros_harness import ROS_ENV, first_frame, get_parameter, stats  # noqa: E402

CLI = Path(sys.executable).with_name("pixelsand")


def _play(path: Path, node: str, *extra: str) -> subprocess.CompletedProcess:
    import os
    return subprocess.run([str(CLI), "show", str(path), "--node", node, *extra], env={**os.environ, **ROS_ENV},
                          capture_output=True, text=True, timeout=120)


def _stats(c) -> dict:
    c.received["stats"].clear()
    c.wait_for(lambda: c.received["stats"], 10, "stats")
    return stats(c.received["stats"][-1][1])


def test_a_show_plays_its_events_against_the_node(tmp_path):
    show = tmp_path / "show.yaml"
    show.write_text("events:\n"
                    "  - {at: 0.0, set: {explosion_strength: 1234.0, gravity: [0, 150.5], "
                    "explosions.explosion0.every: 3}}\n"
                    "  - {at: 0.2, explosion: {x: 30.0, y: 40.0}}\n"
                    "  - {at: 0.3, explosion: {x: 10.0, y: 40.0, strength: 500}}\n"
                    "  - {at: 0.4, force: {x: 20.0, y: 0.0}}\n"
                    "  - {at: 0.6, reset: true}\n"
                    "  - {at: 0.8, pause: true}\n")
    with first_frame("width:=64", "height:=48", name="showtime") as (proc, c, _):
        c.subscribe(DiagnosticStatus, "/showtime/stats", "stats")
        done = _play(show, "/showtime")
        assert done.returncode == 0, done.stderr
        assert len(done.stdout.splitlines()) == 6 and "reset" in done.stdout.splitlines()[4]
        c.wait_for(lambda: _stats(c)["paused"] == 1, 10, "paused by the show")
        s = _stats(c)
        assert s["explosions_received"] == 2 and s["explosions_lost"] == 0 and s["refused"] == 0
        assert s["gravity_x"] == 20.0 and s["gravity_y"] == 150.5          # the parameter plus ~/force
        assert get_parameter(c, "/showtime", "explosion_strength") == 1234.0
        assert get_parameter(c, "/showtime", "explosions.explosion0.every") == 3.0    # a scene element's
        assert proc.poll() is None


def test_a_value_the_node_refuses_stops_the_show_with_its_reason(tmp_path):
    show = tmp_path / "refused.yaml"
    show.write_text("events:\n"
                    "  - {at: 0.0, force: {x: 0.0, y: 5.0e+8}}\n"
                    "  - {at: 0.3, set: {gravity: [0.0, 6.0e+8]}}\n"          # plus the force: over 1e9
                    "  - {at: 0.5, pause: true}\n")
    with first_frame("width:=64", "height:=48", name="refusing") as (_, c, _):
        c.subscribe(DiagnosticStatus, "/refusing/stats", "stats")
        done = _play(show, "/refusing")
        assert done.returncode == 1 and "refused gravity" in done.stderr and "plus ~/force" in done.stderr, done
        assert _stats(c)["paused"] == 0                                    # it stopped there


def test_no_node_no_show(tmp_path):
    show = tmp_path / "alone.yaml"
    show.write_text("events: [{at: 0, pause: true}]\n")
    done = _play(show, "/nobody_here", "--wait", "1")
    assert done.returncode == 1 and "no node /nobody_here" in done.stderr, done.stderr


def test_a_show_switches_the_scene_and_sets_the_new_scenes_elements(tmp_path):
    """A `scene` event waits until the node runs the new scene, so the events after it find the new
    scene's element parameters (the old scene has none of that name)."""
    pour = tmp_path / "pour.yaml"
    pour.write_text("canvas: {width: 48, height: 40}\nimage: builtin:empty\n"
                    "emitters:\n  - {name: pour, rect: [0.4, 0.0, 0.6, 0.2], rate: 300}\n")
    show = tmp_path / "switch.yaml"
    show.write_text(f"events:\n  - {{at: 0.0, scene: {pour}}}\n  - {{at: 0.1, set: {{emitters.pour.rate: 42.0}}}}\n")
    with first_frame("scene:=fireworks", name="switchshow") as (proc, c, _):
        c.subscribe(DiagnosticStatus, "/switchshow/stats", "stats")
        done = _play(show, "/switchshow")
        assert done.returncode == 0, done.stderr
        c.wait_for(lambda: _stats(c)["scene"] == str(pour), 10, "the new scene in ~/stats")   # (after those queued)
        assert _stats(c)["scene_changes"] == 1
        assert get_parameter(c, "/switchshow", "emitters.pour.rate") == 42.0
        assert proc.poll() is None
