"""The package installs the ROS way too: colcon build, the ament index, the
executable where `ros2 run` looks, shaders and config under share/."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_shaders_found_from_the_source_tree():
    from pixelsand_ros.resources import share_dir
    assert (share_dir() / "shaders" / "common.glsl").is_file()


@pytest.mark.slow
@pytest.mark.needs_ros
def test_colcon_build_installs_node_and_share(tmp_path):
    colcon = Path(sys.executable).with_name("colcon")
    if not colcon.exists():
        pytest.fail("colcon is not installed in this environment (make installs it)")
    src = tmp_path / "ws" / "src" / "pixelsand_ros"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "build", "install", "log", "out",
                                                             "*.egg-info", "__pycache__", ".pytest_cache"))
    ws = tmp_path / "ws"
    env = {**os.environ, "PATH": f"{colcon.parent}:{os.environ['PATH']}"}
    res = subprocess.run([str(colcon), "build"], cwd=ws, env=env,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    prefix = ws / "install" / "pixelsand_ros"
    node = prefix / "lib" / "pixelsand_ros" / "pixelsand_node"
    assert node.is_file() and os.access(node, os.X_OK)
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "pixelsand_ros").is_file()
    share = prefix / "share" / "pixelsand_ros"
    assert (share / "package.xml").is_file()
    assert sorted(str(p.relative_to(share)) for p in (share / "shaders").rglob("*.glsl")) == sorted(
        str(p.relative_to(ROOT)) for p in (ROOT / "shaders").rglob("*.glsl"))
    assert {p.name for p in (share / "launch").iterdir()} == {p.name for p in (ROOT / "launch").iterdir()}
    assert {p.name for p in (share / "config").iterdir()} >= {p.name for p in (ROOT / "config").iterdir()
                                                               if p.is_file()}
    assert {p.name for p in (share / "config" / "scenes").iterdir()} == {
        p.name for p in (ROOT / "config" / "scenes").glob("*.yaml")}
    site = next(prefix.glob("lib/python3*/site-packages"))
    # every module of the source tree is installed (a folder without __init__.py would not be)
    assert {str(p.relative_to(site)) for p in (site / "pixelsand_ros").rglob("*.py")} == {
        str(p.relative_to(ROOT)) for p in (ROOT / "pixelsand_ros").rglob("*.py")}

    # the installed package finds its own share/ folder through the ament index
    probe = ("import pixelsand_ros.resources as r, pixelsand_ros.ros.node as n, ament_index_python.packages as a;"
             "print(r.share_dir()); print(a.get_package_share_directory('pixelsand_ros')); print(n.__file__)")
    run_env = {**os.environ, "PYTHONPATH": str(site), "AMENT_PREFIX_PATH": str(prefix),
               "PIXELSAND_SHARE": ""}
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=run_env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [str(share), str(share), str(site / "pixelsand_ros" / "ros" / "node.py")]

    # what `ros2 run pixelsand_ros pixelsand_node` starts: the installed script publishes frames
    from .ros_harness import ROS_ENV, Client, stop_node
    from sensor_msgs.msg import Image
    node_env = {**run_env, **ROS_ENV, "PYTHONPATH": f"{site}:{os.environ.get('PYTHONPATH', '')}"}
    node_env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    proc = subprocess.Popen([str(node), "--ros-args", "-p", "width:=40", "-p", "height:=30"], env=node_env,
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    client = Client("colcon_check")
    try:
        client.subscribe(Image, "/pixelsand/image", "image")
        client.wait_for(lambda: client.received["image"], 30, "a frame from the colcon-installed node")
    finally:
        client.close()
        status, _, log = stop_node(proc)
    assert status == 0, log
    assert f"shaders from {share}" in log    # it ran from the install tree, not the source
    assert "Fast DDS profile fastdds_frames.xml" in log    # (installed, and found there)


@pytest.mark.slow
def test_pip_install_finds_shaders_and_scenes(tmp_path):
    """A plain (non-editable) pip install: package and share/ land in the target
    folder, and the simulation finds its shaders and scenes there; with nowhere to cache
    compiled code, it runs all the same."""
    target = tmp_path / "site"
    res = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                          str(ROOT)], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    probe = ("import pixelsand_ros, pixelsand_ros.resources as r, pixelsand_ros.scenes as s\n"
             "from pixelsand_ros.simulation import Simulation\n"
             "sc = s.load_scene('fountain').with_config(width=32, height=24)\n"
             "sim = Simulation(sc.config); sim.load_image(sc.initial_image()); sim.step(3)\n"
             "print(pixelsand_ros.__file__); print(r.share_dir()); print(sorted(s.builtin_scenes()))")
    env = {**os.environ, "PYTHONPATH": str(target), "PIXELSAND_SHARE": ""}
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    module, share, scenes = out.stdout.strip().splitlines()
    assert module.startswith(str(target)) and share == str(target / "share" / "pixelsand_ros")
    assert eval(scenes) == sorted(p.stem for p in (ROOT / "config" / "scenes").glob("*.yaml"))

    # a read-only install with nowhere to cache: it still runs, compiling in memory, and says so once
    shutil.rmtree(target / "pixelsand_ros" / "__pycache__")
    (target / "pixelsand_ros" / "__pycache__").write_text("not a folder")
    blocked = tmp_path / "a_file"
    blocked.write_text("")
    env = {**env, "NUMBA_CACHE_DIR": str(blocked / "numba"), "XDG_CACHE_HOME": str(blocked / "cache")}
    out = subprocess.run([sys.executable, "-c", probe], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    notes = [line for line in out.stderr.splitlines() if "cannot cache the compiled CPU step" in line]
    assert len(notes) == 1 and "NUMBA_CACHE_DIR" in notes[0], out.stderr


def test_the_rviz_config_shows_cloud_and_map_in_the_world_frame_the_world_launch_file_sets():
    import yaml
    rviz = yaml.safe_load((ROOT / "config" / "pixelsand.rviz").read_text())["Visualization Manager"]
    topics = {d["Class"]: d.get("Topic", {}).get("Value") for d in rviz["Displays"]}
    assert topics["rviz_default_plugins/PointCloud2"] == "/pixelsand/cloud"
    assert topics["rviz_default_plugins/Map"] == "/pixelsand/map"
    launch = (ROOT / "launch" / "pixelsand_world.launch.py").read_text()
    assert rviz["Global Options"]["Fixed Frame"] == "map" and '"world_frame": ("map"' in launch
