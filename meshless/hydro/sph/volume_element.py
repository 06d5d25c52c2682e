r"""The single density / force / energy kernel of the (Z, y) SPH family, numba over CSR pairs.

Every scheme is a choice of the weight Z_i; the engine forms (Saitoh & Makino 2013, ApJ 768, 44,
sec. 2; Hopkins 2013, MNRAS 428, 2840, sec. 2)

    y_i = sum_j Z_j W(r_ij, H_i),      V_i = Z_i / y_i,      p_i = (gamma - 1) m_i u_i / V_i,

and the equations of motion and energy, with the grad-h factors f_ij (derived in docs/hydro.md)

    m_i dv_i/dt = - sum_j [ p_i Z_i Z_j f_ij / y_i^2  grad W_ij(H_i)
                          + p_j Z_i Z_j f_ji / y_j^2  grad W_ij(H_j) ]
                  - sum_j m_i m_j Pi_ij gradbar W_ij                         (AV)
    m_i du_i/dt =   sum_j p_i Z_i Z_j f_ij / y_i^2  v_ij . grad W_ij(H_i)
                  + 1/2 sum_j m_i m_j Pi_ij v_ij . gradbar W_ij                (AV heating)
                  + sum_j m_i m_j (alpha_u/2) v^u_sig (u_i - u_j)/rho_ij r^_ij . gradbar W_ij  (AC)

    f_ij = 1 - (Zt_j / Z_j) g_i,
    g_i  = [H_i/(d yt_i) dy_i/dH_i] / [1 + H_i/(d yt_i) dyt_i/dH_i],

where yt_i = sum_j Zt_j W(r_ij, H_i) is the sum that fixes H_i through
V_d H_i^d yt_i = N_ngb Zt_i (Zt = 1: number density, the definition of
:func:`meshless.neighbors.adaptive_H`; Zt = m: Springel & Hernquist 2002 sec. 2, their h-constraint).
Pair (i, j) enters row i and row j with bitwise opposite forces (same operand order), so
momentum is conserved to round-off, and sum_i [v_i . m_i a_i + m_i du_i/dt] = 0 identically.

Conventions: dx = x_i - x_j by minimum image; grad W_ij(H) = dW/dr(r, H) dx / r; the pair list
is symmetric (row i holds every j with r_ij < max(Hs_i, Hs_j), Hs >= H a search radius) and
every loop skips pairs outside the current supports, so results do not depend on the skin.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numba
from numba import njit, prange

from meshless.kernels import SIGMA, shape  # numba kernel shapes w(q), w'(q)
from meshless.hydro.pairkernels import (_MIR, _NO_MIR, _NO_TR, _NONE, _box_arrays,  # noqa: F401
                                        _powd, _sep, _vdiff, pair_scratch)

__all__ = ["density_sums", "grad_h", "forces", "implicit_volume", "ImplicitVolume"]


@njit(parallel=True, cache=True)
def _density(x, v, H, Z, Zt, m, indptr, indices, L, per, kid, mode, y, dy, yt, dyt, div, curl, ym,
             dwp):
    """mode 0: y only; 1: y, dy/dH, yt, dyt/dH and the mass density ym; 2: also div v, |curl v|;
    -1: y only, from the kernel values a mode-0 pass stored in ``dwp`` at the same x and H;
    3, 4: modes 1, 2 with w and w' read from such a pass (``dwp`` of two entries per pair:
    mode 0 stores w' at ``npairs + p`` when there is room) instead of evaluated: the same
    numbers, so the same sums bitwise (ydisph's last relaxation pass,
    :func:`meshless.hydro.sph.flavour.density_stage`).

    ``dwp`` (one entry per pair, or empty): with mode >= 1, w'(r_ij / H_i) of every pair of
    row i with r_ij < H_i, 0 for the others, for the force pass at the same x and H
    (:func:`_force`); with mode 0, w(r_ij / H_i) (0 outside), for later mode -1 passes (ydisph's
    relaxation: each pass after the first is y_i = sum_j Z_j w_ij, no kernel evaluation). A
    mode -1 pass adds the same products in the same order as mode 0, and + Z_j 0 = +0 for a
    pair outside the support (Z_j finite and positive: the relaxation stops at a non-finite
    iterate before the next pass), so its y is bitwise that of a mode 0 pass. It has no branch:
    measured on a 2D Verlet list of 1e5 particles at 40 neighbours (26% of the pairs outside),
    5 ms a pass on two threads (8.5 on one) against 12 (23) with a test for the zero weights,
    and against 80 (180) for the mode 0 pass that evaluates the kernel. Compacting the rows
    to the inside pairs gave no measurable gain (7.5-8.4 ms against 7.8-8.1 in one run):
    the pass is bound by the gathers of Z_j, not by the pair count.
    """
    keep = dwp.shape[0] > 0
    n, dim = x.shape
    npairs = indices.shape[0]
    two = dwp.shape[0] >= 2 * npairs         # room for w' beside w (mode 0 stores both)
    stored = mode > 2
    if stored:
        mode -= 2
    sig = SIGMA[kid, dim - 1]
    if mode < 0:
        for i in prange(n):
            sy = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                sy += Z[indices[p]] * dwp[p]
            y[i] = sig / _powd(H[i], dim) * sy
        return
    iL = 1.0 / L
    for i in prange(n):
        Hi = H[i]
        Hi2 = Hi * Hi
        ih = 1.0 / Hi
        nw = sig / _powd(Hi, dim)
        ndw = nw * ih
        sy = 0.0
        sdy = 0.0
        st = 0.0
        sdt = 0.0
        sm = 0.0
        sd = 0.0
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            d0, d1, d2 = _sep(x, i, j, L, iL, per, dim)
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            if r2 >= Hi2:
                if keep:
                    dwp[p] = 0.0
                continue
            r = np.sqrt(r2)
            q = r * ih
            if stored:
                w = dwp[p]
                dw = dwp[npairs + p]
            else:
                w, dw = shape(kid, dim, q)
            if keep:
                if mode == 0:
                    dwp[p] = w
                    if two:
                        dwp[npairs + p] = dw
                else:
                    # the force pass's own test is r < H_i (not r^2 < H_i^2): the same value
                    dwp[p] = dw if r < Hi else 0.0
            sy += Z[j] * w
            if mode > 0:
                wh = dim * w + q * dw           # dW/dH = -ndw * wh
                sdy += Z[j] * wh
                st += Zt[j] * w
                sdt += Zt[j] * wh
                sm += m[j] * w
                if mode > 1 and r > 0.0:
                    s = Z[j] * dw / r
                    v0, v1, v2 = _vdiff(v, i, j, dim)
                    sd -= s * (v0 * d0 + v1 * d1 + v2 * d2)
                    c0 -= s * (v1 * d2 - v2 * d1)
                    c1 -= s * (v2 * d0 - v0 * d2)
                    c2 -= s * (v0 * d1 - v1 * d0)
        y[i] = nw * sy
        if mode > 0:
            dy[i] = -ndw * sdy
            yt[i] = nw * st
            dyt[i] = -ndw * sdt
            ym[i] = nw * sm
            if mode > 1:
                div[i] = ndw * sd / y[i]
                curl[i] = ndw * np.sqrt(c0 * c0 + c1 * c1 + c2 * c2) / y[i]


@njit(parallel=True, cache=True)
def _force(x, v, m, u, H, Z, Zt, g, A, rho, c, alpha, indptr, indices, L, per, kid,
           beta, alpha_u, P, F, dU, dVol, vsig, dyt, y, alpha_y, dY, dwp, tr, mir):
    """The pair loop of :func:`forces`.  With ``tr`` (the transpose map of the pair list,
    :meth:`meshless.hydro.pairlist.VerletList.build`) and ``dwp`` from the density pass at
    the same x and H, w'(r/H_i) and w'(r/H_j) are read (entries p and tr[p]) instead of
    evaluated: the same numbers, a third less work.

    With ``mir`` ((pairs, 10), single-threaded calls only: rows in order) each pair is
    evaluated once: row i, for j > i, also writes the terms row j adds for the pair (each
    computed with row j's operands in row j's order, so bitwise what row j would compute:
    coef, the v_sig and the viscous heating are symmetric in i, j) at row j's entry tr[p],
    and row j adds them there in its own sequence.  Nearly half the work again."""
    n, dim = x.shape
    reuse = tr.shape[0] > 0
    half = mir.shape[0] > 0          # callers pass it only single-threaded: rows in order
    iL = 1.0 / L
    sig = SIGMA[kid, dim - 1]
    ndw = np.empty(n)
    iH = np.empty(n)
    AZ = np.empty(n)
    for i in prange(n):
        iH[i] = 1.0 / H[i]
        ndw[i] = sig / _powd(H[i], dim) * iH[i]
        AZ[i] = A[i] * Z[i]
    for i in prange(n):
        Hi = H[i]
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        su = 0.0
        sv = 0.0
        sn = 0.0
        sy = 0.0
        vmax = 2.0 * c[i]
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j == i:
                continue
            if half and j < i:
                # row j (done before this row) evaluated the pair: add its terms in order
                if mir[p, 7] == 0.0:
                    continue
                d0, d1, d2 = _sep(x, i, j, L, iL, per, dim)
                coef = mir[p, 0]
                su += mir[p, 1]
                sv -= mir[p, 4]
                sn += mir[p, 5]
                vs = mir[p, 6]
                if vs > vmax:
                    vmax = vs
                if mir[p, 9] > 0.0:
                    su += mir[p, 2]
                if alpha_u > 0.0:
                    su += mir[p, 3]
                if alpha_y > 0.0:
                    sy += mir[p, 8]
                f0 -= coef * d0
                f1 -= coef * d1
                f2 -= coef * d2
                continue
            d0, d1, d2 = _sep(x, i, j, L, iL, per, dim)
            r2 = d0 * d0 + d1 * d1 + d2 * d2
            Hj = H[j]
            hm = Hi if Hi > Hj else Hj
            if r2 >= hm * hm or r2 == 0.0:
                if half:
                    mir[tr[p], 7] = 0.0
                continue
            r = np.sqrt(r2)
            ir = 1.0 / r
            dwi = 0.0
            dwj = 0.0
            if reuse:
                dwi = dwp[p]
                dwj = dwp[tr[p]]
            else:
                if r < Hi:
                    _, dwi = shape(kid, dim, r * iH[i])
                if r < Hj:
                    _, dwj = shape(kid, dim, r * iH[j])
            si = ndw[i] * dwi * ir          # grad W_ij(H_i) = si dx
            sj = ndw[j] * dwj * ir
            # pressure part: coefficients of grad W_ij(H_i) and grad W_ij(H_j)
            zi = Z[j] - Zt[j] * g[i]
            fi = AZ[i] * zi
            fj = AZ[j] * (Z[i] - Zt[i] * g[j])
            coef = fi * si + fj * sj
            v0, v1, v2 = _vdiff(v, i, j, dim)
            vd = v0 * d0 + v1 * d1 + v2 * d2
            su += fi * si * vd
            sv -= zi * si * vd
            sn += Zt[j] * si * vd
            w = vd * ir
            vs = c[i] + c[j]
            if w < 0.0:
                vs -= beta * w
            if vs > vmax:
                vmax = vs
            sbar = 0.5 * (si + sj)
            if w < 0.0 or alpha_u > 0.0:
                irb = 2.0 / (rho[i] + rho[j])
                if w < 0.0:
                    Pi = -0.5 * (0.5 * (alpha[i] + alpha[j])) * vs * w * irb
                    mm = m[i] * m[j] * Pi
                    coef += mm * sbar
                    hv = 0.5 * mm * sbar * vd           # viscous heating, symmetric in i, j
                    su += hv
                    if half:
                        mir[tr[p], 2] = hv
                if alpha_u > 0.0:
                    vsu = np.sqrt(abs(P[i] - P[j]) * irb)
                    su += 0.5 * alpha_u * m[i] * m[j] * vsu * (u[i] - u[j]) * irb * sbar * r
                    if half:        # row j's term, in row j's operand order
                        mir[tr[p], 3] = (0.5 * alpha_u * m[j] * m[i] * vsu * (u[j] - u[i]) * irb
                                         * sbar * r)
            if alpha_y > 0.0:
                # v^y_sig = cbar |y_i - y_j| / ybar: the flux is quadratic in the jump, so it
                # vanishes like h^2 where y is smooth and acts O(1) at a discontinuity
                sbar = 0.5 * (si + sj)
                dyr = 2.0 * (y[i] - y[j]) / (y[i] + y[j])
                sy += 0.25 * alpha_y * (c[i] + c[j]) * abs(dyr) * Z[j] * dyr * sbar * r
                if half:
                    dyj = 2.0 * (y[j] - y[i]) / (y[j] + y[i])
                    mir[tr[p], 8] = (0.25 * alpha_y * (c[j] + c[i]) * abs(dyj) * Z[i] * dyj * sbar
                                     * r)
            if half:
                # row j's terms of this pair, with row j's operands in row j's order
                q = tr[p]
                zj = Z[i] - Zt[i] * g[j]
                mir[q, 0] = coef
                mir[q, 1] = fj * sj * vd
                mir[q, 4] = zj * sj * vd
                mir[q, 5] = Zt[i] * sj * vd
                mir[q, 6] = vs
                mir[q, 7] = 1.0
                mir[q, 9] = 1.0 if w < 0.0 else 0.0
            f0 -= coef * d0
            f1 -= coef * d1
            f2 -= coef * d2
        F[i, 0] = f0
        if dim > 1:
            F[i, 1] = f1
        if dim > 2:
            F[i, 2] = f2
        dU[i] = su
        dVol[i] = sv
        dyt[i] = sn
        if alpha_y > 0.0:
            dY[i] = sy
        vsig[i] = vmax


def density_sums(x, v, H, Z, Zt, pairs, box, kid, want_div=True, m=None):
    """Kernel sums of one density pass (Saitoh & Makino 2013 eq. 8 form, y_i = sum_j Z_j W_ij).

    Parameters
    ----------
    x, v : (N, dim) positions and velocities
    H : (N,) support radii
    Z, Zt : (N,) weights of y and of the H-defining sum yt
    pairs : object with ``indptr``, ``indices`` (symmetric list, self pair included)
    box : Box or None
    kid : kernel id (:func:`meshless.kernels.kernel_id`)
    want_div : True: also div v and |curl v| (Z-weighted SPH estimates); False: without them;
        "y": only y (the relaxation passes of ydisph)
    m : (N,) masses, optional: then ``ym`` = sum_j m_j W(r_ij, H_i), the SPH mass density
        (the density of the artificial viscosity, :mod:`meshless.hydro.viscosity`), in the same
        pass (not in mode "y")

    Returns
    -------
    dict with y, dy (dy/dH), yt, dyt, div, curl (None without ``want_div``), ym, and dw (the
    kernel derivatives per pair for :func:`forces`, when ``pairs`` has a transpose map ``tr``)
    """
    n, dim = x.shape
    L, per = _box_arrays(box, dim)
    out = {k: np.empty(n) for k in ("y", "dy", "yt", "dyt", "div", "curl", "ym")}
    mode = {False: 1, True: 2, "y": 0}[want_div]
    mm = Zt if m is None else m
    tr = getattr(pairs, "tr", None)
    out["dw"] = np.empty(pairs.indices.shape[0]) if mode > 0 and tr is not None else _NONE
    _density(x, v, H, Z, Zt, mm, pairs.indptr, pairs.indices, L, per, kid, mode,
             out["y"], out["dy"], out["yt"], out["dyt"], out["div"], out["curl"], out["ym"],
             out["dw"])
    if out["dw"] is _NONE:
        out["dw"] = None
    if m is None:
        out["ym"] = None
    if mode < 2:
        out["div"] = out["curl"] = None
    return out


def grad_h(H, dim, dy, yt, dyt):
    """g_i = [H_i/(d yt_i) dy_i/dH] / [1 + H_i/(d yt_i) dyt_i/dH] (docs/hydro.md, eq. G).

    With it f_ij = 1 - (Zt_j / Z_j) g_i; for Z = Zt = m this is Springel & Hernquist 2002
    (their f_i): f_ij = f_i = [1 + H_i/(d rho_i) drho_i/dH]^-1.
    """
    k = H / (dim * yt)
    return k * dy / (1.0 + k * dyt)


def forces(x, v, m, u, H, Z, Zt, g, y, P, rho, c, alpha, pairs, box, kid, beta=2.0, alpha_u=0.0,
           alpha_y=0.0, dY=None, dw=None):
    """Pressure + viscosity (+ conductivity) forces and heating of the (Z, y) family.

    Implements the equations in the module docstring: Hopkins 2013 sec. 2 in the (Z, y)
    notation of Saitoh & Makino 2013 sec. 2 / talk eqs. (6)-(7) with grad-h; Monaghan 1997
    signal-velocity viscosity Pi_ij = -(alpha_ij/2) v_sig w_ij / rho_ij for w_ij = v_ij.r^_ij < 0,
    v_sig = c_i + c_j - beta w_ij; Price 2008 conductivity with v^u_sig = sqrt(|p_i-p_j|/rho_ij);
    the pseudo-density diffusion of ``spsph`` (docs/methods/spsph.md, eq. D),

        D_i = sum_j (alpha_y / 2) v_sig,ij Z_j (y_i - y_j) / ybar_ij  r^_ij . gradbar W_ij,

    ybar_ij = (y_i + y_j)/2, returned as ``dY`` (zero when alpha_y = 0). ``rho`` is the density
    of the viscosity and conductivity terms (the SPH mass density by default, see
    :class:`meshless.hydro.viscosity.Viscosity`), not the scheme's m/V.

    Returns
    -------
    F : (N, dim) force m_i dv_i/dt
    dU : (N,) heating m_i du_i/dt
    dV : (N,) kinematic volume rate dV_i/dt = -(Z_i/y_i^2) sum_j Z_j f_ij v_ij.grad W_ij(H_i)
    vsig : (N,) max_j v_sig,ij over the neighbours (>= 2 c_i)
    dyt : (N,) d yt_i/dt at fixed H_i = sum_j Zt_j v_ij . grad W_ij(H_i) (predicts the next H)

    With ``alpha_y`` > 0 the pseudo-density diffusion D_i is written into the (N,) array ``dY``.
    ``dw``: the ``dw`` of :func:`density_sums` at the same x, H and pair list (the kernel
    derivatives are then read, not evaluated; the results are the same).
    """
    n, dim = x.shape
    L, per = _box_arrays(box, dim)
    A = P / (y * y)
    F = np.zeros((n, dim))
    dU = np.empty(n)
    sv = np.empty(n)
    vsig = np.empty(n)
    dyt = np.empty(n)
    if alpha_y > 0.0:
        if dY is None or dY.shape != (n,):
            raise ValueError("forces: alpha_y > 0 needs an output array dY of shape (N,)")
    else:
        dY = np.empty(0)
    tr = getattr(pairs, "tr", None)
    if dw is None or tr is None:
        dw, tr = _NONE, _NO_TR
    elif dw.shape != (pairs.indices.shape[0],):
        raise ValueError(f"forces: dw has shape {dw.shape}, not one entry per pair "
                         f"({pairs.indices.shape[0]}); pass the dw of density_sums on this list")
    mir = pair_scratch(tr.shape[0]) if tr.shape[0] and numba.get_num_threads() == 1 else _NO_MIR
    _force(x, v, m, u, H, Z, Zt, g, A, rho, c, alpha, pairs.indptr, pairs.indices, L, per, kid,
           float(beta), float(alpha_u), P, F, dU, sv, vsig, dyt, y, float(alpha_y), dY, dw, tr,
           mir)
    dV = sv * Z / (y * y)
    return F, dU, dV, vsig, dyt


# ------------------------------------------------------------------ implicit volume element
@dataclass
class ImplicitVolume:
    """Solution of sum_j V_j W(r_ij, H_i) = 1 (talk eq. 9/12) and its conditioning.

    Attributes
    ----------
    V : (N,) solution (may be negative or wild when K is ill-conditioned)
    residual : max_i |(K V)_i - 1|
    cond : condition number of K (2-norm for method "dense", 1-norm estimate otherwise)
    method : "dense" or "onenormest"
    sigma_min, sigma_max : extreme singular values (dense only, else NaN)
    negative : number of V_i <= 0
    """

    V: np.ndarray
    residual: float
    cond: float
    method: str
    sigma_min: float
    sigma_max: float
    negative: int


def implicit_volume(x, H, box=None, kernel="cubic", method="auto", dense_max=2500):
    """Solve K V = 1, K_ij = W(r_ij, H_i), with scipy.sparse and measure cond(K).

    This is the talk's "better volume element" (eqs. 9 and 12): on a lattice K is diagonal in
    plane waves with eigenvalues the aliased Fourier transform of W, so a kernel whose transform
    has zeros (the B-splines; Dehnen & Aly 2012 sec. 2) makes K (nearly) singular.

    Parameters
    ----------
    x : (N, dim) positions
    H : float or (N,) support radii
    box : Box, optional
    kernel : kernel name
    method : "auto" (dense SVD for N <= dense_max, else 1-norm estimate), "dense", "onenormest"

    Returns
    -------
    ImplicitVolume
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from meshless import kernels, neighbors

    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n, dim = x.shape
    H = np.broadcast_to(np.asarray(H, dtype=float), (n,)).copy()
    pl = neighbors.pairs(x, H, box=box, mode="gather")
    kern = kernels.get(kernels.name_of(kernel, dim), dim)
    vals = kern.w(pl.r, H[pl.rows()])
    K = sp.csr_matrix((vals, pl.indices, pl.indptr), shape=(n, n))
    if method == "auto":
        method = "dense" if n <= dense_max else "onenormest"
    if method not in ("dense", "onenormest"):
        raise ValueError(f"method={method!r}: choose 'auto', 'dense' or 'onenormest'")
    one = np.ones(n)
    lu = spla.splu(K.tocsc())
    V = lu.solve(one)
    res = float(np.max(np.abs(K @ V - one)))
    if method == "dense":
        s = np.linalg.svd(K.toarray(), compute_uv=False)
        smax, smin = float(s[0]), float(s[-1])
        cond = smax / smin if smin > 0 else np.inf
    else:
        smax = smin = np.nan
        inv = spla.LinearOperator((n, n), matvec=lu.solve, rmatvec=lambda b: lu.solve(b, trans="T"),
                                  dtype=float)
        cond = float(spla.onenormest(K) * spla.onenormest(inv))
    return ImplicitVolume(V=V, residual=res, cond=cond, method=method, sigma_min=smin,
                          sigma_max=smax, negative=int(np.sum(V <= 0)))
