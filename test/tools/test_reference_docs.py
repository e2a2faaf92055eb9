"""The generated parts of docs/ (tools/reference_docs.py) are up to date: the force reference names
every registered force with its phases and keys, and `pixelsand docs --check` agrees."""

import subprocess
import sys
from pathlib import Path

import pytest

from pixelsand_ros.forces import FAMILIES, KINDS
from pixelsand_ros.tools.reference_docs import force_reference, render, update

ROOT = Path(__file__).resolve().parents[2]


def test_the_docs_are_the_generated_ones():
    assert update(ROOT, check=True) == [], "run: pixelsand docs"


def test_the_force_reference_lists_every_kind_in_the_order_they_run():
    text = force_reference()
    headings = [line.split("`")[1] for line in text.splitlines() if line.startswith("### ")]
    assert headings == [cls.kind for family in FAMILIES for cls in family.kinds] and set(headings) == set(KINDS)
    assert "### `vortex` (add; up to 4)" in text and "`pull` (number)" in text


def test_render_replaces_only_its_part_and_refuses_a_file_without_it():
    text = "a\n<!-- x: begin -->\nold\n<!-- x: end -->\nb\n"
    assert render(text, "x", "new\n") == "a\n<!-- x: begin -->\nnew\n<!-- x: end -->\nb\n"
    with pytest.raises(ValueError, match="no <!-- y: begin -->"):
        render(text, "y", "")


def test_the_cli_checks_without_writing():
    done = subprocess.run([sys.executable, "-m", "pixelsand_ros.cli", "docs", "--check", "--root", str(ROOT)],
                          capture_output=True, text=True)
    assert done.returncode == 0 and "up to date" in done.stdout, done.stdout + done.stderr
