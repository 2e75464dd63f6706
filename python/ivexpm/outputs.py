"""Outputs y = C x + D u + K x' of a simulation, enclosed with their dependency on p.

A combination of states taken from the state envelope loses the link between
them: z_s + l_C cos(theta0) theta is bounded as if z_s and theta moved
independently. Instead each output joins the system as a state of its own.
Its increment Δ(t) = y(t) - y(0) obeys Δ' = y' = H(p) x̃ with

    H(p) = C̃ Ã(p) + K̃ Ã(p)²,

where C̃ and K̃ are C, D and K written on the augmented state x̃ (D acts on the
road's first state, K on x' = [Ã x̃] restricted to the plant). So the family

    G(p) = [[Ã(p), 0], [H(p), 0]]   (the outputs placed after the plant states)

started from (x̃0, 0) carries every output as the state Δ, and the tight method
keeps its dependency on p like any other state's. y(0) = C̃ x̃0 + K̃ Ã(p) x̃0 is
added back, enclosed over the box; it is a point unless K reaches a
p-dependent part of Ã x̃0, and then inner bounds of that output are left
empty (the sum of two ranges of the same p is not their Minkowski sum).

The derivatives of G follow from those of Ã by the product rule, so any
family (a model, a ``function_family``, an interval matrix's entries) gains
outputs without being written again.

>>> from ivexpm import MacPherson, simulate
>>> env = simulate(MacPherson.paper_uncertain(), [0.0, 1.0], x0=(0.1, 0.0, 0.0, 0.0),
...                outputs=["z_s", "tyre_deflection"], inner=False)
>>> env.states[4:], env.outputs
(('tyre_deflection',), ('z_s', 'tyre_deflection'))
>>> lo, hi = env.state("tyre_deflection")
>>> bool(lo[1] <= env.nominal[1, 4] <= hi[1])
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ivexpm._validate import as_float_array
from ivexpm.matrix import IntervalMatrix
from ivexpm.tight import ParametricMatrix

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OutputMap:
    """m outputs on an augmented state of size N, the first n of them the plant's.

    ``C`` and ``K`` are (m, N) interval matrices: y = C x̃ + K x̃' where K is
    zero beyond the plant's n columns (the road's states are not outputs'
    derivatives).
    """

    names: tuple[str, ...]
    C: IntervalMatrix
    K: IntervalMatrix
    n: int

    @property
    def m(self) -> int:
        return len(self.names)

    @property
    def has_derivatives(self) -> bool:
        """True when some output reads x' (K nonzero): H is quadratic in Ã."""
        return bool((self.K.lo != 0).any() or (self.K.hi != 0).any())

    # -- the block structure ---------------------------------------------------
    def order(self, N: int) -> NDArray[np.intp]:
        """Where each state of [x̃; Δ] goes in G's order: plant, outputs, road."""
        n, m = self.n, self.m
        return np.concatenate([np.arange(n), np.arange(n + m, N + m), np.arange(n, n + m)])

    def embed(self, M: IntervalMatrix, H: IntervalMatrix) -> IntervalMatrix:
        """[[M, 0], [H, 0]] in G's state order; M (..., N, N), H (..., m, N)."""
        return IntervalMatrix._trusted(self._embed(M.lo, H.lo), self._embed(M.hi, H.hi))

    def _embed(self, M: FloatArray, H: FloatArray) -> FloatArray:
        N = M.shape[-1]
        batch = np.broadcast_shapes(M.shape[:-2], H.shape[:-2])
        rows = np.concatenate(
            [np.broadcast_to(M, (*batch, N, N)), np.broadcast_to(H, (*batch, self.m, N))], axis=-2
        )
        where = self.order(N)
        g = np.zeros((*batch, N + self.m, N + self.m))
        g[..., where[:, None], where[None, :N]] = rows  # the outputs' columns stay zero
        return g

    def h(self, M: IntervalMatrix) -> IntervalMatrix:
        """H = C̃ M + K̃ M², batched over M's leading axes."""
        H = self.C @ M
        if self.has_derivatives:
            H = H + self.K @ (M @ M)
        return H

    def h_first(self, M: IntervalMatrix, D: IntervalMatrix) -> IntervalMatrix:
        """dH/dp_j = C̃ D + K̃ (D M + M D), with D = dÃ/dp_j and M = Ã over the same set."""
        H = self.C @ D
        if self.has_derivatives:
            H = H + self.K @ (D @ M + M @ D)
        return H

    def h_second(
        self, M: IntervalMatrix, Dj: IntervalMatrix, Dl: IntervalMatrix, Djl: IntervalMatrix
    ) -> IntervalMatrix:
        """d2H/dp_j dp_l = C̃ Djl + K̃ (Djl M + Dj Dl + Dl Dj + M Djl)."""
        H = self.C @ Djl
        if self.has_derivatives:
            H = H + self.K @ (Djl @ M + Dj @ Dl + Dl @ Dj + M @ Djl)
        return H

    def matrix(self, M: IntervalMatrix) -> IntervalMatrix:
        """G from Ã (..., N, N): an interval matrix for the paper's schemes too."""
        return self.embed(M, self.h(M))

    def initial(self, x_aug: FloatArray) -> FloatArray:
        """[x̃0; 0] in G's order."""
        z = np.concatenate([x_aug, np.zeros(self.m)])
        out = np.empty_like(z)
        out[self.order(x_aug.size)] = z
        return out

    def start(self, A_box: IntervalMatrix, x_aug: FloatArray) -> IntervalMatrix:
        """An enclosure of y(0) = C̃ x̃0 + K̃ Ã(p) x̃0 over the box, (m, 1)."""
        x = IntervalMatrix(x_aug[:, None])
        y0 = self.C @ x
        if self.has_derivatives:
            y0 = y0 + self.K @ (A_box @ x)
        return y0

    def still(self, A_box: IntervalMatrix) -> NDArray[np.bool_]:
        """(m,): the outputs whose H row is exactly zero over the box ``A_box``
        (C = 0 and K = 0, or a step input's D): Δ' = 0, so Δ = 0 exactly, and
        the enclosure's rounding floor there is not the output's."""
        H = self.h(A_box)
        return np.asarray(((H.lo == 0) & (H.hi == 0)).all(axis=1))

    def scaled(self, A_box: IntervalMatrix) -> tuple[OutputMap, FloatArray]:
        """(this map with each row of C and K times a power of two, the factors (m,)).

        The enclosure's error is about the rounding unit times the size of the
        whole state, in every component: an output far smaller than the states
        (y = 1e-10 θ) would drown in it. Scaled to a gain |C̃_i| + |K̃_i Ã| near
        one, each output's Δ is as large as the states it reads, and dividing
        it by the factor afterwards (:func:`unscale`) carries the floor down
        with it. Powers of two scale exactly; a row whose scaling would round
        (an entry overflowing or falling below the normal range) keeps factor 1.
        """
        C_mag = np.maximum(np.abs(self.C.lo), np.abs(self.C.hi)).max(axis=1)
        with np.errstate(all="ignore"):
            slope = np.abs(self.K.mid @ np.nan_to_num(A_box.mid, posinf=0.0, neginf=0.0))
            gain = C_mag + slope.max(axis=1)
            exponent = np.where(
                np.isfinite(gain) & (gain > 0), -np.round(np.log2(np.where(gain > 0, gain, 1))), 0
            )
        exponent = np.clip(exponent, -_MAX_SCALE_EXPONENT, _MAX_SCALE_EXPONENT)
        factor = np.ldexp(1.0, exponent.astype(int))
        rows = (self.C.lo, self.C.hi, self.K.lo, self.K.hi)
        with np.errstate(all="ignore"):
            exact = np.ones(self.m, dtype=bool)
            for M in rows:
                S = M * factor[:, None]
                exact &= ((S / factor[:, None] == M) & np.isfinite(S)).all(axis=1)
                exact &= ((S == 0) == (M == 0)).all(axis=1)
                exact &= ((S == 0) | (np.abs(S) >= np.finfo(np.float64).tiny)).all(axis=1)
        factor = np.where(exact, factor, 1.0)
        f = factor[:, None]
        C = IntervalMatrix._trusted(self.C.lo * f, self.C.hi * f)
        K = IntervalMatrix._trusted(self.K.lo * f, self.K.hi * f)
        return OutputMap(self.names, C, K, self.n), factor

    def family(self, base: ParametricMatrix) -> ParametricMatrix:
        """The family G(p) of :mod:`ivexpm.outputs`' docstring, from Ã(p)'s."""
        return _output_family(self, base)


