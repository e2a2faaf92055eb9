"""What the node publishes of the canvas: ~/image, ~/image/compressed,
~/speed, ~/speed_color and the debug maps, each only while subscribed, and
read back from the simulation only when the state has changed."""

from __future__ import annotations

import array
import threading
import time
from typing import Any, Callable

import numpy as np
from rclpy.qos import QoSProfile
from sensor_msgs.msg import CompressedImage, Image

from ..display import SpeedLines, WallPaint
from ..images.codec import OUTPUT_ENCODINGS, encode_into, encode_png
from .frames import FrameLoop

#: ~/debug/<name> topics: the map as (bytes, encoding)
DEBUG_MAPS = {
    "move": lambda sim: (np.ascontiguousarray(sim.read_move(), "<f4").tobytes(), "32FC2"),
    "intent": lambda sim: (sim.read_intent().tobytes(), "mono8"),
    "delete": lambda sim: (sim.read_delete().tobytes(), "mono8"),
}
#: the maps read straight into a message (Simulation.read_into), by topic, with their encodings
MAPS = {"image": None, "speed": "32FC2", "speed_color": "rgba8"}


class CompressedPublisher:
    """``~/image/compressed``: PNG encoding on a thread of its own, the newest
    frame replacing one still waiting, so a slow encode never stalls a tick."""

    def __init__(self, publisher, counters: dict[str, int]) -> None:
        self._pub = publisher
        self._counters = counters
        self._pending: tuple | None = None
        self._wake = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="pixelsand-png", daemon=True)
        self._thread.start()

    def submit(self, shown: np.ndarray, encoding: str, header) -> None:
        with self._wake:
            if self._pending is not None:
                self._counters["compressed_skipped"] += 1
            self._pending = (shown, encoding, header)
            self._wake.notify()

    def _run(self) -> None:
        while True:
            with self._wake:
                self._wake.wait_for(lambda: self._pending is not None or self._closed)
                if self._closed:
                    return
                (shown, encoding, header), self._pending = self._pending, None
            data, fmt = encode_png(shown, encoding)
            self._pub.publish(CompressedImage(header=header, format=fmt, data=data))
            self._counters["compressed_frames"] += 1
            self._counters["compressed_bytes"] += len(data)

    def close(self) -> None:
        with self._wake:
            self._closed = True
            self._wake.notify()
        self._thread.join(timeout=1.0)


