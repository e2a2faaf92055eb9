"""The Fast DDS profile the node's process runs with unless its user chose one.

Fast DDS's shared-memory segment is 512 KB by default, so a large frame goes out in fragments, and a
subscriber on the same host that is still taking one frame loses the fragments of the next ones
(KEEP_LAST): at 1920×1080 a plain Python subscriber received 20 of the 28 frames a second the node
published. ``config/fastdds_frames.xml`` gives the node's participant a segment that holds whole
frames (its comment has the figures). It is read by Fast DDS when the participant is made, from
``FASTRTPS_DEFAULT_PROFILES_FILE``, so it is chosen here, before ``rclpy.init``. The segment is a
file in /dev/shm; where that is too small for it (a container's default is 64 MB) the first frame
written past the space would end the process (SIGBUS), so there Fast DDS keeps its defaults.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from collections.abc import MutableMapping
from pathlib import Path

from ..resources import config_path

PROFILE = "fastdds_frames.xml"
#: the variable Fast DDS 2 (ROS 2 Jazzy) reads its profiles file from
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
#: what says the user configured Fast DDS themselves (Fast DDS 3 reads the second; the third picks transports)
CHOSEN_BY_USER = (PROFILES_VARIABLE, "FASTDDS_DEFAULT_PROFILES_FILE", "FASTDDS_BUILTIN_TRANSPORTS")
#: the file Fast DDS loads from the working directory by itself
LOCAL_PROFILE = "DEFAULT_FASTRTPS_PROFILES.xml"
FAST_DDS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")
#: where Fast DDS keeps its shared-memory segments, and how many of the profile's it must leave room for
SHM_DIR = Path("/dev/shm")
SEGMENTS_OF_ROOM = 2
XML_NAMESPACE = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def segment_bytes(profile: Path) -> int:
    """The size of the shared-memory segment ``profile`` asks for (its SHM transport's segment_size)."""
    sizes = [int(d.findtext("p:segment_size", namespaces=XML_NAMESPACE))
             for d in ET.parse(profile).getroot().iterfind(".//p:transport_descriptor", XML_NAMESPACE)
             if d.findtext("p:type", namespaces=XML_NAMESPACE) == "SHM"]
    return max(sizes)


def shm_free_bytes() -> int:
    """Free bytes in SHM_DIR (0 where there is none)."""
    try:
        stat = os.statvfs(SHM_DIR)
    except OSError:
        return 0
    return stat.f_bavail * stat.f_frsize


def choose(environ: MutableMapping[str, str], cwd: Path) -> str:
    """Point Fast DDS at the shipped profile in ``environ`` where nothing else configures it: the RMW
    is Fast DDS (Jazzy's default), no variable of CHOSEN_BY_USER is set and ``cwd`` holds no
    LOCAL_PROFILE. PROFILES_VARIABLE set empty keeps Fast DDS's own defaults (it is removed: Fast DDS
    would print an error for the empty path). Returns what was done, for the node's start line."""
    rmw = environ.get("RMW_IMPLEMENTATION") or FAST_DDS[0]
    if rmw not in FAST_DDS:
        return f"DDS: {rmw}, as configured"
    if environ.get(PROFILES_VARIABLE) == "":
        del environ[PROFILES_VARIABLE]    # (Fast DDS would print an error for the empty path)
        return f"Fast DDS's own defaults ({PROFILES_VARIABLE} set empty)"
    chosen = [name for name in CHOSEN_BY_USER if name in environ]
    if chosen:
        return f"Fast DDS configured by {chosen[0]}"
    if (cwd / LOCAL_PROFILE).is_file():
        return f"Fast DDS configured by {cwd / LOCAL_PROFILE}"
    path = config_path(PROFILE)
    if not path.is_file():
        return f"Fast DDS's own defaults ({path} is not installed)"
    needed, free = SEGMENTS_OF_ROOM * segment_bytes(path), shm_free_bytes()
    if free < needed:
        return (f"Fast DDS's own defaults ({SHM_DIR} has {free >> 20} MB free, {PROFILE} wants {needed >> 20}: "
                "a container wants --shm-size=256m)")
    environ[PROFILES_VARIABLE] = str(path)
    return (f"Fast DDS profile {PROFILE} (whole frames in shared memory; set {PROFILES_VARIABLE} to choose "
            "another, or empty for Fast DDS's defaults)")
