r"""Meshless finite mass (MFM; Hopkins 2015, MNRAS 450, 53; Lanson & Vila 2008, SIAM J. Numer.
Anal. 46, 1912 and 1935): a Godunov scheme on the partition-of-unity volumes of the particles.

A flavour of the shared engine (SWIFT keeps MFM as a hydro flavour beside SPH the same way):
the engine solves H from the neighbour number (``adaptive_h``), owns the pair list, the KDK
leapfrog and the time step; this module supplies one evaluation = three numba passes over the
engine's symmetric Verlet list (every row computed in parallel, no writes to other rows).

1. Geometry (per particle, j with r_ij < H_i, self included; Hopkins 2015 eqs. 5-7):

       omega_i = sum_j W_ij(H_i),   V_i = 1 / omega_i,   rho_i = m_i / V_i,
       E_i = sum_j dx_ji dx_ji^T W_ij(H_i),   B_i = E_i^-1,   dx_ji = x_j - x_i,
       N_cond,i = sqrt(|E_i|_F^2 |E_i^-1|_F^2) / d.

   When N_cond > ``cond_max`` E is regularised, E + lambda (tr E / d) I with lambda = 1e-3,
   2e-3, ... until N_cond < cond_max (the GIZMO remedy; docs/methods/mfm.md).
2. Gradients (Lanson & Vila 2008; Hopkins 2015 eq. 6) of rho, P, v:
   grad f_i = B_i sum_j (f_j - f_i) dx_ji W_ij(H_i) -- exact for linear fields where E is
   not regularised -- then the cell-wise limiter (Hopkins 2015 App. B; GIZMO's form):
   grad f_i <- alpha grad f_i, alpha = min(1, min(f_max - f_i, f_i - f_min) / (a h_lim |grad f_i|)),
   f_min/max over i and its face neighbours, h_lim = max(H_i, max_j r_ij), a = ``cell_reach``.
3. Faces (pairs with r_ij < max(H_i, H_j)):

       A_ij = X_i B_i dx_ji W_ij(H_i) + X_j B_j dx_ji W_ij(H_j),  X = V   (Hopkins 2015 sect. 2.3)

   (X_i = X_j = (V_i H_j + V_j H_i)/(H_i + H_j) when |V_i - V_j|/min(V) > 1.5 d, SWIFT's
   large-volume-contrast weights; the SPH-like face |A| = -(X_i V_i W'_ij(H_i) + X_j V_j
   W'_ij(H_j)) along dx_ji when A . dx_ji <= 0, GIZMO's upwind guard). Face at
   x_ij = x_i + H_i/(H_i + H_j) dx_ji moving with v_ij = v_i + H_i/(H_i + H_j) (v_j - v_i)
   (SWIFT); rho, P, v reconstructed there from both sides and limited pairwise (Hopkins 2015
   App. B, psi1, psi2); the 1D Riemann problem along n = A/|A| in the face frame gives the star
   pressure P* and contact speed S* (:mod:`meshless.hydro.mfm.riemann`); the MFM fluxes out of i
   (Hopkins 2015 sec. 2.5; no mass flux) are

       F_p,ij = P* A_ij,      F_E,ij = P* (S* + v_ij . n) |A_ij|,

   m_i dv_i/dt = -sum_j F_p,ij,   m_i du_i/dt = -sum_j (F_E,ij - v_i . F_p,ij).

Each pair is computed in its canonical order (a, b) = (min(i, j), max(i, j)) in both rows, so
F_ji = -F_ij bitwise: momentum is conserved to round-off, masses never change, and
sum_i (m_i v_i . dv_i/dt + m_i du_i/dt) = -sum_ij F_E,ij = 0 exactly (the KDK leapfrog then
conserves total energy to O(dt^2)). Every choice with its source: docs/methods/mfm.md.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from meshless import kernels as _kernels
from meshless.estimators import _invert
from meshless.hydro.mfm.riemann import SOLVERS, exact_star, solve_star
from meshless.hydro.scheme import Evaluation, Scheme, register
from meshless.hydro.pairkernels import _box_arrays, _powd, _sep

__all__ = ["MFM", "geometry", "gradients"]

#: first regularisation weight lambda of E + lambda (tr E / d) I (doubled until N_cond < cond_max)
REG_START = 1e-3


# ------------------------------------------------------------------------------- pass 1
@njit(cache=True)
def _geometry_row(i, x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg):
    """Pass 1 for particle i: omega_i, grad-h factor f_i, B_i = E_i^-1 (regularised when
    N_cond > cond_max), N_cond of the raw E_i, the regularisation weight lambda_i.

    f_i = [1 + H_i/(d omega_i) d omega_i/dH]^-1 (Springel & Hernquist 2002; docs/hydro.md eq. G
    with Z = Zt = 1): d omega_i/dt = f_i sum_j W'(r_ij, H_i) v_ij . x^_ij when H follows the
    neighbour number.
    """
    n, dim = x.shape
    iL = 1.0 / L
    sig = _kernels.SIGMA[kid, dim - 1]
    Hi = H[i]
    Hi2 = Hi * Hi
    ih = 1.0 / Hi
    nw = sig / _powd(Hi, dim)
    s = 0.0
    sh = 0.0
    E = np.zeros((dim, dim))
    for p in range(indptr[i], indptr[i + 1]):
        j = indices[p]
        d0, d1, d2 = _sep(x, j, i, L, iL, per, dim)        # x_j - x_i
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        if r2 >= Hi2:
            continue
        qq = np.sqrt(r2) * ih
        w, dw = _kernels.shape(kid, dim, qq)
        s += w
        sh += dim * w + qq * dw
        E[0, 0] += d0 * d0 * w
        if dim > 1:
            E[0, 1] += d0 * d1 * w
            E[1, 1] += d1 * d1 * w
        if dim > 2:
            E[0, 2] += d0 * d2 * w
            E[1, 2] += d1 * d2 * w
            E[2, 2] += d2 * d2 * w
    omega[i] = nw * s
    # H/(d omega) d omega/dH = -(sum (d w + q w')) / (d sum w)
    fgh[i] = 1.0 / (1.0 - sh / (dim * s))
    tr = 0.0
    for a in range(dim):
        for b in range(a):
            E[a, b] = E[b, a]
    for a in range(dim):
        for b in range(dim):
            E[a, b] *= nw
        tr += E[a, a]
    Bi = np.zeros((dim, dim))
    cond = _invert(E, Bi)
    ncond[i] = cond
    lam = 0.0
    if not (cond < cond_max) and tr > 0.0:
        # GIZMO's remedy: add a growing multiple of tr(E)/d to the diagonal
        lam = REG_START
        Er = np.empty((dim, dim))
        for _ in range(60):
            for a in range(dim):
                for b in range(dim):
                    Er[a, b] = E[a, b]
                Er[a, a] += lam * tr / dim
            cond = _invert(Er, Bi)
            if cond < cond_max:
                break
            lam *= 2.0
    if not (cond < np.inf) or tr == 0.0:
        for a in range(dim):
            for b in range(dim):
                Bi[a, b] = 0.0
        lam = np.inf
    reg[i] = lam
    for a in range(3):
        for b in range(3):
            B[i, a, b] = Bi[a, b] if (a < dim and b < dim) else 0.0


# ------------------------------------------------------------------------------- pass 2
@njit(cache=True)
def _gradient_row(i, x, H, q, B, indptr, indices, L, per, kid, limit, reach, grad):
    """Pass 2 for particle i: grad q_i = B_i sum_j (q_j - q_i) dx_ji W_ij(H_i) (Hopkins 2015
    eq. 6), then the cell-wise limiter (Hopkins 2015 App. B, GIZMO's form): each field's gradient
    is scaled by min(1, min(q_max - q_i, q_i - q_min) / (reach h_lim |grad q_i|)), q_min/max
    over i and every j with r_ij < max(H_i, H_j), h_lim = max(H_i, max_j r_ij).
    """
    n, dim = x.shape
    k = q.shape[1]
    iL = 1.0 / L
    sig = _kernels.SIGMA[kid, dim - 1]
    Hi = H[i]
    ih = 1.0 / Hi
    nw = sig / _powd(Hi, dim)
    acc = np.zeros((k, 3))
    qmin = np.empty(k)
    qmax = np.empty(k)
    for c in range(k):
        qmin[c] = q[i, c]
        qmax[c] = q[i, c]
    rmax = 0.0
    for p in range(indptr[i], indptr[i + 1]):
        j = indices[p]
        if j == i:
            continue
        d0, d1, d2 = _sep(x, j, i, L, iL, per, dim)        # x_j - x_i
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        Hm = Hi if Hi > H[j] else H[j]
        if r2 >= Hm * Hm:
            continue
        r = np.sqrt(r2)
        if r > rmax:
            rmax = r
        for c in range(k):
            qj = q[j, c]
            if qj < qmin[c]:
                qmin[c] = qj
            if qj > qmax[c]:
                qmax[c] = qj
        if r < Hi:
            w, _ = _kernels.shape(kid, dim, r * ih)
            w *= nw
            for c in range(k):
                df = (q[j, c] - q[i, c]) * w
                acc[c, 0] += df * d0
                acc[c, 1] += df * d1
                acc[c, 2] += df * d2
    hlim = Hi if Hi > rmax else rmax
    for c in range(k):
        g2 = 0.0
        for a in range(dim):
            s = 0.0
            for b in range(dim):
                s += B[i, a, b] * acc[c, b]
            grad[i, c, a] = s
            g2 += s * s
        for a in range(dim, 3):
            grad[i, c, a] = 0.0
        if limit and g2 > 0.0:
            room = min(qmax[c] - q[i, c], q[i, c] - qmin[c])
            alpha = room / (reach * hlim * np.sqrt(g2))
            if alpha < 1.0:
                for a in range(dim):
                    grad[i, c, a] *= alpha


# ------------------------------------------------------------------------------- pass 3
@njit(cache=True, inline="always")
def _pair_limit(qi, qj, qrec, frac, psi1, psi2, positive):
    """Pairwise limiter of Hopkins 2015 App. B (as SWIFT writes it): the face value of q
    reconstructed from i (``qrec``) is kept within [min - psi1 |dq|, max + psi1 |dq|] and within
    psi2 |dq| of the linear interpolant qbar = qi + frac (qj - qi) on the side of qj.
    ``positive``: the lower bound is shrunk geometrically instead of crossing zero."""
    dq = abs(qi - qj)
    d1 = psi1 * dq
    d2 = psi2 * dq
    if qi < qj:
        lo = qi - d1
        if positive and lo <= 0.0 < qi:
            lo = qi / (1.0 + d1 / qi)
        t = qi + frac * (qj - qi) + d2
        if qrec < t:
            t = qrec
        return lo if t < lo else t
    hi = qi + d1
    t = qi + frac * (qj - qi) - d2
    if qrec > t:
        t = qrec
    return hi if t > hi else t


@njit(cache=True)
def _face_row(i, x, v, H, omega, fgh, B, q, grad, c, indptr, indices, L, per, kid, gamma,
              psi1, psi2, vol_corr, solver, first_order, midpoint, eps_entropic, F, dU, vsig,
              stats):
    """Pass 3 for particle i: the MFM fluxes of all its faces, each pair in canonical order
    (module docstring, step 3). stats[i] = (SPH-like faces, first-order faces, exact-solver
    fallbacks, entropic faces)."""
    n, dim = x.shape
    iL = 1.0 / L
    sig = _kernels.SIGMA[kid, dim - 1]
    big = 1.5 * dim
    ii = np.int64(i)
    f = np.zeros(3)
    du = 0.0
    vmax = 2.0 * c[i]
    n_sph = 0
    n_first = 0
    n_exact = 0
    n_ent = 0
    ql = np.empty(5)
    qr = np.empty(5)
    for p in range(indptr[i], indptr[i + 1]):
        j = np.int64(indices[p])
        if j == ii:
            continue
        a = ii
        b = j
        if j < ii:
            a = j
            b = ii
        d0, d1, d2 = _sep(x, b, a, L, iL, per, dim)        # x_b - x_a
        r2 = d0 * d0 + d1 * d1 + d2 * d2
        Ha = H[a]
        Hb = H[b]
        Hm = Ha if Ha > Hb else Hb
        if r2 >= Hm * Hm or r2 == 0.0:
            continue
        r = np.sqrt(r2)
        wa = 0.0
        dwa = 0.0
        wb = 0.0
        dwb = 0.0
        if r < Ha:
            wa, dwa = _kernels.shape(kid, dim, r / Ha)
            na = sig / _powd(Ha, dim)
            wa *= na
            dwa *= na / Ha
        if r < Hb:
            wb, dwb = _kernels.shape(kid, dim, r / Hb)
            nb = sig / _powd(Hb, dim)
            wb *= nb
            dwb *= nb / Hb
        Va = 1.0 / omega[a]
        Vb = 1.0 / omega[b]
        Xa = Va
        Xb = Vb
        if vol_corr and abs(Va - Vb) > big * min(Va, Vb):
            Xa = (Va * Hb + Vb * Ha) / (Ha + Hb)
            Xb = Xa
        # effective face A_ab = X_a B_a dx_ba W_ab(H_a) + X_b B_b dx_ba W_ab(H_b)
        A0 = 0.0
        A1 = 0.0
        A2 = 0.0
        ca = Xa * wa
        cb = Xb * wb
        A0 = ca * (B[a, 0, 0] * d0 + B[a, 0, 1] * d1 + B[a, 0, 2] * d2) \
            + cb * (B[b, 0, 0] * d0 + B[b, 0, 1] * d1 + B[b, 0, 2] * d2)
        A1 = ca * (B[a, 1, 0] * d0 + B[a, 1, 1] * d1 + B[a, 1, 2] * d2) \
            + cb * (B[b, 1, 0] * d0 + B[b, 1, 1] * d1 + B[b, 1, 2] * d2)
        A2 = ca * (B[a, 2, 0] * d0 + B[a, 2, 1] * d1 + B[a, 2, 2] * d2) \
            + cb * (B[b, 2, 0] * d0 + B[b, 2, 1] * d1 + B[b, 2, 2] * d2)
        if not (A0 * d0 + A1 * d1 + A2 * d2 > 0.0):
            # not upwind (or no geometry): SPH-like face along the line of centres
            an = -(Xa * Va * dwa + Xb * Vb * dwb) / r
            A0 = an * d0
            A1 = an * d1
            A2 = an * d2
            n_sph += 1
        Aabs = np.sqrt(A0 * A0 + A1 * A1 + A2 * A2)
        if not (Aabs > 0.0):
            continue
        n0 = A0 / Aabs
        n1 = A1 / Aabs
        n2 = A2 / Aabs
        # face position (fraction s of the way from a to b) and velocity
        s = 0.5 if midpoint else Ha / (Ha + Hb)
        vf0 = v[a, 0] + s * (v[b, 0] - v[a, 0])
        vf1 = 0.0
        vf2 = 0.0
        if dim > 1:
            vf1 = v[a, 1] + s * (v[b, 1] - v[a, 1])
        if dim > 2:
            vf2 = v[a, 2] + s * (v[b, 2] - v[a, 2])
        k = 2 + dim
        ok = False
        if not first_order:
            ok = True
            for cc in range(k):
                ga = grad[a, cc, 0] * d0 + grad[a, cc, 1] * d1 + grad[a, cc, 2] * d2
                gb = grad[b, cc, 0] * d0 + grad[b, cc, 1] * d1 + grad[b, cc, 2] * d2
                qa = q[a, cc]
                qb = q[b, cc]
                pos = cc < 2
                ql[cc] = _pair_limit(qa, qb, qa + s * ga, s, psi1, psi2, pos)
                qr[cc] = _pair_limit(qb, qa, qb - (1.0 - s) * gb, 1.0 - s, psi1, psi2, pos)
            if not (ql[0] > 0.0 and qr[0] > 0.0 and ql[1] > 0.0 and qr[1] > 0.0):
                ok = False
        use_first = first_order or not ok
        if use_first and not first_order:
            n_first += 1
        while True:
            if use_first:
                for cc in range(k):
                    ql[cc] = q[a, cc]
                    qr[cc] = q[b, cc]
            ul = (ql[2] - vf0) * n0
            ur = (qr[2] - vf0) * n0
            if dim > 1:
                ul += (ql[3] - vf1) * n1
                ur += (qr[3] - vf1) * n1
            if dim > 2:
                ul += (ql[4] - vf2) * n2
                ur += (qr[4] - vf2) * n2
            ps, ss = solve_star(solver, ql[0], ul, ql[1], qr[0], ur, qr[1], gamma)
            if solver == 0 and ps == 0.0:
                # HLLC's star pressure can vanish in strong rarefactions without vacuum:
                # the exact solver decides (GIZMO falls back to it as well)
                ps, ss = exact_star(ql[0], ul, ql[1], qr[0], ur, qr[1], gamma)
                n_exact += 1
            if (ps >= 0.0 and ps < np.inf and ss == ss) or use_first:
                break
            use_first = True
            n_first += 1
        if not (ps >= 0.0 and ps < np.inf):
            ps = 0.0
            ss = 0.0
        # fluxes out of a (into b): momentum P* A, energy P* (S* + v_f . n) |A|
        fp0 = ps * A0
        fp1 = ps * A1
        fp2 = ps * A2
        vn = vf0 * n0 + vf1 * n1 + vf2 * n2
        fe = ps * (ss + vn) * Aabs
        if eps_entropic > 0.0 and abs(ss) < eps_entropic * min(c[a], c[b]):
            # slow contact: split the pair's work P* A . v_ab between a and b in proportion
            # to their kernel-volume changes (docs/methods/mfm.md, "energy")
            ka = Va * Va * fgh[a] * dwa
            kb = Vb * Vb * fgh[b] * dwb
            wa_ = ka / (ka + kb) if ka + kb != 0.0 else s
            vab = (v[a, 0] - v[b, 0]) * n0
            if dim > 1:
                vab += (v[a, 1] - v[b, 1]) * n1
            if dim > 2:
                vab += (v[a, 2] - v[b, 2]) * n2
            # heating of a = -(fe - v_a . F_p) = wa_ P* |A| (v_ab . n)
            va_n = v[a, 0] * n0
            if dim > 1:
                va_n += v[a, 1] * n1
            if dim > 2:
                va_n += v[a, 2] * n2
            fe = ps * Aabs * (va_n - wa_ * vab)
            n_ent += 1
        vi0 = v[i, 0]
        vi1 = v[i, 1] if dim > 1 else 0.0
        vi2 = v[i, 2] if dim > 2 else 0.0
        work = fe - (vi0 * fp0 + vi1 * fp1 + vi2 * fp2)
        if ii == a:
            f[0] -= fp0
            f[1] -= fp1
            f[2] -= fp2
            du -= work
        else:
            f[0] += fp0
            f[1] += fp1
            f[2] += fp2
            du += work
        # signal velocity c_a + c_b - min(0, v_ab . x_ab / r)
        w = (v[a, 0] - v[b, 0]) * d0
        if dim > 1:
            w += (v[a, 1] - v[b, 1]) * d1
        if dim > 2:
            w += (v[a, 2] - v[b, 2]) * d2
        w = -w / r
        vs = c[a] + c[b]
        if w < 0.0:
            vs -= w
        if vs > vmax:
            vmax = vs
    for a_ in range(dim):
        F[i, a_] = f[a_]
    dU[i] = du
    vsig[i] = vmax
    stats[i, 0] = n_sph
    stats[i, 1] = n_first
    stats[i, 2] = n_exact
    stats[i, 3] = n_ent


@njit(parallel=True, cache=True)
def _mfm_pass(x, v, m, u, H, indptr, indices, L, per, kid, gamma, cond_max, limit, reach,
              psi1, psi2, vol_corr, solver, first_order, midpoint, eps_entropic,
              omega, fgh, B, ncond, reg, q, grad, c, F, dU, vsig, stats):
    """The three passes of one MFM evaluation (module docstring), each parallel over rows."""
    n, dim = x.shape
    for i in prange(n):
        _geometry_row(i, x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg)
        rho = m[i] * omega[i]
        q[i, 0] = rho
        q[i, 1] = (gamma - 1.0) * rho * u[i]
        for a in range(dim):
            q[i, 2 + a] = v[i, a]
        c[i] = np.sqrt(gamma * (gamma - 1.0) * u[i])
    for i in prange(n):
        if first_order:
            for k in range(q.shape[1]):
                for a in range(3):
                    grad[i, k, a] = 0.0
        else:
            _gradient_row(i, x, H, q, B, indptr, indices, L, per, kid, limit, reach, grad)
    for i in prange(n):
        _face_row(i, x, v, H, omega, fgh, B, q, grad, c, indptr, indices, L, per, kid, gamma,
                  psi1, psi2, vol_corr, solver, first_order, midpoint, eps_entropic, F, dU,
                  vsig, stats)


@njit(cache=True)
def _geometry_serial(x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg):
    for i in range(x.shape[0]):
        _geometry_row(i, x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg)


@njit(cache=True)
def _gradients_serial(x, H, q, B, indptr, indices, L, per, kid, limit, reach, grad):
    for i in range(x.shape[0]):
        _gradient_row(i, x, H, q, B, indptr, indices, L, per, kid, limit, reach, grad)


# ------------------------------------------------------------------------------ helpers
def _primitives(rho, P, v):
    """(N, 2 + dim) array of rho, P, v (the reconstructed fields)."""
    return np.ascontiguousarray(np.column_stack([rho, P, v]))


def geometry(x, H, indptr, indices, box, kid, cond_max=100.0):
    """Pass 1 on a symmetric CSR list: omega, f (grad-h), B (N, 3, 3), N_cond, lambda.

    ``lambda`` is the regularisation weight used (0: none; inf: no neighbour geometry).
    """
    n, dim = x.shape
    L, per = _box_arrays(box, dim)
    omega = np.empty(n)
    fgh = np.empty(n)
    B = np.empty((n, 3, 3))
    ncond = np.empty(n)
    reg = np.empty(n)
    _geometry_serial(x, H, indptr, indices, L, per, kid, float(cond_max), omega, fgh, B, ncond, reg)
    return omega, fgh, B, ncond, reg


def gradients(x, H, f, box=None, kernel="cubic", cond_max=100.0, limit=False, reach=0.25):
    """MFM's gradient of fields f at the particles (Lanson & Vila 2008; Hopkins 2015 eq. 6).

    grad f_i = B_i sum_j (f_j - f_i) (x_j - x_i) W(r_ij, H_i), B_i = E_i^-1: exact for linear
    fields wherever E_i is not regularised (N_cond < cond_max). With ``limit`` the cell-wise
    limiter of the scheme is applied.

    Parameters
    ----------
    x : (N, dim) positions
    H : (N,) or float support radii
    f : (N,) or (N, k) fields
    box : Box, optional
    kernel : kernel name
    cond_max : regularisation threshold on N_cond
    limit : apply the cell-wise slope limiter
    reach : its reach a (h_lim = max(H_i, max_j r_ij))

    Returns
    -------
    (N, dim) or (N, k, dim) array

    Examples
    --------
    >>> x = np.random.default_rng(0).random((300, 2))          # open domain, ~38 neighbours
    >>> g = gradients(x, 0.2, 3 * x[:, 0] - x[:, 1])
    >>> inner = np.all((x > 0.2) & (x < 0.8), axis=1)           # full supports
    >>> bool(np.allclose(g[inner], [3.0, -1.0], rtol=0, atol=1e-12))
    True
    """
    from meshless import neighbors
    from meshless.geometry import as_positions

    x = as_positions(x)
    n, dim = x.shape
    H = np.broadcast_to(np.asarray(H, dtype=float), (n,)).copy()
    f = np.asarray(f, dtype=float)
    single = f.ndim == 1
    f2 = np.ascontiguousarray(f[:, None] if single else f)
    if f2.shape[0] != n or not np.all(np.isfinite(f2)):
        raise ValueError(f"f has shape {f.shape} (or non-finite values); expected finite values "
                         f"of shape ({n},) or ({n}, k)")
    kid = _kernels.kernel_id(_kernels.name_of(kernel))
    pl = neighbors.pairs(x, H, box=box, mode="symmetric", geometry=False)
    omega, _, B, _, _ = geometry(x, H, pl.indptr, pl.indices, box, kid, cond_max)
    L, per = _box_arrays(box, dim)
    g = np.empty((n, f2.shape[1], 3))
    _gradients_serial(x, H, f2, B, pl.indptr, pl.indices, L, per, kid, bool(limit), float(reach), g)
    g = g[:, :, :dim]
    return g[:, 0] if single else g


# ------------------------------------------------------------------------------ scheme
@register
class MFM(Scheme):
    """Meshless finite mass (Hopkins 2015), a flavour with its own face loop (module docstring).

    Default neighbours (cubic spline): 1D 4, 2D 20, 3D 32 (docs/methods/mfm.md, measured).

    Parameters (keywords of ``hydro.run``)
    --------------------------------------
    riemann : "hllc" (default; Toro 2009 sec. 10.6, the exact solver where its star pressure
        vanishes) or "exact" (Toro ch. 4 on :mod:`meshless.reference.riemann`'s functions)
    psi1, psi2 : pairwise limiter constants (Hopkins 2015 App. B; 0.5, 0.25 as the paper and
        SWIFT; GIZMO's code uses psi2 = 0.375)
    cell_reach : a of the cell-wise limiter (0.25, GIZMO's; SWIFT's limiter is a ~ 1)
    cond_max : N_cond above which E is regularised (100, SWIFT's threshold)
    volume_correction : SWIFT's large-volume-contrast face weights (True)
    face : "weighted" (x_i + H_i/(H_i + H_j) x_ji, SWIFT; default) or "midpoint" (GIZMO)
    entropic_below : eps of the entropic energy split for slow contacts, |S*| < eps min(c)
        (0: Hopkins' Riemann energy flux everywhere, default; GIZMO's switch uses 0.5)
    limiter : False switches both limiters off; reconstruction : "linear" (second order,
        default) or "constant" (first order: face states = particle states)

    The engine's artificial viscosity is not used (the Riemann solver is the dissipation).
    """

    name = "mfm"
    adaptive_h = True
    #: the engine's artificial viscosity (``av``) does not act on this scheme
    uses_viscosity = False
    #: the face states and the Riemann solver assume the ideal gas
    general_eos = False
    default_neighbours = {1: 4.0, 2: 20.0, 3: 32.0}
    defaults = {"riemann": "hllc", "psi1": 0.5, "psi2": 0.25, "cell_reach": 0.25,
                "cond_max": 100.0, "volume_correction": True, "limiter": True,
                "reconstruction": "linear", "face": "weighted", "entropic_below": 0.0}

    def __init__(self, **params):
        super().__init__(**params)
        p = self.params
        if p["riemann"] not in SOLVERS:
            raise ValueError(f"mfm riemann={p['riemann']!r}: choose one of {', '.join(SOLVERS)}")
        for name in ("psi1", "psi2"):
            if not (np.isfinite(p[name]) and p[name] >= 0):
                raise ValueError(f"mfm {name}={p[name]!r} must be a finite number >= 0 "
                                 "(Hopkins 2015 App. B uses psi1 = 0.5, psi2 = 0.25)")
        if not (np.isfinite(p["cell_reach"]) and p["cell_reach"] > 0):
            raise ValueError(f"mfm cell_reach={p['cell_reach']!r} must be > 0 (GIZMO: 0.25)")
        if not (p["cond_max"] > 1):
            raise ValueError(f"mfm cond_max={p['cond_max']!r} must be > 1 (N_cond >= 1 always; "
                             "SWIFT uses 100)")
        if not (p["entropic_below"] >= 0):
            raise ValueError(f"mfm entropic_below={p['entropic_below']!r} must be >= 0 (0: the "
                             "Riemann energy flux everywhere; GIZMO's switch uses 0.5)")
        if p["face"] not in ("weighted", "midpoint"):
            raise ValueError(f"mfm face={p['face']!r}: choose 'weighted' (x_i + H_i/(H_i + H_j) "
                             "x_ji, SWIFT) or 'midpoint' (GIZMO)")
        if p["reconstruction"] not in ("linear", "constant"):
            raise ValueError(f"mfm reconstruction={p['reconstruction']!r}: choose 'linear' "
                             "(second order) or 'constant' (first order)")

    # ----------------------------------------------------------------- evaluation
    def _geometry(self, sim, x):
        st = sim.state
        return geometry(x, st.H, sim.pairs.indptr, sim.pairs.indices, sim.box, sim.kid,
                        self.params["cond_max"])

    def evaluate(self, sim, x, v, u, V, alpha, t):
        """Forces and heating of MFM at (x, v, u) (module docstring; the viscosity is unused)."""
        p = self.params
        st = sim.state
        n, dim = x.shape
        omega = np.empty(n)
        fgh = np.empty(n)
        B = np.empty((n, 3, 3))
        ncond = np.empty(n)
        reg = np.empty(n)
        q = np.empty((n, 2 + dim))
        grad = np.empty((n, 2 + dim, 3))
        c = np.empty(n)
        F = np.zeros((n, dim))
        dU = np.empty(n)
        vsig = np.empty(n)
        stats = np.empty((n, 4), dtype=np.int64)
        lim = bool(p["limiter"])
        big = 1e300
        _mfm_pass(x, np.ascontiguousarray(v), st.m, np.ascontiguousarray(u), st.H,
                  sim.pairs.indptr, sim.pairs.indices, sim.pairs.L, sim.pairs.per, sim.kid,
                  sim.gamma, float(p["cond_max"]), lim, float(p["cell_reach"]),
                  float(p["psi1"]) if lim else big, float(p["psi2"]) if lim else big,
                  bool(p["volume_correction"]), SOLVERS[p["riemann"]],
                  p["reconstruction"] == "constant", p["face"] == "midpoint",
                  float(p["entropic_below"]), omega, fgh, B, ncond, reg, q, grad, c, F, dU,
                  vsig, stats)
        Vol = 1.0 / omega
        tot = stats.sum(axis=0)
        info = {"ncond_max": float(np.max(ncond)), "regularised": float(np.sum(reg > 0)),
                "sph_faces": float(tot[0]) / 2.0, "first_order_faces": float(tot[1]) / 2.0,
                "exact_fallbacks": float(tot[2]) / 2.0, "entropic_faces": float(tot[3]) / 2.0}
        return Evaluation(F=F, dU=dU, rho=q[:, 0].copy(), P=q[:, 1].copy(), c=c, vsig=vsig,
                          h=2.0 * Vol ** (1.0 / dim), V=Vol, Z=np.ones(n), y=omega, info=info)

    def output(self, sim):
        """rho = m / V, V = 1 / sum_j W_ij(H_i) at the current x (Z = 1, y = omega)."""
        st = sim.state
        omega = self._geometry(sim, st.x)[0]
        return {"Z": np.ones(st.n), "y": omega, "rho": st.m * omega, "V": 1.0 / omega}
