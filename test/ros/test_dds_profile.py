"""The Fast DDS profile the node runs with (ros/dds_profile.py, config/fastdds_frames.xml): chosen only
where the user configured nothing, and in effect in the node's own process (its shared-memory
segment holds whole frames)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")
from pixelsand_ros.resources import config_path  # noqa: E402
from pixelsand_ros.ros import dds_profile  # noqa: E402

from ..ros_harness import first_frame, stop_node  # noqa: E402

NS = dds_profile.XML_NAMESPACE
#: the largest map the node publishes at 1920×1080: ~/speed, 32FC2
FULL_HD_SPEED_BYTES = 1920 * 1080 * 8


def test_with_nothing_configured_the_node_points_fast_dds_at_the_shipped_profile(tmp_path):
    environ: dict[str, str] = {}
    note = dds_profile.choose(environ, tmp_path)
    assert Path(environ[dds_profile.PROFILES_VARIABLE]) == config_path(dds_profile.PROFILE)
    assert config_path(dds_profile.PROFILE).is_file()
    assert dds_profile.PROFILE in note and dds_profile.PROFILES_VARIABLE in note


@pytest.mark.parametrize("environ,says", [
    ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}, "FASTRTPS_DEFAULT_PROFILES_FILE"),
    ({"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}, "FASTDDS_DEFAULT_PROFILES_FILE"),
    ({"FASTDDS_BUILTIN_TRANSPORTS": "LARGE_DATA"}, "FASTDDS_BUILTIN_TRANSPORTS"),
    ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, "rmw_cyclonedds_cpp"),
])
def test_what_the_user_configured_is_left_as_it_is(environ, says, tmp_path):
    before = dict(environ)
    assert says in dds_profile.choose(environ, tmp_path)
    assert environ == before


def test_an_empty_profiles_file_means_fast_dds_defaults_and_is_taken_away(tmp_path):
    """(Fast DDS prints an error line for an empty path, on standard output)"""
    environ = {dds_profile.PROFILES_VARIABLE: ""}
    assert "own defaults" in dds_profile.choose(environ, tmp_path)
    assert environ == {}


def test_where_shared_memory_is_too_small_for_its_segment_fast_dds_keeps_its_defaults(tmp_path, monkeypatch):
    """(a container's /dev/shm is 64 MB unless it is given more: a frame written past it ends the process)"""
    segment = dds_profile.segment_bytes(config_path(dds_profile.PROFILE))
    monkeypatch.setattr(dds_profile, "shm_free_bytes", lambda: 64 << 20)
    environ: dict[str, str] = {}
    note = dds_profile.choose(environ, tmp_path)
    assert environ == {} and "64 MB free" in note and "--shm-size" in note
    monkeypatch.setattr(dds_profile, "shm_free_bytes", lambda: dds_profile.SEGMENTS_OF_ROOM * segment)
    assert dds_profile.PROFILE in dds_profile.choose(environ, tmp_path) and environ


def test_a_profile_in_the_working_directory_is_left_to_fast_dds(tmp_path):
    (tmp_path / dds_profile.LOCAL_PROFILE).write_text("<profiles/>")
    environ = {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}
    assert dds_profile.LOCAL_PROFILE in dds_profile.choose(environ, tmp_path)
    assert dds_profile.PROFILES_VARIABLE not in environ


def test_the_profile_holds_a_full_hd_speed_map_whole_and_keeps_udp_for_other_hosts():
    root = ET.parse(config_path(dds_profile.PROFILE)).getroot()
    kinds = {d.findtext("p:transport_id", namespaces=NS): d for d in root.iterfind(".//p:transport_descriptor", NS)}
    shm = [d for d in kinds.values() if d.findtext("p:type", namespaces=NS) == "SHM"]
    assert len(shm) == 1
    largest = int(shm[0].findtext("p:maxMessageSize", namespaces=NS))
    assert largest >= FULL_HD_SPEED_BYTES
    assert dds_profile.segment_bytes(config_path(dds_profile.PROFILE)) >= 2 * largest    # (room for one in flight)
    assert any(d.findtext("p:type", namespaces=NS) == "UDPv4" for d in kinds.values())
    participant = root.find(".//p:participant", NS)
    assert participant.get("is_default_profile") == "true"
    used = {t.text for t in participant.iterfind(".//p:userTransports/p:transport_id", NS)}
    assert used == set(kinds)


def _shared_segments(pid: int) -> list[int]:
    """Sizes (bytes) of the Fast DDS shared-memory segments mapped in process ``pid``."""
    sizes = []
    for line in Path(f"/proc/{pid}/maps").read_text().splitlines():
        if "/dev/shm/fastrtps_" in line and "_port" not in line:
            start, end = (int(a, 16) for a in line.split()[0].split("-"))
            sizes.append(end - start)
    return sizes


@pytest.mark.parametrize("configured", [False, True], ids=["shipped", "user's own"])
def test_the_node_process_runs_with_the_profile_unless_the_user_chose(configured, monkeypatch):
    if configured:
        monkeypatch.setenv(dds_profile.PROFILES_VARIABLE, "")    # Fast DDS's own defaults
    else:
        monkeypatch.delenv(dds_profile.PROFILES_VARIABLE, raising=False)
    for name in dds_profile.CHOSEN_BY_USER[1:]:
        monkeypatch.delenv(name, raising=False)
    with first_frame("width:=64", "height:=48") as (proc, _, _):
        segments = _shared_segments(proc.pid)
        status, _, out = stop_node(proc)
    assert status == 0, out
    whole_frames = [size for size in segments if size >= FULL_HD_SPEED_BYTES]
    if configured:
        assert not whole_frames, segments
        assert "Fast DDS's own defaults" in out and "XMLPARSER" not in out
    else:
        assert whole_frames, segments
        assert f"Fast DDS profile {dds_profile.PROFILE}" in out
