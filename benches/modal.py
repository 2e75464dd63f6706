"""The modal engine against the tight method alone, in one run.

Run:  python benches/modal.py            (about 5 minutes on the 2-core VM)
      python benches/modal.py --quick    (201 times, 60 random samples)

For each case (the suspension from the 10 cm snap or under the harmonic road,
on the paper's box and on boxes of +-10 % and +-20 % in all five physical
parameters) it times three things back to back and prints their widths
against a sampled hull:

- ``simulate(..., modal=False)``: the tight method alone (with its refinement);
- ``simulate(...)``: the same, intersected with the modal engine's bounds;
- ``tight.modal_bounds`` alone: the core's modal engine, one call.

The hull is the box's 32 vertices and uniform random points, each solved with
scipy (exp(A h) once, then steps on the grid): it lies inside the true range,
so the ratios are upper bounds of the overestimation. A ratio is taken where
the hull is wider than 1e-3 of the state's peak, over the four plant states;
"late" is t > 1 s. Misses count sampled states outside an envelope (by more
than 1e-9 relative); there should be none.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
from scipy.linalg import expm as scipy_expm

from ivexpm import MacPherson, simulate, tight
from ivexpm.inputs import SNAP, Sine, augment
from ivexpm.models import DEFAULTS, PAPER_UNCERTAINTY
from ivexpm.simulation import _model_family

HARMONIC = Sine(0.02, 10.0)


def model(rel: float | None) -> MacPherson:
    if rel is None:
        return MacPherson.paper_uncertain()
    box = {n: (DEFAULTS[n] * (1 - rel), DEFAULTS[n] * (1 + rel)) for n in PAPER_UNCERTAINTY}
    return MacPherson(**box)


def hull(m: MacPherson, road: Sine | None, t: np.ndarray, count: int) -> np.ndarray:
    """(2, k, 4): the sampled hull's lower and upper plant states."""
    fam = _model_family(m, road)
    assert fam.ends is not None and fam.float_points is not None
    lo, _, hi = fam.ends
    d = lo.size
    rng = np.random.default_rng(0)
    unit = [np.array(v, dtype=float) for v in itertools.product((0, 1), repeat=d)]
    unit += [rng.random(d) for _ in range(count)]
    mats = fam.float_points(np.array([lo + (hi - lo) * u for u in unit]))
    n = mats.shape[1]
    if road is None:
        x0 = np.zeros(n)
        x0[:4] = SNAP
    else:
        z = np.zeros((4, 4))
        x0 = augment(z, z, np.zeros((4, 1)), np.zeros((4, 1)), np.zeros(4), road)[2]
    h = t[1] - t[0]
    out = np.empty((len(unit), t.size, 4))
    for s, M in enumerate(mats):
        E = scipy_expm(M * h)
        x = x0.copy()
        for k in range(t.size):
            out[s, k] = x[:4]
            x = E @ x
    return np.stack([out.min(axis=0), out.max(axis=0)])


def figures(lo: np.ndarray, hi: np.ndarray, ref: np.ndarray, t: np.ndarray) -> str:
    hl, hh = ref
    peak = np.maximum(np.abs(hl), np.abs(hh)).max(axis=0)
    cmp = (hh - hl > 1e-3 * peak) & (t[:, None] > 0)
    ratio = np.where(cmp, (hi - lo) / np.where(cmp, hh - hl, 1.0), np.nan)
    miss = int(((hl < lo - 1e-9 * np.abs(lo)) | (hh > hi + 1e-9 * np.abs(hi))).sum())
    late = ratio[t > 1.0]
    return (
        f"{np.nanmax(ratio):8.4g} {np.nanmedian(ratio):7.4g} {np.nanmax(late):8.4g} "
        f"{np.nanmedian(late):7.4g} {miss:6d}"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    k, count = (201, 60) if args.quick else (1001, 200)
    t = np.linspace(0.0, 10.0, k)
    cases = [
        ("paper box, snap", None, None),
        ("paper box, harmonic", None, HARMONIC),
        ("+-10 %, snap", 0.10, None),
        ("+-10 %, harmonic", 0.10, HARMONIC),
        ("+-20 %, snap", 0.20, None),
    ]
    print(f"{k} times in [0, 10] s; hull from 32 vertices and {count} random points\n")
    print("| case | run | time (s) | worst | median | worst late | median late | misses |")
    print("|---|---|---|---|---|---|---|---|")
    for name, rel, road in cases:
        m = model(rel)
        ref = hull(m, road, t, count)
        kw: dict = {"x0": SNAP} if road is None else {"road": road}
        for label, modal in (("tight alone", False), ("tight + modal", True)):
            start = time.perf_counter()
            env = simulate(m, t, modal=modal, **kw)
            took = time.perf_counter() - start
            row = figures(env.lo[:, :4], env.hi[:, :4], ref, t)
            print(f"| {name} | {label} | {took:.1f} | " + " | ".join(row.split()) + " |")
        fam = _model_family(m, road)
        n = fam.at(np.zeros((1, np.size(fam.radius)))).shape[1]
        x0 = np.zeros(n)
        if road is None:
            x0[:4] = SNAP
        else:
            z = np.zeros((4, 4))
            x0 = augment(z, z, np.zeros((4, 1)), np.zeros((4, 1)), np.zeros(4), road)[2]
        start = time.perf_counter()
        bounds = tight.modal_bounds(fam, t, x0)
        took = time.perf_counter() - start
        assert bounds is not None
        row = figures(bounds[0][:, :4], bounds[1][:, :4], ref, t)
        print(f"| {name} | modal alone | {took:.2f} | " + " | ".join(row.split()) + " |")


if __name__ == "__main__":
    main()
