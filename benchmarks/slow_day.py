"""Run a benchmark as on a slower day: its processes inside a CPU cgroup whose quota lets them have only
part of this machine's cores, with the bench's dense 512² figure and triad measured in that cgroup
before and after it (what issue #31 asks to be quoted with every real-time result).

These machines' speed moves about 3× between days and within an hour (dense 512² from 70 to 270 M
cell-steps/s), so a target set "on a day as slow as" one cannot be checked when the day is fast. A CPU
quota takes time from every process of the run alike (the node, its threads, the subscriber, DDS's
threads), as a busier host does. It is not the same thing: a quota is spent in short bursts (a period
of ``--period-us``) where a slower CPU runs every instruction slower, so quote the figures measured
inside it, never the quota alone.

    .venv/bin/python benchmarks/slow_day.py --cpus 1.2 -- .venv/bin/python benchmarks/scenes_realtime.py \
        --seconds 40 --scenes display --size display=1920x1080
    .venv/bin/python benchmarks/slow_day.py --dense 81 -- COMMAND ...   # the quota that makes dense 512² ~81 M

Needs a writable cgroup CPU controller (root in a container with cgroup v1's ``cpu`` or v2's ``cpu.max``);
says so and exits 2 where there is none. Prints the command's output, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

V1, V2 = Path("/sys/fs/cgroup/cpu"), Path("/sys/fs/cgroup")
#: the dense figure: the bench's CPU backend at 512², float, one round, every core
BENCH = ["bench", "--sizes", "512x512", "--precisions", "float", "--backends", "cpu", "--first-step-runs", "0",
         "--rounds", "1", "--no-sparse", "--json"]
#: the quota's range a calibration searches, in cores, and how many probes it takes
SEARCH, PROBES = (0.5, float(os.cpu_count() or 1)), 6


def quota_us(cpus: float, period_us: int) -> int:
    """The quota of ``cpus`` cores each period, as the kernel takes it; ValueError where it cannot."""
    if not 1000 <= period_us <= 1_000_000:
        raise ValueError(f"the period must be 1000-1000000 us, as the kernel takes it (got {period_us})")
    if not 0 < cpus <= (os.cpu_count() or 1):
        raise ValueError(f"the cores must be > 0 and at most this machine's {os.cpu_count()} (got {cpus})")
    if cpus * period_us < 1000:
        raise ValueError(f"{cpus} cores of a {period_us} us period is under the least quota, 1000 us: "
                         "give a longer --period-us")
    return round(cpus * period_us)


class CpuQuota:
    """A cgroup of its own holding the processes it starts to ``cpus`` cores (a quota of cpus × period
    each period), removed on exit."""

    def __init__(self, cpus: float, period_us: int):
        quota_us(cpus, period_us)    # (refused before anything is made)
        self.period_us = period_us
        self.path, self.v2 = self._make()
        try:
            self.set(cpus)
        except OSError:
            self.path.rmdir()
            raise

    @staticmethod
    def _make() -> tuple[Path, bool]:
        name = f"pixelsand-slow-{os.getpid()}"
        controllers = V2 / "cgroup.controllers"
        if (V1 / "cpu.cfs_quota_us").exists():
            path, v2 = V1 / name, False
        elif controllers.exists() and "cpu" in controllers.read_text().split():
            path, v2 = V2 / name, True
        else:
            raise OSError("no cgroup CPU controller here (neither /sys/fs/cgroup/cpu nor cgroup v2's cpu)")
        try:
            path.mkdir()
        except OSError as error:
            raise OSError(f"cannot make the cgroup {path} ({error.strerror}): it needs a writable cgroup CPU "
                          "controller (root)") from error
        return path, v2

    def set(self, cpus: float) -> None:
        quota = quota_us(cpus, self.period_us)
        self.cpus = cpus
        if self.v2:
            (self.path / "cpu.max").write_text(f"{quota} {self.period_us}")
        else:
            (self.path / "cpu.cfs_period_us").write_text(str(self.period_us))
            (self.path / "cpu.cfs_quota_us").write_text(str(quota))

    def run(self, command: list[str], **kwargs) -> subprocess.CompletedProcess:
        """``command`` with its whole process tree in the cgroup (the child joins it before it execs)."""
        procs = self.path / "cgroup.procs"
        return subprocess.run(command, preexec_fn=lambda: procs.write_text(str(os.getpid())), **kwargs)

    def __enter__(self) -> "CpuQuota":
        return self

    def __exit__(self, *exc) -> None:
        try:
            self.path.rmdir()
        except OSError as error:    # a process of the command still in it (interrupted)
            print(f"slow_day: left {self.path} ({error.strerror}): rmdir it once its processes end", file=sys.stderr)


def dense(quota: CpuQuota) -> dict:
    """The bench's dense 512² figure (M cell-steps/s) and triad (GB/s), measured inside ``quota``."""
    out = quota.run([sys.executable, "-m", "pixelsand_ros.cli", *BENCH], capture_output=True, text=True,
                    check=True)
    result = json.loads(out.stdout)
    return {"dense_512_msteps": result["cpu_msteps"]["512x512 float"], "triad_gb_per_s": result["triad"]["gb_per_s"]}


def calibrate(quota: CpuQuota, target: float) -> list[dict]:
    """Bisect the quota (cores) for the dense figure ``target``; leaves ``quota`` at the probe nearest it
    and returns every probe. The figure is about monotonic in the quota, but the machine's own speed
    drifts while it searches: the figures measured around the run are what counts."""
    low, high = SEARCH
    probes = []
    for _ in range(PROBES):
        quota.set((low + high) / 2)
        probes.append({"cpus": round(quota.cpus, 3), **dense(quota)})
        print(f"  {probes[-1]}", file=sys.stderr, flush=True)
        low, high = (quota.cpus, high) if probes[-1]["dense_512_msteps"] < target else (low, quota.cpus)
    quota.set(min(probes, key=lambda p: abs(p["dense_512_msteps"] - target))["cpus"])
    return probes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    how = parser.add_mutually_exclusive_group(required=True)
    how.add_argument("--cpus", type=float, help="cores the command's processes may use in all")
    how.add_argument("--dense", type=float, help="find the quota that makes dense 512² this many M cell-steps/s")
    parser.add_argument("--period-us", type=int, default=2000, help="the quota's period (short: smoother)")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- then the command to run")
    args = parser.parse_args()
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("give the command to run after --")
    try:
        with CpuQuota(SEARCH[1] if args.cpus is None else args.cpus, args.period_us) as quota:
            probes = calibrate(quota, args.dense) if args.dense else []
            before = dense(quota)
            rc = quota.run(command).returncode
            after = dense(quota)
    except (OSError, ValueError) as error:
        print(f"slow_day: {error}", file=sys.stderr)
        return 2
    except subprocess.CalledProcessError as error:    # the bench itself failed
        print(f"slow_day: the bench failed (status {error.returncode}):\n{error.stderr[-2000:]}", file=sys.stderr)
        return 2
    print(json.dumps({"cpus": round(quota.cpus, 3), "period_us": args.period_us, "before": before, "after": after,
                      "calibration": probes, "command": command, "returncode": rc}))
    return rc


if __name__ == "__main__":
    sys.exit(main())
