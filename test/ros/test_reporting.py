"""The node's reporter (ros/reporting.py), with a stand-in node and source: OK running, WARN paused,
its figures, the status line."""

from __future__ import annotations

import time

import pytest

pytest.importorskip("rclpy", reason="rclpy is not installed (make installs the ROS 2 Jazzy wheels)")

from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402

from pixelsand_ros.ros.reporting import Reporter  # noqa: E402


class _Publisher:
    def __init__(self, subscribers: int) -> None:
        self.sent, self.subscribers = [], subscribers

    def publish(self, msg) -> None:
        self.sent.append(msg)

    def get_subscription_count(self) -> int:
        return self.subscribers


class _Node:
    """The few things of a node the reporter uses."""

    def __init__(self) -> None:
        self.publishers: dict[str, _Publisher] = {}
        self.lines: list[str] = []

    def create_publisher(self, _type, topic: str, _qos):
        self.publishers[topic] = _Publisher(1)
        return self.publishers[topic]

    def get_fully_qualified_name(self) -> str:
        return "/robot1/sand"

    def get_logger(self):
        node = self

        class Logger:
            def info(self, line: str) -> None:
                node.lines.append(line)
        return Logger()

    def get_clock(self):
        from rclpy.clock import Clock
        return Clock()


class _Source:
    backend, backend_reason, label, canvas = "cpu", "auto: software GL", "cpu (2 threads)", "48x32"
    paused, sim_time, dropped_s, ticks, lost = False, 0.0, 0.0, 0, 0

    def figures(self) -> dict:
        return {"frames": self.ticks, "refused": 3}

    def particles(self) -> int:
        return 1234

    def subscribers(self) -> dict:
        return {"image": 1, "speed": 0, "speed_color": 0}


def test_the_reporter_says_ok_running_warn_paused_and_carries_the_figures():
    node, source = _Node(), _Source()
    params = {"rate": 30.0, "time_scale": 1.0, "status_period": 0.0}
    reporter = Reporter(node, source, params.__getitem__)
    reporter.report()
    stats = node.publishers["~/stats"].sent[-1]
    values = {kv.key: kv.value for kv in stats.values}
    assert stats.name == "/robot1/sand" and stats.hardware_id == "cpu" and "auto: software GL" in stats.message
    assert values["refused"] == "3" and "real_time_factor" in values and "fps" in values
    (status,) = node.publishers["/diagnostics"].sent[-1].status
    assert status.level == DiagnosticStatus.WARN and "real-time factor" in status.message   # no window yet: 0
    source.paused = True
    reporter._last_diagnostics = 0.0
    reporter.report()
    (status,) = node.publishers["/diagnostics"].sent[-1].status
    assert status.level == DiagnosticStatus.WARN and status.message == "paused"
    assert {kv.key: kv.value for kv in status.values}["particles"] == "1234"


def test_the_status_line_names_the_backend_and_the_subscribers():
    node, source = _Node(), _Source()
    params = {"rate": 30.0, "time_scale": 1.0, "status_period": 1e-9}
    reporter = Reporter(node, source, params.__getitem__)
    reporter._last_status = 0.0
    reporter.report()
    (line,) = node.lines
    assert "cpu (2 threads)" in line and "1234 particles" in line and "image=1 speed=0 speed_color=0" in line


def test_diagnostics_warn_while_the_middleware_loses_messages():
    node, source = _Node(), _Source()
    params = {"rate": 30.0, "time_scale": 0.0, "status_period": 0.0}     # (no real-time warning)
    reporter = Reporter(node, source, params.__getitem__)
    source.lost = 7
    reporter._window = (reporter._window[0] - 2.0, *reporter._window[1:])   # a window has passed
    reporter.report()
    (status,) = node.publishers["/diagnostics"].sent[-1].status
    assert status.level == DiagnosticStatus.WARN and "7 messages lost by the middleware" in status.message
    reporter._window = (reporter._window[0] - 2.0, *reporter._window[1:])   # a window without losses
    reporter._last_diagnostics = 0.0
    reporter.report()
    (status,) = node.publishers["/diagnostics"].sent[-1].status
    assert status.level == DiagnosticStatus.OK, status.message


def test_the_stats_carry_the_cpu_the_process_took_a_wall_second():
    """(so a slow real-time factor can be told apart: the node short of CPU, or the machine)"""
    node, source = _Node(), _Source()
    reporter = Reporter(node, source, {"rate": 30.0, "time_scale": 1.0, "status_period": 0.0}.__getitem__)
    _, *rest, _ = reporter._window
    reporter._window = (time.perf_counter() - 2.0, *rest, time.process_time() - 3.0)   # 3 CPU s in 2 wall s
    reporter._last_stats = 0.0
    reporter.report()
    values = {kv.key: kv.value for kv in node.publishers["~/stats"].sent[-1].values}
    assert float(values["cpu_cores"]) == pytest.approx(1.5, abs=0.1)
