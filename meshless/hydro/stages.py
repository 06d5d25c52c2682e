r"""The engine's compiled stages of one KDK step, shared by both engines.

One step (Springel 2005, MNRAS 364, 1105, sec. 4: kick-drift-kick with predicted v, u):

1. :func:`kick_drift_predict`: half kick v += a dt/2, u += du dt/2, alpha and the evolved
   fields Q (V of ``ve``, the pseudo-density of ``spsph``, ...) by their rates; drift
   x += v dt (fixed particles excluded, periodic axes wrapped as :meth:`Box.wrap` does); the
   predicted vp = v + a dt/2, up, ap, Qp the evaluation uses; the Newton start of H,
   H (1 + dt dH/H) limited to [0.8, 1.25];
2. the flavour's evaluation at the drifted positions (H solved first when it is adaptive);
3. :func:`finish`: a = F/m (+ the external acceleration), du = dU/m, fixed particles frozen,
   and the per-particle time step dt_i = C min[h_i / v_sig,i, sqrt(h_i / |a_i|)] (Monaghan
   1997; h_i = H_i/2 unless the flavour gives its own length);
4. :func:`closing_kick`: the second half kick with the new rates;
5. :func:`next_dt`: the global step, the first NaN else the first minimum over the moving
   particles (and which particle set it).

The Python step (:meth:`meshless.hydro.integrate.Simulation.step`) calls these one after the
other; the compiled step loop (:mod:`meshless.hydro.steploop`) calls the same functions many
steps per call, so the two give the same trajectory bitwise.  Every stage is second order in
dt together (KDK leapfrog).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from meshless.hydro.external import ARRAY, NONE, acceleration

__all__ = ["kick_drift_predict", "finish", "cfl_length", "closing_kick", "next_dt", "h_rate"]

#: status codes of the stages and of the compiled step loop
OK, LANDED, REBUILD, CHECK, BAD_U, OUTSIDE, NO_H, BAD_ZY, BAD_Z = 0, 1, 2, 3, 4, 5, 6, 7, 8


@njit(cache=True, inline="always")
def _half_kick(i, v, u, alpha, Q, a, du, dalpha, dQ, hdt, switch, amin, amax):
    """One particle's half kick, v += a dt/2, u += du dt/2, Q += dQ dt/2 and alpha by its rate
    (clipped to [amin, amax]): the first and the last stage of KDK."""
    for d in range(v.shape[1]):
        v[i, d] = v[i, d] + hdt * a[i, d]
    u[i] = u[i] + hdt * du[i]
    for r in range(Q.shape[0]):
        Q[r, i] = Q[r, i] + hdt * dQ[r, i]
    if switch:
        alpha[i] = min(max(alpha[i] + hdt * dalpha[i], amin), amax)


@njit(cache=True, parallel=True)
def kick_drift_predict(x, v, u, alpha, Q, a, du, dalpha, dQ, fixed, dt, L, lo, hi, per,
                       switch, amin, amax, vp, up, ap, Qp, H, dH, check_box):
    """Stage 1 (module docstring) in place; returns the first particle whose position is not
    finite or outside a non-periodic axis, else -1 (only when ``check_box``)."""
    n, dim = x.shape
    k = Q.shape[0]
    hdt = 0.5 * dt
    for i in prange(n):
        _half_kick(i, v, u, alpha, Q, a, du, dalpha, dQ, hdt, switch, amin, amax)
        if not fixed[i]:
            for d in range(dim):
                x[i, d] = x[i, d] + dt * v[i, d]
        for d in range(dim):
            if per[d]:                      # geometry.Box.wrap, value for value:
                ad = x[i, d] - lo[d]        # mod(a, L) is a itself for 0 <= a < L
                if not (ad >= 0.0 and ad < L[d]):
                    ad = np.mod(ad, L[d])
                xd = lo[d] + ad
                x[i, d] = lo[d] if xd >= hi[d] else xd
            vp[i, d] = v[i, d] + hdt * a[i, d]
        up[i] = u[i] + hdt * du[i]
        for r in range(k):
            Qp[r, i] = Q[r, i] + hdt * dQ[r, i]
        ap[i] = min(max(alpha[i] + hdt * dalpha[i], amin), amax) if switch else alpha[i]
        s = 1.0 + dt * dH[i] / H[i]
        H[i] = H[i] * min(max(s, 0.8), 1.25)
    if check_box:
        for i in range(n):
            for d in range(dim):
                xd = x[i, d]
                if not np.isfinite(xd) or (not per[d] and (xd < lo[d] or xd > hi[d])):
                    return i
    return -1


@njit(cache=True, parallel=True)
def finish(F, dU, m, x, t, akind, aprm, ext, fixed, dalpha, dQ, cfl, h, vsig, a, du, dti):
    """Stage 3: a, du from the flavour's F = m dv/dt and dU = m du/dt, the external
    acceleration (:func:`meshless.hydro.external.acceleration`, or the values ``ext`` of a
    Python callable for kind ARRAY), fixed particles frozen (a, du, dalpha, dQ zero), dt_i."""
    n, dim = x.shape
    k = dQ.shape[0]
    for i in prange(n):
        a0, a1, a2 = acceleration(akind, aprm, x, i, t)
        s = 0.0
        for d in range(dim):
            ai = F[i, d] / m[i]
            if akind == ARRAY:
                ai = ai + ext[i, d]
            elif akind != NONE:
                ai = ai + (a0 if d == 0 else (a1 if d == 1 else a2))
            a[i, d] = ai
            s += ai * ai
        du[i] = dU[i] / m[i]
        if fixed[i]:
            for d in range(dim):
                a[i, d] = 0.0
            du[i] = 0.0
            dalpha[i] = 0.0
            for r in range(k):
                dQ[r, i] = 0.0
        d1 = cfl * h[i] / vsig[i]
        if akind != 0:
            an = np.sqrt(s)
            if an > 0.0:
                d2 = cfl * np.sqrt(h[i] / an)
                dd = d1 if d1 <= d2 else d2
                if np.isnan(d2) or np.isnan(dd):
                    dd = d1
                d1 = dd
        dti[i] = d1


@njit(cache=True, parallel=True)
def cfl_length(H, h):
    """The default length of the CFL condition, h_i = H_i / 2 (Monaghan's h of the cubic spline,
    so C = 0.3 keeps its customary meaning for every kernel; docs/hydro.md section 3)."""
    for i in prange(H.shape[0]):
        h[i] = 0.5 * H[i]


@njit(cache=True, parallel=True)
def closing_kick(v, u, alpha, Q, a, du, dalpha, dQ, dt, switch, amin, amax):
    """Stage 4: v += a dt/2, u += du dt/2, alpha and Q by their rates (alpha clipped)."""
    hdt = 0.5 * dt
    for i in prange(v.shape[0]):
        _half_kick(i, v, u, alpha, Q, a, du, dalpha, dQ, hdt, switch, amin, amax)


@njit(cache=True)
def next_dt(dti, fixed):
    """Stage 5: (dt, particle) -- the first NaN, else the first minimum of dt_i over the moving
    particles; (inf, -1) when every particle is fixed."""
    limiter = -1
    best = np.inf
    for i in range(dti.shape[0]):
        if fixed[i]:
            continue
        if np.isnan(dti[i]):
            return dti[i], i
        if limiter < 0 or dti[i] < best:
            limiter = i
            best = dti[i]
    return best, limiter


@njit(cache=True, parallel=True)
def h_rate(H, dim, yt, dyt, dyts, dH):
    """dH/dt from the H constraint V_d H^d yt = const (the next step's Newton start):
    d ln H/dt = -(1/d) (d yt/dt|_H / yt) / (1 + H/(d yt) d yt/dH)  (docs/hydro.md)."""
    for i in prange(H.shape[0]):
        k = H[i] / (dim * yt[i])
        dH[i] = -k * dyt[i] / (1.0 + k * dyts[i])
