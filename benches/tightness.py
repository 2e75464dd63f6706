"""Tightness of the envelopes against the Monte Carlo hull, and speed, in one run.

Run:  python benches/tightness.py [--samples 200] [--quick]
      (needs `pip install ".[plot]"`; python-flint is used when installed)

For every case it prints, per method, the worst ratio of envelope width to
sampled-hull width over all states and all times in (0, 10] s (where the hull
is wider than 1e-9 of the state's scale), the share of (time, state) points
within 1.01x, and the wall time. The hull is the box's vertices plus random
points, solved with scipy; it is an inner approximation of the true range, so
these ratios are upper bounds of the true overestimation. Nothing is asserted:
the figures go in the README.
"""

from __future__ import annotations

import argparse
import os
import time

# One core for the timings, as the target asks; set before rayon starts.
os.environ.setdefault("RAYON_NUM_THREADS", "1")

import sys  # noqa: E402

import numpy as np  # noqa: E402
from scipy.linalg import expm as scipy_expm  # noqa: E402

import ivexpm  # noqa: E402
from ivexpm import IntervalMatrix, MacPherson, expm, simulate  # noqa: E402
from ivexpm.inputs import SNAP, Sine  # noqa: E402
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY  # noqa: E402
from ivexpm.sampling import sample  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compare import arb_mat, arb_widths, octave_expm, to_arb  # noqa: E402

HARMONIC = Sine(0.02, 10.0)


def wide_box() -> MacPherson:
    return MacPherson(
        **{
            n: (DEFAULTS[n] * (1 - 10 * r), DEFAULTS[n] * (1 + 10 * r))
            for n, r in PAPER_UNCERTAINTY.items()
        }
    )


CASES = [
    ("paper box, passive transient", MacPherson.paper_uncertain, SNAP, None, 1.01),
    ("paper box, passive harmonic", MacPherson.paper_uncertain, None, HARMONIC, 1.01),
    ("paper box, active transient", lambda: MacPherson.paper_active(True), SNAP, None, 1.01),
    ("paper box, active harmonic", lambda: MacPherson.paper_active(True), None, HARMONIC, 1.01),
    ("10x box, passive transient", wide_box, SNAP, None, 1.10),
    ("10x box, passive harmonic", wide_box, None, HARMONIC, 1.10),
]


def ratios(env: ivexpm.Envelope, smp: ivexpm.sampling.Samples) -> np.ndarray:
    lo, hi = smp.hull()
    hull = hi - lo
    scale = np.abs(smp.trajectories).max(axis=(0, 1))
    keep = hull > 1e-9 * scale
    keep[0] = False  # t = 0: the envelope is x0 itself
    return env.width[keep] / hull[keep]


def suspension(samples: int, quick: bool) -> None:
    methods: list[tuple[str, dict]] = [
        ("scaling_squaring", {"method": "scaling_squaring"}),
        ("tight (default)", {"method": "tight"}),
    ]
    if not quick:
        methods.append(("tight, first order", {"method": "tight", "second_order": False}))
    print("## Suspension envelopes: worst width / sampled hull over 1001 times, all states")
    print(f"(hull: vertices + {samples} random points, scipy)\n")
    print("| case | target | method | worst | share <= target | time |")
    print("|---|---|---|---|---|---|")
    for label, make, x0, road, target in CASES:
        model = make()
        smp = sample(model, x0=x0, road=road, n_random=samples)
        for name, kwargs in methods:
            t0 = time.perf_counter()
            env = simulate(model, x0=x0, road=road, **kwargs)
            dt = time.perf_counter() - t0
            r = ratios(env, smp)
            assert env.contains(smp.trajectories), (label, name)  # a miss is a bug
            worst = "inf" if not np.isfinite(r).all() else f"{r.max():.4g}"
            share = float(np.mean(r <= target))
            print(f"| {label} | {target} | {name} | {worst} | {share:.1%} | {dt:.2f} s |")
    print()


def speed() -> None:
    model = MacPherson.paper_uncertain()
    t0 = time.perf_counter()
    sample(model, x0=SNAP, n_random=1000 - 32)
    mc = time.perf_counter() - t0
    print("## Speed: paper-box passive transient, 1001 times, one core")
    print(f"scipy Monte Carlo of 1000 samples: {mc * 1e3:.0f} ms")
    for label, kwargs in (("tight (default)", {}), ("tight, first order", {"second_order": False})):
        t0 = time.perf_counter()
        simulate(model, x0=SNAP, **kwargs)
        ours = time.perf_counter() - t0
        print(
            f"{label}: {ours * 1e3:.0f} ms (target <= 100 ms); MC / ours = {mc / ours:.2f}x"
            " (target >= 10x)"
        )
    print()


