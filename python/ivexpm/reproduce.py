"""The paper's experiments (§6–7, Figs. 6–12), rerun with guaranteed envelopes.

``ivexpm reproduce --out DIR`` calls :func:`reproduce`: it simulates every case
with every exponential scheme (:func:`run`), compares each envelope with the
Monte Carlo hull, and writes the figures, one CSV per envelope, and the
divergence table (:func:`write`), all under one progress bar.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ivexpm._progress import counter
from ivexpm._validate import count
from ivexpm.envelope import Envelope
from ivexpm.exponential import METHODS, TIGHT
from ivexpm.inputs import SNAP, Input, Sine
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY, MacPherson
from ivexpm.sampling import Samples, sample
from ivexpm.simulation import DEFAULT_TIMES, simulate

# A scheme has diverged once its envelope is this many times the sampled hull.
DIVERGENCE_FACTOR = 10.0
# Hull widths below this fraction of a state's scale are rounding noise.
NOISE = 1e-9
HARMONIC = Sine(0.02, 10.0)  # §6.2
# The paper's three schemes, then the dependency-aware default.
ALL_METHODS = (*METHODS, TIGHT)


@dataclass(frozen=True)
class Case:
    """One experiment: a model, an initial state and a road input."""

    name: str
    title: str
    model: Callable[[], MacPherson]
    x0: tuple[float, ...] | None
    road: Input | None


UNCERTAIN_CASES = (
    Case("passive_transient", "passive, snap, uncertain", MacPherson.paper_uncertain, SNAP, None),
    Case(
        "passive_harmonic",
        "passive, 0.02 sin(10 t), uncertain",
        MacPherson.paper_uncertain,
        None,
        HARMONIC,
    ),
    Case(
        "active_transient",
        "skyhook c_sky in [784, 816], snap",
        lambda: MacPherson.paper_active(uncertain=True),
        SNAP,
        None,
    ),
    Case(
        "active_harmonic",
        "skyhook c_sky in [784, 816], 0.02 sin(10 t)",
        lambda: MacPherson.paper_active(uncertain=True),
        None,
        HARMONIC,
    ),
)


FIXED_CASES = (
    Case("passive_transient_fixed", "passive, snap, fixed", MacPherson.paper, SNAP, None),
    Case("passive_harmonic_fixed", "passive, harmonic, fixed", MacPherson.paper, None, HARMONIC),
    Case("active_transient_fixed", "skyhook 800, snap, fixed", MacPherson.paper_active, SNAP, None),
)


def wide_model() -> MacPherson:
    """The paper's suspension with all five physical parameters at ±10 %: the
    range a designer explores (the load alone moves m_s by about that much)."""
    return MacPherson(
        **{n: (DEFAULTS[n] * (1 - WIDE), DEFAULTS[n] * (1 + WIDE)) for n in PAPER_UNCERTAINTY}
    )


# The relative half-width of every uncertain parameter in the wide case.
WIDE = 0.1
WIDE_CASE = Case(
    "wide_transient", "passive, snap, all five parameters ±10 %", wide_model, SNAP, None
)


def divergence_time(
    envelope: Envelope, samples: Samples, factor: float = DIVERGENCE_FACTOR
) -> float | None:
    """The first time at which any state's envelope exceeds ``factor`` x the hull width.

    Times where the hull's width is below ``NOISE`` of the state's scale are
    skipped. ``None`` means never, on this grid.
    """
    lo, hi = samples.hull()
    hull = hi - lo
    scale = np.abs(samples.trajectories).max(axis=(0, 1))
    keep = hull > NOISE * scale
    wide = keep & (envelope.width > factor * np.where(keep, hull, np.inf))
    rows = np.flatnonzero(wide.any(axis=1))
    return float(envelope.times[rows[0]]) if rows.size else None


def settling_time(times: NDArray[np.float64], x: NDArray[np.float64], band: float) -> float:
    """The last time at which |x| exceeds ``band`` (0 if it never does)."""
    out = np.flatnonzero(np.abs(x) > band)
    return float(times[min(out[-1] + 1, times.size - 1)]) if out.size else 0.0


@dataclass
class Results:
    """What :func:`reproduce` computed: envelopes, samples and divergence times."""

    envelopes: dict[tuple[str, str], Envelope]
    samples: dict[str, Samples]
    divergence: dict[tuple[str, str], float | None]
    settling: dict[str, float]


# The largest ``n_random`` that :func:`run` accepts: every uncertain case keeps
# its samples, so the run holds four times as many as one call of ``sample``.
# 200 (the default) / 10 000 take 19 / 67 s and 0.3 / 2.0 GB on the default grid.
SAMPLES_LIMIT = 10_000


# -- the progress bar's weights --------------------------------------------------
# What each step costs, in CPU seconds on the default grid (1001 points, 200
# samples), measured step by step (the mean of two runs). The bar advances by
# these, so that it moves in proportion to the time and its ETA holds: a bar over
# the 29 simulations alone sat at 28/29 while the wide case took 60 % of the
# run, and the CSVs and figures, about a third of the time, came after it.
# Simulations and figures scale with the number of time points, Monte Carlo
# runs also with the number of samples (plus the box's vertices, 2^5 at most).
_COST = {
    # The paper's three schemes, by road: a snap, or a harmonic input.
    "sim snap": 0.13,
    "sim harmonic": 0.38,
    # The tight scheme, by case: its refinement and inner bounds vary most.
    "sim passive_transient": 3.6,
    "sim passive_harmonic": 11.1,
    "sim active_transient": 1.2,
    "sim active_harmonic": 3.2,
    "sim passive_transient_fixed": 0.18,
    "sim passive_harmonic_fixed": 0.53,
    "sim active_transient_fixed": 0.16,
    "sim wide_transient": 53.0,
    "sample passive_transient": 2.3,
    "sample passive_harmonic": 1.25,
    "sample active_transient": 0.45,
    "sample active_harmonic": 0.95,
    "sample passive_transient_fixed": 0.03,
    "sample passive_harmonic_fixed": 0.02,
    "sample active_transient_fixed": 0.03,
    "sample wide_transient": 1.9,
    "csv": 0.07,
    "figure envelope": 1.4,
    "figure deviation": 4.0,
    "figure overlay": 1.6,
    "figure wide": 1.25,
    "figure ratio": 0.9,
}
_DEFAULT_POINTS, _DEFAULT_SAMPLES, _VERTICES = 1001, 200, 32
_BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}{postfix}"


def _ms(seconds: float) -> int:
    # Whole milliseconds, so that the steps add up to the bar's total exactly.
    return max(1, round(1000 * seconds))


def _simulation_cost(case: Case, method: str, points: int) -> int:
    if method == TIGHT:
        key = case.name
    else:
        key = "snap" if case.road is None else "harmonic"
    return _ms(_COST[f"sim {key}"] * points / _DEFAULT_POINTS)


def _sampling_cost(case: str, points: int, n_random: int) -> int:
    scale = (n_random + _VERTICES) / (_DEFAULT_SAMPLES + _VERTICES)
    return _ms(_COST[f"sample {case}"] * scale * points / _DEFAULT_POINTS)


def _csv_cost(points: int) -> int:
    return _ms(_COST["csv"] * points / _DEFAULT_POINTS)


def _figure_cost(kind: str, points: int) -> int:
    # Drawing has a fixed part (layout, text) and a part per point.
    return _ms(_COST[f"figure {kind}"] * (0.5 + 0.5 * points / _DEFAULT_POINTS))


def _tasks() -> list[tuple[Case, str]]:
    """Every (case, scheme) that :func:`run` simulates, in order."""
    tasks = [(c, m) for c in UNCERTAIN_CASES + FIXED_CASES for m in ALL_METHODS]
    return [*tasks, (WIDE_CASE, TIGHT)]


def _run_cost(points: int, n_random: int) -> int:
    tasks = _tasks()
    total = sum(_simulation_cost(c, m, points) for c, m in tasks)
    cases = {c.name for c, _ in tasks}
    return total + sum(_sampling_cost(c, points, n_random) for c in cases)


def _writing_cost(points: int) -> int:
    figures = sum(_figure_cost(f.kind, points) for f in FIGURES)
    return len(_tasks()) * _csv_cost(points) + figures


def run(
    times: NDArray[np.float64] | None = None,
    *,
    n_random: int = 200,
    progress: bool = False,
    bar: Any = None,
    max_pieces: int | None = None,
) -> Results:
    """Simulates every uncertain case with every scheme, plus the fixed-value cases.

    ``n_random`` random points are sampled per uncertain case (besides the
    vertices), at most :data:`SAMPLES_LIMIT` (10_000); beyond, ``ValueError``.
    ``progress`` shows a bar, advanced by each step's cost (``_COST``);
    ``bar``, from :func:`reproduce`, is one to advance instead.
    ``max_pieces`` is the tight envelopes' refinement budget
    (:func:`ivexpm.simulate`'s, default 64 pieces); only the wide case is
    refined, and a smaller budget gives a wider, still guaranteed, envelope.
    """
    n_random = count(n_random, "n_random", SAMPLES_LIMIT)
    t = DEFAULT_TIMES if times is None else np.asarray(times, dtype=np.float64)
    own = bar is None
    if own:
        bar = counter(_run_cost(t.size, n_random), "reproduce", progress, _BAR_FORMAT)
    tasks = _tasks()
    envelopes: dict[tuple[str, str], Envelope] = {}
    samples: dict[str, Samples] = {}
    try:
        for case, method in tasks:
            model = case.model()
            bar.set_postfix_str(f"{case.name}, {method}")
            envelopes[case.name, method] = simulate(
                model, t, x0=case.x0, road=case.road, method=method, max_pieces=max_pieces
            )
            bar.update(_simulation_cost(case, method, t.size))
            if case.name not in samples:
                bar.set_postfix_str(f"{case.name}, Monte Carlo")
                samples[case.name] = sample(model, t, x0=case.x0, road=case.road, n_random=n_random)
                bar.update(_sampling_cost(case.name, t.size, n_random))
    finally:
        if own:
            bar.close()
    divergence: dict[tuple[str, str], float | None] = {
        (c.name, m): divergence_time(envelopes[c.name, m], samples[c.name])
        for c in UNCERTAIN_CASES
        for m in ALL_METHODS
    }
    band = 0.02 * SNAP[0]  # within 2 % of the initial displacement
    settling = {
        name: settling_time(t, envelopes[name, "scaling_squaring"].nominal[:, 0], band)
        for name in ("passive_transient_fixed", "active_transient_fixed")
    }
    return Results(envelopes, samples, divergence, settling)


def reproduce(
    out: str | os.PathLike[str],
    times: NDArray[np.float64] | None = None,
    *,
    n_random: int = 200,
    progress: bool = False,
    stream: TextIO | None = None,
    max_pieces: int | None = None,
) -> tuple[Results, list[Path]]:
    """:func:`run`, then :func:`write` to ``out``, under one progress bar.

    Each step (a simulation, a Monte Carlo run, a CSV, a figure) advances the
    bar by its measured share of the time, so the bar moves evenly and its
    ETA holds; the report goes to ``stream`` once the bar is closed.
    ``max_pieces`` is :func:`run`'s.
    """
    n_random = count(n_random, "n_random", SAMPLES_LIMIT)
    t = DEFAULT_TIMES if times is None else np.asarray(times, dtype=np.float64)
    total = _run_cost(t.size, n_random) + _writing_cost(t.size)
    bar = counter(total, "reproduce", progress, _BAR_FORMAT)
    try:
        results = run(t, n_random=n_random, bar=bar, max_pieces=max_pieces)
        written = write(results, out, bar=bar)
    finally:
        bar.close()
    if stream is not None:
        report(results, written, stream)
    return results, written


def divergence_table(results: Results) -> str:
    """The divergence times as a Markdown table."""
    lines = [
        f"| case | {' | '.join(ALL_METHODS)} |",
        "|---|" + "---|" * len(ALL_METHODS),
    ]
    for c in UNCERTAIN_CASES:
        cells = []
        for m in ALL_METHODS:
            d = results.divergence[c.name, m]
            cells.append("never" if d is None else f"{d:g} s")
        lines.append(f"| {c.name} | {' | '.join(cells)} |")
    return "\n".join(lines)


def write(
    results: Results,
    out: str | os.PathLike[str],
    stream: TextIO | None = None,
    *,
    progress: bool = False,
    bar: Any = None,
) -> list[Path]:
    """Writes the figures (PNG), the envelopes (CSV) and the divergence table,
    and reports to ``stream``. ``progress`` and ``bar`` are as in :func:`run`."""
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    times = next(iter(results.envelopes.values())).times
    own = bar is None
    if own:
        bar = counter(_writing_cost(times.size), "write", progress, _BAR_FORMAT)
    written: list[Path] = []
    try:
        for (case, method), envelope in results.envelopes.items():
            path = root / f"{case}_{method}.csv"
            bar.set_postfix_str(path.name)
            envelope.to_csv(path)
            written.append(path)
            bar.update(_csv_cost(times.size))
        for figure in FIGURES:
            bar.set_postfix_str(figure.name)
            figure.draw(results).savefig(root / figure.name, dpi=110)
            written.append(root / figure.name)
            bar.update(_figure_cost(figure.kind, times.size))
        (root / "divergence.md").write_text(divergence_table(results) + "\n")
        written.append(root / "divergence.md")
    finally:
        if own:
            bar.close()
    if stream is not None:
        report(results, written, stream)
    return written


@dataclass(frozen=True)
class Figure:
    """One figure of :func:`write`: which envelopes (``(case, scheme)`` keys, one
    per ``labels`` entry for an overlay, one per scheme for a width ratio) and
    samples it draws. ``kind`` is the plot: ``envelope``, ``deviation`` (an
    envelope with panels of the deviation from the nominal), ``overlay`` or
    ``ratio``; ``wide`` is an envelope of two states."""

    name: str
    kind: str
    title: str
    envelopes: tuple[tuple[str, str], ...]
    samples: str | None = None
    labels: tuple[str, ...] = ()

    def draw(self, results: Results) -> Any:
        """The matplotlib Figure."""
        from ivexpm import plot

        envs = [results.envelopes[k] for k in self.envelopes]
        smp = None if self.samples is None else results.samples[self.samples]
        if self.kind == "overlay":
            return plot.plot_overlay(dict(zip(self.labels, envs)), title=self.title)
        if self.kind == "ratio":
            assert smp is not None
            by_scheme = {m: e for (_, m), e in zip(self.envelopes, envs)}
            return plot.plot_width_ratio(by_scheme, smp, title=self.title)
        return plot.plot_envelope(
            envs[0],
            smp,
            deviation=self.kind == "deviation",
            states=["z_s", "theta"] if self.kind == "wide" else None,
            title=self.title,
        )


FIGURES = (
    *(
        Figure(
            f"fig06_passive_transient_fixed_{m}.png",
            "envelope",
            f"Fig. 6: passive transient, fixed parameters ({m})",
            (("passive_transient_fixed", m),),
        )
        for m in METHODS
    ),
    *(
        Figure(
            f"fig0{n}_passive_transient_uncertain_{m}.png",
            "deviation",
            f"Fig. {n}: passive transient, uncertain parameters ({m})",
            (("passive_transient", m),),
            "passive_transient",
        )
        for m in METHODS
        for n in ("8" if m == "scaling_squaring" else "7",)
    ),
    Figure(
        "fig09_passive_harmonic_fixed.png",
        "envelope",
        "Fig. 9: passive harmonic response, fixed parameters",
        (("passive_harmonic_fixed", "scaling_squaring"),),
    ),
    Figure(
        "fig09_passive_harmonic_uncertain.png",
        "deviation",
        "Fig. 9: passive harmonic response, uncertain parameters",
        (("passive_harmonic", "scaling_squaring"),),
        "passive_harmonic",
    ),
    Figure(
        "fig10_active_vs_passive.png",
        "overlay",
        "Fig. 10: active (skyhook) against passive, snap",
        (
            ("passive_transient_fixed", "scaling_squaring"),
            ("active_transient_fixed", "scaling_squaring"),
        ),
        labels=("passive", "skyhook 800 N s/m"),
    ),
    *(
        Figure(
            f"fig{n}_{case}.png",
            "deviation",
            f"Fig. {n}: {case.replace('_', ' ')}, c_sky in [784, 816]",
            ((case, "scaling_squaring"),),
            case,
        )
        for n, case in (("11", "active_transient"), ("12", "active_harmonic"))
    ),
    Figure(
        "tight_passive_transient.png",
        "deviation",
        "Passive transient, uncertain parameters, method='tight'",
        (("passive_transient", TIGHT),),
        "passive_transient",
    ),
    Figure(
        "wide_passive_transient.png",
        "wide",
        "Passive snap, all five parameters ±10 %: envelope and certified inner band",
        ((WIDE_CASE.name, TIGHT),),
        WIDE_CASE.name,
    ),
    *(
        Figure(
            f"width_ratio_{c.name}.png",
            "ratio",
            c.title,
            tuple((c.name, m) for m in ALL_METHODS),
            c.name,
        )
        for c in UNCERTAIN_CASES
    ),
)


def report(results: Results, written: list[Path], stream: TextIO) -> None:
    """Prints the divergence table, the tight envelopes' tightness and the settling times."""
    factor = f"{DIVERGENCE_FACTOR:g}x"
    print(f"First time each envelope exceeds {factor} the sampled hull:", file=stream)
    print(divergence_table(results), file=stream)
    print("\nCertified tightness of the tight envelopes (outer / inner width):", file=stream)
    for c in (*UNCERTAIN_CASES, WIDE_CASE):
        tight_env = results.envelopes[c.name, TIGHT]
        if tight_env.inner_lo is not None:
            print(f"  {c.name}: {tight_env.tightness_summary()}", file=stream)
    s = results.settling
    print(
        "\nBody settling time (|z_s| < 2 mm, nominal):"
        f" passive {s['passive_transient_fixed']:g} s,"
        f" skyhook {s['active_transient_fixed']:g} s",
        file=stream,
    )
    root = written[-1].parent if written else Path(".")
    print(f"\nWrote {len(written)} files to {root}", file=stream)