# The largest power of two an output is scaled by (either way): far beyond any
# physical ratio of sizes, and well inside the exponent range.
_MAX_SCALE_EXPONENT = 600


def unscale(
    lo: FloatArray, hi: FloatArray, factor: FloatArray, *, inward: bool = False
) -> tuple[FloatArray, FloatArray]:
    """Bounds of Δ from bounds (lo, hi), (..., m), of the scaled factor·Δ.

    Division by a power of two is exact unless the quotient leaves the normal
    range; there the bound steps one float outward (an envelope) or inward
    (``inward``: an inner bound, which must stay inside the true range). Since
    multiplying back by the factor is exact, ``q * factor`` shows which way the
    quotient q was rounded.
    """
    with np.errstate(all="ignore"):
        a, b = lo / factor, hi / factor
        back_a, back_b = a * factor, b * factor
        if inward:
            a = np.where(back_a < lo, np.nextafter(a, np.inf), a)
            b = np.where(back_b > hi, np.nextafter(b, -np.inf), b)
        else:
            a = np.where(back_a > lo, np.nextafter(a, -np.inf), a)
            b = np.where(back_b < hi, np.nextafter(b, np.inf), b)
    return a, b


def _output_family(o: OutputMap, base: ParametricMatrix) -> ParametricMatrix:
    d = int(np.size(base.radius))
    N = base.at(np.zeros((1, d))).shape[-1]
    zero = IntervalMatrix(np.zeros((N, N)))

    def whole() -> tuple[IntervalMatrix, list[IntervalMatrix]]:
        M = base.box
        return o.embed(M, o.h(M)), [o.embed(D, o.h_first(M, D)) for D in base.derivatives]

    def at(keys: FloatArray) -> IntervalMatrix:
        return o.matrix(base.at(keys))

    centre_derivatives = None
    if base.center_derivatives is not None:
        M_c = base.at(np.zeros((1, d)))[0]
        centre_derivatives = [o.embed(D, o.h_first(M_c, D)) for D in base.center_derivatives]

    second = None
    if base.second is not None:
        given = base.second
        if not o.has_derivatives:
            second = {p: o.embed(v, o.C @ v) for p, v in given.items()}
        elif base.center_derivatives is not None:
            # With K, D_j D_l + D_l D_j is nonzero where d2Ã/dp_j dp_l is zero,
            # so every pair appears. Ã and its slopes over the box come from
            # Taylor forms at the centre, which need neither the box enclosure
            # nor the slopes over the box (the costly part of a family, which
            # the Taylor models' pieces never compute).
            M, Ds = _taylor_box(base, d, zero)
            pairs = [(j, k) for j in range(d) for k in range(j, d)]
            # All pairs in one batch: a few large products instead of many small.
            Djk = _stack([given.get(p, zero) for p in pairs])
            Dj = _stack([Ds[j] for j, _ in pairs])
            Dk = _stack([Ds[k] for _, k in pairs])
            G = o.embed(Djk, o.h_second(M, Dj, Dk, Djk))
            second = {p: IntervalMatrix._trusted(G.lo[i], G.hi[i]) for i, p in enumerate(pairs)}

    derivatives_at = None
    if base.derivatives_at is not None:
        slopes_at = base.derivatives_at

        def derivatives_at(keys: FloatArray) -> Sequence[IntervalMatrix]:
            M_k = base.at(keys)
            return [o.embed(D, o.h_first(M_k, D)) for D in slopes_at(keys)]

    split = None
    if base.split is not None:
        halve = base.split

        def split(j: int) -> tuple[ParametricMatrix, ParametricMatrix]:
            left, right = halve(j)
            return _output_family(o, left), _output_family(o, right)

    points = None
    if base.points is not None:
        base_points = base.points

        def points(values: FloatArray) -> IntervalMatrix:
            return o.matrix(base_points(values))

    float_points = None
    if base.float_points is not None:
        base_floats = base.float_points
        C, K = o.C.mid, o.K.mid

        def float_points(values: FloatArray) -> FloatArray:
            # For ranking candidate points only: plain floating point.
            M = base_floats(values)
            H = C @ M + K @ (M @ M) if o.has_derivatives else C @ M
            return o._embed(M, H)

    return ParametricMatrix(
        whole,
        base.radius,
        at,
        split,
        centre_derivatives,
        second,
        derivatives_at,
        base.ends,
        points,
        float_points,
    )


