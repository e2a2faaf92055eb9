"""The node's frame loop (ros/frames.py), ROS-free, in this process: ticks, pauses, frames by hand,
explosion floods, resets and images decoded off the tick."""

from __future__ import annotations

import numpy as np
import pytest

from pixelsand_ros.images import builtin
from pixelsand_ros.ros.frames import MAX_QUEUED_EXPLOSIONS, MAX_TICK_S, FrameLoop, step_cap
from pixelsand_ros.scenes import load_scene
from pixelsand_ros.simulation import Simulation


COUNTERS = ("explosions_received", "explosions_applied", "explosions_dropped", "ticks_cut", "ticks_while_loading",
            "images_loaded", "images_replaced")


@pytest.fixture
def loop(closing):
    scene = load_scene("default").with_config(width=48, height=32, backend="numpy")
    sim = closing(Simulation(scene.config))
    image = builtin("pour", 48, 32, 1)
    sim.load_image(image)
    params = {"rate": 30.0, "time_scale": 1.0, "max_substeps_per_frame": 1000}
    loaded = []
    frames = FrameLoop(sim, scene, image, "builtin:pour", dict.fromkeys(COUNTERS, 0), params.__getitem__, now=100.0,
                       on_load=lambda: loaded.append(sim.steps))
    frames.loaded = loaded
    yield frames
    frames.close()


def _stepped(loop) -> float:
    """Steps run plus steps owed and dropped (what a tick's wall-time budget left undone is owed to the
    next ticks, up to a frame period, and the rest dropped and counted)."""
    return loop.sim.steps + (loop.dropped_s + loop.behind_s * loop.param("time_scale")) * 240


def _all_of(steps: float, wall_steps: int) -> bool:
    """Whether ``steps`` account for the wall time's ``wall_steps``: all of them but the fraction of a step
    the timeline carries to the next frame (under one; owed time, repaid in seconds, can leave 0.99…, and
    the sum of the other terms, floats, then round to one step short: both ends allow for that)."""
    return wall_steps - 1 - 1e-6 < steps <= wall_steps + 1e-6


def test_a_tick_steps_the_time_since_the_last_and_a_stall_is_dropped_and_counted(loop):
    loop.tick(100.125)
    assert loop.sim.steps > 0 and _all_of(_stepped(loop), 30)   # 240 steps/s × 0.125 s
    before = loop.sim.steps
    loop.tick(105.125)                  # a 5 s stall: only MAX_TICK_S of it is stepped, the rest dropped
    assert loop.sim.steps - before <= int(240 * MAX_TICK_S)
    assert _all_of(_stepped(loop), 30 + 5 * 240)                # simulated + owed + dropped = wall


def test_at_a_low_rate_a_frame_period_is_no_stall_and_the_time_adds_up(loop):
    """(at 0.1 Hz, 36 of 40 s used to be neither simulated nor counted as dropped)"""
    loop.param = {"rate": 0.1, "time_scale": 2.0, "max_substeps_per_frame": 1000}.__getitem__
    for k in range(1, 5):               # 10 s frames: each one's time is due (some of it dropped by the caps)
        loop.tick(100.0 + 10.0 * k)
        assert _all_of((loop.sim.sim_time + loop.dropped_s + 2.0 * loop.behind_s) * 240, 240 * 2 * 10 * k)


@pytest.mark.parametrize("setting,steps", [(0, 500), (16, 480)])
def test_by_default_a_tick_may_run_what_its_period_needs_at_any_max_speed(closing, monkeypatch, setting, steps):
    """At max_speed 500 and 30 Hz a frame is 16.7 steps: the cap of 16 that was the default dropped
    4 % of the time on every machine (the shipped `original` scene); 0 caps at two periods' steps."""
    import pixelsand_ros.ros.frames as frames
    monkeypatch.setattr(frames, "TICK_BUDGET_SHARE", 1e6)    # (a busy machine's budget cuts are not the point)
    monkeypatch.setattr(frames, "TICK_BUDGET_MAX_S", 1e6)
    scene = load_scene("default").with_config(width=24, height=16, backend="numpy", max_speed=500.0)
    sim = closing(Simulation(scene.config))
    image = builtin("pour", 24, 16, 1)
    sim.load_image(image)
    params = {"rate": 30.0, "time_scale": 1.0, "max_substeps_per_frame": setting}
    loop = FrameLoop(sim, scene, image, "builtin:pour", dict.fromkeys(COUNTERS, 0), params.__getitem__, now=0.0)
    try:
        for k in range(1, 31):
            loop.tick(k / 30)
        assert sim.steps == steps    # (a capped frame's rest is owed, up to a period, then dropped)
        assert loop.dropped_s + loop.behind_s == pytest.approx((500 - steps) / 500, abs=1 / 500)
    finally:
        loop.close()


def test_the_automatic_cap_is_two_frame_periods_of_steps_and_a_setting_is_kept():
    assert step_cap(0, 500.0, 1.0, 30.0) == 34 and step_cap(0, 240.0, 1.0, 30.0) == 16
    assert step_cap(0, 240.0, 10.0, 30.0) == 160 and step_cap(0, 240.0, 0.0, 30.0) == 1
    assert step_cap(7, 500.0, 1.0, 30.0) == 7


