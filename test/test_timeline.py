"""Simulated time (timeline.py through Simulation.advance): a deadline cuts a frame and counts the
rest as dropped."""

from __future__ import annotations

import time

import pytest

from pixelsand_ros.images import builtin
from pixelsand_ros.simulation import SimConfig, Simulation

W, H = 48, 32


def test_a_deadline_cuts_the_frame_and_counts_the_rest_as_dropped():
    with Simulation(SimConfig(width=W, height=H, backend="numpy")) as s:
        s.load_image(builtin("pour", W, H, 1))
        result = s.advance(0.5, deadline=time.perf_counter())        # already passed: nothing runs
        assert (result.steps, result.cut) == (0, True) and result.dropped_s == pytest.approx(0.5)
        result = s.advance(0.05, deadline=time.perf_counter() + 3600)
        assert (result.steps, result.cut, result.dropped_s) == (12, False, 0.0)
        assert s.steps == 12
