"""Large interval matrices (issue 23): ivexpm.expm against numpy's float matmul and
python-flint's arb_mat.exp, in one run.

Run:  python benches/large.py        (python-flint from `pip install ".[bench]"`)

A stable n x n matrix (entries N(0, 1/n), shifted by -1.5 I) with relative radius
1e-3, at t = 1. Times are the best of a few runs (other tenants interrupt least);
widths are the largest entry width. Nothing is asserted: the figures go in
docs/performance.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

import ivexpm

try:
    from flint import arb, arb_mat
except ImportError:  # pragma: no cover - the bench extra installs it
    arb = arb_mat = None

SIZES = (8, 16, 32, 64, 128, 256)
FLINT_UP_TO = 128  # arb_mat.exp at 256 takes about ten seconds a call


def best_time(fn: Callable[[], object], budget: float = 0.5, most: int = 50) -> float:
    best, spent, runs = float("inf"), 0.0, 0
    while runs < 3 or (spent < budget and runs < most):
        t0 = time.perf_counter()
        fn()
        dt = time.perf_counter() - t0
        best, spent, runs = min(best, dt), spent + dt, runs + 1
    return best


def stable(n: int, seed: int = 0) -> ivexpm.IntervalMatrix:
    rng = np.random.default_rng(seed)
    mid = rng.standard_normal((n, n)) / np.sqrt(n) - 1.5 * np.eye(n)
    return ivexpm.IntervalMatrix.from_midrad(mid, 1e-3 * np.abs(mid))


def flint_exp(A: ivexpm.IntervalMatrix) -> tuple[Callable[[], object], Callable[[], float]]:
    n = A.shape[0]
    M = arb_mat(
        [[arb(float(A.lo[i, j])).union(arb(float(A.hi[i, j]))) for j in range(n)] for i in range(n)]
    )

    def width() -> float:
        E = M.exp()
        return max(float(E[i, j].rad()) * 2 for i in range(n) for j in range(n))

    return M.exp, width


def main() -> None:
    print(
        f"{'n':>4} {'expm ms':>9} {'matmul us':>10} {'/matmul':>8} {'growth':>7} "
        f"{'flint ms':>9} {'speed-up':>8} {'width':>10} {'/flint':>7}"
    )
    previous = None
    for n in SIZES:
        A = stable(n)
        t_ours = best_time(lambda A=A: ivexpm.expm(A, 1.0))
        E = ivexpm.expm(A, 1.0)
        width = float(np.max(E.hi - E.lo))
        F = np.random.default_rng(1).standard_normal((n, n))
        t_mm = best_time(lambda F=F: F @ F, budget=0.2, most=2000)
        growth = "" if previous is None else f"{t_ours / previous:7.1f}"
        previous = t_ours
        flint = speed = ratio = ""
        if arb_mat is not None and n <= FLINT_UP_TO:
            run, flint_width = flint_exp(A)
            t_flint = best_time(run, budget=1.0, most=5)
            flint, speed = f"{t_flint * 1e3:9.2f}", f"{t_flint / t_ours:8.1f}"
            ratio = f"{width / flint_width():7.2f}"
        print(
            f"{n:4d} {t_ours * 1e3:9.3f} {t_mm * 1e6:10.1f} {t_ours / t_mm:8.0f} {growth:>7} "
            f"{flint:>9} {speed:>8} {width:10.3e} {ratio:>7}",
            flush=True,
        )

    batch = ivexpm.IntervalMatrix.from_midrad(
        np.stack([stable(16, seed).mid for seed in range(1000)]),
        1e-3 * np.abs(np.stack([stable(16, seed).mid for seed in range(1000)])),
    )
    t_batch = best_time(lambda: ivexpm.expm(batch, 1.0), budget=2.0, most=5)
    print(f"batch of 1000 16 x 16: {t_batch / 1000 * 1e6:.1f} us per matrix")
    independent_entries()
    tight_on_large_matrices()


def sampled_hull(A: ivexpm.IntervalMatrix, count: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """The hull of exp(M) over random vertices and interior points M of A (float
    expm: an inner estimate of the true hull, far wider than its rounding)."""
    from scipy.linalg import expm as float_expm

    rng = np.random.default_rng(seed)
    lo, hi = np.full(A.shape, np.inf), np.full(A.shape, -np.inf)
    for k in range(count):
        u = rng.integers(0, 2, A.shape) if k % 2 == 0 else rng.random(A.shape)
        E = float_expm(A.lo + (A.hi - A.lo) * u)
        lo, hi = np.minimum(lo, E), np.maximum(hi, E)
    return lo, hi


def polished_hull(
    A: ivexpm.IntervalMatrix, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The sampled hull widened by the vertices that push each entry's
    linearisation at the centre to its ends (2 n^2 of them): true values too,
    and near the ends of the true hull where random vertices fall far short."""
    from scipy.linalg import expm as float_expm
    from scipy.linalg import expm_frechet

    n = A.shape[0]
    mid, rad = 0.5 * (A.lo + A.hi), 0.5 * (A.hi - A.lo)
    frechet = np.empty((n, n, n, n))
    for i in range(n):
        for j in range(n):
            unit = np.zeros((n, n))
            unit[i, j] = 1.0
            frechet[i, j] = expm_frechet(mid, unit, compute_expm=False)
    lo, hi = lo.copy(), hi.copy()
    for row in range(n):
        for col in range(n):
            for sign in (-1.0, 1.0):
                M = np.clip(mid + sign * np.sign(frechet[:, :, row, col]) * rad, A.lo, A.hi)
                E = float_expm(M)
                lo, hi = np.minimum(lo, E), np.maximum(hi, E)
    return lo, hi


