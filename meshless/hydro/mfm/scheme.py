r"""Meshless finite mass (MFM; Hopkins 2015, MNRAS 450, 53; Lanson & Vila 2008, SIAM J. Numer.
Anal. 46, 1912 and 1935): a Godunov scheme on the partition-of-unity volumes of the particles.

A flavour of the shared engine (SWIFT keeps MFM as a hydro flavour beside SPH the same way):
the engine solves H from the neighbour number (``adaptive_h``), owns the pair list and the time
step; this module supplies one evaluation = three numba passes over the engine's symmetric
Verlet list (every row computed in parallel, no writes to other rows), and the scheme's
``step`` hook advances the conserved variables (:mod:`meshless.hydro.mfm.integrate`: momentum
and total energy kicked by the face fluxes, a cold-flow entropy floor).

1. Geometry (per particle, j with r_ij < H_i, self included; Hopkins 2015 eqs. 5-7):

       omega_i = sum_j W_ij(H_i),   V_i = 1 / omega_i,   rho_i = m_i / V_i,
       E_i = sum_j dx_ji dx_ji^T W_ij(H_i),   B_i = E_i^-1,   dx_ji = x_j - x_i,
       N_cond,i = sqrt(|E_i|_F^2 |E_i^-1|_F^2) / d.

   When N_cond > ``cond_max`` E is regularised, E + lambda (tr E / d) I with lambda = 1e-3,
   2e-3, ... until N_cond < cond_max (the GIZMO remedy; docs/methods/mfm.md).
2. Gradients (Lanson & Vila 2008; Hopkins 2015 eq. 6) of rho, P, v:
   grad f_i = B_i sum_j (f_j - f_i) dx_ji W_ij(H_i) -- exact for linear fields where E is
   not regularised; :func:`meshless.estimators.lv_sum` / ``lv_apply``, the project's one copy --
   then the cell-wise limiter (Hopkins 2015 App. B; GIZMO's ``local_slopelimiter``):
   grad f_i <- alpha grad f_i, alpha = min(1, min(d_lo + s d_hi, d_hi) / (a h_lim |grad f_i|)),
   d_lo <= d_hi the distances of f_i to f_max and f_min over i and its face neighbours,
   s = ``overshoot`` (GIZMO's pure-hydro tolerance 0.1), h_lim = H_i (``cell_length``
   "support", GIZMO's pure hydro) or max(H_i, max_j r_ij) ("reach"), a = ``cell_reach``; rho and
   P also stay positive over the longest face distance (GIZMO's ``pos_preserve``).
3. Faces (pairs with r_ij < max(H_i, H_j)):

       A_ij = X_i B_i dx_ji W_ij(H_i) + X_j B_j dx_ji W_ij(H_j),  X = V   (Hopkins 2015 sect. 2.3)

   (X_i = X_j = (V_i H_j + V_j H_i)/(H_i + H_j) when |V_i - V_j|/min(V) > 1.5 d, SWIFT's
   large-volume-contrast weights; the SPH-like face |A| = -(X_i V_i W'_ij(H_i) + X_j V_j
   W'_ij(H_j)) along dx_ji when A . dx_ji <= 0, GIZMO's upwind guard). Face at
   x_ij = x_i + H_i/(H_i + H_j) dx_ji moving with v_ij = v_i + H_i/(H_i + H_j) (v_j - v_i)
   (SWIFT); rho, P and the normal velocity v . n (``limit_velocity="normal"``; "components":
   each component, as GIZMO and SWIFT) reconstructed there from both sides and limited pairwise
   (Hopkins 2015 App. B: within psi1 |dq| of the pair's range and, with psi2 set, within
   psi2 |dq| of the linear interpolant); the 1D Riemann problem along n = A/|A| in the face
   frame gives the star pressure P* and contact speed S* (:mod:`meshless.hydro.mfm.riemann`);
   the MFM fluxes out of i
   (Hopkins 2015 sec. 2.5; no mass flux) are

       F_p,ij = P* A_ij,      F_E,ij = P* (S* + v_ij . n) |A_ij|,

   m_i dv_i/dt = -sum_j F_p,ij,   m_i du_i/dt = -sum_j (F_E,ij - v_i . F_p,ij).

   The pass also returns dE_i = -sum_j F_E,ij (the total-energy rate the conserved kicks use)
   and e_i = max_j |v_j - v_i|^2 / 2 (the cold-flow switch). A particle in entropy mode
   (:mod:`~meshless.hydro.mfm.integrate`) enters with P_i = A_i rho_i^gamma from its entropy.

Each pair is computed in its canonical order (a, b) = (min(i, j), max(i, j)) in both rows, so
F_ji = -F_ij bitwise: momentum is conserved to round-off, masses never change, and
sum_i (m_i v_i . dv_i/dt + m_i du_i/dt) = -sum_ij F_E,ij = 0 exactly; the conserved-variable
kicks then keep total energy to round-off at any step (the engine's (v, u) leapfrog,
``integrator="leapfrog"``, to O(dt^2)). Every choice with its source: docs/methods/mfm.md.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from meshless import kernels as _kernels
from meshless.estimators import _invert, lv_apply, lv_moments, lv_sum
from meshless.hydro.mfm.riemann import SOLVERS, barotropic, exact_star, pinf, solve_star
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
        lv_moments(E, d0, d1, d2, w)
    omega[i] = nw * s
    # H/(d omega) d omega/dH = -(sum (d w + q w')) / (d sum w)
    fgh[i] = 1.0 / (1.0 - sh / (dim * s))
    tr = 0.0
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
def _gradient_row(i, x, H, q, B, indptr, indices, L, per, kid, limit, lim, grad):
    """Pass 2 for particle i: grad q_i = B_i sum_j (q_j - q_i) dx_ji W_ij(H_i) (Hopkins 2015
    eq. 6), then the cell-wise limiter (Hopkins 2015 App. B, as GIZMO's ``local_slopelimiter``):
    each field's gradient is scaled by min(1, f / (a h_lim |grad q_i|)) with
    f = min(d_min + s d_max, d_max), d_min/d_max the smaller/larger of q_max - q_i and
    q_i - q_min over i and every j with r_ij < max(H_i, H_j), ``lim`` = (a, s, length):
    h_lim = H_i (length 0, GIZMO's pure hydro) or max(H_i, max_j r_ij) (length 1); for rho and P
    (fields 0, 1) also positivity over the longest face distance (GIZMO's ``pos_preserve``).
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
                lv_sum(acc, c, (q[j, c] - q[i, c]) * w, d0, d1, d2)
    reach = lim[0]
    stol = lim[1]
    dmax = Hi if Hi > rmax else rmax
    hlim = dmax if lim[2] > 0.0 else Hi
    for c in range(k):
        g2 = lv_apply(B[i], acc, c, dim, grad[i, c])
        for a in range(dim, 3):
            grad[i, c, a] = 0.0
        if limit and g2 > 0.0:
            g = np.sqrt(g2)
            up = qmax[c] - q[i, c]
            dn = q[i, c] - qmin[c]
            lo = up if up < dn else dn
            hi = dn if up < dn else up
            room = lo + stol * hi
            if room > hi:
                room = hi
            alpha = room / (reach * hlim * g)
            if c < 2 and q[i, c] > 0.0:
                # positivity over the longest face distance (GIZMO's pos_preserve: its
                # 0.5 (q_i + min_j (q_j - q_i)) is half the neighbour minimum)
                fmin = 0.5 * qmin[c]
                t = q[i, c] - room
                if t < fmin:
                    fmin = t
                if fmin < 1e-300 * q[i, c]:
                    fmin = 1e-300 * q[i, c]
                if fmin < 0.0:
                    fmin = 0.0
                a2 = (q[i, c] - fmin) / (dmax * g)
                if a2 < alpha:
                    alpha = a2
            if alpha < 1.0:
                for a in range(dim):
                    grad[i, c, a] *= alpha


# ------------------------------------------------------------------------------- pass 3
@njit(cache=True, inline="always")
def _pair_limit(qi, qj, qrec, frac, psi1, psi2, positive):
    """Pairwise limiter of Hopkins 2015 App. B (as SWIFT writes it): the face value of q
    reconstructed from i (``qrec``) is kept within [min - psi1 |dq|, max + psi1 |dq|] and, when
    psi2 >= 0, within psi2 |dq| of the linear interpolant qbar = qi + frac (qj - qi) on the side
    of qj (psi2 < 0: no interpolant bound, docs/methods/mfm.md). ``positive``: the lower bound
    is shrunk geometrically instead of crossing zero."""
    dq = abs(qi - qj)
    d1 = psi1 * dq
    if qi < qj:
        lo = qi - d1
        if positive and lo <= 0.0 < qi:
            lo = qi / (1.0 + d1 / qi)
        t = qj + d1
        if psi2 >= 0.0:
            t = qi + frac * (qj - qi) + psi2 * dq
        if qrec < t:
            t = qrec
        return lo if t < lo else t
    hi = qi + d1
    t = qj - d1
    if positive and t <= 0.0 < qj:
        t = qj / (1.0 + d1 / qj)
    if psi2 >= 0.0:
        t = qi + frac * (qj - qi) - psi2 * dq
    if qrec > t:
        t = qrec
    return hi if t > hi else t


@njit(cache=True)
def _face_row(i, x, v, H, omega, fgh, B, q, grad, c, indptr, indices, L, per, kid, gamma, pinf,
              psi1, psi2, vol_corr, solver, first_order, midpoint, eps_entropic, normal_v, F, dU,
              dE, vsig, ekin, stats):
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
    de = 0.0
    ek = 0.0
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
        vfn = vf0 * n0 + vf1 * n1 + vf2 * n2
        ok = False
        if not first_order:
            ok = True
            kk = 3 if normal_v else k
            for cc in range(kk):
                if normal_v and cc == 2:
                    # the normal velocity is the field of the Riemann problem: reconstruct
                    # and limit v . n itself (rotation invariant; docs/methods/mfm.md)
                    qa = v[a, 0] * n0
                    qb = v[b, 0] * n0
                    ga = (grad[a, 2, 0] * d0 + grad[a, 2, 1] * d1 + grad[a, 2, 2] * d2) * n0
                    gb = (grad[b, 2, 0] * d0 + grad[b, 2, 1] * d1 + grad[b, 2, 2] * d2) * n0
                    if dim > 1:
                        qa += v[a, 1] * n1
                        qb += v[b, 1] * n1
                        ga += (grad[a, 3, 0] * d0 + grad[a, 3, 1] * d1 + grad[a, 3, 2] * d2) * n1
                        gb += (grad[b, 3, 0] * d0 + grad[b, 3, 1] * d1 + grad[b, 3, 2] * d2) * n1
                    if dim > 2:
                        qa += v[a, 2] * n2
                        qb += v[b, 2] * n2
                        ga += (grad[a, 4, 0] * d0 + grad[a, 4, 1] * d1 + grad[a, 4, 2] * d2) * n2
                        gb += (grad[b, 4, 0] * d0 + grad[b, 4, 1] * d1 + grad[b, 4, 2] * d2) * n2
                else:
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
                if normal_v:
                    wl = q[a, 2] * n0
                    wr = q[b, 2] * n0
                    if dim > 1:
                        wl += q[a, 3] * n1
                        wr += q[b, 3] * n1
                    if dim > 2:
                        wl += q[a, 4] * n2
                        wr += q[b, 4] * n2
                    ql[2] = wl
                    qr[2] = wr
            if normal_v:
                ul = ql[2] - vfn
                ur = qr[2] - vfn
            else:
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
            ps = pinf                         # the physical P* = 0
            ss = 0.0
        # q holds the shifted pressure P + p_inf (an ideal gas for the Riemann problem); the
        # fluxes take the physical P* (docs/methods/mfm.md, "stiffened gas")
        ps = ps - pinf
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
            de -= fe
        else:
            f[0] += fp0
            f[1] += fp1
            f[2] += fp2
            du += work
            de += fe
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
        # kinetic energy of the relative motion (the cold-flow switch; GIZMO's MaxKineticEnergyNgb)
        e2 = (v[a, 0] - v[b, 0]) ** 2
        if dim > 1:
            e2 += (v[a, 1] - v[b, 1]) ** 2
        if dim > 2:
            e2 += (v[a, 2] - v[b, 2]) ** 2
        if e2 > ek:
            ek = e2
    for a_ in range(dim):
        F[i, a_] = f[a_]
    dU[i] = du
    dE[i] = de
    ekin[i] = 0.5 * ek
    vsig[i] = vmax
    stats[i, 0] = n_sph
    stats[i, 1] = n_first
    stats[i, 2] = n_exact
    stats[i, 3] = n_ent


@njit(parallel=True, cache=True)
def _mfm_pass(x, v, m, u, ent, A, H, indptr, indices, L, per, kid, gamma, pinf, cond_max, limit,
              lim,
              psi1, psi2, vol_corr, solver, first_order, midpoint, eps_entropic, normal_v,
              omega, fgh, B, ncond, reg, q, grad, c, F, dU, dE, vsig, ekin, stats):
    """The three passes of one MFM evaluation (module docstring), each parallel over rows."""
    n, dim = x.shape
    for i in prange(n):
        _geometry_row(i, x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg)
        rho = m[i] * omega[i]
        q[i, 0] = rho
        # the shifted pressure P + p_inf of the stiffened gas (p_inf = 0: the ideal gas)
        if ent[i]:
            P = A[i] * rho ** gamma            # entropy mode: P + p_inf = A rho^gamma
        else:
            P = (gamma - 1.0) * rho * u[i] - (gamma - 1.0) * pinf
        q[i, 1] = P
        for a in range(dim):
            q[i, 2 + a] = v[i, a]
        c[i] = np.sqrt(gamma * P / rho)
    for i in prange(n):
        if first_order:
            for k in range(q.shape[1]):
                for a in range(3):
                    grad[i, k, a] = 0.0
        else:
            _gradient_row(i, x, H, q, B, indptr, indices, L, per, kid, limit, lim, grad)
    for i in prange(n):
        _face_row(i, x, v, H, omega, fgh, B, q, grad, c, indptr, indices, L, per, kid, gamma, pinf,
                  psi1, psi2, vol_corr, solver, first_order, midpoint, eps_entropic, normal_v,
                  F, dU, dE, vsig, ekin, stats)


@njit(cache=True)
def _geometry_serial(x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg):
    for i in range(x.shape[0]):
        _geometry_row(i, x, H, indptr, indices, L, per, kid, cond_max, omega, fgh, B, ncond, reg)


@njit(cache=True)
def _gradients_serial(x, H, q, B, indptr, indices, L, per, kid, limit, lim, grad):
    for i in range(x.shape[0]):
        _gradient_row(i, x, H, q, B, indptr, indices, L, per, kid, limit, lim, grad)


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
    _gradients_serial(x, H, f2, B, pl.indptr, pl.indices, L, per, kid, bool(limit),
                      np.array([float(reach), 0.0, 1.0]), g)
    g = g[:, :, :dim]
    return g[:, 0] if single else g


# ------------------------------------------------------------------------------ scheme
@register
class MFM(Scheme):
    """Meshless finite mass (Hopkins 2015), a flavour with its own face loop (module docstring).

    Default neighbours (cubic spline): 1D 4, 2D 16, 3D 32 (docs/methods/mfm.md, measured).

    Parameters (keywords of ``hydro.run``)
    --------------------------------------
    riemann : "hllc" (default; Toro 2009 sec. 10.6, the exact solver where its star pressure
        vanishes) or "exact" (Toro ch. 4 on :mod:`meshless.reference.riemann`'s functions)
    psi1, psi2 : pairwise limiter constants (Hopkins 2015 App. B; psi1 = 0.5; psi2 = None: no
        interpolant bound, default (measured, docs/methods/mfm.md sect. 2a); the paper and
        SWIFT use psi2 = 0.25, GIZMO 0.375)
    cell_reach : a of the cell-wise limiter (0.25, GIZMO's; SWIFT's limiter is a ~ 1)
    overshoot : s, the cell-wise limiter's overshoot tolerance (0.1, GIZMO's pure hydro; 0: none)
    cell_length : "support" (h_lim = H_i, GIZMO's pure hydro; default) or "reach"
        (max(H_i, max_j r_ij), GIZMO with self-gravity)
    limit_velocity : "normal" (reconstruct and limit v . n, the Riemann problem's velocity;
        default) or "components" (each component, GIZMO and SWIFT)
    integrator : "conserved" (momentum and total energy kicked by the fluxes, energy to
        round-off; default) or "leapfrog" (the engine's KDK on v and u, energy to O(dt^2))
    cold_switch : eta of the cold-flow entropy floor (1e-2; 0: only where u would be <= 0),
        :mod:`meshless.hydro.mfm.integrate`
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
    claims = frozenset({"momentum", "mass", "energy", "energy_identity", "uniform", "galilean", "soundwave_1d", "soundwave_2d", "contact", "restart", "errors"})
    adaptive_h = True
    #: the engine's artificial viscosity (``av``) does not act on this scheme
    uses_viscosity = False
    #: the face states and the Riemann solver take an ideal gas in the (shifted) pressure
    #: (``pinf``): the ideal and the stiffened gas, and the Tait equation as an isentrope of it
    general_eos = ("IdealGas", "StiffenedGas", "Tait")
    default_neighbours = {1: 4.0, 2: 16.0, 3: 32.0}
    defaults = {"riemann": "hllc", "psi1": 0.5, "psi2": None, "cell_reach": 0.25,
                "cond_max": 100.0, "volume_correction": True, "limiter": True,
                "reconstruction": "linear", "face": "weighted", "entropic_below": 0.0,
                "overshoot": 0.1, "cell_length": "support", "limit_velocity": "normal",
                "integrator": "conserved", "cold_switch": 1e-2}

    def __init__(self, **params):
        super().__init__(**params)
        p = self.params
        if p["riemann"] not in SOLVERS:
            raise ValueError(f"mfm riemann={p['riemann']!r}: choose one of {', '.join(SOLVERS)}")
        for name in ("psi1", "psi2"):
            if name == "psi2" and p[name] is None:
                continue
            if not (isinstance(p[name], (int, float)) and np.isfinite(p[name]) and p[name] >= 0):
                raise ValueError(f"mfm {name}={p[name]!r} must be a finite number >= 0 "
                                 "(Hopkins 2015 App. B uses psi1 = 0.5, psi2 = 0.25; psi2=None: "
                                 "no interpolant bound)")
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
        if not (np.isfinite(p["overshoot"]) and p["overshoot"] >= 0):
            raise ValueError(f"mfm overshoot={p['overshoot']!r} must be a finite number >= 0 "
                             "(GIZMO's pure-hydro tolerance: 0.1; 0: none)")
        if p["cell_length"] not in ("support", "reach"):
            raise ValueError(f"mfm cell_length={p['cell_length']!r}: choose 'support' (h_lim = "
                             "H_i, GIZMO's pure hydro) or 'reach' (max(H_i, max_j r_ij))")
        if p["limit_velocity"] not in ("normal", "components"):
            raise ValueError(f"mfm limit_velocity={p['limit_velocity']!r}: choose 'normal' (v . n, "
                             "the Riemann problem's velocity) or 'components'")
        if p["integrator"] not in ("conserved", "leapfrog"):
            raise ValueError(f"mfm integrator={p['integrator']!r}: choose 'conserved' (momentum "
                             "and total energy, round-off) or 'leapfrog' (the engine's, on v, u)")
        if not (np.isfinite(p["cold_switch"]) and p["cold_switch"] >= 0):
            raise ValueError(f"mfm cold_switch={p['cold_switch']!r} must be a finite number >= 0 "
                             "(1e-2 default; 0: the entropy floor only where u_E <= 0)")

    def step(self, sim, dt):
        """The conserved-variable KDK of :mod:`meshless.hydro.mfm.integrate` (``integrator=
        "conserved"``, default), or None: the engine's leapfrog on (v, u) (``"leapfrog"``)."""
        if self.params["integrator"] == "leapfrog":
            return None
        from meshless.hydro.mfm import integrate as _int
        return _int.step(self, sim, dt)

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
        dE = np.empty(n)
        vsig = np.empty(n)
        stats = np.empty((n, 4), dtype=np.int64)
        lim = bool(p["limiter"])
        big = 1e300
        ent, Aent = getattr(self, "_entropy_mode", None) or (None, None)
        self._entropy_mode = None
        bar = barotropic(sim.eos)
        if bar is not None:
            # Tait: P + p_inf = A rho^gamma at every particle, A fixed (the entropy mode)
            ent = np.ones(n, dtype=np.bool_)
            Aent = np.full(n, bar)
        elif ent is None:
            ent = np.zeros(n, dtype=np.bool_)
            Aent = np.zeros(n)
        ekin = np.empty(n)
        _mfm_pass(x, np.ascontiguousarray(v), st.m, np.ascontiguousarray(u), ent, Aent, st.H,
                  sim.pairs.indptr, sim.pairs.indices, sim.pairs.L, sim.pairs.per, sim.kid,
                  sim.gamma, pinf(sim.eos), float(p["cond_max"]), lim,
                  np.array([float(p["cell_reach"]), float(p["overshoot"]),
                            1.0 if p["cell_length"] == "reach" else 0.0]),
                  float(p["psi1"]) if lim else big,
                  (-1.0 if p["psi2"] is None else float(p["psi2"])) if lim else big,
                  bool(p["volume_correction"]), SOLVERS[p["riemann"]],
                  p["reconstruction"] == "constant", p["face"] == "midpoint",
                  float(p["entropic_below"]), p["limit_velocity"] == "normal", omega, fgh, B, ncond, reg, q, grad, c, F, dU,
                  dE, vsig, ekin, stats)
        # the rates the conserved-variable kicks need (kept in the state: restarts continue
        # bitwise): hydro acceleration, total-energy rate de/dt, relative kinetic energy
        ex = st.extra
        ex["mfm_ah"] = F / st.m[:, None]
        ex["mfm_de"] = dE / st.m
        ex["mfm_ekin"] = ekin
        Vol = 1.0 / omega
        tot = stats.sum(axis=0)
        info = {"ncond_max": float(np.max(ncond)), "regularised": float(np.sum(reg > 0)),
                "sph_faces": float(tot[0]) / 2.0, "first_order_faces": float(tot[1]) / 2.0,
                "exact_fallbacks": float(tot[2]) / 2.0, "entropic_faces": float(tot[3]) / 2.0}
        return Evaluation(F=F, dU=dU, rho=q[:, 0].copy(), P=q[:, 1] - pinf(sim.eos), c=c, vsig=vsig,
                          h=2.0 * Vol ** (1.0 / dim), V=Vol, Z=np.ones(n), y=omega, info=info)

    def output(self, sim):
        """rho = m / V, V = 1 / sum_j W_ij(H_i) at the current x (Z = 1, y = omega)."""
        st = sim.state
        omega = self._geometry(sim, st.x)[0]
        return {"Z": np.ones(st.n), "y": omega, "rho": st.m * omega, "V": 1.0 / omega}