def test_paused_it_steps_nothing_and_resumes_from_the_resume(loop):
    loop.pause(True, 100.0)
    loop.tick(101.0)
    assert loop.sim.steps == 0 and loop.values()["paused"] == 1
    loop.pause(False, 102.0)
    loop.tick(102.125)                               # the paused second is not stepped afterwards
    assert loop.sim.steps > 0 and _all_of(_stepped(loop), 30)


def test_a_frame_asked_for_by_hand_runs_every_step_of_it(loop, monkeypatch):
    """~/step's frame is not held to a tick's wall-time budget: with none left at all (a busy
    machine) a tick drops time, the frame asked for by hand still runs all of its steps."""
    import pixelsand_ros.ros.frames as frames
    monkeypatch.setattr(frames, "TICK_BUDGET_MAX_S", 0.0)
    assert loop.advance(0.125) < 30 and loop.dropped_s > 0
    before, owed, dropped = loop.sim.steps, loop.behind_s, loop.dropped_s
    assert loop.advance(0.125, budgeted=False) == 30 and loop.sim.steps - before == 30
    assert (loop.behind_s, loop.dropped_s) == (owed, dropped)    # (what the ticks owe stays theirs)


def test_what_a_costly_tick_leaves_undone_the_next_ticks_make_up_up_to_a_frame_period(loop, monkeypatch):
    """A burst of costly frames (an explosion) cut at the budget used to drop its time for good, though
    the cheap frames after it had room to spare: real time fell below 1 on a machine that keeps up."""
    import pixelsand_ros.ros.frames as frames
    monkeypatch.setattr(frames, "TICK_BUDGET_MAX_S", 0.0)      # a tick with no budget at all runs nothing
    step = 1 / 240                                            # (the timeline keeps a step's fraction)
    loop.tick(100.0 + 1 / 30)
    assert loop.sim.steps == 0 and loop.dropped_s == 0 and loop.behind_s == pytest.approx(1 / 30, abs=step)
    loop.tick(100.0 + 3 / 30)                                 # owed: one period; the rest dropped
    assert loop.sim.steps == 0 and loop.behind_s == pytest.approx(1 / 30)
    assert loop.dropped_s == pytest.approx(2 / 30, abs=step)
    monkeypatch.setattr(frames, "TICK_BUDGET_MAX_S", 1e6)     # room again: the owed period is made up
    monkeypatch.setattr(frames, "TICK_BUDGET_SHARE", 1e6)
    loop.tick(100.0 + 4 / 30)
    assert 16 <= loop.sim.steps <= 17 and loop.behind_s == 0 and _all_of(_stepped(loop), 32)


@pytest.mark.parametrize("leave", ["pause", "switch"])
def test_what_is_owed_is_dropped_and_counted_on_a_pause_or_a_switch(loop, monkeypatch, closing, leave):
    import pixelsand_ros.ros.frames as frames
    monkeypatch.setattr(frames, "TICK_BUDGET_MAX_S", 0.0)
    loop.tick(100.0 + 1 / 30)
    assert loop.behind_s > 0
    if leave == "pause":
        loop.pause(True, 100.1)
    else:
        scene = load_scene("default").with_config(width=48, height=32, backend="numpy")
        loop.switch(closing(Simulation(scene.config)), scene, builtin("pour", 48, 32, 1), "builtin:pour")
    assert loop.behind_s == 0 and loop.dropped_s == pytest.approx(1 / 30, abs=1 / 240)


def test_an_explosion_flood_keeps_the_newest_and_counts_the_rest(loop):
    for k in range(MAX_QUEUED_EXPLOSIONS + 10):
        loop.queue_explosion(24.0, 16.0, float(k + 1), 5.0)
    c = loop.counters
    assert c["explosions_received"] == MAX_QUEUED_EXPLOSIONS + 10 and c["explosions_dropped"] == 10
    assert loop.values()["explosions_queued"] == MAX_QUEUED_EXPLOSIONS
    loop.advance(1 / 30)
    assert c["explosions_applied"] == MAX_QUEUED_EXPLOSIONS and loop.values()["explosions_queued"] == 0


def test_a_reset_drops_queued_explosions_restarts_the_scene_and_says_so(loop):
    loop.tick(100.5)
    loop.queue_explosion(24.0, 16.0, 300.0, 5.0)
    loop.reset()
    assert loop.counters["explosions_dropped"] == 1 and loop.loaded == [loop.sim.steps]
    assert np.array_equal(loop.sim.read_image(), loop.initial)


def test_an_image_decoded_off_the_tick_is_applied_on_a_later_tick(loop):
    other = builtin("heap", 48, 32, 2)
    loop.loader.submit("image:builtin:heap", lambda: other)
    while loop.loader.busy:
        assert loop.tick(100.0) is None
    assert loop.image_spec == "builtin:heap" and np.array_equal(loop.initial, other)
    assert loop.counters["images_loaded"] == 1 and loop.loaded


def test_an_image_that_fails_to_decode_is_handed_back_with_its_reason(loop):
    def bad():
        raise ValueError("not a PNG")
    loop.loader.submit("reset_image", bad)
    failed = None
    while failed is None:
        failed = loop.tick(100.0)
    assert failed == ("reset_image", "not a PNG") and loop.image_spec == "builtin:pour"
