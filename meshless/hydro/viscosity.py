"""Artificial viscosity settings shared by every scheme, and the viscosity switches.

The pair term itself lives in :mod:`meshless.hydro.sph.volume_element` (one loop for everything):
Monaghan 1997 (J. Comput. Phys. 136, 298) signal-velocity form, for approaching pairs only
(w_ij = v_ij . r^_ij < 0),

    Pi_ij = -(alpha_ij / 2) v_sig,ij w_ij / rho_ij,   v_sig,ij = c_i + c_j - beta w_ij,

rho_ij = (rho_i + rho_j)/2, alpha_ij = (alpha_i + alpha_j)/2, entering momentum and energy with
the symmetrised gradient gradbar W_ij = [grad W_ij(H_i) + grad W_ij(H_j)]/2 so that total
energy is conserved.  Per-particle alpha_i comes from:

* a constant (``alpha``, default 1, with ``beta`` = 2);
* optionally times the Balsara (1995) factor F_i = |div v| / (|div v| + |curl v| + 1e-4 c_i/h_i);
* optionally a time-dependent alpha_i (Morris & Monaghan 1997, J. Comput. Phys. 136, 41,
  with the (alpha_max - alpha) source factor of Rosswog et al. 2000):
  d alpha_i/dt = -(alpha_i - alpha_min)/tau_i + max(-div v_i, 0)(alpha_max - alpha_i),
  tau_i = h_i / (ell c_i).

Here h_i = H_i/2 (H the support radius; for the cubic spline this is Monaghan's h).

**Which density.** rho_i in Pi_ij is the SPH mass density sum_j m_j W(r_ij, H_i) for every
scheme (``density="mass"``, default), as Monaghan (1997) wrote it, computed in the density pass
every scheme makes anyway.  ``density="scheme"`` uses the scheme's own m_i/V_i instead.  The
difference matters only where the scheme's volume is not the mass volume: for DISPH
(V = Z/y with Z = (gamma-1) m u) a cold particle within H of hot gas gets a tiny V, hence a huge
m/V, and Pi_ij ~ 1/rho_ij vanishes there; at Toro's test 3 the hot gas then streams through
the cold gas unopposed (L1(rho) 5.7 instead of 0.7 at n = 200, 8 neighbours; docs/hydro.md,
"Strong shocks").
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Viscosity:
    """Artificial-viscosity parameters.

    Parameters
    ----------
    alpha, beta : float
        Monaghan 1997 coefficients (defaults 1 and 2). alpha = 0 switches the viscosity off.
    balsara : bool
        Multiply alpha_i by the Balsara (1995) shear factor (useless in 1D: no curl).
    switch : None or "mm97"
        Time-dependent alpha (Morris & Monaghan 1997).
    alpha_min, alpha_max, ell : float
        Floor, ceiling and decay constant of the "mm97" switch (0.1, 1.5, 0.1).
    """

    alpha: float = 1.0
    beta: float = 2.0
    balsara: bool = False
    switch: str | None = None
    alpha_min: float = 0.1
    alpha_max: float = 1.5
    ell: float = 0.1
    density: str = "mass"

    def __post_init__(self):
        if self.density not in ("mass", "scheme"):
            raise ValueError(f"viscosity density={self.density!r}: use 'mass' (sum_j m_j W_ij, "
                             "default) or 'scheme' (the scheme's m/V)")
        if self.switch not in (None, "mm97"):
            raise ValueError(f"viscosity switch={self.switch!r}: use None or 'mm97' (Morris & Monaghan 1997)")
        for k in ("alpha", "beta", "alpha_min", "alpha_max", "ell"):
            v = getattr(self, k)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"viscosity {k}={v!r} must be finite and >= 0")
        if self.switch and not self.alpha_min <= self.alpha_max:
            raise ValueError(f"alpha_min={self.alpha_min} must not exceed alpha_max={self.alpha_max}")

    @classmethod
    def make(cls, av) -> "Viscosity":
        """Accept None (defaults), a Viscosity, a dict of its fields, or False / 0 (off)."""
        if av is None or av is True:
            return cls()
        if isinstance(av, cls):
            return av
        if av is False or (isinstance(av, (int, float)) and av == 0):
            return cls(alpha=0.0)
        if isinstance(av, dict):
            return cls(**av)
        raise ValueError(f"av={av!r}: give None, a dict like {{'alpha': 1, 'beta': 2, 'balsara': True}} "
                         "or a meshless.hydro.Viscosity")

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def needs_div(self) -> bool:
        """Whether alpha_i reads div v (and |curl v|): the mm97 switch or the Balsara factor."""
        return self.switch is not None or self.balsara

    def initial_alpha(self, n):
        return np.full(n, self.alpha_min if self.switch else self.alpha)

    def effective_alpha(self, alpha_i, div, curl, c, H):
        """alpha_i, times the Balsara factor when enabled (:func:`balsara`)."""
        if not self.balsara:
            return alpha_i
        a, d, w, cc, h = np.broadcast_arrays(*(np.asarray(q, dtype=float)
                                               for q in (alpha_i, div, curl, c, H)))
        out = np.empty(a.shape)
        _balsara_array(a.ravel(), d.ravel(), w.ravel(), cc.ravel(), h.ravel(), out.reshape(-1))
        return out

    def rate(self, alpha_i, div, c, H):
        """d alpha_i / dt of the Morris & Monaghan 1997 switch (:func:`switch_rate`; zero
        without a switch)."""
        if self.switch is None:
            return np.zeros_like(alpha_i)
        a, d, cc, h = np.broadcast_arrays(*(np.asarray(q, dtype=float) for q in (alpha_i, div, c, H)))
        out = np.empty(a.shape)
        _rate_array(a.ravel(), d.ravel(), cc.ravel(), h.ravel(), self.alpha_min, self.alpha_max,
                    self.ell, out.reshape(-1))
        return out

    def clip(self, alpha_i):
        if self.switch is None:
            return alpha_i
        return np.clip(alpha_i, self.alpha_min, self.alpha_max)


@njit(cache=True, inline="always")
def balsara(alpha, div, curl, c, H):
    """alpha |div v| / (|div v| + |curl v| + 1e-4 c / h), h = H/2 (Balsara 1995, eq. 4.1 form
    used by Monaghan 1997)."""
    ad = abs(div)
    return alpha * ad / (ad + abs(curl) + 1e-4 * c / (0.5 * H) + 1e-300)


@njit(cache=True, inline="always")
def switch_rate(alpha, div, c, H, alpha_min, alpha_max, ell):
    """d alpha/dt = -(alpha - alpha_min)/tau + max(-div v, 0)(alpha_max - alpha), tau = h/(ell c),
    h = H/2 (Morris & Monaghan 1997, eq. 15 with Rosswog et al. 2000's source term)."""
    tau = 0.5 * H / (ell * max(c, 1e-300))
    return -(alpha - alpha_min) / tau + max(-div, 0.0) * (alpha_max - alpha)


@njit(cache=True)
def _balsara_array(alpha, div, curl, c, H, out):
    for i in range(alpha.shape[0]):
        out[i] = balsara(alpha[i], div[i], curl[i], c[i], H[i])


@njit(cache=True)
def _rate_array(alpha, div, c, H, alpha_min, alpha_max, ell, out):
    for i in range(alpha.shape[0]):
        out[i] = switch_rate(alpha[i], div[i], c[i], H[i], alpha_min, alpha_max, ell)
