r"""Star states of the 1D Riemann problem for the faces of ``mfm``: HLLC (default) and exact.

Meshless finite mass (Hopkins 2015, MNRAS 450, 53, sec. 2.5) solves, at every effective face,
the 1D Riemann problem along the face normal in the frame of the face and keeps only the star
(contact) state: the face moves with the contact, no mass crosses it, and the fluxes are
momentum P* n and energy P* S* (plus the boost back to the lab frame). So only the star
pressure P* and the contact speed S* are needed, never a full Godunov flux.

``hllc_star`` (Toro 2009, *Riemann Solvers and Numerical Methods for Fluid Dynamics*, 3rd ed.,
sec. 10.4-10.6; Batten et al. 1997):

    p_pvrs = (p_L + p_R)/2 - (u_R - u_L)(rho_L + rho_R)(c_L + c_R)/8,   p_e = max(0, p_pvrs)
                                                                        (Toro eq. 10.67, 9.20)
    q_K = 1 if p_e <= p_K else sqrt(1 + (gamma+1)/(2 gamma) (p_e/p_K - 1))      (eq. 10.69)
    S_L = u_L - c_L q_L,   S_R = u_R + c_R q_R                                  (eq. 10.68)
    S*  = [p_R - p_L + rho_L u_L (S_L - u_L) - rho_R u_R (S_R - u_R)]
          / [rho_L (S_L - u_L) - rho_R (S_R - u_R)]                            (eq. 10.70)
    P*  = p_K + rho_K (S_K - u_K)(S* - u_K), the same for K = L, R            (eq. 10.36)

P* is returned as the mean of the two (equal in exact arithmetic) forms, so it is symmetric
under the mirror exchange L <-> R, u -> -u. This is the star pressure GIZMO's MFM uses (the
HLLC contact pressure; SWIFT's MFM uses p_e itself, see docs/methods/mfm.md).

``exact_star``: Toro's exact solver (ch. 4), the one copy in the project:
:func:`meshless.reference.riemann.exact_star` (numba-compiled; the reference's ``star`` calls
it too). Newton on f_L(p) + f_R(p) + u_R - u_L = 0 (eqs. 4.5-4.8, 4.37) from Toro's adaptive
guess (sect. 4.3.2), safeguarded by bisection; S* = (u_L + u_R)/2 + (f_R(P*) - f_L(P*))/2
(eq. 4.9). With vacuum generation (eq. 4.40) it returns P* = 0 and the mean of the two
vacuum-front speeds.

Both return ``P* < 0`` never; a non-physical input (rho or p not > 0) gives ``P* = -1`` so the
caller can fall back (``mfm`` retries the face with first-order states).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from meshless.hydro.eos import Tait
from meshless.reference import riemann as _ref
from meshless.reference.riemann import exact_star

__all__ = ["hllc_star", "exact_star", "star", "SOLVERS", "pinf", "barotropic"]

#: solver name -> id used inside the numba face loop
SOLVERS = {"hllc": 0, "exact": 1}

@njit(cache=True)
def hllc_star(rl, ul, pl, rr, ur, pr, g):
    """(P*, S*) of the HLLC solver with pressure-based wave speeds (module docstring).

    Returns (-1, 0) for a non-physical state (rho or p not > 0).
    """
    if not (rl > 0.0 and rr > 0.0 and pl > 0.0 and pr > 0.0):
        return -1.0, 0.0
    cl = math.sqrt(g * pl / rl)
    cr = math.sqrt(g * pr / rr)
    pe = 0.5 * (pl + pr) - 0.125 * (ur - ul) * (rl + rr) * (cl + cr)
    if pe < 0.0:
        pe = 0.0
    k = 0.5 * (g + 1.0) / g
    ql = 1.0
    if pe > pl:
        ql = math.sqrt(1.0 + k * (pe / pl - 1.0))
    qr = 1.0
    if pe > pr:
        qr = math.sqrt(1.0 + k * (pe / pr - 1.0))
    sl = ul - cl * ql
    sr = ur + cr * qr
    al = rl * (sl - ul)          # < 0
    ar = rr * (sr - ur)          # > 0
    ss = (pr - pl + al * ul - ar * ur) / (al - ar)
    ps = 0.5 * ((pl + al * (ss - ul)) + (pr + ar * (ss - ur)))
    if ps < 0.0:
        ps = 0.0
    return ps, ss


@njit(cache=True)
def solve_star(solver, rl, ul, pl, rr, ur, pr, g):
    if solver == 1:
        return exact_star(rl, ul, pl, rr, ur, pr, g)
    return hllc_star(rl, ul, pl, rr, ur, pr, g)


def star(left, right, gamma, solver="hllc"):
    """Star pressure and contact speed (P*, S*) for (rho, u, p) states left and right.

    Parameters
    ----------
    left, right : (rho, u, p) tuples (u along the normal, from left to right)
    gamma : float
    solver : "hllc" (Toro 2009 sec. 10.6) or "exact" (Toro ch. 4)

    Returns
    -------
    P_star, S_star : float

    Examples
    --------
    >>> p, s = star((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), 1.4, solver="exact")   # Sod
    >>> round(p, 5), round(s, 5)
    (0.30313, 0.92745)
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver={solver!r}: choose one of {', '.join(SOLVERS)}")
    rl, ul, pl = _ref._state(left, "left")
    rr, ur, pr = _ref._state(right, "right")
    g = _ref._gamma(gamma)
    ps, ss = solve_star(SOLVERS[solver], rl, ul, pl, rr, ur, pr, g)
    return float(ps), float(ss)


def pinf(eos):
    """The pressure shift p_inf in which the equation of state is an ideal gas (0 for the ideal
    gas): mfm solves its Riemann problems in P + p_inf (docs/methods/mfm.md, "Equations of
    state"): the stiffened gas's p_inf, the Tait equation's B - p_b."""
    if isinstance(eos, Tait):
        return float(eos.B - eos.p_b)
    return float(getattr(eos, "p_inf", 0.0))


def barotropic(eos):
    """A of P + p_inf = A rho^gamma for the Tait equation (B / rho0^gamma), None otherwise."""
    if isinstance(eos, Tait):
        return float(eos.B) / float(eos.rho0) ** float(eos.gamma)
    return None
