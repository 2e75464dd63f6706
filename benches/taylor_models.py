"""How much of the tight envelope's excess is the Taylor models' remainder, and how much
the range bound of their quadratic.

Run:  python benches/taylor_models.py        (needs scipy for the sampled hull)

On the paper box's passive transient it computes the order-2 Taylor models of
exp(A(p) t) x0 (ivexpm.taylor_model, rigorous), and prints, against the sampled hull:

- the width of the rigorous bound over the whole box, the quadratic bounded per
  parameter on 16 sub-boxes (no faces);
- the width of the quadratic's range taken from 4032 points of the box (the vertices
  and random points: an inner estimate, not a bound) plus the remainder: what a perfect
  range bound of the quadratic would reach;
- the remainder's share of the hull.

Nothing is asserted; the README quotes the figures.
"""

from __future__ import annotations

import time

import numpy as np

from ivexpm import MacPherson, taylor_model
from ivexpm.inputs import SNAP
from ivexpm.sampling import sample
from ivexpm.simulation import parametric_family


def main() -> None:
    model = MacPherson.paper_uncertain()
    fam = parametric_family(model, None)
    assert fam.center_derivatives is not None and fam.second is not None
    d = int(np.size(fam.radius))
    r = np.asarray(fam.radius)
    pairs = [(j, k) for j in range(d) for k in range(j, d)]
    A_c = fam.at(np.zeros((1, d)))[0]
    times = np.linspace(0.0, 10.0, 1001)
    X0 = np.array(SNAP)[:, None]
    t0 = time.perf_counter()
    resp = taylor_model.response(
        (A_c.lo, A_c.hi),
        [(D.lo, D.hi) for D in fam.center_derivatives],
        {k: (v.lo, v.hi) for k, v in fam.second.items()},
        r,
        times[1:],
        X0,
    )
    dt = time.perf_counter() - t0
    assert resp is not None
    smp = sample(model, times, x0=SNAP, n_random=200)
    lo, hi = smp.hull()
    hull = (hi - lo)[1:]
    keep = hull > 1e-9 * np.abs(smp.trajectories).max(axis=(0, 1))
    whole = np.zeros((len(times) - 1, len(SNAP), 1, d))
    tau = (np.zeros(d), np.zeros(d))  # no fixed parameters here
    low = taylor_model.face_bounds(resp, whole, r, tau, lower=True)[:, :, 0]
    high = taylor_model.face_bounds(resp, whole, r, tau, lower=False)[:, :, 0]
    rng = np.random.default_rng(0)
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * d)).reshape(d, -1).T
    cloud = np.concatenate([corners, rng.uniform(-1, 1, (4000, d))]) * r
    q = resp.q0[:, :, 0, None] + np.einsum("kjn,pj->knp", resp.g[:, :, :, 0], cloud)
    for p, (j, k) in enumerate(pairs):
        q = q + resp.c[:, p, :, 0, None] * (cloud[:, j] * cloud[:, k])[None, None]
    R = resp.R[:, :, 0]
    bound = np.where(keep, (high - low) / hull, np.nan)
    ideal = np.where(keep, (q.max(axis=-1) - q.min(axis=-1) + 2 * R) / hull, np.nan)
    share = np.where(keep, 2 * R / hull, np.nan)
    print("Paper box, passive transient: width / sampled hull, per state")
    print("  t     | rigorous, whole box         | quadratic from points + R   | remainder share")
    for k in range(99, 1000, 100):
        print(
            f"{times[k + 1]:5.1f} s | {np.round(bound[k], 4)} | {np.round(ideal[k], 4)}"
            f" | {np.round(share[k], 4)}"
        )
    for name, M in (("rigorous, whole box", bound), ("quadratic from points + R", ideal)):
        ok = M[~np.isnan(M)]
        print(
            f"{name}: worst {ok.max():.4f}, median {np.median(ok):.4f},"
            f" within 1.01: {np.mean(ok <= 1.01):.1%}"
        )
    print(f"remainder share: worst {np.nanmax(share):.4f}; the models took {dt:.2f} s")


if __name__ == "__main__":
    main()
