"""ivexpm: guaranteed enclosures of interval matrix exponentials.

Every result is an *enclosure*: it contains the exact value for every point
inside the inputs. The numerics run in Rust (``ivexpm._core``) with directed
rounding; this package is a thin numpy-friendly layer over it.

>>> import ivexpm
>>> A = ivexpm.IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
>>> E = ivexpm.expm(A)
>>> E[1, 1].contains(7.38905609893065)
True

Simulating the paper's suspension over its whole parameter box:

>>> env = ivexpm.simulate(ivexpm.MacPherson.paper_uncertain(), x0=ivexpm.inputs.SNAP)
>>> env.lo.shape
(1001, 4)
"""

from ivexpm import inputs, models
from ivexpm._core import Interval
from ivexpm.envelope import Envelope
from ivexpm.exponential import METHODS, ExpmInfo, expm
from ivexpm.matrix import IntervalMatrix
from ivexpm.models import MacPherson
from ivexpm.simulation import simulate

__all__ = [
    "METHODS",
    "Envelope",
    "ExpmInfo",
    "Interval",
    "IntervalMatrix",
    "MacPherson",
    "expm",
    "inputs",
    "models",
    "simulate",
]
__version__ = "0.1.0"
