"""Equations of state: the ideal gas p = (gamma - 1) rho u, the stiffened gas and Tait.

Every EOS has ``gamma``, ``pressure(rho, u)``, ``sound_speed(rho, u)``, ``internal_energy(rho,
p)`` and ``pressure_shift`` (the constant s with p + s = (gamma - 1) rho u for the ideal and
stiffened gases); a problem carries a non-ideal one as ``problem.eos`` and the (Z, y) family
uses it for p and c (docs/hydro.md, "Equations of state").

Every scheme of the (Z, y) family uses it in the form p_i = (gamma - 1) m_i u_i / V_i with the
particle volume V_i = Z_i / y_i (Saitoh & Makino 2013, ApJ 768, 44, sec. 2; Hopkins 2013,
MNRAS 428, 2840, sec. 2), so that the density is rho_i = m_i / V_i whatever Z is.

Each EOS also has ``kind`` and ``params`` (a float64 array): :func:`pressure_sound` is the one
compiled copy of its p(rho, u) and c(rho, u), called per particle by the compiled passes and,
through :func:`_pressure_sound_array`, by the ``pressure`` and ``sound_speed`` methods, so
the Python step and the compiled step loop compute the same numbers bitwise.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

#: ``kind`` of each equation of state in :func:`pressure_sound`
IDEAL, STIFFENED, TAIT = 0, 1, 2


@njit(cache=True, inline="always")
def pressure_sound(kind, prm, rho, u):
    """p and c of one particle: ideal (prm = gamma), stiffened (gamma, p_inf), Tait (gamma,
    rho0, B, p_b); the formulas of the classes below (their docstrings cite the sources)."""
    g = prm[0]
    if kind == IDEAL:
        return (g - 1.0) * rho * u, np.sqrt(g * (g - 1.0) * max(u, 0.0))
    if kind == STIFFENED:
        p = (g - 1.0) * rho * u - g * prm[1]
        return p, np.sqrt(g * max(p + prm[1], 0.0) / rho)
    r = rho / prm[1]
    return prm[2] * (r ** g - 1.0) + prm[3], np.sqrt(g * prm[2] / prm[1]) * r ** (0.5 * (g - 1.0))


@njit(cache=True)
def _pressure_sound_array(kind, prm, rho, u, p, c):
    for i in range(rho.shape[0]):
        p[i], c[i] = pressure_sound(kind, prm, rho[i], u[i])


def _evaluate(eos, rho, u, which):
    """``pressure`` / ``sound_speed`` of ``eos`` on broadcast arrays, by :func:`pressure_sound`."""
    r, e = np.broadcast_arrays(np.asarray(rho, dtype=float), np.asarray(u, dtype=float))
    shape = r.shape
    r = np.ascontiguousarray(r).reshape(-1)
    e = np.ascontiguousarray(e).reshape(-1)
    p, c = np.empty(r.size), np.empty(r.size)
    _pressure_sound_array(eos.kind, eos.params, r, e, p, c)
    out = (p if which == "p" else c).reshape(shape)
    return out if shape else out[()]


@dataclass(frozen=True)
class IdealGas:
    """Ideal gas with ratio of specific heats ``gamma`` (> 1).

    Examples
    --------
    >>> g = IdealGas(1.4)
    >>> round(float(g.pressure(1.0, 2.5)), 12)
    1.0
    >>> round(float(g.sound_speed(1.0, 2.5)), 9)   # sqrt(gamma (gamma - 1) u)
    1.183215957
    """

    gamma: float

    def __post_init__(self):
        if not (np.isfinite(self.gamma) and self.gamma > 1.0):
            raise ValueError(f"gamma = {self.gamma!r}: an ideal gas needs gamma > 1 (e.g. 5/3 or 1.4)")

    kind = IDEAL

    @property
    def params(self):
        return np.array([float(self.gamma)])

    def pressure(self, rho, u):
        """p = (gamma - 1) rho u."""
        return _evaluate(self, rho, u, "p")

    pressure_shift = 0.0

    def sound_speed(self, rho, u):
        """Adiabatic sound speed c = sqrt(gamma p / rho) = sqrt(gamma (gamma - 1) u) (``rho``
        unused; the argument order is that of every equation of state here)."""
        return _evaluate(self, rho, u, "c")

    def internal_energy(self, rho, p):
        """u = p / ((gamma - 1) rho)."""
        return np.asarray(p) / ((self.gamma - 1.0) * np.asarray(rho))

    def thermal_weight(self, m, u):
        """(gamma - 1) m u = p V: the DISPH weight Z of Saitoh & Makino 2013 eq. (4)-(5)."""
        return (self.gamma - 1.0) * np.asarray(m) * np.asarray(u)


# --------------------------------------------------------------------------- liquids
#
# The liquid equations of state for free surfaces and air-on-water problems (issue 8). Each has
# ``gamma`` and the methods ``pressure(rho, u)``, ``sound_speed(rho, u)`` and
# ``internal_energy(rho, p)`` (note the two-argument sound speed, unlike ``IdealGas``).


@dataclass(frozen=True)
class StiffenedGas:
    """Stiffened gas, p = (gamma - 1) rho u - gamma p_inf.

    Harlow & Amsden (1971, Fluid Dynamics, LANL monograph LA-4700); Menikoff & Plohr (1989, Rev.
    Mod. Phys. 61, 75, sec. II.B); Saurel & Abgrall (1999, JCP 150, 425, eq. 2.3 with their
    pi = p_inf). The gas is an ideal gas in the shifted pressure p + gamma p_inf = (gamma - 1)
    rho u, so

    * c^2 = gamma (p + p_inf) / rho;
    * u = (p + gamma p_inf) / ((gamma - 1) rho);
    * the isentropes are (p + p_inf) rho^-gamma = const.

    A liquid has p_inf >> p: the density hardly changes, and p -> 0 (a free surface) at finite
    rho and c. ``p_inf = 0`` is the ideal gas. Water is often modelled with gamma = 4.4 (or 6.1)
    and p_inf = 6e8 Pa (Saurel & Abgrall 1999, sec. 6).

    Examples
    --------
    >>> w = StiffenedGas(7.0, 100.0)
    >>> float(w.pressure(1.0, w.internal_energy(1.0, 0.0)))   # u at p = 0 gives p = 0 back
    0.0
    >>> round(float(w.sound_speed(1.0, w.internal_energy(1.0, 0.0))) ** 2, 9)   # gamma p_inf / rho
    700.0
    """

    gamma: float
    p_inf: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.gamma) and self.gamma > 1.0):
            raise ValueError(f"gamma = {self.gamma!r}: a stiffened gas needs gamma > 1 (e.g. 4.4 "
                             "or 7 for water)")
        if not (np.isfinite(self.p_inf) and self.p_inf >= 0.0):
            raise ValueError(f"p_inf = {self.p_inf!r} must be finite and >= 0 (0 is the ideal gas)")

    @property
    def pressure_shift(self):
        """gamma p_inf: p + gamma p_inf = (gamma - 1) rho u is the ideal-gas-like pressure."""
        return self.gamma * self.p_inf

    kind = STIFFENED

    @property
    def params(self):
        return np.array([float(self.gamma), float(self.p_inf)])

    def pressure(self, rho, u):
        """p = (gamma - 1) rho u - gamma p_inf."""
        return _evaluate(self, rho, u, "p")

    def sound_speed(self, rho, u):
        """c = sqrt(gamma (p + p_inf) / rho) (0 where p + p_inf <= 0)."""
        return _evaluate(self, rho, u, "c")

    def internal_energy(self, rho, p):
        """u = (p + gamma p_inf) / ((gamma - 1) rho)."""
        return (np.asarray(p) + self.gamma * self.p_inf) / ((self.gamma - 1.0) * np.asarray(rho))

    def thermal_weight(self, m, u):
        """(gamma - 1) m u = (p + gamma p_inf) V: the DISPH weight of the shifted pressure."""
        return (self.gamma - 1.0) * np.asarray(m) * np.asarray(u)


@dataclass(frozen=True)
class Tait:
    """Tait (Cole) equation of state, p = B [(rho / rho0)^gamma - 1] + p_b, barotropic.

    Cole (1948, Underwater Explosions), as used for weakly compressible SPH by Monaghan (1994,
    JCP 110, 399, eq. 3.2; gamma = 7, B = c0^2 rho0 / gamma, c0 about 10 x the largest flow
    speed) and Batchelor (1967, eq. 1.7.4). The pressure depends on rho only; ``u`` is ignored by
    :meth:`pressure` and :meth:`sound_speed`, and :meth:`internal_energy` returns the isentropic
    (compression) energy

        u(rho) = int p / rho^2 d rho = B (rho/rho0)^(gamma-1) / ((gamma - 1) rho0) + (B - p_b) / rho,

    positive for B >= p_b, so that du/dt = (p / rho^2) d rho/dt is the energy equation an SPH
    engine integrates and the sum of kinetic and u stays conserved. c^2 = dp/d rho =
    gamma B rho^(gamma-1) / rho0^gamma.

    Examples
    --------
    >>> t = Tait(7.0, rho0=1.0, c0=10.0)
    >>> float(t.pressure(1.0, 0.0)), round(float(t.sound_speed(1.0, 0.0)), 12)
    (0.0, 10.0)
    """

    gamma: float = 7.0
    rho0: float = 1.0
    c0: float = 10.0
    p_b: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.gamma) and self.gamma > 1.0):
            raise ValueError(f"gamma = {self.gamma!r}: the Tait equation needs gamma > 1 (7 for "
                             "water)")
        if not (self.rho0 > 0 and self.c0 > 0 and np.isfinite(self.rho0 * self.c0)):
            raise ValueError(f"rho0 = {self.rho0!r}, c0 = {self.c0!r} must be positive and finite")
        if not (np.isfinite(self.p_b) and 0.0 <= self.p_b <= self.B):
            raise ValueError(f"p_b = {self.p_b!r} must lie in [0, B = {self.B:.6g}] (background "
                             "pressure)")

    @property
    def B(self):
        """B = c0^2 rho0 / gamma (Monaghan 1994)."""
        return self.c0 ** 2 * self.rho0 / self.gamma

    @property
    def pressure_shift(self):
        """B - p_b: p + (B - p_b) = B (rho/rho0)^gamma > 0."""
        return self.B - self.p_b

    kind = TAIT

    @property
    def params(self):
        return np.array([float(self.gamma), float(self.rho0), float(self.B), float(self.p_b)])

    def pressure(self, rho, u=None):
        """p = B [(rho/rho0)^gamma - 1] + p_b (``u`` is ignored)."""
        return _evaluate(self, rho, 0.0 if u is None else u, "p")

    def sound_speed(self, rho, u=None):
        """c = sqrt(gamma B / rho0) (rho/rho0)^((gamma-1)/2) (``u`` is ignored)."""
        return _evaluate(self, rho, 0.0 if u is None else u, "c")

    def density(self, p):
        """rho(p) = rho0 ((p - p_b)/B + 1)^(1/gamma), the inverse of :meth:`pressure`."""
        q = (np.asarray(p, dtype=float) - self.p_b) / self.B + 1.0
        if np.any(q <= 0):
            raise ValueError(f"p = {p!r} is below -B + p_b: no density gives that pressure")
        return self.rho0 * q ** (1.0 / self.gamma)

    def internal_energy(self, rho, p=None):
        """Isentropic u(rho) (class docstring); ``p`` only checks consistency when given."""
        rho = np.asarray(rho, dtype=float)
        if p is not None and not np.allclose(p, self.pressure(rho), rtol=1e-9,
                                             atol=1e-12 * self.B):
            raise ValueError("Tait is barotropic: p must equal pressure(rho); pass p=None or the "
                             "matching pressure")
        return (self.B * (rho / self.rho0) ** (self.gamma - 1.0) / ((self.gamma - 1.0) * self.rho0)
                + (self.B - self.p_b) / rho)
