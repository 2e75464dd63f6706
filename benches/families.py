"""Families recorded as tapes (issue 22, item 2): the cases of docs/performance.md's
"Families as tapes" table, timed, with the sampled hull they must contain and a
200-point scipy Monte Carlo of the same case timed in the same run.

Run:  python benches/families.py     (about a minute on the 2-core VM)

Each row prints the tight ``simulate`` wall time, the Monte Carlo's (vertices and
200 random points), their ratio, the sum of the envelope's widths (to compare
runs), and whether every sample lies inside the envelope. Nothing is asserted.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

import ivexpm
from ivexpm.inputs import SNAP, Sine
from ivexpm.sampling import sample
from ivexpm.tight import function_family

MASSES = (1.0, 1.5, 2.0)
LADDER = np.array([40.0, 30.0, 20.0, 10.0, 0.8, 0.6, 0.5])


def ladder(p: Any) -> list[list[Any]]:
    """Three masses in a chain: springs p[0..3], dampers p[4..6] (6 states)."""
    k, c = p[:4], p[4:7]
    A: list[list[Any]] = [[0.0] * 6 for _ in range(6)]
    for i in range(3):
        A[i][3 + i] = 1.0
        A[3 + i][i] = -(k[i] + k[i + 1]) / MASSES[i]
        if i > 0:
            A[3 + i][i - 1] = k[i] / MASSES[i]
        if i < 2:
            A[3 + i][i + 1] = k[i + 1] / MASSES[i]
        A[3 + i][3 + i] = -c[i] / MASSES[i]
    return A


def oscillator(p: Any) -> list[list[Any]]:
    return [[0.0, 1.0], [-p[0] / p[1], -1.0 / p[1]]]


def cases() -> list[tuple[str, Callable[[], Any], Callable[[], Any]]]:
    paper = ivexpm.MacPherson.paper_uncertain()
    wide = ivexpm.MacPherson(ks=(18e3, 22e3), ms=(450, 550))
    osc = (function_family(oscillator, [3.8, 0.9], [4.2, 1.1]), [0.0, 1.0])
    chain = (function_family(ladder, 0.98 * LADDER, 1.02 * LADDER), [0, 0, 0, 0, 0, 0.5])
    t_osc, t_chain = np.linspace(0, 5, 501), np.linspace(0, 5, 251)
    harmonic = Sine(0.02, 10.0)
    return [
        (
            "paper box, snap",
            lambda: ivexpm.simulate(paper, x0=SNAP),
            lambda: sample(paper, x0=SNAP),
        ),
        (
            "paper box, harmonic",
            lambda: ivexpm.simulate(paper, road=harmonic),
            lambda: sample(paper, road=harmonic),
        ),
        (
            "ks, ms ±10 %, snap, 8 pieces",
            lambda: ivexpm.simulate(wide, x0=SNAP, max_pieces=8),
            lambda: sample(wide, x0=SNAP),
        ),
        (
            "oscillator d = 2, harmonic",
            lambda: ivexpm.simulate(osc, t_osc, road=Sine(0.5, 2.0)),
            lambda: sample(osc, t_osc, road=Sine(0.5, 2.0)),
        ),
        (
            "6-state ladder d = 7 ±2 %, 4 pieces",
            lambda: ivexpm.simulate(chain, t_chain, road=Sine(0.1, 3.0), max_pieces=4),
            lambda: sample(chain, t_chain, road=Sine(0.1, 3.0)),
        ),
    ]


def main() -> None:
    print("| case | tight simulate | Monte Carlo (200 + vertices) | ratio | width sum | inside |")
    print("|---|---|---|---|---|---|")
    for name, tight, monte_carlo in cases():
        start = time.perf_counter()
        env = tight()
        t_tight = time.perf_counter() - start
        start = time.perf_counter()
        mc = monte_carlo()
        t_mc = time.perf_counter() - start
        inside = bool(env.contains(mc.trajectories))
        width = float(np.nansum(env.hi - env.lo))
        print(
            f"| {name} | {t_tight:.2f} s | {t_mc:.2f} s | {t_tight / t_mc:.1f}× |"
            f" {width:.6e} | {inside} |"
        )


if __name__ == "__main__":
    main()
