"""The modal engine's eigenvalue models over pieces of a box, against 40-digit
eigenvalues (mpmath) of sampled point matrices."""

from __future__ import annotations

import itertools
from typing import Any

import mpmath
import numpy as np
import pytest

import ivexpm
from ivexpm import _core
from ivexpm.models import _A_LAYOUT, PHYSICAL, _entries
from ivexpm.simulation import _model_family
from ivexpm.tight import ParametricMatrix, function_family

mpmath.mp.dps = 50


def models(fam: ParametricMatrix, x0: Any = None) -> Any:
    centre = fam.at(np.zeros((1, np.size(fam.radius))))[0]
    slopes = fam.derivatives
    n = centre.shape[0]
    start = np.eye(n)[0] if x0 is None else np.asarray(x0, dtype=np.float64)
    return _core.mode_models(
        centre.lo,
        centre.hi,
        np.stack([s.lo for s in slopes]),
        np.stack([s.hi for s in slopes]),
        np.atleast_1d(fam.radius).astype(np.float64),
        start,
        start,
    )


def model_value(c: Any, g: Any, dp: list[Any]) -> tuple[tuple[Any, Any], tuple[Any, Any]]:
    """The (re, im) bounds of centre + sum_k grad_k dp_k, from (4,) and (d, 4) bounds."""
    re = interval_sum(mpmath.mpf(c[0]), mpmath.mpf(c[1]), g[:, 0], g[:, 1], dp)
    im = interval_sum(mpmath.mpf(c[2]), mpmath.mpf(c[3]), g[:, 2], g[:, 3], dp)
    return re, im


def holds(bounds: tuple[tuple[Any, Any], tuple[Any, Any]], z: Any) -> bool:
    (a, b), (c, d) = bounds
    return bool(a <= mpmath.re(z) <= b and c <= mpmath.im(z) <= d)


def interval_sum(lo: Any, hi: Any, glo: Any, ghi: Any, dp: list[Any]) -> tuple[Any, Any]:
    for a, b, x in zip(glo, ghi, dp):
        products = (mpmath.mpf(a) * x, mpmath.mpf(b) * x)
        lo, hi = lo + min(products), hi + max(products)
    return lo, hi


def check(fam: ParametricMatrix, matrix: Any, lo: Any, hi: Any, random: int, x0: Any = None) -> int:
    """Exact eigenvalues and coefficients at the box's vertices and random points
    lie in the models: each eigenvalue in its mode's model (one mode per
    eigenvalue), and each coefficient c_ij = v_j(i) (u_j . x0) / (u_j . v_j)
    in that mode's coefficient model."""
    found = models(fam, x0)
    assert found is not None
    lam_c, lam_g, coef_c, coef_g = found
    n = lam_c.shape[0]
    start = (
        [mpmath.mpf(1 if i == 0 else 0) for i in range(n)]
        if x0 is None
        else [mpmath.mpf(float(v)) for v in x0]
    )
    assert fam.ends is not None
    centre = fam.ends[1]
    rng = np.random.default_rng(11)
    corners = [np.array(c) for c in itertools.product(*zip(lo, hi))]
    points = corners + [rng.uniform(lo, hi) for _ in range(random)]
    checked = 0
    for p in points:
        dp = [mpmath.mpf(float(a)) - mpmath.mpf(float(c)) for a, c in zip(p, centre)]
        E, EL, ER = mpmath.eig(
            mpmath.matrix(matrix([mpmath.mpf(float(v)) for v in p])), left=True, right=True
        )
        for e in range(n):
            lam = E[e]
            modes = [j for j in range(n) if holds(model_value(lam_c[j], lam_g[j], dp), lam)]
            assert len(modes) == 1, (p, lam, modes)
            (j,) = modes
            ux = mpmath.fsum(EL[e, m] * start[m] for m in range(n))
            uv = mpmath.fsum(EL[e, m] * ER[m, e] for m in range(n))
            for i in range(n):
                c = ER[i, e] * ux / uv
                assert holds(model_value(coef_c[j, i], coef_g[j, i], dp), c), (p, j, i, c)
            checked += 1
    return checked


def oscillators(p: Any) -> list[list[Any]]:
    # Two masses on springs k1, k2 with dampers c1, c2 (d = 4, n = 4).
    k1, k2, c1, c2 = p
    return [
        [0.0, 1.0, 0.0, 0.0],
        [-(k1 + k2), -(c1 + c2), k2, c2],
        [0.0, 0.0, 0.0, 1.0],
        [k2 / 2.0, c2 / 2.0, -k2 / 2.0, -c2 / 2.0],
    ]


@pytest.mark.parametrize("rel", [0.02, 0.1])
def test_eigenvalue_models_of_a_two_mass_chain_hold_the_exact_eigenvalues(rel: float) -> None:
    nominal = np.array([40.0, 15.0, 0.6, 0.3])
    lo, hi = nominal * (1 - rel), nominal * (1 + rel)
    fam = function_family(oscillators, lo, hi)
    assert check(fam, oscillators, lo, hi, random=12, x0=[0.1, 0.0, -0.05, 0.2]) == 4 * (16 + 12)


@pytest.mark.parametrize("rel", [0.01, 0.05])
def test_eigenvalue_models_of_the_suspension_hold_the_exact_eigenvalues(rel: float) -> None:
    base = ivexpm.MacPherson.paper()
    names = ("ks", "kt", "ms", "mu", "cp")
    model = base.replace(
        **{n: ((1 - rel) * base.parameters[n], (1 + rel) * base.parameters[n]) for n in names}
    )
    fam = _model_family(model, None)
    geometry = model._geometry
    # The geometry's constants at their midpoints, inside the model's enclosures.
    g = type(geometry)(*(mpmath.mpf(getattr(geometry, x).mid) for x in "LcSPG"))

    def matrix(p: list[Any]) -> Any:
        values = {n: mpmath.mpf(float(model.nominal.parameters[n])) for n in PHYSICAL}
        values.update(zip(model.uncertain, p))
        e = _entries(values, g)
        A = [[mpmath.mpf(0)] * 4 for _ in range(4)]
        A[0][1] = A[2][3] = mpmath.mpf(1)
        for (i, j), key in _A_LAYOUT.items():
            A[i][j] = e[key]
        return A

    lo = [model.uncertain[n][0] for n in model.uncertain]
    hi = [model.uncertain[n][1] for n in model.uncertain]
    assert check(fam, matrix, lo, hi, random=8, x0=[0.0, 0.0, 0.1, 0.0]) == 4 * (32 + 8)


def test_meeting_eigenvalues_give_no_model() -> None:
    # A critically damped oscillator: the pair meets on the real axis in the box.
    fam = function_family(lambda p: [[0.0, 1.0], [-p[0], -2.0]], [0.9], [1.1])
    assert models(fam) is None
