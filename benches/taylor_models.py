"""An experiment, not a method: order-2 Taylor models in the parameters for the tight envelope.

Run:  python benches/taylor_models.py        (needs scipy for the sampled hull)

It measures how wide a Taylor-model enclosure of exp(A(p) t) x0 would be on the paper
box's passive transient, to decide what the tight method should become (see the README,
"What limits it"). Everything here is plain floating point, so nothing it prints is a
guaranteed bound; the widths are what a rigorous version, with its roundings in the
remainder, would reach up to a few ulps.

The model: in the complex eigenbasis V of A(c), B(p) = V^-1 A(p) V is carried as
B0 + sum_j B1_j d_j + sum_{j<=k} B2_jk d_j d_k + R, with point (complex) coefficients and
an entrywise magnitude bound R for everything of higher order. Products truncate to
degree 2 and bound the dropped terms over the box by magnitudes; exp comes from a Taylor
series in this arithmetic, its series remainder, and squarings. In this basis B0 is
diagonal, so |B0| does not wrap rotations, and R stays small. The output's quadratic in
d is then bounded over the box per parameter (exactly) and by magnitudes across pairs.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ivexpm import MacPherson
from ivexpm.inputs import SNAP
from ivexpm.sampling import sample
from ivexpm.simulation import parametric_family


class TaylorModel:
    """c0 + sum_j c1[j] d_j + sum_p c2[p] d_j d_k + [-R, R], for |d_j| <= r_j."""

    def __init__(self, c0, c1, c2, R, r, pairs):  # type: ignore[no-untyped-def]
        self.c0, self.c1, self.c2, self.R, self.r, self.pairs = c0, c1, c2, R, r, pairs
        self.rr = np.array([r[j] * r[k] for j, k in pairs])

    def like(self, c0, c1, c2, R):  # type: ignore[no-untyped-def]
        return TaylorModel(c0, c1, c2, R, self.r, self.pairs)

    def first(self) -> np.ndarray:
        return np.tensordot(self.r, np.abs(self.c1), 1)

    def second(self) -> np.ndarray:
        return np.tensordot(self.rr, np.abs(self.c2), 1)

    def magnitude(self) -> np.ndarray:
        return np.abs(self.c0) + self.first() + self.second()

    def scale(self, a: float) -> TaylorModel:
        return self.like(self.c0 * a, self.c1 * a, self.c2 * a, self.R * abs(a))

    def plus_identity(self) -> TaylorModel:
        return self.like(self.c0 + np.eye(len(self.c0)), self.c1, self.c2, self.R)

    def __matmul__(self, o: TaylorModel) -> TaylorModel:
        c0 = self.c0 @ o.c0
        c1 = self.c0[None] @ o.c1 + self.c1 @ o.c0[None]
        c2 = self.c0[None] @ o.c2 + self.c2 @ o.c0[None]
        for p, (j, k) in enumerate(self.pairs):
            c2[p] += self.c1[j] @ o.c1[k] + (self.c1[k] @ o.c1[j] if j != k else 0)
        dropped = self.first() @ o.second() + self.second() @ o.first()
        dropped += self.second() @ o.second()
        R = self.magnitude() @ o.R + self.R @ o.magnitude() + self.R @ o.R + dropped
        return self.like(c0, c1, c2, R)


def expm(X: TaylorModel, t: float, order: int = 12) -> TaylorModel:
    norm = float((X.magnitude() + X.R).sum(axis=1).max()) * t
    s = max(0, math.ceil(math.log2(norm / 0.5)))
    Y = X.scale(t / 2**s)
    H = Y.scale(1.0 / order).plus_identity()
    for k in range(order - 1, 0, -1):
        H = (Y @ H).scale(1.0 / k).plus_identity()
    ny = float((Y.magnitude() + Y.R).sum(axis=1).max())
    H.R = H.R + ny ** (order + 1) / math.factorial(order + 1) / (1 - ny / (order + 2))
    for _ in range(s):
        H = H @ H
    return H


def quadratic_min(a: np.ndarray, b: np.ndarray, r: float) -> np.ndarray:
    ends = np.minimum(-a * r, a * r) + b * r * r
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where((b > 0) & (np.abs(a) < 2 * b * r), -a * a / (4 * b), np.inf)
    return np.minimum(ends, vertex)


def main() -> None:
    model = MacPherson.paper_uncertain()
    fam = parametric_family(model, None)
    assert fam.center_derivatives is not None and fam.second is not None
    d = int(np.size(fam.radius))
    r = np.asarray(fam.radius)
    pairs = [(j, k) for j in range(d) for k in range(j, d)]
    A_c = fam.at(np.zeros((1, d)))[0].mid
    zero = np.zeros_like(A_c)
    lam, V = np.linalg.eig(A_c)
    Vi = np.linalg.inv(V)
    D1 = [Vi @ D.mid @ V for D in fam.center_derivatives]
    # The coefficient of d_j d_k is the second derivative, halved on the diagonal.
    D2 = [
        Vi @ ((0.5 if j == k else 1.0) * fam.second.get((j, k), IntervalZero(zero)).mid) @ V
        for j, k in pairs
    ]
    n = len(A_c)
    B = TaylorModel(
        np.diag(lam).astype(complex), np.array(D1), np.array(D2), np.zeros((n, n)), r, pairs
    )
    times = np.linspace(0.0, 10.0, 1001)
    smp = sample(model, times, x0=SNAP, n_random=200)
    lo, hi = smp.hull()
    hull = hi - lo
    keep = hull > 1e-9 * np.abs(smp.trajectories).max(axis=(0, 1))
    w = Vi @ np.array(SNAP)
    t0 = time.perf_counter()
    ratios, remainders, ideal = [], [], []
    every = range(10, 1001, 10)
    # Points of the box for the quadratic's range: the 32 vertices and random ones.
    rng = np.random.default_rng(0)
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * d)).reshape(d, -1).T
    cloud = np.concatenate([corners, rng.uniform(-1, 1, (4000, d))]) * r
    for k in every:
        E = expm(B, float(times[k]))
        x = (V @ E.c0 @ w).real
        g = [(V @ E.c1[j] @ w).real for j in range(d)]
        c = [(V @ E.c2[p] @ w).real for p in range(len(pairs))]
        R = np.abs(V) @ E.R @ np.abs(w)
        low, up = x - R, x + R
        for p, (j, m) in enumerate(pairs):
            if j == m:
                low = low + quadratic_min(g[j], c[p], r[j])
                up = up - quadratic_min(-g[j], -c[p], r[j])
            else:
                low = low - np.abs(c[p]) * r[j] * r[m]
                up = up + np.abs(c[p]) * r[j] * r[m]
        ratios.append(np.where(keep[k], (up - low) / hull[k], np.nan))
        # The quadratic at the points: its range from inside, plus the remainder.
        q = x[:, None] + np.array(g).T @ cloud.T
        for p, (j, m) in enumerate(pairs):
            q = q + c[p][:, None] * (cloud[:, j] * cloud[:, m])[None]
        width = q.max(axis=1) - q.min(axis=1) + 2 * R
        ideal.append(np.where(keep[k], width / hull[k], np.nan))
        remainders.append(np.where(keep[k], 2 * R / hull[k], np.nan))
    dt = time.perf_counter() - t0
    Q, S, Pts = np.array(ratios), np.array(remainders), np.array(ideal)
    print("Paper box, passive transient, 100 of the 1001 times (plain floats, an experiment)")
    print("width / sampled hull per state: with the per-parameter range bound of the")
    print("quadratic; with its range from 4032 points of the box; the remainder's share")
    for i in range(0, len(every), 10):
        t = times[every[i]]
        print(f"{t:5.1f} s | {np.round(Q[i], 4)} | {np.round(Pts[i], 4)} | {np.round(S[i], 4)}")
    for name, M in (("per-parameter bound", Q), ("range from points", Pts)):
        ok = M[~np.isnan(M)]
        print(
            f"{name}: worst {ok.max():.4f}, median {np.median(ok):.4f},"
            f" within 1.01: {np.mean(ok <= 1.01):.1%}"
        )
    print(f"remainder share of the hull: worst {np.nanmax(S):.4f} (numpy, {dt:.2f} s)")


class IntervalZero:
    """A stand-in with a .mid for the pairs whose second derivative is zero."""

    def __init__(self, z: np.ndarray) -> None:
        self.mid = z


if __name__ == "__main__":
    main()
