"""The paper's experiments (§6–7, Figs. 6–12), rerun with guaranteed envelopes.

``ivexpm reproduce --out DIR`` calls :func:`reproduce`: it simulates every case
with every exponential scheme, compares each envelope with the Monte Carlo
hull, and writes the figures, one CSV per envelope, and the divergence table.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from ivexpm._progress import progress as progress_bar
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


def run(
    times: NDArray[np.float64] | None = None,
    *,
    n_random: int = 200,
    progress: bool = False,
) -> Results:
    """Simulates every uncertain case with every scheme, plus the fixed-value cases.

    ``n_random`` random points are sampled per uncertain case (besides the
    vertices), at most :data:`SAMPLES_LIMIT` (10_000); beyond, ``ValueError``.
    """
    n_random = count(n_random, "n_random", SAMPLES_LIMIT)
    t = DEFAULT_TIMES if times is None else np.asarray(times, dtype=np.float64)
    tasks: list[tuple[Case, str]] = [
        (c, m) for c in UNCERTAIN_CASES + FIXED_CASES for m in ALL_METHODS
    ]
    tasks.append((WIDE_CASE, TIGHT))
    envelopes: dict[tuple[str, str], Envelope] = {}
    samples: dict[str, Samples] = {}
    for case, method in progress_bar(tasks, "reproduce", progress):
        model = case.model()
        envelopes[case.name, method] = simulate(model, t, x0=case.x0, road=case.road, method=method)
        if case.name not in samples:
            samples[case.name] = sample(model, t, x0=case.x0, road=case.road, n_random=n_random)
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
    results: Results, out: str | os.PathLike[str], stream: TextIO | None = None
) -> list[Path]:
    """Writes the figures (PNG), the envelopes (CSV) and the divergence table."""
    from ivexpm import plot

    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def save(fig: Any, name: str) -> None:
        path = root / name
        fig.savefig(path, dpi=110)
        written.append(path)

    for (case, method), envelope in results.envelopes.items():
        path = root / f"{case}_{method}.csv"
        envelope.to_csv(path)
        written.append(path)

    env, smp = results.envelopes, results.samples
    for method in METHODS:
        save(
            plot.plot_envelope(
                env["passive_transient_fixed", method],
                title=f"Fig. 6: passive transient, fixed parameters ({method})",
            ),
            f"fig06_passive_transient_fixed_{method}.png",
        )
        fig_no = "8" if method == "scaling_squaring" else "7"
        save(
            plot.plot_envelope(
                env["passive_transient", method],
                smp["passive_transient"],
                title=f"Fig. {fig_no}: passive transient, uncertain parameters ({method})",
            ),
            f"fig0{fig_no}_passive_transient_uncertain_{method}.png",
        )
    save(
        plot.plot_envelope(
            env["passive_harmonic_fixed", "scaling_squaring"],
            title="Fig. 9: passive harmonic response, fixed parameters",
        ),
        "fig09_passive_harmonic_fixed.png",
    )
    save(
        plot.plot_envelope(
            env["passive_harmonic", "scaling_squaring"],
            smp["passive_harmonic"],
            title="Fig. 9: passive harmonic response, uncertain parameters",
        ),
        "fig09_passive_harmonic_uncertain.png",
    )
    save(
        plot.plot_overlay(
            {
                "passive": env["passive_transient_fixed", "scaling_squaring"],
                "skyhook 800 N s/m": env["active_transient_fixed", "scaling_squaring"],
            },
            title="Fig. 10: active (skyhook) against passive, snap",
        ),
        "fig10_active_vs_passive.png",
    )
    for fig_no, case in (("11", "active_transient"), ("12", "active_harmonic")):
        save(
            plot.plot_envelope(
                env[case, "scaling_squaring"],
                smp[case],
                title=f"Fig. {fig_no}: {case.replace('_', ' ')}, c_sky in [784, 816]",
            ),
            f"fig{fig_no}_{case}.png",
        )
    save(
        plot.plot_envelope(
            env["passive_transient", TIGHT],
            smp["passive_transient"],
            title="Passive transient, uncertain parameters, method='tight'",
        ),
        "tight_passive_transient.png",
    )
    save(
        plot.plot_envelope(
            env[WIDE_CASE.name, TIGHT],
            smp[WIDE_CASE.name],
            states=["z_s", "theta"],
            title="Passive snap, all five parameters ±10 %: envelope and certified inner band",
        ),
        "wide_passive_transient.png",
    )
    for c in UNCERTAIN_CASES:
        save(
            plot.plot_width_ratio(
                {m: env[c.name, m] for m in ALL_METHODS},
                smp[c.name],
                title=c.title,
            ),
            f"width_ratio_{c.name}.png",
        )

    table = divergence_table(results)
    (root / "divergence.md").write_text(table + "\n")
    written.append(root / "divergence.md")
    if stream is not None:
        factor = f"{DIVERGENCE_FACTOR:g}x"
        print(f"First time each envelope exceeds {factor} the sampled hull:", file=stream)
        print(table, file=stream)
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
        print(f"\nWrote {len(written)} files to {root}", file=stream)
    return written