# The most outputs a simulation takes (simulate, nominal_responses, design's
# requirements). Each one joins the system as a state of its own, so memory
# grows as (n + m)^2 and work as (n + m)^3 per time: 10^4 outputs needed 24 GB.
# More raise ValueError.
MAX_OUTPUTS = 64

# One output's row: (C lo, C hi) on the plant's n states, (D lo, D hi) on the
# input u, and K on x' (plant states).
Row = tuple[FloatArray, FloatArray, float, float, FloatArray]


def resolve(
    outputs: Any,
    states: Sequence[str],
    named: dict[str, Row],
    N: int,
    has_road: bool,
) -> tuple[tuple[str, ...], OutputMap | None]:
    """(every output's name, the map of those that are not states) for
    ``simulate``'s ``outputs``: names, or a (C, D) pair.

    Names are the system's states or its named outputs (``named``, such as
    :meth:`ivexpm.models.MacPherson.output_rows`). A (C, D) pair gives
    y = C x + D u with C (m, n) (or (n,) for one output) and D (m,), (m, 1)
    or a scalar; its outputs are named ``y0``, ``y1``, ... The map is None
    when every output is a state.
    """
    n = len(states)
    if isinstance(outputs, str):
        raise TypeError(
            f"outputs must be a sequence of names or a (C, D) pair, got the string"
            f" {outputs!r}; write outputs=[{outputs!r}]"
        )
    if (
        isinstance(outputs, tuple)
        and len(outputs) == 2
        and not all(isinstance(v, str) for v in outputs)
    ):
        rows = _matrix_rows(outputs[0], outputs[1], n)
        names: tuple[str, ...] = tuple(f"y{i}" for i in range(len(rows)))
    else:
        try:
            names = tuple(outputs)
        except TypeError:
            raise TypeError(
                "outputs must be a sequence of names or a (C, D) pair, got"
                f" {type(outputs).__name__}"
            ) from None
        rows = []
        for k, name in enumerate(names):
            if not isinstance(name, str):
                raise TypeError(f"outputs[{k}] must be a name (str), got {type(name).__name__}")
            if name in named:
                rows.append(named[name])
            elif name in states:
                e = np.zeros(n)
                e[states.index(name)] = 1.0
                rows.append((e, e, 0.0, 0.0, np.zeros(n)))
            else:
                known = ", ".join([*states, *(s for s in named if s not in states)])
                raise ValueError(f"unknown output {name!r} (outputs[{k}]); expected one of {known}")
        if len(set(names)) != len(names):
            dup = next(x for x in names if names.count(x) > 1)
            raise ValueError(f"output {dup!r} is asked for twice")
    if not names:
        raise ValueError("outputs must name at least one output")
    if len(names) > MAX_OUTPUTS:
        raise ValueError(
            f"outputs has {len(names)} outputs, more than MAX_OUTPUTS = {MAX_OUTPUTS}"
            " (ivexpm.outputs.MAX_OUTPUTS)"
        )
    # A state asked for by name is already a column of the envelope.
    extra = [(x, r) for x, r in zip(names, rows) if x not in states]
    if not extra:
        return names, None
    m = len(extra)
    C_lo, C_hi, K = np.zeros((m, N)), np.zeros((m, N)), np.zeros((m, N))
    for i, (_, (clo, chi, dlo, dhi, krow)) in enumerate(extra):
        C_lo[i, :n], C_hi[i, :n], K[i, :n] = clo, chi, krow
        if has_road:  # u is the road's first state, right after the plant's
            C_lo[i, n], C_hi[i, n] = dlo, dhi
    new = tuple(x for x, _ in extra)
    return names, OutputMap(new, IntervalMatrix(C_lo, C_hi), IntervalMatrix(K), n)


