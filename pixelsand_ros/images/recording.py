"""Recordings without ROS: frames written to an MCAP file as ROS 2 messages
(CDR-encoded ``sensor_msgs/msg/Image`` on the topic names the node uses), which
Foxglove and ``ros2 bag play`` open. The ``mcap`` and ``mcap-ros2-support``
packages do the encoding; this module only knows the message layout.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..validate import shown
from .codec import OUTPUT_ENCODINGS, encode_frame

#: sensor_msgs/msg/Image and what it depends on, in the concatenated form a
#: ROS 2 MCAP schema (encoding "ros2msg") carries
IMAGE_MSGDEF = """std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


class Recorder:
    """Writes frames to ``path`` as ``<prefix>/image`` (``encoding``) and,
    with ``speed``, ``<prefix>/speed`` (32FC2, px/s), stamped with the
    simulated instant after ``origin_s`` (seconds since the UNIX epoch)."""

    def __init__(self, path: str | Path, origin_s: float, prefix: str = "/pixelsand", encoding: str = "rgba8",
                 frame_id: str = "pixelsand", speed: bool = True) -> None:
        from mcap_ros2.writer import Writer
        if encoding not in OUTPUT_ENCODINGS:
            raise ValueError(f"encoding must be one of {', '.join(OUTPUT_ENCODINGS)}, got {shown(encoding)}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file)
        self._schema = self._writer.register_msgdef("sensor_msgs/msg/Image", IMAGE_MSGDEF)
        self._origin_ns = round(origin_s * 1e9)
        self._prefix, self._encoding, self._frame_id, self._speed = prefix.rstrip("/"), encoding, frame_id, speed
        self.frames = 0

    def write(self, sim_time: float, rgba: np.ndarray, speed: np.ndarray | None = None) -> None:
        """One frame: the shown canvas (HxWx4) and, if recording speeds, the speed map (HxWx2)."""
        stamp_ns = self._origin_ns + round(sim_time * 1e9)
        data, step = encode_frame(rgba, self._encoding)
        self._put("image", stamp_ns, rgba.shape, self._encoding, step, data)
        if self._speed:
            raw = np.ascontiguousarray(speed, "<f4").tobytes()
            self._put("speed", stamp_ns, rgba.shape, "32FC2", rgba.shape[1] * 8, raw)
        self.frames += 1

    def _put(self, name: str, stamp_ns: int, shape: tuple, encoding: str, step: int, data: bytes) -> None:
        header = {"stamp": {"sec": stamp_ns // 1_000_000_000, "nanosec": stamp_ns % 1_000_000_000},
                  "frame_id": self._frame_id}
        message = {"header": header, "height": shape[0], "width": shape[1], "encoding": encoding,
                   "is_bigendian": 0, "step": step, "data": data}
        self._writer.write_message(f"{self._prefix}/{name}", self._schema, message, log_time=stamp_ns,
                                   publish_time=stamp_ns, sequence=self.frames)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
