"""External accelerations with a compiled form: uniform gravity and a point mass.

A problem's ``accel`` is a callable ``accel(x, t) -> (N, dim)``. The two here are also
*compiled hooks*: ``kind`` and ``params`` select :func:`acceleration`, the one copy of the
formula, which the compiled step loop calls per particle and ``__call__`` calls over the array,
so both engines compute the same numbers bitwise. Any other callable still works; the engine
then takes the Python step (``engine="auto"``) because the compiled loop cannot call it.

Examples
--------
>>> import numpy as np
>>> g = UniformGravity(dim=2, g=0.5)
>>> g(np.zeros((2, 2)), 0.0).tolist()
[[0.0, -0.5], [0.0, -0.5]]
>>> k = PointMass(GM=1.0, r_min=0.1, r_max=10.0)
>>> k(np.array([[2.0, 0.0]]), 0.0).tolist()        # -GM x / r^3
[[-0.25, -0.0]]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

__all__ = ["UniformGravity", "PointMass", "acceleration", "compiled_form", "NONE", "UNIFORM",
           "POINT_MASS", "ARRAY"]

#: ``kind`` of :func:`acceleration` (ARRAY: a Python callable's values, evaluated before the
#: compiled stage reads them)
NONE, UNIFORM, POINT_MASS, ARRAY = 0, 1, 2, 3


@njit(cache=True, inline="always")
def acceleration(kind, prm, x, i, t):
    """(a_0, a_1, a_2) of particle i at time t.

    UNIFORM: prm = (g, axis): -g along ``axis``.  POINT_MASS: prm = (GM, r_min, r_max):
    -GM x / r^3 for r_min < r < r_max in the plane of the first two axes (Hopkins 2015
    Keplerian disc; REFERENCES.md), zero elsewhere.
    """
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    if kind == UNIFORM:
        ax = int(prm[1])
        if ax == 0:
            a0 = -prm[0]
        elif ax == 1:
            a1 = -prm[0]
        else:
            a2 = -prm[0]
    elif kind == POINT_MASS:
        r = np.hypot(x[i, 0], x[i, 1])
        if r > prm[1] and r < prm[2]:
            r3 = r ** 3.0
            a0 = -prm[0] * x[i, 0] / r3
            a1 = -prm[0] * x[i, 1] / r3
    return a0, a1, a2


@njit(cache=True)
def _acceleration_array(kind, prm, x, t, out):
    n, dim = x.shape
    for i in range(n):
        a0, a1, a2 = acceleration(kind, prm, x, i, t)
        out[i, 0] = a0
        if dim > 1:
            out[i, 1] = a1
        if dim > 2:
            out[i, 2] = a2


class _Compiled:
    def __call__(self, x, t):
        x = np.ascontiguousarray(np.asarray(x, dtype=float))
        if x.ndim == 1:
            x = x[:, None]
        out = np.zeros(x.shape)
        _acceleration_array(self.kind, self.params, x, float(t), out)
        return out


@dataclass(frozen=True)
class UniformGravity(_Compiled):
    """a = -g along the last axis (``axis`` = dim - 1) of a ``dim``-dimensional problem."""

    dim: int
    g: float

    kind = UNIFORM

    def __post_init__(self):
        if self.dim not in (1, 2, 3):
            raise ValueError(f"UniformGravity dim={self.dim!r} must be 1, 2 or 3")
        if not np.isfinite(self.g):
            raise ValueError(f"UniformGravity g={self.g!r} must be finite")

    @property
    def params(self):
        return np.array([float(self.g), float(self.dim - 1)])


@dataclass(frozen=True)
class PointMass(_Compiled):
    """a = -GM x / r^3 for r_min < r < r_max (r in the plane of the first two axes), else 0."""

    GM: float = 1.0
    r_min: float = 0.0
    r_max: float = np.inf

    kind = POINT_MASS

    def __post_init__(self):
        if not (np.isfinite(self.GM) and 0.0 <= self.r_min < self.r_max):
            raise ValueError(f"PointMass GM={self.GM!r}, force range ({self.r_min!r}, "
                             f"{self.r_max!r}): GM must be finite and 0 <= r_min < r_max")

    @property
    def params(self):
        return np.array([float(self.GM), float(self.r_min), float(self.r_max)])


def compiled_form(accel):
    """(kind, params) of an acceleration the compiled loop can evaluate, or None."""
    if accel is None:
        return NONE, np.zeros(1)
    if isinstance(accel, _Compiled):
        return accel.kind, accel.params
    return None
