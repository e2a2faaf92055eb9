"""The fast subsets of `pixelsand accuracy` and `pixelsand stability`: every
invariant holds on the stiff and extreme cases, and the default setting's
error stays within its documented bound (bounds on error, never on time)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pixelsand_ros.tools import accuracy, stability
from pixelsand_ros.config import BACKENDS


@pytest.fixture(scope="module")
def quick_results():
    return accuracy.sweep(quick=True)


@pytest.mark.parametrize("case", list(accuracy.CASES))
def test_default_setting_error_within_bound(quick_results, case):
    r = accuracy.default_result(quick_results, case)
    assert r is not None and r.lost == 0
    if r.pos_at_1s_max is not None:
        assert r.pos_at_1s_max <= accuracy.DEFAULT_POSITION_BOUND_PX, r
    assert r.vel_max <= accuracy.DEFAULT_VELOCITY_BOUND, r


@pytest.mark.needs_gl
@pytest.mark.needs_numba
@pytest.mark.parametrize("case", list(accuracy.CASES))
def test_backends_report_the_same_error(quick_results, case):
    rows = [r for r in quick_results if r.case == case]
    for precision in ("float", "rgba8"):
        errors = {b: next((r.pos_rms, r.pos_max, r.vel_rms, r.vel_max) for r in rows
                          if r.setting.backend == b and r.setting.precision == precision) for b in BACKENDS}
        assert errors["gl"] == errors["cpu"] == errors["numpy"], errors


@pytest.mark.parametrize("case", ["free_fall", "projectile"])
def test_ballistic_error_is_float_rounding(quick_results, case):
    """The move integrator is exact for constant acceleration (the mean of the speeds before and
    after the forces): what is left of the error is float rounding, not the g·t·dt/2 = 0.417 px of
    updating the position with the new speed alone."""
    r = accuracy.default_result(quick_results, case)
    assert r.pos_at_1s_max <= accuracy.BALLISTIC_POSITION_BOUND_PX, r


def test_pareto_front_is_not_dominated(quick_results):
    for case in accuracy.CASES:
        rows = [r for r in quick_results if r.case == case]
        front = [r for r in rows if r.pareto]
        assert front
        for r in front:
            e = accuracy._error(r)
            assert not any(accuracy._error(o) < e and o.seconds_per_sim_second < r.seconds_per_sim_second
                           for o in rows)


@pytest.mark.parametrize("case", [c for c in stability.CASES if c.quick], ids=lambda c: c.name)
def test_stability_case_holds_every_invariant(case):
    outcome = stability.run_case(case, quick=True)
    assert outcome.passed, outcome.invariants
    assert outcome.worst_speed <= outcome.max_speed


@pytest.mark.parametrize("name,changes,word", stability.REFUSED, ids=[r[0] for r in stability.REFUSED])
def test_stability_refusals(name, changes, word):
    outcome = stability.refused(name, changes, word)
    assert outcome.passed and outcome.handling.startswith("refused: ")


def test_catch_up_cap_holds():
    case = next(c for c in stability.CASES if c.frame is not None)
    outcome = stability.run_case(case, quick=True)
    assert outcome.steps == case.quick_steps and "dropped" in outcome.notes


def _pixelsand(*args):
    exe = Path(sys.executable).with_name("pixelsand")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=600, env=os.environ)


@pytest.mark.slow
def test_stability_command_writes_its_report(tmp_path):
    res = _pixelsand("stability", "--quick", "--json", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""                     # quiet in --json mode
    data = json.loads(res.stdout)
    assert data["passed"] and data == json.loads((tmp_path / "stability.json").read_text())
    assert "All cases pass" in (tmp_path / "STABILITY.md").read_text()


@pytest.mark.slow
@pytest.mark.needs_gl
def test_accuracy_command_writes_table_json_and_plot(tmp_path):
    res = _pixelsand("accuracy", "--quick", "--cases", "free_fall", "collision", "--backends", "gl",
                     "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert "[" in res.stderr and "done" in res.stderr      # progress shown
    assert json.loads((tmp_path / "accuracy" / "results.json").read_text())["results"]
    assert (tmp_path / "accuracy" / "error_vs_time.png").stat().st_size > 10_000
    page = (tmp_path / "ACCURACY.md").read_text()
    assert "Which setting to pick" in page and "free_fall" in page
    # the granular section: a row per angle, the silo's fit, its plot
    assert "## Granular behaviour" in page and "| 30° |" in page and "Fitted exponent" in page
    assert "Hopper:" in page and "fitted exponent of the flow" in page
    assert (tmp_path / "accuracy" / "granular.png").stat().st_size > 10_000
    granular = json.loads((tmp_path / "accuracy" / "results.json").read_text())["summary"]["granular"]
    assert [h["angle_deg"] for h in granular["heaps"]] == [20.0, 30.0, 40.0]


DOCS = Path(__file__).resolve().parents[2] / "docs"


def test_the_accuracy_report_in_docs_is_what_its_stored_results_render_to(tmp_path):
    """`pixelsand accuracy --measure` (no section) writes the report again from OUT/accuracy/results.json:
    from the repository's own, exactly docs/ACCURACY.md (so the page holds nothing its figures do not)."""
    (tmp_path / "accuracy").mkdir()
    (tmp_path / "accuracy" / "results.json").write_bytes((DOCS / "accuracy" / "results.json").read_bytes())
    res = _pixelsand("accuracy", "--measure", "--json", "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "ACCURACY.md").read_text() == (DOCS / "ACCURACY.md").read_text()
    assert (tmp_path / "accuracy" / "granular.png").stat().st_size > 10_000


def test_measuring_one_section_without_stored_results_says_so(tmp_path):
    res = _pixelsand("accuracy", "--measure", "granular", "--out", str(tmp_path))
    assert res.returncode == 1 and "results.json: not found" in res.stderr, res.stderr
    assert not (tmp_path / "ACCURACY.md").exists()