class FramePublisher:
    """Publishes each map that has a subscriber; reads back nothing else, and
    nothing at all for a map whose message still holds the state (idle).

    Parameters
    ----------
    node
        The node the publishers belong to (``create_publisher``).
    loop
        The frame loop, whose simulation (the one running now) is read from.
    qos
        The image topics' QoS.
    counters
        The node's counters (frames, readbacks, compressed frames).
    param
        The node's live parameters by name (encoding, frame_id, speed_lines).
    """

    def __init__(self, node, loop: FrameLoop, qos: QoSProfile, counters: dict[str, int],
                 param: Callable[[str], Any]) -> None:
        self.loop = loop
        self.counters = counters
        self.param = param
        self.pubs = {name: node.create_publisher(Image, f"~/{name}", qos) for name in MAPS}
        self.pub_compressed = node.create_publisher(CompressedImage, "~/image/compressed", qos)
        self.compressed = CompressedPublisher(self.pub_compressed, counters)
        self.pub_debug = {name: node.create_publisher(Image, f"~/debug/{name}", qos) for name in DEBUG_MAPS}
        self.lines = SpeedLines(param("speed_lines"))
        self.walls = WallPaint()
        self.last_publish = 0.0
        self._messages: dict[tuple[str, str], Image] = {}   # reused: publish copies them out
        self._current: set[tuple[str, str]] = set()         # messages that hold the state as it is now

    def set_speed_lines(self, fade: float) -> None:
        self.lines = SpeedLines(fade)

    def follow_walls(self, color) -> None:
        """Show the walls and bodies where the simulation has them now, in ``color`` (RGBA), on ~/image
        from the next frame (display.WallPaint.follow: nothing to do where they did not change)."""
        if self.walls.follow(self.loop.sim, color):
            self._current.clear()

    def reset(self) -> None:
        """The canvas started again: no trails of what was before."""
        self.lines.reset()

    def switched(self) -> None:
        """The loop runs another simulation (a scene switch, perhaps another canvas size): nothing
        of the old one is shown or reused."""
        self.reset()
        self.walls.forget()
        self._messages.clear()
        self._current.clear()

    def subscribers(self) -> dict[str, int]:
        return {name: pub.get_subscription_count() for name, pub in self.pubs.items()}

    def since_last(self) -> float:
        """Seconds since the last publish."""
        return time.perf_counter() - self.last_publish

    def publish(self, stamp) -> None:
        """Publish the frame at ``stamp`` (a builtin_interfaces Time) on every subscribed topic."""
        self.counters["frames"] += 1
        self.last_publish = time.perf_counter()
        if not self.loop.sim.idle or self.lines.fade > 0:
            self._current.clear()
        encoding = self.param("encoding")
        shown = None   # the canvas as shown (speed lines applied), read once for every topic that needs it
        if self.pub_compressed.get_subscription_count() > 0:
            shown = self._shown()
            header = Image().header
            header.stamp, header.frame_id = stamp, self.param("frame_id")
            self.compressed.submit(shown, encoding, header)
        for name, pub in self.pubs.items():
            if pub.get_subscription_count() > 0:
                pub.publish(self._message(name, MAPS[name] or encoding, stamp, shown))
        for name, pub in self.pub_debug.items():
            if pub.get_subscription_count() > 0:
                self.counters["readback_debug"] += 1
                pub.publish(self._debug_message(name, stamp))

    def _shown(self) -> np.ndarray:
        self.counters["readback_image"] += 1
        shown = self.lines.apply(self.loop.sim.read_image())
        self.walls.apply(shown)
        return shown

    def _debug_message(self, name: str, stamp) -> Image:
        """A debug view: move as 32FC2 px, intent and delete as mono8 codes
        (0-7: ring index of model.RING, 8: none, 9: leaving)."""
        data, encoding = DEBUG_MAPS[name](self.loop.sim)
        msg = Image(height=self.loop.sim.height, width=self.loop.sim.width, encoding=encoding, is_bigendian=0,
                    step=self.loop.sim.width * (8 if encoding == "32FC2" else 1))
        msg.header.stamp = stamp
        msg.header.frame_id = self.param("frame_id")
        msg.data = array.array("B", data)
        return msg

    def _message(self, name: str, encoding: str, stamp, shown: np.ndarray | None) -> Image:
        """The Image for one map. rgba8, 32FC2 and speed colours are read
        straight from the backend into the message's own data array (one copy);
        other image encodings, and frames already read for another topic, are
        converted on the CPU."""
        msg = self._messages.get((name, encoding))
        if msg is None:
            msg = Image(height=self.loop.sim.height, width=self.loop.sim.width, encoding=encoding, is_bigendian=0)
            msg.step = self.loop.sim.width * (8 if encoding == "32FC2" else OUTPUT_ENCODINGS[encoding])
            msg.data = array.array("B", bytes(msg.step * msg.height))
            self._messages[(name, encoding)] = msg
        msg.header.stamp = stamp
        msg.header.frame_id = self.param("frame_id")
        if (name, encoding) in self._current:
            return msg
        self._current.add((name, encoding))
        if name == "image" and (shown is not None or encoding != "rgba8" or self.lines.fade > 0):
            encode_into(self._shown() if shown is None else shown, encoding, msg.data)
        else:
            self.counters[f"readback_{name}"] += 1
            self.loop.sim.read_into(name, msg.data)
            if name == "image":
                self.walls.apply(msg.data)
        return msg

    def close(self) -> None:
        self.compressed.close()
