"""Start the node as its own process through its installed executable, and a
real rclpy client in the test process to talk to it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from collections import deque
from contextlib import contextmanager

import numpy as np
import rclpy
from rcl_interfaces.msg import Parameter as ParamMsg, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image

NODE_EXE = Path(sys.executable).with_name("pixelsand_node")
ROOT_PARAMS = Path(__file__).resolve().parents[1] / "config" / "pixelsand.params.yaml"
#: one DDS domain per test run, kept on this host
DOMAIN_ID = str(10 + os.getpid() % 200)
ROS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": DOMAIN_ID}
os.environ.update(ROS_ENV)


def start_node(*params: str, name: str = "pixelsand", extra_args: tuple = ()) -> subprocess.Popen:
    """Run pixelsand_node with ``-p`` params ('name:=value')."""
    args = [str(NODE_EXE), "--ros-args", "-r", f"__node:={name}"]
    for p in params:
        args += ["-p", p]
    args += list(extra_args)
    return subprocess.Popen(args, env={**os.environ, **ROS_ENV}, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def stop_node(proc: subprocess.Popen, sig=signal.SIGINT, timeout: float = 5.0) -> tuple[int, float, str]:
    """Signal the process; return (exit status, seconds to exit, its output)."""
    t = time.monotonic()
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        return -9, time.monotonic() - t, out
    return proc.returncode, time.monotonic() - t, out


def wait_exit(proc: subprocess.Popen, timeout: float = 30.0) -> tuple[int, str]:
    """Wait for the process to end by itself; (exit status, output)."""
    out, _ = proc.communicate(timeout=timeout)
    return proc.returncode, out


class Client:
    """A client node in its own rclpy context."""

    def __init__(self, name: str = "pixelsand_test_client"):
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list | deque] = {}
        self.counts: dict[str, int] = {}    # messages taken by each subscription, kept or not
        self._subs: dict[str, object] = {}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def wait_for(self, predicate, timeout: float = 10.0, what: str = "condition") -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate():
                return
            self.executor.spin_once(timeout_sec=0.02)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def subscribe(self, msg_type, topic: str, key: str | None = None, reliable: bool = True, depth: int = 5,
                  keep: int | None = None):
        """Collect (receive time, message) in ``received[key]``; replaces an earlier one of that key.

        ``keep``: hold only the newest ``keep`` messages, as a display does (a benchmark's subscriber
        that kept every full-HD frame would grow by 250 MB a second, and its page faults would take
        a core from the node it measures).
        """
        key = key or topic
        self.unsubscribe(key)
        self.received[key] = [] if keep is None else deque(maxlen=keep)
        qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT)
        self.counts[key] = 0

        def take(msg) -> None:
            self.received[key].append((time.monotonic(), msg))
            self.counts[key] += 1
        self._subs[key] = self.node.create_subscription(msg_type, topic, take, qos)

    def unsubscribe(self, key: str) -> None:
        if key in self._subs:
            self.node.destroy_subscription(self._subs.pop(key))

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        client = self.node.create_client(srv_type, name)
        self.wait_for(lambda: client.service_is_ready(), timeout, f"service {name}")
        future = client.call_async(request)
        self.wait_for(future.done, timeout, f"reply from {name}")
        self.node.destroy_client(client)
        return future.result()


@contextmanager
def first_frame(*params: str, name: str = "pixelsand", topic: str | None = None, extra_args: tuple = ()):
    """Start a node, wait for its first frame on ``topic`` (default /NAME/image);
    yield (process, client, frame); close the client. The caller stops the node
    (to check how it ends) unless it is still running at exit, when it is stopped."""
    proc = start_node(*params, name=name, extra_args=extra_args)
    client = Client()
    try:
        client.subscribe(Image, topic or f"/{name}/image", "image")
        client.wait_for(lambda: client.received["image"], 30, f"a frame from {name}")
        yield proc, client, client.received["image"][-1][1]
    finally:
        client.close()
        if proc.poll() is None:
            status, _, out = stop_node(proc)
            assert status == 0, out


def image_array(msg) -> np.ndarray:
    """sensor_msgs/Image → numpy (rgba8 → HxWx4 uint8; 32FC2 → HxWx2 float32)."""
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if msg.encoding == "32FC2":
        return data.view("<f4").reshape(msg.height, msg.width, 2)
    channels = {"rgba8": 4, "rgb8": 3, "bgr8": 3, "mono8": 1}[msg.encoding]
    return data.reshape(msg.height, msg.step)[:, :msg.width * channels].reshape(msg.height, msg.width, channels)


def stats(msg) -> dict[str, float | str]:
    """~/stats values: numbers as floats, the rest (the scene's name) as they are."""
    def value(text: str) -> float | str:
        try:
            return float(text)
        except ValueError:
            return text
    return {kv.key: value(kv.value) for kv in msg.values}


def parameter_value(value) -> ParameterValue:
    """A Python value as the ParameterValue a `ros2 param set` would send."""
    v = ParameterValue()
    if isinstance(value, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, value
    elif isinstance(value, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, value
    elif isinstance(value, list) and all(isinstance(x, float) for x in value):
        v.type, v.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, value
    elif isinstance(value, list) and value and all(type(x) is int for x in value):
        v.type, v.integer_array_value = ParameterType.PARAMETER_INTEGER_ARRAY, value
    else:
        v.type, v.string_array_value = ParameterType.PARAMETER_STRING_ARRAY, value
    return v


def set_parameter(c: Client, node: str, name: str, value) -> tuple[bool, str]:
    """Set one parameter through the node's set_parameters service: (successful, reason)."""
    req = SetParameters.Request(parameters=[ParamMsg(name=name, value=parameter_value(value))])
    res = c.call(SetParameters, f"{node}/set_parameters", req).results[0]
    return res.successful, res.reason


def get_parameter(c: Client, node: str, name: str):
    """One parameter's value through the node's get_parameters service."""
    from rclpy.parameter import parameter_value_to_python
    reply = c.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=[name]))
    return parameter_value_to_python(reply.values[0])
