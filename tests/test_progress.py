"""The progress bars have a fixed total, only move forward, and end at it (issue 21, item 13).

tqdm is replaced by a recorder, so each bar's total and position can be read
at every update, whatever code drives it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ivexpm.design import Peak, Scenario, Settles, pave
from ivexpm.inputs import SNAP
from ivexpm.models import MacPherson

tqdm = pytest.importorskip("tqdm")


class Recorder:
    """tqdm's interface, noting (total, n) at every change."""

    bars: list[Recorder] = []
    hook: Any = None  # called at every update

    def __init__(self, iterable: Any = None, total: float | None = None, **kwargs: Any) -> None:
        self.iterable, self.n, self.closed = iterable, 0.0, False
        self.history: list[tuple[float | None, float]] = []
        self.total = len(iterable) if total is None and iterable is not None else total
        Recorder.bars.append(self)

    def __setattr__(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)
        if name == "total":
            self.history.append((value, self.n))

    def __iter__(self) -> Any:
        for item in self.iterable:
            yield item
            self.update(1)
        self.close()  # as tqdm does at the end

    def update(self, n: float = 1) -> None:
        assert not self.closed
        self.n += n
        self.history.append((self.total, self.n))
        if Recorder.hook is not None:
            Recorder.hook()

    def refresh(self) -> None:
        pass

    def set_postfix_str(self, text: str = "", refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        self.closed = True


@pytest.fixture
def recorder(monkeypatch: pytest.MonkeyPatch) -> type[Recorder]:
    Recorder.bars, Recorder.hook = [], None
    monkeypatch.setattr(tqdm, "tqdm", Recorder)
    return Recorder


def _fixed_monotone_complete(bar: Recorder) -> None:
    totals = {t for t, _ in bar.history}
    assert len(totals) == 1, f"the total changed: {sorted(totals, key=str)}"
    ns = [n for _, n in bar.history]
    assert all(a <= b for a, b in zip(ns, ns[1:])), "the bar went back"
    assert bar.n == bar.total and bar.closed


@pytest.mark.parametrize("workers", [1, 2])
def test_pave_counts_the_decided_share_of_the_box_to_a_fixed_100(
    recorder: type[Recorder], workers: int
) -> None:
    scenario = Scenario(x0=SNAP, times=np.linspace(0.0, 3.0, 31), name="snap")
    reqs = [Settles("z_s", within=0.004, by=2.0), Peak("susp_travel", 0.12)]
    paving = pave(
        MacPherson,
        {"cp": (500.0, 4000.0)},
        {"ms": (490.0, 510.0)},
        scenarios=[scenario],
        requirements=reqs,
        eps=1 / 8,
        workers=workers,
        progress=True,
    )
    (bar,) = recorder.bars
    _fixed_monotone_complete(bar)
    # Several levels of bisection, yet one total from the start.
    assert paving.evaluated > 3
    # The bar moved only when a box was final: at the end of the first level
    # (the whole box, undetermined and split) it had not moved.
    assert bar.history[1][1] == 0


def test_decided_share_is_exact_for_halves_that_do_not_split_evenly() -> None:
    from ivexpm._progress import DecidedShare

    whole = np.array([[0.1, 0.7], [1.0, 3.0]])
    bar = DecidedShare(whole, lambda box, v: True, "t", enabled=False)
    mid = 0.5 * (0.1 + 0.7)  # rounded: the halves are not exactly half each
    bar.done(np.array([[0.1, mid], [1.0, 3.0]]), 1)
    bar.done(np.array([[mid, 0.7], [1.0, 2.0]]), -1)
    bar.done(np.array([[mid, 0.7], [2.0, 3.0]]), 0)
    assert bar.percent == 100.0


def test_reproduce_writes_figures_csv_and_table_under_one_bar(
    recorder: type[Recorder],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # The one full `ivexpm reproduce` of the suite (it draws 17 figures): its
    # files and table, and its single bar over the whole run.
    from ivexpm.cli import main

    seen: list[int] = []
    recorder.hook = lambda: seen.append(len(list(tmp_path.glob("*.png"))))
    assert (
        main(
            [
                "reproduce",
                "--out",
                str(tmp_path),
                "--points",
                "41",
                "--samples",
                "5",
                "--max-pieces",
                "4",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    (bar,) = recorder.bars
    _fixed_monotone_complete(bar)
    # The figures are written under the bar, which moves once they are.
    assert seen[-1] == len(list(tmp_path.glob("*.png"))) == 17
    # One step per simulation, Monte Carlo run, CSV and figure.
    assert len(bar.history) - 1 == 29 + 8 + 29 + 17
    assert "Wrote 47 files" in out
    assert "| passive_transient |" in out and "settling" in out
    assert "passive_transient: outer / inner width: worst" in out
    assert "wide_transient: outer / inner width" in out
    for name in FIGURES:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    lines = (tmp_path / "passive_transient_scaling_squaring.csv").read_text().splitlines()
    assert len(lines) == 42 and lines[0].startswith("t,z_s_lo,z_s_hi,z_s_nominal")
    with open(tmp_path / "passive_transient_tight.csv") as f:
        assert "z_s_inner_lo,z_s_inner_hi" in f.readline()
    assert "scaling_squaring" in (tmp_path / "divergence.md").read_text()


FIGURES = [
    "fig06_passive_transient_fixed_taylor.png",
    "fig06_passive_transient_fixed_horner.png",
    "fig06_passive_transient_fixed_scaling_squaring.png",
    "fig07_passive_transient_uncertain_taylor.png",
    "fig07_passive_transient_uncertain_horner.png",
    "fig08_passive_transient_uncertain_scaling_squaring.png",
    "fig09_passive_harmonic_fixed.png",
    "fig09_passive_harmonic_uncertain.png",
    "fig10_active_vs_passive.png",
    "fig11_active_transient.png",
    "fig12_active_harmonic.png",
    "width_ratio_passive_transient.png",
    "wide_passive_transient.png",
]
