"""Particle estimators of values and gradients: SPH, kernel-corrected SPH, partition of unity.

Every estimator is one numba loop over a CSR :class:`meshless.neighbors.PairList` (``dx`` =
x_i - x_j by minimum image, the self pair included) and works in 1, 2 and 3 dimensions. The
kernel is always evaluated with the support radius of the particle the estimate is for,
W_ij = W(|x_i - x_j|, H_i) (a "gather" estimate; build the pair list with
``neighbors.pairs(x, H, box, mode="gather")``). V_j denotes a particle volume, m_j / rho_j for SPH
or 1 / omega_j for the partition of unity.

=============================  ===============================================================
``density``                    rho_i = sum_j m_j W_ij                       (Monaghan 1992 eq. 2.5)
``number_density``             omega_i = sum_j W_ij; ``volumes``: V_i = 1/omega_i
                               (talk eq. 15 at x_i; Hopkins 2015 eq. 7)
``sph_value``                  <f>_i = sum_j V_j f_j W_ij                   (Monaghan 1992 eq. 2.3)
``sph_gradient(form="eq13")``  sum_j V_j f_j grad_i W_ij                    (talk eq. 13)
``sph_gradient("difference")`` sum_j V_j (f_j - f_i) grad_i W_ij           (Monaghan 1992 eq. 2.12)
``sph_gradient("corrected")``  L_i sum_j V_j (f_j - f_i) grad_i W_ij, with
                               L_i = [sum_j V_j grad_i W_ij (x) (x_j - x_i)]^-1
                               (Randles & Libersky 1996; Bonet & Lok 1999 eq. 45)
``shepard_value``              sum_j V_j f_j W_ij / sum_j V_j W_ij          (Bonet & Lok 1999 eq. 30)
``partition_of_unity``         psi_j(x_i) = W_ij / omega_i                  (talk eqs. 14-15)
``pou_value``                  <f>_i = sum_j f_j psi_j(x_i)                  (talk eq. 16)
``lanson_vila_gradient``       sum_j (f_j - f_i) B_i (x_j - x_i) psi_j(x_i),
                               B_i = [sum_j (x_j - x_i)(x) (x_j - x_i) psi_j(x_i)]^-1
                               (Lanson & Vila 2008; Hopkins 2015 eqs. 5-6)
``e0_error``                   E0_i = H_i sum_j V_j grad_i W_ij            (Read, Hayfield &
                               Agertz 2010; see docs/estimators.md)
=============================  ===============================================================

Field arguments ``f`` are (N,) or (N, k) (k fields at once); gradients come back as (N, dim)
or (N, k, dim). A singular or ill-conditioned moment matrix raises ``ValueError`` naming the
particle, its neighbour count and the fix.

Examples
--------
>>> import numpy as np
>>> from meshless import neighbors, particles
>>> from meshless.geometry import Box
>>> box = Box([0, 0], [1, 1], periodic=True)
>>> x = particles.random(400, box, seed=1)
>>> H = neighbors.adaptive_H(x, 30, box=box)
>>> pl = neighbors.pairs(x, H, box=box)
>>> f = 2.0 * x[:, 0] - x[:, 1] + 0.3               # linear, continuous across the periodic seam
>>> g = lanson_vila_gradient(pl, f, partition_of_unity(pl, H))
>>> bool(np.all(np.abs(g[(x[:, 0] > 0.3) & (x[:, 0] < 0.7) & (x[:, 1] > 0.3) & (x[:, 1] < 0.7)]
...                    - [2.0, -1.0]) < 1e-10))
True
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from meshless import kernels as _kernels

__all__ = ["density", "number_density", "volumes", "sph_value", "shepard_value", "sph_gradient",
           "correction_matrix", "partition_of_unity", "pou_value", "lanson_vila_matrix",
           "lanson_vila_gradient", "e0_error", "COND_MAX", "lv_moments", "lv_sum", "lv_apply"]

#: moment matrices with a larger condition number (Frobenius estimate) are rejected
COND_MAX = 1e12


# ------------------------------------------------------------------ argument handling

def _dim(pl):
    return pl.dx.shape[1]


def _kid(kernel, pairs):
    """Kernel id of a name or a ``kernels.get`` object (checked against the pairs' dim)."""
    return _kernels.kernel_id(_kernels.name_of(kernel, _dim(pairs)))


def _per_particle(a, n, name):
    a = np.asarray(a, dtype=float)
    a = np.broadcast_to(a, (n,)) if a.ndim == 0 else a
    if a.shape != (n,):
        raise ValueError(f"{name} has shape {a.shape}, expected ({n},) (one value per particle of the pair list)")
    if not np.all(np.isfinite(a)):
        i = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"{name}[{i}] = {a[i]!r} is not finite")
    return np.ascontiguousarray(a)


