"""Families with many parameters: the tight method with and without its centred form.

Run:  python benches/many_parameters.py        (needs scipy)

A random stable 6 x 6 affine family A0 + sum_k p_k A_k, p in [-1, 1]^d, where each
term moves three entries by 2 % of A0's (5 % for d = 8) plus a tenth of that. For
t = 0.5, 1, 2 and 4 it prints the worst and the median ratio of the width of
`tight.enclose` to the hull, and the time, with the centred form on and then off
(`tight._centred` replaced). The hull is 300 random vertices and points plus, at each
time, the 2 n^2 vertices that push each entry's linearisation to its ends (true values,
near the ends of the true range). Nothing is asserted: the figures go in
docs/performance.md.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.linalg import expm as float_expm
from scipy.linalg import expm_frechet

from ivexpm import tight

TIMES = np.array([0.5, 1.0, 2.0, 4.0])


def family(seed: int, d: int, rel: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = 6
    A0 = rng.standard_normal((n, n)) / np.sqrt(n) - np.eye(n)
    terms = np.zeros((d, n, n))
    for k in range(d):
        where = rng.choice(n * n, 3, replace=False)
        terms[k].flat[where] = A0.flat[where] * rel + rel * 0.1
    return A0, terms


def hull(A0: np.ndarray, terms: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of exp(A(p) t) over the reference points, (times, n, n)."""
    rng = np.random.default_rng(seed + 100)
    d, n = terms.shape[0], A0.shape[0]
    lo = np.full((TIMES.size, n, n), np.inf)
    hi = np.full((TIMES.size, n, n), -np.inf)

    def add(s: int, p: np.ndarray) -> None:
        E = float_expm((A0 + np.tensordot(p, terms, 1)) * TIMES[s])
        lo[s], hi[s] = np.minimum(lo[s], E), np.maximum(hi[s], E)

    for k in range(300):
        p = rng.choice([-1.0, 1.0], d) if k % 2 == 0 else rng.uniform(-1.0, 1.0, d)
        for s in range(TIMES.size):
            add(s, p)
    for s, t in enumerate(TIMES):
        slopes = np.stack([expm_frechet(A0 * t, T * t, compute_expm=False) for T in terms])
        for i in range(n):
            for j in range(n):
                for sign in (-1.0, 1.0):
                    add(s, sign * np.sign(slopes[:, i, j]))
    return lo, hi


def run(A0: np.ndarray, terms: np.ndarray) -> tuple[np.ndarray, float]:
    d, n = terms.shape[0], A0.shape[0]
    fam = tight.affine_family(A0, list(terms), -np.ones(d), np.ones(d))
    t0 = time.perf_counter()
    lo, hi = tight.enclose(fam, TIMES, np.eye(n))
    return hi - lo, time.perf_counter() - t0


def main() -> None:
    centred = tight._centred
    print("6 x 6 affine families, width / hull per time (worst / median), and the time\n")
    for d, rel, seed in ((20, 0.02, 0), (20, 0.02, 1), (8, 0.05, 0), (8, 0.05, 1)):
        A0, terms = family(seed, d, rel)
        lo, hi = hull(A0, terms, seed)
        for label, bound in (("on", centred), ("off", lambda *args: None)):
            tight._centred = bound
            width, elapsed = run(A0, terms)
            ratio = width / (hi - lo)
            cells = "  ".join(
                f"{ratio[s].max():8.3f} / {np.median(ratio[s]):7.3f}" for s in range(TIMES.size)
            )
            head = f"d = {d:2d} at {rel:.0%}, seed {seed}, centred {label:3s}"
            print(f"{head}: {cells}  {elapsed:.2f} s")
        tight._centred = centred
    print(f"\ntimes: {', '.join(str(t) for t in TIMES)}")


if __name__ == "__main__":
    main()
