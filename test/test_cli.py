"""The pixelsand CLI as a user runs it: its own process, real files."""

import json
import os
import subprocess
import sys
from pathlib import Path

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


def test_render_sheet_puts_frames_side_by_side(tmp_path):
    out = tmp_path / "sheet.png"
    res = pixelsand("render", "--scene", "hourglass", "--frames", "6", "--sheet", "3", "--out", str(out))
    assert res.returncode == 0, res.stderr
    with Image.open(out) as sheet:
        assert sheet.size == (3 * 180 + 2 * 4, 270)
    bad = pixelsand("render", "--frames", "2", "--sheet", "2", "--out", str(tmp_path / "x.gif"))
    assert bad.returncode == 1 and "--out must end in .png" in bad.stderr


def test_bench_json(tmp_path):
    res = pixelsand("bench", "--sizes", "32x32,48x40", "--steps", "4", "--repeats", "2", "--json")
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert len(lines) == 1
    data = json.loads(lines[0])
    for key in ("gl_msteps", "numpy_msteps", "ratio"):
        assert set(data[key]) == {"32x32", "48x40"}
        assert all(v > 0 for v in data[key].values())
    assert data["first_step_s"] > 0


def test_bad_scene_is_one_clear_line():
    res = pixelsand("render", "--scene", "nope", "--frames", "1")
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pixelsand: error: unknown scene 'nope'; built-in: ")
    assert "default" in lines[0] and ".yaml" in lines[0]