def _fields(f, n):
    """f as a C-contiguous (N, k) array and whether it was one field."""
    f = np.asarray(f, dtype=float)
    single = f.ndim == 1
    f2 = f[:, None] if single else f
    if f2.ndim != 2 or f2.shape[0] != n:
        raise ValueError(f"f has shape {f.shape}, expected ({n},) or ({n}, k)")
    if not np.all(np.isfinite(f2)):
        raise ValueError("f contains NaN or inf; pass finite field values")
    return np.ascontiguousarray(f2), single


def _out(g, single):
    return g[:, 0] if single else g


def _H(pl, H):
    h = _per_particle(H, pl.n, "H")
    if np.any(h <= 0):
        i = int(np.flatnonzero(h <= 0)[0])
        raise ValueError(f"H[{i}] = {h[i]!r}: the support radius must be positive")
    return h


def _check_matrices(cond, pl, what, fix):
    bad = ~(cond < COND_MAX)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"particle {i}: the {what} is singular or ill-conditioned (condition ~ {cond[i]:.3g}) "
            f"with {int(pl.counts()[i])} neighbours (self included); {int(bad.sum())} particles "
            f"affected. {fix}")


# ------------------------------------------------------------------ small dense algebra (njit)

@njit(cache=True)
def _invert(A, out):
    """Invert a 1x1, 2x2 or 3x3 matrix by cofactors; return a Frobenius condition estimate."""
    d = A.shape[0]
    if d == 1:
        if A[0, 0] == 0.0:
            return np.inf
        out[0, 0] = 1.0 / A[0, 0]
        return 1.0
    if d == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        if det == 0.0:
            return np.inf
        out[0, 0] = A[1, 1] / det
        out[1, 1] = A[0, 0] / det
        out[0, 1] = -A[0, 1] / det
        out[1, 0] = -A[1, 0] / det
    else:
        c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
        c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
        c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
        det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
        if det == 0.0:
            return np.inf
        out[0, 0] = c00 / det
        out[1, 0] = c01 / det
        out[2, 0] = c02 / det
        out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) / det
        out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) / det
        out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) / det
        out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) / det
        out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) / det
        out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) / det
    na = 0.0
    ni = 0.0
    for a in range(d):
        for b in range(d):
            na += A[a, b] * A[a, b]
            ni += out[a, b] * out[a, b]
    return np.sqrt(na * ni) / d


# ------------------------------------------------------------------ the Lanson-Vila estimator (njit)
# The one copy of Hopkins 2015 eqs. 5-6 in the project: the loops below and the passes of
# meshless.hydro.mfm call these three primitives (a row accumulates E_i and sum_j df_j dx_ji w_j,
# then applies B_i = E_i^-1).  dx_ji = x_j - x_i as three scalars (d0, d1, d2); w the weight of
# j (psi_j(x_i), or W_ij: the factor 1/omega_i cancels in B_i times the sum).

@njit(cache=True)
def lv_moments(E, d0, d1, d2, w):
    """E += w dx dx^T (E is dim x dim; Hopkins 2015 eq. 6, E_i = sum_j dx_ji dx_ji^T psi_j)."""
    dim = E.shape[0]
    E[0, 0] += d0 * d0 * w
    if dim > 1:
        E[0, 1] += d0 * d1 * w
        E[1, 0] += d1 * d0 * w
        E[1, 1] += d1 * d1 * w
    if dim > 2:
        E[0, 2] += d0 * d2 * w
        E[2, 0] += d2 * d0 * w
        E[1, 2] += d1 * d2 * w
        E[2, 1] += d2 * d1 * w
        E[2, 2] += d2 * d2 * w


@njit(cache=True)
def lv_sum(acc, c, df, d0, d1, d2):
    """acc[c] += df dx (the sum of eq. 5, df = (f_j - f_i) times the weight of j)."""
    acc[c, 0] += df * d0
    acc[c, 1] += df * d1
    acc[c, 2] += df * d2


