"""The console script's paper example."""

from __future__ import annotations

import io
import subprocess
import sys

from ivexpm.cli import main, paper_example


def test_paper_example_prints_all_schemes_and_the_hull() -> None:
    buf = io.StringIO()
    paper_example(buf)
    out = buf.getvalue()
    for word in ("exact hull", "taylor", "horner", "scaling_squaring", "(2,1)", "/ hull"):
        assert word in out
    assert main(["paper-example"]) == 0


def test_console_script_runs() -> None:
    r = subprocess.run(
        [sys.executable, "-m", "ivexpm.cli", "paper-example"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "scaling_squaring" in r.stdout