def _matrix_rows(C_in: Any, D_in: Any, n: int) -> list[Row]:
    C = as_float_array(C_in, "C")
    if C.ndim == 1:
        C = C[None, :]
    if C.ndim != 2 or C.shape[1] != n or C.shape[0] == 0:
        raise ValueError(f"C must have shape (m, {n}) with m >= 1, got {C.shape}")
    m = C.shape[0]
    if D_in is None:
        D = np.zeros(m)
    else:
        D = as_float_array(D_in, "D")
        D = np.broadcast_to(D, (m,)) if D.ndim == 0 else D.reshape(-1)
        if D.shape != (m,):
            raise ValueError(f"D must have shape ({m},) or ({m}, 1), got {np.shape(D_in)}")
    for name, a in (("C", C), ("D", D)):
        if not np.isfinite(a).all():
            idx = tuple(int(v) for v in np.argwhere(~np.isfinite(a))[0])
            raise ValueError(f"{name}{list(idx)} is not finite: {a[idx]}")
    return [(C[i], C[i], float(D[i]), float(D[i]), np.zeros(n)) for i in range(m)]


def _taylor_box(
    base: ParametricMatrix, d: int, zero: IntervalMatrix
) -> tuple[IntervalMatrix, list[IntervalMatrix]]:
    """Enclosures of Ã and of each dÃ/dp_j over the box, from the centre's
    values and the second derivatives over the box (Taylor's theorem with the
    remainder in Lagrange's form): Ã(c + δ) ∈ Ã(c) + Σ D_j(c) δ_j +
    ½ Σ D_jl(box) δ_j δ_l and D_j(c + δ) ∈ D_j(c) + Σ_l D_jl(box) δ_l."""
    assert base.center_derivatives is not None and base.second is not None
    shape = zero.shape
    r = np.asarray(base.radius, dtype=np.float64)

    def hess(j: int, k: int) -> IntervalMatrix:
        assert base.second is not None
        return base.second.get((min(j, k), max(j, k)), zero)

    H = _stack([_stack([hess(j, k) for k in range(d)]) for j in range(d)])  # (d, d, N, N)
    D_c = _stack(list(base.center_derivatives))  # (d, N, N)
    lo_d = -r[:, None, None] * np.ones(shape)
    delta = IntervalMatrix(lo_d, -lo_d)  # (d, N, N): [-r_j, r_j] in every entry
    Ds = D_c + _sum(H * delta[None], axis=1)  # D_j(c) + Σ_l D_jl δ_l
    M = base.at(np.zeros((1, d)))[0] + _sum(D_c * delta, axis=0)
    # ½ Σ_jl D_jl δ_j δ_l, with δ_j² in [0, r_j²] on the diagonal.
    prod = delta[:, None] * delta[None, :]
    diag = np.arange(d)
    sq = IntervalMatrix(np.zeros((d, *shape)), np.asarray(prod.hi)[diag, diag])
    off = H * prod
    M = M + _sum(0.5 * (H[diag, diag] * sq), axis=0)
    off_lo, off_hi = np.asarray(off.lo).copy(), np.asarray(off.hi).copy()
    off_lo[diag, diag] = off_hi[diag, diag] = 0.0
    M = M + 0.5 * _sum(_sum(IntervalMatrix._trusted(off_lo, off_hi), axis=0), axis=0)
    return M, [IntervalMatrix._trusted(Ds.lo[j], Ds.hi[j]) for j in range(d)]


def _stack(mats: Sequence[IntervalMatrix]) -> IntervalMatrix:
    return IntervalMatrix._trusted(np.stack([m.lo for m in mats]), np.stack([m.hi for m in mats]))


def _sum(M: IntervalMatrix, axis: int) -> IntervalMatrix:
    """The sum along axis 0 or 1, one interval addition at a time (each rounds outward)."""
    parts: list[IntervalMatrix] = [M[i] if axis == 0 else M[:, i] for i in range(M.shape[axis])]
    total = parts[0]
    for x in parts[1:]:
        total = total + x
    return total