@njit(cache=True)
def lv_apply(B, acc, c, dim, out):
    """out[a] = sum_b B[a, b] acc[c, b] for a < dim (grad f_i = B_i sum_j ...); returns |out|^2."""
    g2 = 0.0
    for a in range(dim):
        s = 0.0
        for b in range(dim):
            s += B[a, b] * acc[c, b]
        out[a] = s
        g2 += s * s
    return g2


# ------------------------------------------------------------------ loops (njit)

@njit(parallel=True, cache=True)
def _kernel_sum(indptr, r, w, H, kid, dim, out):
    """out_i = sum_j w_j W(r_ij, H_i) (w indexed per pair)."""
    n = indptr.size - 1
    for i in prange(n):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += w[p] * _kernels.w_scalar(kid, dim, r[p], H[i])
        out[i] = s


@njit(parallel=True, cache=True)
def _value_sum(indptr, indices, r, V, f, H, kid, dim, shepard, out):
    """out_i = sum_j V_j f_j W_ij (divided by sum_j V_j W_ij if shepard)."""
    n = indptr.size - 1
    k = f.shape[1]
    for i in prange(n):
        norm = 0.0
        for c in range(k):
            out[i, c] = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            wv = V[j] * _kernels.w_scalar(kid, dim, r[p], H[i])
            norm += wv
            for c in range(k):
                out[i, c] += wv * f[j, c]
        if shepard:
            for c in range(k):
                out[i, c] /= norm


@njit(parallel=True, cache=True)
def _sph_grad(indptr, indices, dx, r, V, f, H, kid, dim, difference, out):
    """out_i = sum_j V_j (f_j - [difference] f_i) grad_i W(r_ij, H_i); grad_i W = W' dx / r."""
    n = indptr.size - 1
    k = f.shape[1]
    for i in prange(n):
        for c in range(k):
            for a in range(dim):
                out[i, c, a] = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            if r[p] <= 0.0:
                continue
            j = indices[p]
            g = V[j] * _kernels.dw_scalar(kid, dim, r[p], H[i]) / r[p]
            for c in range(k):
                df = f[j, c] - f[i, c] if difference else f[j, c]
                for a in range(dim):
                    out[i, c, a] += g * df * dx[p, a]


@njit(parallel=True, cache=True)
def _correction(indptr, indices, dx, r, V, H, kid, dim, L, cond):
    """L_i = M_i^-1, M_i^{ab} = sum_j V_j (grad_i W_ij)^a (x_j - x_i)^b (Bonet & Lok 1999 eq. 45)."""
    n = indptr.size - 1
    for i in prange(n):
        M = np.zeros((dim, dim))
        for p in range(indptr[i], indptr[i + 1]):
            if r[p] <= 0.0:
                continue
            g = V[indices[p]] * _kernels.dw_scalar(kid, dim, r[p], H[i]) / r[p]
            for a in range(dim):
                for b in range(dim):
                    # grad^a = g dx^a, (x_j - x_i)^b = -dx^b
                    M[a, b] -= g * dx[p, a] * dx[p, b]
        out = np.zeros((dim, dim))
        cond[i] = _invert(M, out)
        for a in range(dim):
            for b in range(dim):
                L[i, a, b] = out[a, b]


@njit(parallel=True, cache=True)
def _apply(Lmat, g, out):
    """out_i^{c,a} = sum_b L_i^{ab} g_i^{c,b}."""
    n, k, dim = g.shape
    for i in prange(n):
        for c in range(k):
            for a in range(dim):
                s = 0.0
                for b in range(dim):
                    s += Lmat[i, a, b] * g[i, c, b]
                out[i, c, a] = s


@njit(parallel=True, cache=True)
def _pou(indptr, r, H, kid, dim, psi, omega):
    """psi_j(x_i) = W(r_ij, H_i) / omega_i, omega_i = sum_j W(r_ij, H_i) (talk eqs. 14-15)."""
    n = indptr.size - 1
    for i in prange(n):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            w = _kernels.w_scalar(kid, dim, r[p], H[i])
            psi[p] = w
            s += w
        omega[i] = s
        if s > 0.0:
            for p in range(indptr[i], indptr[i + 1]):
                psi[p] /= s


@njit(parallel=True, cache=True)
def _pou_value(indptr, indices, psi, f, out):
    n = indptr.size - 1
    k = f.shape[1]
    for i in prange(n):
        for c in range(k):
            s = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                s += psi[p] * f[indices[p], c]
            out[i, c] = s


