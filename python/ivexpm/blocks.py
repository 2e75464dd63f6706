"""The core's verified block-diagonalising basis of a float matrix.

T^-1 A T is block diagonal up to rounding: a scaled rotation [[s, w], [-w, s]]
per complex pair, a 1 x 1 block per simple real eigenvalue, and one upper
quasi-triangular block per cluster of equal or close eigenvalues, defective
ones included (an integrator fed by a step's constant state is a Jordan block
of zeros, whose eigenvectors are parallel). ``Ti`` encloses T^-1 rigorously;
T is any float matrix. docs/algorithms.md ("A block basis") says how the
clusters are chosen.

>>> import numpy as np
>>> b = block_basis(np.array([[0.0, 1.0], [0.0, 0.0]]))   # a Jordan block
>>> b.clusters, b.pairs
((2,), ())
>>> float((b.Ti.hi - b.Ti.lo).max()) < 1e-15      # T^-1, about an ulp wide
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ivexpm import _core
from ivexpm.matrix import IntervalMatrix

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class BlockBasis:
    """T (n, n) floats, ``Ti`` enclosing T^-1, the sizes of the diagonal blocks
    of T^-1 A T (one per cluster, in order) and the first index of each 2 x 2
    rotation block on its diagonal."""

    T: FloatArray
    Ti: IntervalMatrix
    clusters: tuple[int, ...]
    pairs: tuple[int, ...]
    condition: float

    def complex_columns(self) -> ComplexArray:
        """T with each rotation pair's columns (u, y) replaced by the complex
        eigenvector columns (u + i y, u - i y) / sqrt(2): the basis in which the
        pair's block is diagonal, diag(s + i w, s - i w)."""
        V = self.T.astype(np.complex128)
        for k in self.pairs:
            u, y = self.T[:, k], self.T[:, k + 1]
            V[:, k] = (u + 1j * y) / np.sqrt(2.0)
            V[:, k + 1] = (u - 1j * y) / np.sqrt(2.0)
        return V


def block_basis(a: FloatArray) -> BlockBasis | None:
    """The verified block basis of the square float matrix ``a``, or None where
    none verifies (a non-finite entry, more than 128 rows, no convergence)."""
    a = np.ascontiguousarray(a, dtype=np.float64)
    n = a.shape[0]
    if a.ndim != 2 or a.shape != (n, n) or n == 0 or not np.isfinite(a).all():
        return None
    out = _core.block_basis(a.ravel(), n)
    if out is None:
        return None
    t, lo, hi, clusters, pairs, condition = out
    return BlockBasis(
        t.reshape(n, n),
        IntervalMatrix._trusted(lo.reshape(n, n), hi.reshape(n, n)),
        tuple(clusters),
        tuple(pairs),
        float(condition),
    )
