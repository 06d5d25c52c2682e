r"""The geometric-volume coupling of efg: a pressure on the cells' own volumes (issue 19, Deliver 1).

efg evolves its volumes V_K by the Galerkin flux D_K (E2), which sees only the smooth part of
the motion; the conforming (Voronoi / midpoint) cells |Omega_K| follow the particles
themselves. Nothing ties the two, so in a long shear flow they drift apart (KH 128^2: V / |Omega|
from 0.1 to 5.9 before the breakdown, docs/methods/efg-hydro.md sec. 10). This term gives the
geometric volume its own pressure

    q_K = k rho_K c_K^2 (V_K - W_K) / W_K,      W_K = r_K G_K                          (G1)

(G_K the cell volume at the current positions, r_K = V_K / |Omega_K| at t = 0, so that the
initial state, a contact's unequal cells included, is its reference), acting through the
derivative of the cell volumes with respect to the positions (the geometric pressure force of
a Voronoi moving mesh; Springel 2010, MNRAS 401, 791, sec. 3.3, and Hess & Springel 2010, MNRAS
406, 2289, eq. 22: the face of cells K and L, of area A_KL and centroid c_KL, between generators
a distance r_KL apart)

    dG_K / dx_L = A_KL (x_L - c_KL) / r_KL   (L a face neighbour of K),
    dG_K / dx_K = - sum_L dG_K / dx_L                                                   (G2)

    F_J = sum_K q_K r_K dG_K / dx_J,     m_K du_K / dt -= q_K r_K dG_K / dt.            (G3)

A cell geometrically smaller than its evolved volume (W < V) gets q > 0 and pushes its
neighbours out; one larger pulls them in: the stiffness of an equation of state, k rho c^2,
against the part of the motion that D does not see.

Conservation, for any field q and any face vectors e (docs/methods/efg-hydro.md sec. 11.5):
per face the two forces are equal and opposite (momentum exact), and
sum_J F_J . v_J = sum_K q_K r_K dG_K/dt cancels the heating exactly (the energy rate, and
stage by stage the RK2-average identity of sec. 3, since the force and the heating use the same
e and the same transport velocity). Between rebuilds (frozen operators) G is the linearisation
G_K(x) = |Omega_K|(X) + sum dG_K/dx_J . (x_J - X_J) with the build's e, so the force is
exactly the gradient of the G the heating uses. A uniform translation leaves G and V unchanged,
so a moving contact keeps q = 0.

Free-surface faces (vacuum generators move with their particle) contribute no derivative.
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["face_gradients", "volume_change", "pressures", "forces"]


def face_gradients(faces, x, box):
    """(eKL, eLK), each (nf, dim): dG_owner / dx_neigh and dG_neigh / dx_owner per face (G2).

    The face centroid is the area-weighted mean of its quadrature points (the face rules
    integrate linear functions exactly; 1D: the midpoint), taken relative to the owner by the
    minimum image; the separation vector d = x_L - x_K likewise."""
    K, L = faces.owner, faces.neigh
    nf = K.size
    dim = x.shape[1]
    q = faces.qface
    w = np.sqrt((faces.qn * faces.qn).sum(axis=1))
    rel = box.minimum_image(faces.qp - x[K[q]])
    area = np.asarray(faces.area, float)
    safe = np.where(area > 0.0, area, 1.0)
    cK = np.stack([np.bincount(q, weights=w * rel[:, a], minlength=nf) for a in range(dim)],
                  axis=1) / safe[:, None]
    d = box.minimum_image(x[L] - x[K])
    s = (area / faces.sep)[:, None]
    return np.ascontiguousarray(s * (d - cK)), np.ascontiguousarray(-s * cK)


@njit(cache=True)
def volume_change(K, L, eKL, eLK, dx, n):
    """sum_J dG_K/dx_J . dx_J per cell (G2): dG/dt for a velocity, the linearised volume
    change for a displacement. One sequential pass over the faces."""
    nf, dim = eKL.shape
    out = np.zeros(n)
    for f in range(nf):
        k, l = K[f], L[f]
        gk = 0.0
        gl = 0.0
        for a in range(dim):
            dd = dx[l, a] - dx[k, a]
            gk += eKL[f, a] * dd
            gl -= eLK[f, a] * dd
        out[k] += gk
        out[l] += gl
    return out


def pressures(k, rho, c, V, V0, G0, G):
    """q_K = k rho c^2 (V - W) / W (G1) with W = r G, r = V0 / G0, written as
    (V G0 - V0 G) / (V0 G): exactly zero while V and G keep their t = 0 values (a set at rest
    feels no round-off force from the reference; r G would differ from V0 in the last digit)."""
    return k * rho * c * c * (V * G0 - V0 * G) / (V0 * G)


@njit(cache=True)
def forces(K, L, eKL, eLK, qr, n):
    """F_J = sum_K qr_K dG_K / dx_J (G3), qr = q r: per face (qr_L eLK - qr_K eKL) on the owner
    and its opposite on the neighbour (equal and opposite: momentum exact)."""
    nf, dim = eKL.shape
    F = np.zeros((n, dim))
    for f in range(nf):
        k, l = K[f], L[f]
        for a in range(dim):
            fa = qr[l] * eLK[f, a] - qr[k] * eKL[f, a]
            F[k, a] += fa
            F[l, a] -= fa
    return F