def interval_matrices() -> None:
    print("## Interval-matrix expm: worst entry width / hull width")
    print("| case | hull | scaling_squaring | tight | python-flint | Octave interval |")
    print("|---|---|---|---|---|---|")
    a = np.array([-9.0, -7.0])
    paper = IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
    paper_hull = np.array(
        [[np.ptp(np.exp(a)), 0.0], [np.ptp((np.exp(2) - np.exp(a)) / (2 - a)), 0.0]]
    )
    b = np.array([-3.0, -2.0])
    gn = IntervalMatrix([[0, 1], [0, -3]], [[0, 1], [0, -2]])
    gn_hull = np.array([[0.0, np.ptp((np.exp(b) - 1) / b)], [0.0, np.ptp(np.exp(b))]])
    cases = [
        ("§4 example, t = 1", paper, 1.0, paper_hull, "exact"),
        ("Goldsztejn-Neumaier, t = 1", gn, 1.0, gn_hull, "exact"),
    ]
    osc = IntervalMatrix([[0, 1], [-4.1, -1.1]], [[0, 1], [-3.9, -0.9]])
    rng = np.random.default_rng(0)
    pts = [(x, y) for x in (-4.1, -3.9) for y in (-1.1, -0.9)]
    pts += [(rng.uniform(-4.1, -3.9), rng.uniform(-1.1, -0.9)) for _ in range(2000)]
    for t in (1.0, 5.0, 20.0):
        S = np.array([scipy_expm(np.array([[0, 1], [x, y]]) * t) for x, y in pts])
        cases.append((f"damped oscillator, t = {t:g}", osc, t, np.ptp(S, axis=0), "sampled"))
    for label, A, t, hull, kind in cases:
        keep = hull > 0
        row = [label, kind]
        for method in ("scaling_squaring", "tight"):
            E = expm(A, t, method=method)
            row.append(f"{(E.wid[keep] / hull[keep]).max():.5g}")
        if arb_mat is not None:
            F = (to_arb(A.lo, A.hi) * t).exp()
            row.append(f"{(arb_widths(F, 2)[keep] / hull[keep]).max():.4g}")
        else:
            row.append("not installed")
        # Octave gets A t with its bounds multiplied in floating point (exact for t = 1).
        oct_result = octave_expm(A.lo * t, A.hi * t)
        if oct_result is None:
            row.append("not installed")
        else:
            olo, ohi, _ = oct_result
            row.append(f"{((ohi - olo)[keep] / hull[keep]).max():.4g}")
        print("| " + " | ".join(row) + " |")
    print()


def suspension_peers() -> None:
    """PEERS.md's measurement: exp(A t) x0 for the componentwise hull A of the paper box."""
    model = MacPherson.paper_uncertain()
    A = model.state_space().A
    times = np.array([0.1, 1.0, 2.0, 5.0, 10.0])
    smp = sample(model, np.concatenate([[0.0], times]), x0=SNAP, n_random=200)
    lo, hi = smp.hull()
    hull = (hi - lo)[1:, 0]
    tight = simulate(model, np.concatenate([[0.0], times]), x0=SNAP).width[1:, 0]
    plain = (expm(A, times) @ np.array(SNAP)).wid[:, 0]
    print("## Paper box, passive, z_s width / sampled hull at t = 0.1, 1, 2, 5, 10 s")
    print("| method | " + " | ".join(f"{t:g} s" for t in times) + " |")
    print("|---|" + "---|" * len(times))
    print("| tight | " + " | ".join(f"{v:.3g}" for v in tight / hull) + " |")
    print("| scaling_squaring | " + " | ".join(f"{v:.3g}" for v in plain / hull) + " |")
    if arb_mat is not None:
        x0 = to_arb(np.array(SNAP)[:, None], np.array(SNAP)[:, None])
        ratios = []
        for k, t in enumerate(times):
            z = ((to_arb(A.lo, A.hi) * float(t)).exp() * x0)[0, 0]
            ratios.append((float(z.upper()) - float(z.lower())) / hull[k])
        print("| python-flint arb_mat.exp | " + " | ".join(f"{v:.3g}" for v in ratios) + " |")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--quick", action="store_true", help="skip the slow second-order runs")
    args = parser.parse_args()
    interval_matrices()
    suspension_peers()
    speed()
    suspension(args.samples, args.quick)


if __name__ == "__main__":
    main()
