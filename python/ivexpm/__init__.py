"""ivexpm: guaranteed enclosures of interval matrix exponentials.

Every result is an *enclosure*: it contains the exact value for every point
inside the inputs. The numerics run in Rust (``ivexpm._core``) with directed
rounding; this package is a thin numpy-friendly layer over it.

>>> import ivexpm
>>> A = ivexpm.IntervalMatrix([[-9, 0], [1, 2]], [[-7, 0], [1, 2]])
>>> E = ivexpm.expm(A)
>>> E[1, 1].contains(7.38905609893065)
True
"""

from ivexpm._core import Interval
from ivexpm.exponential import METHODS, ExpmInfo, expm
from ivexpm.matrix import IntervalMatrix

__all__ = ["METHODS", "ExpmInfo", "Interval", "IntervalMatrix", "expm"]
__version__ = "0.1.0"