@njit(parallel=True, cache=True)
def _lv_matrix(indptr, dx, psi, dim, B, cond):
    """B_i = E_i^-1, E_i^{ab} = sum_j (x_j - x_i)^a (x_j - x_i)^b psi_j(x_i) (Hopkins 2015 eq. 6)."""
    n = indptr.size - 1
    for i in prange(n):
        E = np.zeros((dim, dim))
        for p in range(indptr[i], indptr[i + 1]):
            d1 = -dx[p, 1] if dim > 1 else 0.0
            d2 = -dx[p, 2] if dim > 2 else 0.0
            lv_moments(E, -dx[p, 0], d1, d2, psi[p])          # (x_j - x_i) = -dx
        out = np.zeros((dim, dim))
        cond[i] = _invert(E, out)
        for a in range(dim):
            for b in range(dim):
                B[i, a, b] = out[a, b]


@njit(parallel=True, cache=True)
def _lv_grad(indptr, indices, dx, psi, B, f, out):
    """out_i = sum_j (f_j - f_i) B_i (x_j - x_i) psi_j(x_i) (Hopkins 2015 eq. 5)."""
    n = indptr.size - 1
    k = f.shape[1]
    dim = dx.shape[1]
    for i in prange(n):
        acc = np.zeros((k, 3))
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            d1 = -dx[p, 1] if dim > 1 else 0.0
            d2 = -dx[p, 2] if dim > 2 else 0.0
            for c in range(k):
                lv_sum(acc, c, (f[j, c] - f[i, c]) * psi[p], -dx[p, 0], d1, d2)
        for c in range(k):
            lv_apply(B[i], acc, c, dim, out[i, c])


# ------------------------------------------------------------------ public API

def density(pairs, m, H, kernel: str = "cubic") -> np.ndarray:
    """SPH density rho_i = sum_j m_j W(|x_i - x_j|, H_i), self included (Monaghan 1992 eq. 2.5).

    Parameters
    ----------
    pairs : PairList
        Gather neighbours of every particle (r_ij < H_i), e.g. ``neighbors.pairs(x, H, box)``.
    m : float or (N,) array
        Masses.
    H : float or (N,) array
        Support radii.
    kernel : str
        Kernel name (:mod:`meshless.kernels`).

    Returns
    -------
    (N,) array
    """
    n = pairs.n
    m = _per_particle(m, n, "m")
    out = np.empty(n)
    _kernel_sum(pairs.indptr, pairs.r, np.ascontiguousarray(m[pairs.indices]), _H(pairs, H),
                _kid(kernel, pairs), _dim(pairs), out)
    return out


def number_density(pairs, H, kernel: str = "cubic") -> np.ndarray:
    """Kernel number density omega_i = sum_j W(|x_i - x_j|, H_i) (talk eq. 15 at x = x_i;
    Hopkins 2015 eq. 7). ``1 / omega_i`` is the partition-of-unity particle volume."""
    out = np.empty(pairs.n)
    _kernel_sum(pairs.indptr, pairs.r, np.ones(pairs.npairs), _H(pairs, H),
                _kid(kernel, pairs), _dim(pairs), out)
    return out


def volumes(pairs, H, kernel: str = "cubic") -> np.ndarray:
    """Number-density particle volumes V_i = 1 / omega_i = 1 / sum_j W_ij(H_i)
    (Hopkins 2015 eq. 7; the talk's eq. 15 evaluated at x_i)."""
    return 1.0 / number_density(pairs, H, kernel)


def sph_value(pairs, f, V, H, kernel: str = "cubic") -> np.ndarray:
    """SPH interpolant <f>_i = sum_j V_j f_j W_ij(H_i), V_j = m_j / rho_j (Monaghan 1992 eq. 2.3).

    Returns (N,) for f of shape (N,), (N, k) for (N, k).
    """
    n = pairs.n
    f2, single = _fields(f, n)
    out = np.empty(f2.shape)
    _value_sum(pairs.indptr, pairs.indices, pairs.r, _per_particle(V, n, "V"), f2, _H(pairs, H),
               _kid(kernel, pairs), _dim(pairs), False, out)
    return _out(out, single)


