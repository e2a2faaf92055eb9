"""Every hostile scene file of ``test/hostile_inputs.py`` through the CLI (``pixelsand render``)
and the node (``pixelsand_node -p scene:=...``): how long each takes to answer, its exit status,
whether it printed one line or a traceback, and its peak memory above a normal start.

    .venv/bin/python benchmarks/hostile_inputs.py [--timeout 20] [--only CLASS] [--old-tree PATH]

``--old-tree`` runs an older checkout's CLI and node instead (before and after in one table).
A case still running at ``--timeout`` is killed and shown so. Prints a markdown table and a
summary line (worst time, worst peak above a normal start). Needs the ROS wheels for the node.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from test.hostile_inputs import CASES  # noqa: E402

ROS_ENV = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "ROS_DOMAIN_ID": str(10 + os.getpid() % 200)}
#: runs argv[2:] as its child and writes the child's peak memory (KiB) to the file argv[1]: a child's
#: ru_maxrss starts from its parent's at the fork, so the fork is made from this small process
MEASURE = ("import os, signal, sys\npid = os.fork()\nif pid == 0:\n    os.execvp(sys.argv[2], sys.argv[2:])\n"
           "signal.signal(signal.SIGINT, signal.SIG_IGN)\n_, status, usage = os.wait4(pid, 0)\n"
           "open(sys.argv[1], 'w').write(str(usage.ru_maxrss))\n"
           "sys.exit(os.waitstatus_to_exitcode(status) % 256)")


def commands(old_tree: str | None) -> dict[str, list[str]]:
    """How to run the CLI and the node, from this tree or an older one."""
    if old_tree is None:
        bin_dir = Path(sys.executable).parent
        return {"cli": [str(bin_dir / "pixelsand")], "node": [str(bin_dir / "pixelsand_node")]}
    path = f"import sys; sys.path.insert(0, {old_tree!r})\n"
    node = (path + "try:\n    from pixelsand_ros.ros.node import main\nexcept ImportError:\n"
            "    from pixelsand_ros.node import main\nsys.exit(main())")
    return {"cli": [sys.executable, "-c", path + "from pixelsand_ros.cli import main; sys.exit(main())"],
            "node": [sys.executable, "-c", node]}


def tree_rss_mb(pid: int) -> float:
    """Resident memory of the processes under ``pid`` (not itself), MB, now."""
    total = 0.0
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except OSError:
        return 0.0
    for child in map(int, children):
        try:
            rss = next(line for line in Path(f"/proc/{child}/status").read_text().splitlines()
                       if line.startswith("VmRSS:"))
            total += int(rss.split()[1]) / 1024
        except (OSError, StopIteration):
            pass
        total += tree_rss_mb(child)
    return total


def run(command: list[str], timeout: float, stop_after: float | None = None) -> dict:
    """Run to its end (or kill it at ``timeout``; SIGINT it at ``stop_after``): seconds, status,
    output lines, whether a traceback showed, and its peak resident memory (MB, its children too)."""
    with tempfile.TemporaryFile() as out, tempfile.NamedTemporaryFile("r") as peak:
        started = time.monotonic()
        proc = subprocess.Popen([sys.executable, "-S", "-c", MEASURE, peak.name, *command], stdout=out,
                                stderr=subprocess.STDOUT, env={**os.environ, **ROS_ENV}, start_new_session=True)
        timer = threading.Timer(timeout, lambda: os.killpg(proc.pid, signal.SIGKILL))    # (it and its children)
        nudge = None if stop_after is None else threading.Timer(stop_after, os.killpg, (proc.pid, signal.SIGINT))
        for t in (timer, nudge):
            if t is not None:
                t.start()
        sampled = 0.0    # (a killed run leaves no peak of its own: its memory, sampled while it ran)
        while proc.poll() is None:
            sampled = max(sampled, tree_rss_mb(proc.pid))
            time.sleep(0.1)
        seconds = time.monotonic() - started
        timer.cancel()
        if nudge is not None:
            nudge.cancel()
        out.seek(0)
        text = out.read().decode(errors="replace")
        peak_kib = float(peak.read() or "nan")    # (none when it was killed: the measuring process went too)
    lines = [line for line in text.splitlines() if line.strip()]
    return {"seconds": seconds, "status": proc.returncode, "killed": seconds >= timeout, "lines": len(lines),
            "traceback": "Traceback" in text, "peak_mb": peak_kib / 1024, "sampled_mb": sampled,
            "last": lines[-1] if lines else ""}


def describe(r: dict, base_mb: float) -> str:
    if r["killed"]:
        return f"killed after {r['seconds']:.0f} s, at {r['sampled_mb'] - base_mb:+.0f} MB"
    what = "traceback" if r["traceback"] else f"{r['lines']} line" + ("s" if r["lines"] != 1 else "")
    return f"{r['seconds']:.2f} s, status {r['status']}, {what}, {r['peak_mb'] - base_mb:+.0f} MB"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds before a case is killed")
    parser.add_argument("--only", help="only cases of this class (e.g. 'alias bomb')")
    parser.add_argument("--old-tree", help="an older checkout to run instead of this one")
    args = parser.parse_args()
    cmd = commands(args.old_tree)
    folder = Path(tempfile.mkdtemp(prefix="hostile-"))
    normal = folder / "normal.yaml"
    normal.write_text("canvas: {width: 32, height: 24}\nimage: builtin:scatter\n")
    render = ["render", "--frames", "1", "--out", str(folder / "out.png"), "--scene"]
    base = {"cli": run(cmd["cli"] + render + [str(normal)], 120),
            "node": run(cmd["node"] + ["--ros-args", "-p", f"scene:={normal}"], 120, stop_after=8.0)}
    print(f"normal start: CLI {base['cli']['peak_mb']:.0f} MB, node {base['node']['peak_mb']:.0f} MB peak\n")
    print("| input | class | CLI | node |\n| --- | --- | --- | --- |")
    worst_s = worst_mb = 0.0
    for i, case in enumerate(c for c in CASES if args.only in (None, c.group)):
        sub = folder / f"case{i}"
        sub.mkdir()
        path = case.make(sub)
        cli = run(cmd["cli"] + render + [str(path)], args.timeout)
        node = run(cmd["node"] + ["--ros-args", "-p", f"scene:={path}"], args.timeout)
        worst_s = max(worst_s, cli["seconds"], node["seconds"])
        worst_mb = max([worst_mb, *(r["peak_mb"] - base[k]["peak_mb"] for k, r in (("cli", cli), ("node", node))
                                    if not r["killed"])])
        print(f"| {case.name} | {case.group} | {describe(cli, base['cli']['peak_mb'])} | "
              f"{describe(node, base['node']['peak_mb'])} |", flush=True)
    print(f"\nworst answer {worst_s:.2f} s; worst peak {worst_mb:+.0f} MB above a normal start "
          "(MB: peak resident memory of the process, or of its largest child; a killed one: its resident memory "
          "when last sampled, its children added)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
