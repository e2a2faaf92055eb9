"""benchmarks/slow_day.py: a command's processes held to part of the machine's cores by a cgroup of
their own, which is gone afterwards; bad quotas refused before anything is made."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "slow_day", Path(__file__).resolve().parents[2] / "benchmarks" / "slow_day.py")
slow_day = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(slow_day)

#: a CPU-bound child that needs several periods' quota of the test's (tens of ms of CPU)
BUSY = [sys.executable, "-c", "n = 0\nfor i in range(500_000): n += i\nprint(open('/proc/self/cgroup').read())"]
#: a twentieth of a core, 5 ms each 100 ms: a busy child gets more than that of a loaded machine's cores
#: (unless more than 20 processes want each one), so it is held back by the quota however busy the machine
CPUS, PERIOD_US = 0.05, 100_000


def _quota_or_refusal(cpus: float, period_us: int = 2000):
    """A CpuQuota, or None where this machine has no writable cgroup CPU controller (after checking that
    the refusal says so)."""
    try:
        return slow_day.CpuQuota(cpus, period_us)
    except OSError as error:
        assert "cgroup" in str(error), error
        return None


def test_a_command_runs_in_a_cgroup_of_its_own_held_to_its_quota_and_the_cgroup_goes_after():
    quota = _quota_or_refusal(CPUS, PERIOD_US)
    if quota is None:
        return
    with quota:
        path = quota.path
        out = quota.run(BUSY, capture_output=True, text=True, check=True).stdout
        assert path.name in out    # the child ran inside it
        if quota.v2:
            assert (path / "cpu.max").read_text().split() == ["5000", "100000"]
        else:
            assert (path / "cpu.cfs_quota_us").read_text().strip() == "5000"
            assert (path / "cpu.cfs_period_us").read_text().strip() == "100000"
        stat = (path / "cpu.stat").read_text()
        throttled = int(next(line.split()[1] for line in stat.splitlines() if line.startswith("nr_throttled")))
        assert throttled > 0    # it was held back
    assert not path.exists()


@pytest.mark.parametrize("cpus,period_us,says", [
    (0.0, 2000, "must be > 0"), (-1.0, 2000, "must be > 0"), (float("nan"), 2000, "must be > 0"),
    (float(os.cpu_count() + 1), 2000, "at most"), (0.4, 2000, "least quota"), (1.0, 10, "period must be"),
])
def test_a_quota_it_cannot_set_is_refused_and_leaves_no_cgroup(cpus, period_us, says):
    with pytest.raises(ValueError, match=says):
        slow_day.CpuQuota(cpus, period_us)
    name = f"pixelsand-slow-{os.getpid()}"    # (the one this process would make)
    assert not (slow_day.V1 / name).exists() and not (slow_day.V2 / name).exists()


def test_the_command_line_refuses_a_missing_command_and_bad_cores_with_status_2():
    script = str(Path(slow_day.__file__))
    missing = subprocess.run([sys.executable, script, "--cpus", "1"], capture_output=True, text=True)
    assert missing.returncode == 2 and "give the command" in missing.stderr
    bad = subprocess.run([sys.executable, script, "--cpus", "0", "--", "true"], capture_output=True, text=True)
    assert bad.returncode == 2 and "must be > 0" in bad.stderr