def shepard_value(pairs, f, V, H, kernel: str = "cubic") -> np.ndarray:
    """Zeroth-order corrected (Shepard) interpolant sum_j V_j f_j W_ij / sum_j V_j W_ij
    (Bonet & Lok 1999 eq. 30); exact for constants, the value partner of the corrected gradient."""
    n = pairs.n
    f2, single = _fields(f, n)
    out = np.empty(f2.shape)
    _value_sum(pairs.indptr, pairs.indices, pairs.r, _per_particle(V, n, "V"), f2, _H(pairs, H),
               _kid(kernel, pairs), _dim(pairs), True, out)
    return _out(out, single)


def correction_matrix(pairs, V, H, kernel: str = "cubic") -> np.ndarray:
    """Kernel-gradient correction L_i = [sum_j V_j grad_i W_ij (x) (x_j - x_i)]^-1.

    Randles & Libersky 1996; Bonet & Lok 1999 eq. 45 (their "corrected kernel gradient"
    grad~W = L grad W). With M_i^{ab} = sum_j V_j (grad_i W_ij)^a (x_j - x_i)^b, the difference-form
    gradient of a linear field f = c . x is M_i c, so L_i = M_i^-1 makes it exact.

    Returns
    -------
    (N, dim, dim) array

    Raises
    ------
    ValueError
        When some M_i is singular or ill-conditioned (too few or collinear neighbours).
    """
    n, dim = pairs.n, _dim(pairs)
    L = np.empty((n, dim, dim))
    cond = np.empty(n)
    _correction(pairs.indptr, pairs.indices, pairs.dx, pairs.r, _per_particle(V, n, "V"),
                _H(pairs, H), _kid(kernel, pairs), dim, L, cond)
    _check_matrices(cond, pairs, "kernel-gradient correction matrix sum_j V_j grad W_ij (x) x_ji",
                    "Use a larger H (more neighbours) or the uncorrected form.")
    return L


def sph_gradient(pairs, f, V, H, kernel: str = "cubic", form: str = "eq13") -> np.ndarray:
    """SPH gradient estimates at the particles.

    ``form="eq13"``: <grad f>_i = sum_j V_j f_j grad_i W_ij (the talk's eq. 13; Monaghan 1992
    eq. 2.2), with V_j = m_j / rho_j. Not exact even for a constant: the error is
    f_i E0_i / H_i (see :func:`e0_error`), O(1) or growing as h -> 0 at fixed neighbour number on
    a disordered set.

    ``form="difference"``: sum_j V_j (f_j - f_i) grad_i W_ij (Monaghan 1992 eq. 2.12): exact for
    constants; on disordered sets an O(1) relative error remains for linear fields.

    ``form="corrected"``: L_i applied to the difference form, L_i from
    :func:`correction_matrix` (Randles & Libersky 1996; Bonet & Lok 1999): exact for linear
    fields on any set with a regular moment matrix.

    Parameters
    ----------
    pairs : PairList
    f : (N,) or (N, k) array
    V : float or (N,) array
        Particle volumes m_j / rho_j (or 1 / omega_j).
    H : float or (N,) array
    kernel : str
    form : {"eq13", "difference", "corrected"}

    Returns
    -------
    (N, dim) or (N, k, dim) array
    """
    if form not in ("eq13", "difference", "corrected"):
        raise ValueError(f"form = {form!r}: choose 'eq13', 'difference' or 'corrected'")
    n, dim = pairs.n, _dim(pairs)
    f2, single = _fields(f, n)
    Vv = _per_particle(V, n, "V")
    Hv = _H(pairs, H)
    kid = _kid(kernel, pairs)
    g = np.empty((n, f2.shape[1], dim))
    _sph_grad(pairs.indptr, pairs.indices, pairs.dx, pairs.r, Vv, f2, Hv, kid, dim,
              form != "eq13", g)
    if form == "corrected":
        L = correction_matrix(pairs, Vv, Hv, kernel)
        out = np.empty_like(g)
        _apply(L, g, out)
        g = out
    return _out(g, single)


def partition_of_unity(pairs, H, kernel: str = "cubic", return_omega: bool = False):
    """Partition-of-unity functions psi_j(x_i) = W(x_i - x_j, H_i) / omega(x_i) at the particles.

    Talk eqs. 14-15 (Hopkins 2015 eq. 5), with h(x) = H_i at x = x_i; sum_j psi_j(x_i) = 1
    (eq. 17) to round-off.

    Returns
    -------
    psi : (npairs,) array
        Aligned with the pair list: ``psi[p]`` belongs to row i, column ``pairs.indices[p]``.
    omega : (N,) array, only if ``return_omega``
        omega(x_i) = sum_j W_ij(H_i); V_i = 1 / omega_i.
    """
    psi = np.empty(pairs.npairs)
    omega = np.empty(pairs.n)
    _pou(pairs.indptr, pairs.r, _H(pairs, H), _kid(kernel, pairs), _dim(pairs), psi, omega)
    if np.any(omega <= 0):
        i = int(np.flatnonzero(omega <= 0)[0])
        raise ValueError(f"particle {i}: omega = sum_j W_ij = 0 (no neighbour inside H); use a larger H")
    return (psi, omega) if return_omega else psi


