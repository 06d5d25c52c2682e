"""Particle state of the hydrodynamics engine.

One dataclass for every scheme: the primary fields (x, v, m, u, H), the derived ones written by
the last force evaluation (rho, p, c, Z, y), the per-scheme fields (V for ``ve``, alpha_visc
for the time-dependent viscosity) and the time derivatives the leapfrog needs (a, du, dV,
dalpha).  ``fixed`` marks wall / boundary particles whose x, v, u never change.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from meshless.errors import Breakdown

#: arrays every state carries (also what snapshots write first)
PUBLIC = ("x", "v", "m", "u", "rho", "p")


@dataclass
class State:
    """Arrays of N particles in ``dim`` dimensions (float64 unless noted).

    Attributes
    ----------
    x, v : (N, dim) positions and velocities
    m, u : (N,) masses and specific internal energies
    H : (N,) kernel support radii (W = 0 for r >= H)
    fixed : (N,) bool, particles whose x, v, u stay at their initial values
    rho, p, c : (N,) density m/V, pressure, sound speed of the last evaluation
    Z, y : (N,) the volume-element weight and its kernel sum, V = Z / y
        (Saitoh & Makino 2013 sec. 2)
    V : (N,) particle volume: Z / y, or the evolved volume of ``ve``
    alpha_visc : (N,) artificial-viscosity alpha per particle
    a, du, dV, dalpha : time derivatives of v, u, V, alpha_visc
    divv : (N,) SPH velocity divergence (computed when a viscosity switch reads it, else 0)
    dH : (N,) dH/dt implied by the neighbour-number constraint (the next Newton start)
    t : float or None
        The time of the state where one is known: set by ``Simulation.output_state`` (so on
        ``Result.state``; a snapshot is a ``(t, arrays)`` pair), read by ``Problem.errors`` and
        ``Problem.measure`` when they are not given a time. Not an array field: not in
        :meth:`arrays`, not checkpointed (a checkpoint stores the run's time itself).
    """

    t = None

    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    u: np.ndarray
    H: np.ndarray
    fixed: np.ndarray
    rho: np.ndarray = None
    p: np.ndarray = None
    c: np.ndarray = None
    Z: np.ndarray = None
    y: np.ndarray = None
    V: np.ndarray = None
    alpha_visc: np.ndarray = None
    a: np.ndarray = None
    du: np.ndarray = None
    dV: np.ndarray = None
    dalpha: np.ndarray = None
    divv: np.ndarray = None
    dH: np.ndarray = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.x = np.array(self.x, dtype=np.float64, order="C", ndmin=2)
        n = self.x.shape[0]
        self.v = np.array(self.v, dtype=np.float64, order="C").reshape(n, -1)
        self.m = np.array(self.m, dtype=np.float64).reshape(n)
        self.u = np.array(self.u, dtype=np.float64).reshape(n)
        self.H = np.array(self.H, dtype=np.float64).reshape(n)
        self.fixed = np.zeros(n, dtype=bool) if self.fixed is None else \
            np.array(self.fixed, dtype=bool).reshape(n)
        z = np.zeros(n)
        for name in ("rho", "p", "c", "Z", "y", "V", "du", "dV", "dalpha", "divv", "dH"):
            if getattr(self, name) is None:
                setattr(self, name, z.copy())
        if self.alpha_visc is None:
            self.alpha_visc = np.ones(n)
        if self.a is None:
            self.a = np.zeros_like(self.x)

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def dim(self) -> int:
        return self.x.shape[1]

    def arrays(self) -> dict:
        """Every array field by name (copies), ``extra`` entries included."""
        out = {f.name: np.array(getattr(self, f.name)) for f in fields(self) if f.name != "extra"}
        out.update({k: np.array(v) for k, v in self.extra.items()})
        return out

    def copy(self) -> "State":
        s = State(**{f.name: np.array(getattr(self, f.name)) for f in fields(self) if f.name != "extra"})
        s.extra = {k: np.array(v) for k, v in self.extra.items()}
        s.t = self.t
        return s

    @classmethod
    def from_arrays(cls, arrays: dict) -> "State":
        names = {f.name for f in fields(cls)} - {"extra"}
        s = cls(**{k: np.array(arrays[k]) for k in names if k in arrays})
        s.extra = {k: np.array(v) for k, v in arrays.items() if k not in names}
        return s

    def kinetic_energy(self) -> float:
        return float(0.5 * np.sum(self.m * np.sum(self.v * self.v, axis=1)))

    def thermal_energy(self) -> float:
        return float(np.sum(self.m * self.u))

    def energy(self) -> float:
        """Total energy sum_i m_i (v_i^2 / 2 + u_i) (no external potential)."""
        return self.kinetic_energy() + self.thermal_energy()

    def momentum(self) -> np.ndarray:
        """Total momentum sum_i m_i v_i."""
        return np.sum(self.m[:, None] * self.v, axis=0)


def check_inside(box, x, t):
    """Positions finite and inside the non-periodic axes after a drift, else a Breakdown."""
    try:
        box.check(x)
    except ValueError as exc:
        bad = ~np.all(np.isfinite(x), axis=1)
        for a in np.flatnonzero(~box.periodic):
            bad |= (x[:, a] < box.lo[a]) | (x[:, a] > box.hi[a])
        i = int(np.flatnonzero(bad)[0]) if bad.any() else None
        raise Breakdown(f"{exc} (at t={t!r})", t=t, particle=i, quantity="x") from None


def check_u(x, v, u, fixed, t, fix="lower cfl, or raise the viscosity"):
    """Internal energy positive and finite on the moving particles before an evaluation, else a
    Breakdown naming the first bad particle, its u, x, v and ``fix``."""
    mv = ~fixed
    if np.any(u[mv] <= 0) or not np.all(np.isfinite(u)):
        bad = np.flatnonzero(~(u > 0) & mv)
        i = int(bad[0]) if bad.size else int(np.flatnonzero(~np.isfinite(u))[0])
        raise Breakdown(f"internal energy of particle {i} is {u[i]!r} at t={t!r} "
                        f"(x={x[i].tolist()}, v={v[i].tolist()}); the time step is too large "
                        f"for this flow: {fix}", t=t, particle=i, quantity="u",
                        value=float(u[i]))
