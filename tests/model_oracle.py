"""The MacPherson linearization evaluated in 40-digit mpmath, as a reference.

It runs the package's own entry formulas (``ivexpm.models._entries``, plain
``+ - * /``) on mpmath numbers, with the geometry's sin, cos and sqrt taken at
40 digits from the exact float parameters. The tests check the package's
interval enclosures and the linearization's derivation separately (against
finite differences of the nonlinear model), so this oracle does not assume
the formulas are right; it only removes floating-point rounding.
"""

from __future__ import annotations

from collections.abc import Mapping

from mpmath import mp, mpf

from ivexpm.models import _A_LAYOUT, PHYSICAL, MacPherson, _entries, _Geometry


def geometry_mp(model: MacPherson) -> _Geometry:
    lA, lB, lC = mpf(model.lA), mpf(model.lB), mpf(model.lC)
    beta = mpf(model.alpha) + mpf(model.theta0)
    a = lA**2 + lB**2
    b = 2 * lA * lB
    P = -(b * mp.sin(beta)) / (2 * mp.sqrt(a - b * mp.cos(beta)))
    th = mpf(model.theta0)
    return _Geometry(L=lC, c=mp.cos(th), S=mp.sin(th) ** 2, P=P, G=P**2)


def matrices_mp(
    model: MacPherson, values: Mapping[str, float]
) -> tuple[list[list[mpf]], list[mpf]]:
    """(A, B2) at the given physical parameter values, in 40-digit arithmetic."""
    with mp.workdps(40):
        p = {n: mpf(values[n]) for n in PHYSICAL}
        e = _entries(p, geometry_mp(model))
        A = [[mpf(0)] * 4 for _ in range(4)]
        A[0][1] = A[2][3] = mpf(1)
        for (i, j), key in _A_LAYOUT.items():
            A[i][j] = e[key]
        B2 = [mpf(0), e["b2_2"], mpf(0), e["b2_4"]]
        return A, B2
