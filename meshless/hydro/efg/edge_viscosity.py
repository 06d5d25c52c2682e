r"""The face loops of efg's edge viscosity, compiled (docs/methods/efg-hydro.md sec. 3, 11).

The pairwise viscosity of Caramana, Shashkov & Whalen 1998 (JCP 144, 70, sec. 3) acts on each
cell face f between particles K and L with normal n_f (owner -> neighbour) and area A_f:

    w_f   = (v_L - v_K) . n_f                                   (normal velocity jump)
    q_f   = rho_f (c_Q w_Q^2 + c_L c_f (-w_q)),  rho_f = (rho_K + rho_L)/2, c_f = (c_K + c_L)/2
    F_K  -= q_f A_f n_f,   F_L += q_f A_f n_f                   (equal and opposite)
    du/dt heat: -(1/2) q_f A_f (v_L - v_K) . n_f to each of K and L

with w_q the (limited) compressive jump and w_Q the one of the quadratic term. These loops do
what the numpy expressions of ``EFG._stage`` and ``EFG._rates`` did, in the same order of
operations (each face's arithmetic parenthesised as before, the per-particle sums accumulated
face by face from zero as ``np.bincount`` does, the owners' and the neighbours' sums kept
apart and added at the end), so the forces and heating are bitwise those of the numpy code
(checked on efg's runs in every frame when they moved here). One pass over the faces replaces
a dozen temporaries of the face count.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["normal_jump", "forces", "heating"]


@njit(cache=True, inline="always")
def _jump(K, L, nrm, v, f):
    """(v_L - v_K) . n_f of face f (the sum from 0, as numpy's ``sum(axis=1)``)."""
    k, l = K[f], L[f]
    s = 0.0
    for a in range(nrm.shape[1]):
        s += (v[l, a] - v[k, a]) * nrm[f, a]
    return s


@njit(parallel=True, cache=True)
def normal_jump(K, L, nrm, v):
    """w_f = (v_L - v_K) . n_f per face."""
    nf = nrm.shape[0]
    w = np.empty(nf)
    for f in prange(nf):
        w[f] = _jump(K, L, nrm, v, f)
    return w


@njit(cache=True)
def forces(K, L, nrm, area, rho, c, wQ, wq, cQ, cL, bal, n):
    """(Fv, qa): the viscous particle forces (n, dim) and q_f A_f per face. ``bal``: a
    per-face factor multiplying q_f (the Balsara switch), or empty for none. Sequential: the
    face order of the sums is np.bincount's."""
    nf, dim = nrm.shape
    qa = np.empty(nf)
    FK = np.zeros((n, dim))
    FL = np.zeros((n, dim))
    use_bal = bal.shape[0] > 0
    for f in range(nf):
        k, l = K[f], L[f]
        q = (0.5 * (rho[k] + rho[l])) * ((cQ * wQ[f]) * wQ[f]
                                         + ((cL * 0.5) * (c[k] + c[l])) * (-wq[f]))
        if use_bal:
            q = q * bal[f]
        qa[f] = q * area[f]
        for a in range(dim):
            fa = qa[f] * nrm[f, a]
            FK[k, a] += -fa
            FL[l, a] += fa
    return FK + FL, qa


@njit(cache=True)
def heating(K, L, nrm, qa, v, n):
    """-(1/2) (sum over the faces of K + of L) of q_f A_f (v_L - v_K) . n_f, per particle."""
    nf = nrm.shape[0]
    HK = np.zeros(n)
    HL = np.zeros(n)
    for f in range(nf):
        work = qa[f] * _jump(K, L, nrm, v, f)
        HK[K[f]] += work
        HL[L[f]] += work
    return -0.5 * (HK + HL)
