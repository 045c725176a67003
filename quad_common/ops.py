"""Array back-ends for the flight core.

Every core function is written once, component by component (``x[0]``, ``x[1]``, ...), with
elementary operations taken from an *ops* namespace. Two namespaces exist:

* :data:`SCALAR` — Python floats and the :mod:`math` module. One vehicle, no array overhead: this is
  what the nodes and ``quad-sitl sim`` run, fast enough for > 20x real time at 1 kHz physics.
* :mod:`numpy` — each component is an array of shape ``(N,)`` (a batch of N vehicles, gains or
  scenarios flown side by side). This is what ``quad-sitl sweep`` runs.

Because the code path is the same, a batch of N and N single runs agree to the last bit when both
use numpy, and to rounding (~1e-15 relative) between numpy and floats.
"""

from __future__ import annotations

import math

import numpy as np


class _ScalarOps:
    """The subset of the numpy API the core needs, on Python floats."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    tan = staticmethod(math.tan)
    sqrt = staticmethod(math.sqrt)
    arctan = staticmethod(math.atan)
    arctan2 = staticmethod(math.atan2)
    hypot = staticmethod(math.hypot)
    exp = staticmethod(math.exp)
    abs = staticmethod(abs)
    minimum = staticmethod(min)
    maximum = staticmethod(max)

    @staticmethod
    def where(cond, a, b):
        return a if cond else b

    @staticmethod
    def sign(x):
        return (x > 0.0) - (x < 0.0) + 0.0

    @staticmethod
    def clip(x, lo, hi):
        return min(max(x, lo), hi)

    @staticmethod
    def isfinite(x):
        return math.isfinite(x)


SCALAR = _ScalarOps()


def ops_for(*values):
    """Return the ops namespace that fits ``values``: numpy if any is an ndarray, else SCALAR."""
    for v in values:
        if isinstance(v, np.ndarray):
            return np
    return SCALAR


def wrap_angle(a, xp=SCALAR):
    """Wrap an angle (rad) to (-pi, pi]."""
    return xp.arctan2(xp.sin(a), xp.cos(a))
