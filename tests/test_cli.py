"""The console script's paper example."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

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


def test_paper_example_prints_the_tight_method_at_the_hull() -> None:
    # The README quotes the tight method's ratio to the exact hull: 1.0000.
    buf = io.StringIO()
    paper_example(buf)
    rows = [line.split() for line in buf.getvalue().splitlines() if line.startswith("tight ")]
    assert [row[1] for row in rows] == ["(1,1)", "(2,1)", "(1,2)", "(2,2)"]
    ratios = [float(row[-1]) for row in rows if row[-1] != "(point)"]
    assert len(ratios) == 2 and all(1.0 <= x < 1.00005 for x in ratios), rows


def test_version(capsys: object) -> None:
    import pytest

    import ivexpm

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"ivexpm {ivexpm.__version__}\n"  # type: ignore[attr-defined]
    pyproject = (Path(__file__).resolve().parent.parent / "pyproject.toml").read_text()
    assert f'\nversion = "{ivexpm.__version__}"\n' in pyproject


# `ivexpm reproduce` itself runs once in the suite, under its progress bar:
# test_progress.py::test_reproduce_writes_figures_csv_and_table_under_one_bar.


def test_reproduce_rejects_bad_options(capsys: object) -> None:
    import pytest

    for args in (["--samples", "-1"], ["--points", "1"], ["--max-pieces", "0"]):
        with pytest.raises(SystemExit) as exc:
            main(["reproduce", *args])
        assert exc.value.code == 2
        assert args[0] in capsys.readouterr().err  # type: ignore[attr-defined]


def test_design_writes_the_map(tmp_path: object, capsys: object) -> None:
    import pytest

    pytest.importorskip("matplotlib")
    assert main(["design", "--out", str(tmp_path), "--eps", "1/2", "--no-progress"]) == 0
    out = capsys.readouterr().out  # type: ignore[attr-defined]
    assert "design_ks_cp: " in out and "undetermined" in out
    for ext in ("png", "csv", "json"):
        assert (tmp_path / f"design_ks_cp.{ext}").stat().st_size > 0  # type: ignore[operator]


def test_design_rejects_a_bad_eps(capsys: object) -> None:
    import pytest

    with pytest.raises(SystemExit):
        main(["design", "--eps", "2", "--no-progress"])
    assert "--eps must be a fraction in (0, 1]" in capsys.readouterr().err  # type: ignore[attr-defined]


def test_design_rejects_a_negative_over_negative_eps(capsys: object) -> None:
    import pytest

    with pytest.raises(SystemExit):
        main(["design", "--eps=-1/-4", "--no-progress"])
    assert "--eps must be a fraction in (0, 1]" in capsys.readouterr().err  # type: ignore[attr-defined]


def test_an_out_that_is_a_file_is_refused_before_the_run(tmp_path: object, capsys: object) -> None:
    import pytest

    target = tmp_path / "taken"  # type: ignore[operator]
    target.write_text("keep me")
    with pytest.raises(SystemExit):
        main(["design", "--out", str(target), "--eps", "1/2", "--no-progress"])
    assert "is a file" in capsys.readouterr().err  # type: ignore[attr-defined]
    assert target.read_text() == "keep me"
