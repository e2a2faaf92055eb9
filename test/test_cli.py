"""The pixelsand CLI as a user runs it: its own process, real files."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]


def pixelsand(*args, env=None, timeout=240):
    exe = Path(sys.executable).with_name("pixelsand")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})


def test_render_writes_a_gif_and_prints_stats(tmp_path):
    out = tmp_path / "r.gif"
    res = pixelsand("render", "--frames", "12", "--out", str(out))
    assert res.returncode == 0, res.stderr
    stats = json.loads(res.stdout.strip().splitlines()[-1])
    assert stats["frames"] == 12 and stats["steps"] == 12 * 8  # 240 px/s at 30 fps
    assert stats["particles_start"] == stats["particles_end"] > 1000
    assert stats["steps_per_s"] > 0
    with Image.open(out) as gif:
        assert gif.n_frames == 12 and gif.size == (320, 240)


def test_render_png_frames_numpy_backend(tmp_path):
    res = pixelsand("render", "--frames", "3", "--backend", "numpy", "--out", str(tmp_path / "f"))
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == [f"frame_000{i}.png" for i in range(3)]


@pytest.mark.slow
def test_render_sheet_puts_frames_side_by_side(tmp_path):
    out = tmp_path / "sheet.png"
    res = pixelsand("render", "--scene", "hourglass", "--frames", "6", "--sheet", "3", "--out", str(out))
    assert res.returncode == 0, res.stderr
    with Image.open(out) as sheet:
        assert sheet.size == (3 * 180 + 2 * 4, 270)
    bad = pixelsand("render", "--frames", "2", "--sheet", "2", "--out", str(tmp_path / "x.gif"))
    assert bad.returncode == 1 and "--out must end in .png" in bad.stderr


@pytest.mark.slow
def test_bench_json(tmp_path):
    res = pixelsand("bench", "--sizes", "32x32", "--steps", "4", "--repeats", "2", "--rounds", "2",
                    "--first-step-runs", "1", "--no-sparse", "--json")    # (sparse_cost: test_sparse_bench_…)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert len(lines) == 1
    data = json.loads(lines[0])
    keys = {"32x32 float", "32x32 rgba8"}
    for key in ("gl_msteps", "cpu_msteps", "numpy_msteps", "cpu_over_gl", "cpu_over_numpy"):
        assert set(data[key]) == keys
        assert all(v > 0 for v in data[key].values())
    assert all(len(r["cpu_rounds"]) == 2 and r["renderer"] for r in data["results"])
    assert data["triad"]["gb_per_s"] > 0 and data["bytes_per_cell_step"] > 0
    assert set(data["cpu_share_of_bound"]) == keys
    assert all(data["first_step"][k] > 0 for k in ("gl_s", "cpu_cold_cache_s", "cpu_warm_cache_s"))


@pytest.mark.needs_numba
@pytest.mark.parametrize("workload", ["falling column", "scattered blasts"])
def test_sparse_bench_reports_its_cost_share_against_the_target(workload):
    """bench's sparse workloads (at full HD in `pixelsand bench`) on a small canvas, in this process."""
    from pixelsand_ros.tools import bench
    out = bench.sparse_cost(workload, width=160, height=96, steps=8, repeats=1)
    assert out["workload"] == workload and out["size"] == "160x96"
    assert 0 < out["pixel_share"] < 1 and out["cost_share"] > 0 and out["dense_ms"] > 0
    assert out["target"] == pytest.approx(1.5 * out["pixel_share"] + 0.05, abs=1e-3)


@pytest.mark.needs_numba
def test_repose_bench_reports_the_extra_share_against_the_target():
    """bench's angle-of-repose cost (at 512² in `pixelsand bench`) on a small canvas, in this process."""
    from pixelsand_ros.tools import bench
    out = bench.repose_cost(side=64, steps=4, repeats=1)
    assert out["target"] == bench.REPOSE_TARGET and out["met"] == (out["dense"]["extra_share"] <= 0.15)
    for workload in ("dense", "collapsing block"):
        assert out[workload]["plain_ms"] > 0 and out[workload]["repose_ms"] > 0
        assert out[workload]["extra_share"] == pytest.approx(
            out[workload]["repose_ms"] / out[workload]["plain_ms"] - 1, abs=0.5)    # (a median of ratios)
        assert np.isfinite(out[workload]["same_state_extra_share"]) and out[workload]["same_state_extra_share"] > -1


@pytest.mark.needs_numba
def test_scene_frames_bench_times_the_frames_after_the_first_second():
    """bench.scene_frames plays a shipped scene frame by frame (compare_trees' frame workloads)."""
    from pixelsand_ros.tools import bench
    out = bench.scene_frames("default", seconds=1.5, fps=10.0, threads=1)
    assert out["scene"] == "default" and out["frames"] == 5 and out["steps"] > 0
    assert 0 < out["median_ms"] and 0 < out["mean_ms"]
    assert out["share_of_period"] == pytest.approx(out["mean_ms"] * 10.0 / 1e3, abs=1e-3)


def test_bad_scene_is_one_clear_line():
    res = pixelsand("render", "--scene", "nope", "--frames", "1")
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pixelsand: error: unknown scene 'nope'; built-in: ")
    assert "default" in lines[0] and ".yaml" in lines[0]


def test_render_records_ros2_messages_to_mcap(tmp_path):
    """What Foxglove and `ros2 bag play` read: CDR sensor_msgs/msg/Image on the node's topic
    names, stamped at the simulated instants, the same frames the library computes."""
    import numpy as np
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from pixelsand_ros.scenes import SceneRunner, load_scene
    from pixelsand_ros.simulation import Simulation

    out = tmp_path / "run.mcap"
    res = pixelsand("render", "--frames", "5", "--fps", "10", "--stamp-origin", "1000.5", "--out", str(out))
    assert res.returncode == 0, res.stderr
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        messages = [(c.topic, s.name, s.encoding, c.message_encoding, m.log_time, msg)
                    for s, c, m, msg in reader.iter_decoded_messages()]
    assert header.profile == "ros2"
    assert {c.topic for c in summary.channels.values()} == {"/pixelsand/image", "/pixelsand/speed"}
    assert all(s == "sensor_msgs/msg/Image" and enc == "ros2msg" and menc == "cdr"
               for _, s, enc, menc, _, _ in messages)
    images = [(t, msg) for topic, _, _, _, t, msg in messages if topic == "/pixelsand/image"]
    speeds = [msg for topic, _, _, _, _, msg in messages if topic == "/pixelsand/speed"]
    assert len(images) == len(speeds) == 5
    stamps = [msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 for _, msg in images]
    np.testing.assert_allclose(stamps, [1000.5 + 0.1 * (k + 1) for k in range(5)], atol=1e-6)
    assert [t for t, _ in images] == [msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for _, msg in images]
    scene = load_scene("default")
    with Simulation(scene.config) as sim:        # the same frames, computed here
        sim.load_image(scene.initial_image())
        runner = SceneRunner(scene, sim)
        for (_, msg), speed in zip(images, speeds):
            runner.advance(0.1)
            assert (msg.encoding, msg.width, msg.height, msg.step) == ("rgba8", 320, 240, 1280)
            assert msg.header.frame_id == "pixelsand"
            np.testing.assert_array_equal(np.frombuffer(bytes(msg.data), np.uint8).reshape(240, 320, 4),
                                          sim.read_image())
            assert (speed.encoding, speed.step) == ("32FC2", 320 * 8)
            np.testing.assert_array_equal(np.frombuffer(bytes(speed.data), "<f4").reshape(240, 320, 2),
                                          sim.read_speed())