def independent_entries() -> None:
    """A stable 8 x 8 with all 64 entries independent (relative radius 5 %): the
    widths over the sampled hull's and over the polished hull's, worst entry
    and median."""
    A = ivexpm.IntervalMatrix.from_midrad(stable(8, 3).mid, 0.05 * np.abs(stable(8, 3).mid))
    lo, hi = sampled_hull(A, 4000)
    plo, phi = polished_hull(A, lo, hi)
    print("\nstable 8 x 8, 64 independent entries (5 %), width / hull:")
    print("  (sampled: 4 000 random vertices and points; polished: and the 128 vertices")
    print("  that push each entry's linearisation to its ends)")
    ratio = (phi - plo) / (hi - lo)
    print(f"  polished / sampled  worst {ratio.max():6.2f}  median {np.median(ratio):6.2f}")
    for method in ("scaling_squaring", "tight"):
        t0 = time.perf_counter()
        E = ivexpm.expm(A, 1.0, method=method)
        dt = time.perf_counter() - t0
        for name, (h_lo, h_hi) in (("sampled", (lo, hi)), ("polished", (plo, phi))):
            ratio = (E.hi - E.lo) / (h_hi - h_lo)
            print(
                f"  {method:17s} / {name:8s} worst {ratio.max():6.2f}  "
                f"median {np.median(ratio):6.2f}  ({dt * 1e3:.1f} ms)"
            )


def tight_on_large_matrices() -> None:
    """method="tight" where d of the n^2 entries are uncertain (10 %): its time and
    its widths over scaling and squaring's (the tight result is intersected with it)."""
    print("\ntight on large matrices, d entries at 10 %: time, width / scaling_squaring's")
    for n, d in ((24, 24), (32, 4), (64, 1)):
        mid = stable(n, 1).mid
        which = np.random.default_rng(0).choice(n * n, size=d, replace=False)
        rad = np.zeros(n * n)
        rad[which] = 0.1 * np.abs(mid.ravel()[which]) + 1e-2
        A = ivexpm.IntervalMatrix.from_midrad(mid, rad.reshape(n, n))
        t0 = time.perf_counter()
        E = ivexpm.expm(A, 1.0, method="tight")
        elapsed = time.perf_counter() - t0
        S = ivexpm.expm(A, 1.0)
        ratio = (E.hi - E.lo) / (S.hi - S.lo)
        print(
            f"  n = {n:3d}, d = {d:2d}: {elapsed:6.2f} s, median {np.median(ratio):.3f}, "
            f"least {ratio.min():.3f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