def pou_value(pairs, f, psi) -> np.ndarray:
    """Partition-of-unity estimate <f>(x_i) = sum_j f_j psi_j(x_i) (talk eq. 16)."""
    n = pairs.n
    f2, single = _fields(f, n)
    psi = np.ascontiguousarray(psi, dtype=float)
    if psi.shape != (pairs.npairs,):
        raise ValueError(f"psi has shape {psi.shape}, expected ({pairs.npairs},): one value per pair")
    out = np.empty(f2.shape)
    _pou_value(pairs.indptr, pairs.indices, psi, f2, out)
    return _out(out, single)


def lanson_vila_matrix(pairs, psi) -> np.ndarray:
    """B_i = E_i^-1, E_i = sum_j (x_j - x_i) (x) (x_j - x_i) psi_j(x_i) (Hopkins 2015 eq. 6;
    Lanson & Vila 2008). Returns (N, dim, dim); raises ValueError when some E_i is singular."""
    n, dim = pairs.n, _dim(pairs)
    psi = np.ascontiguousarray(psi, dtype=float)
    if psi.shape != (pairs.npairs,):
        raise ValueError(f"psi has shape {psi.shape}, expected ({pairs.npairs},): one value per pair")
    B = np.empty((n, dim, dim))
    cond = np.empty(n)
    _lv_matrix(pairs.indptr, pairs.dx, psi, dim, B, cond)
    _check_matrices(cond, pairs, "Lanson-Vila matrix E_i = sum_j x_ji (x) x_ji psi_j",
                    "Use a larger H (more neighbours); GIZMO falls back to the SPH gradient there.")
    return B


def lanson_vila_gradient(pairs, f, psi, B=None) -> np.ndarray:
    """Least-squares (matrix) gradient of Lanson & Vila 2008 / Hopkins 2015 eqs. 5-6.

    grad f_i = sum_j (f_j - f_i) psit_j(x_i),  psit_j(x_i) = B_i (x_j - x_i) psi_j(x_i),
    B_i = E_i^-1, E_i = sum_j (x_j - x_i) (x) (x_j - x_i) psi_j(x_i): the kernel-weighted
    least-squares fit of a linear function through f_i, hence exact for linear fields on any
    set with a regular E_i.

    Parameters
    ----------
    pairs : PairList
    f : (N,) or (N, k) array
    psi : (npairs,) array from :func:`partition_of_unity`
    B : (N, dim, dim) array, optional
        Precomputed :func:`lanson_vila_matrix`.

    Returns
    -------
    (N, dim) or (N, k, dim) array
    """
    n, dim = pairs.n, _dim(pairs)
    f2, single = _fields(f, n)
    if B is None:
        B = lanson_vila_matrix(pairs, psi)
    psi = np.ascontiguousarray(psi, dtype=float)
    out = np.empty((n, f2.shape[1], dim))
    _lv_grad(pairs.indptr, pairs.indices, pairs.dx, psi, np.ascontiguousarray(B), f2, out)
    return _out(out, single)


def e0_error(pairs, V, H, kernel: str = "cubic") -> np.ndarray:
    """Zeroth-order error vector E0_i = H_i sum_j V_j grad_i W_ij(H_i).

    Read, Hayfield & Agertz 2010 (MNRAS 405, 1513): the discrete version of the integral of
    grad W, which vanishes in the continuum and on symmetric lattices; it is the error of the
    eq.-13 gradient of a constant field times H, and (for uniform pressure and density) the SPH
    force is proportional to it. Its size, ``numpy.linalg.norm(E0, axis=1)``, is a
    dimensionless noise measure of a particle set. The paper's weighting is discussed in
    docs/estimators.md.

    Returns
    -------
    (N, dim) array
    """
    n = pairs.n
    Hv = _H(pairs, H)
    g = sph_gradient(pairs, np.ones(n), V, Hv, kernel, form="eq13")
    return g * Hv[:, None]
