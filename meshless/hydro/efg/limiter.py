r"""The limited edge viscosity of the EFG scheme: the velocity jump across each cell face left by a
limited linear reconstruction (docs/methods/efg-hydro.md sec. 11.3).

With the least-squares gradient J_K of the particle velocities over the face neighbours
(weights |f| / s, exact for linear fields: v_L - v_K = J_K d for a linear v), d = x_L - x_K,
the raw jump delta = (v_L - v_K) . d, the cell slopes g_K = d . J_K d, g_L = d . J_L d and the
one-sided slopes 2 g - delta (on a line the least-squares gradient is the central one),

    delta* = delta - (1 - sigma) [lim(2 g_K - delta, delta) + lim(2 g_L - delta, delta)] / 2,

clipped to lie between 0 and delta, faded for close pairs (s < eta_c l: factor
exp(-((s/l - eta_c)/eta_f)^2), Spheral's eta_crit of the CRKSPH viscosity, Frontiere, Raskin &
Owen 2017, JCP 332, 160, sec. 2.3), and switched off by the compression switch
sigma = clip((C - C_0) / (C_1 - C_0), 0, 1), C = max over the two cells of -tr(J) l / c. ``lim``
is van Leer's harmonic mean 2 a b / (a + b) (a b > 0, else 0; van Leer 1977, JCP 23, 276) or
minmod. Returns w* = delta* / |d| per face.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["limited_jump", "LIMITERS"]

#: limiter names -> kernel codes ("none": the raw jump, no reconstruction)
LIMITERS = {"vanleer": 0, "minmod": 1, "none": -1}


@njit(cache=True)
def _lim(a, b, kind):
    if a * b <= 0.0:
        return 0.0
    if kind == 0:
        return 2.0 * a * b / (a + b)
    return a if abs(a) < abs(b) else b


@njit(parallel=True, cache=True)
def _jump(K, L, d, area, v, V, c, kind, eta_c, eta_f, c0, c1, sws, g0, g1):
    """The face loop of :func:`limited_jump`: the least-squares sums (a scatter, sequential),
    then the per-cell gradients and the per-face limited jumps (independent: parallel)."""
    n = V.size
    nf = K.size
    dim = d.shape[1]
    inv_d = 1.0 / dim
    ell = np.empty(n)                        # V^(1/d), once per cell
    for i in prange(n):
        ell[i] = V[i] ** inv_d
    M = np.zeros((n, dim, dim))
    Bm = np.zeros((n, dim, dim))
    sep = np.empty(nf)
    for f in range(nf):
        k, l = K[f], L[f]
        s2 = 0.0
        for a in range(dim):
            s2 += d[f, a] * d[f, a]
        s = np.sqrt(s2)
        sep[f] = s
        w = area[f] / s
        for a in range(dim):
            dva = v[l, a] - v[k, a]
            for b in range(dim):
                dd = w * d[f, a] * d[f, b]
                M[k, a, b] += dd
                M[l, a, b] += dd
                db = w * dva * d[f, b]
                Bm[k, a, b] += db
                Bm[l, a, b] += db
    J = np.empty((n, dim, dim))
    comp = np.empty(n)
    for i in prange(n):
        if dim == 1:
            J[i, 0, 0] = Bm[i, 0, 0] / M[i, 0, 0]
        elif dim == 2:
            det = M[i, 0, 0] * M[i, 1, 1] - M[i, 0, 1] * M[i, 1, 0]
            i00 = M[i, 1, 1] / det
            i11 = M[i, 0, 0] / det
            i01 = -M[i, 0, 1] / det
            i10 = -M[i, 1, 0] / det
            for a in range(2):
                J[i, a, 0] = Bm[i, a, 0] * i00 + Bm[i, a, 1] * i10
                J[i, a, 1] = Bm[i, a, 0] * i01 + Bm[i, a, 1] * i11
        else:
            J[i] = Bm[i] @ np.linalg.inv(M[i])
        tr = 0.0
        for a in range(dim):
            tr += J[i, a, a]
        comp[i] = -tr * ell[i] / c[i]
    out = np.empty(nf)
    for f in prange(nf):
        k, l = K[f], L[f]
        gk = 0.0
        gl = 0.0
        delta = 0.0
        for a in range(dim):
            delta += (v[l, a] - v[k, a]) * d[f, a]
            for b in range(dim):
                gk += d[f, a] * J[k, a, b] * d[f, b]
                gl += d[f, a] * J[l, a, b] * d[f, b]
        corr = 0.5 * (_lim(2.0 * gk - delta, delta, kind) + _lim(2.0 * gl - delta, delta, kind))
        lbar = 0.5 * (ell[k] + ell[l])
        eta = sep[f] / lbar
        if eta < eta_c:
            corr *= np.exp(-((eta - eta_c) / eta_f) ** 2)
        cm = max(comp[k], comp[l])
        sw = min(1.0, max(0.0, (cm - c0) / (c1 - c0)))
        if sws.shape[0] > 0:
            sws[f] = min(1.0, max(0.0, (cm - g0) / (g1 - g0)))
        corr *= 1.0 - sw
        if delta < 0.0:
            corr = min(0.0, max(corr, delta))
        else:
            corr = max(0.0, min(corr, delta))
        out[f] = (delta - corr) / sep[f]
    return out


def limited_jump(K, L, d, area, v, V, c, limiter="vanleer", eta=(0.5, 0.2), switch=(0.02, 0.1),
                 with_switch=False, gate=(0.02, 0.1)):
    """w* per face (module docstring). ``d`` (nf, dim): x_L - x_K (minimum image).
    ``with_switch``: also return, per face, the compression switch at the thresholds ``gate``
    (the linear term's gate of efg's ``shear_alpha``, docs/methods/efg-hydro.md sec. 11.4)."""
    kind = LIMITERS[limiter]
    if kind < 0:
        raise ValueError("limited_jump: limiter 'none' has no reconstruction")
    sws = np.empty(len(K) if with_switch else 0)
    out = _jump(np.ascontiguousarray(K, np.int64), np.ascontiguousarray(L, np.int64),
                np.ascontiguousarray(d, float), np.ascontiguousarray(area, float),
                np.ascontiguousarray(v, float), np.ascontiguousarray(V, float),
                np.ascontiguousarray(c, float), kind, float(eta[0]), float(eta[1]),
                float(switch[0]), float(switch[1]), sws, float(gate[0]), float(gate[1]))
    return (out, sws) if with_switch else out
