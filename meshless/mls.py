"""Moving-least-squares (MLS) shape functions of polynomial order 0..3 in 1, 2 and 3 dimensions.

The MLS approximation (Lancaster & Salkauskas 1981; Nayroles, Touzot & Villon 1992; Belytschko,
Lu & Gu 1994) of nodal values u_I is u^h(x) = sum_I phi_I(x) u_I with

    phi_I(x) = p^T(x) A^{-1}(x) B_I(x),   A(x) = sum_J w_J(x) p(x_J) p^T(x_J),   B_I = w_I(x) p(x_I)

(Dolbow & Belytschko 1998, sec. 2, eqs. for Phi = p^T A^{-1} B and A; the weight of node I is
w_I(x) = W(|x - x_I|, H_I), a kernel of :mod:`meshless.kernels` with the node's support radius).

Here p is the complete monomial basis of total degree <= ``order`` written in the *shifted and
scaled* variable s = (y - xbar) / h, centred at the evaluation point (xbar = x) and scaled by the
largest support radius seen there (h = max_I H_I, so |s| < 1). The shape functions do not depend
on xbar or h (the polynomial space is invariant under translation and scaling), so

    phi_I(x) = w_I e_1^T A^{-1} p(s_I),   s_I = (x_I - x) / h,   A = sum_J w_J p(s_J) p(s_J)^T,

and the derivatives follow by differentiating with xbar, h frozen and then setting xbar = x
(docs/mls.md derives this and shows that differentiating the moving basis gives the same):

    gamma = A^{-1} e_1,
    gamma_,a  = A^{-1} (e_(a)/h - A_,a gamma),
    gamma_,ab = A^{-1} (c_ab e_(ab)/h^2 - A_,a gamma_,b - A_,b gamma_,a - A_,ab gamma),
    phi_I      = w_I gamma . p_I,
    phi_I,a    = w_I gamma_,a . p_I + w_I,a gamma . p_I,
    phi_I,ab   = w_I gamma_,ab . p_I + w_I,a gamma_,b . p_I + w_I,b gamma_,a . p_I + w_I,ab gamma . p_I,

with A_,a = sum_J w_J,a p_J p_J^T, e_(a) the basis vector of the monomial s_a, e_(ab) that of s_a s_b
and c_ab = 2 if a = b else 1 (this is Dolbow & Belytschko's phi_,i = p_,i^T A^-1 B + p^T (A^-1)_,i B
+ p^T A^-1 B_,i with (A^-1)_,i = -A^-1 A_,i A^-1, organised as in Belytschko, Krongauz, Fleming,
Organ & Liu 1996, J. Comput. Appl. Math. 74, 111, who solve A gamma = p instead of forming A^-1 B).

The hot loop is one numba kernel for every dimension and order (the monomial tables are built
here in Python and passed in): per point it accumulates the weighted moments of the monomials of
degree <= 2 order (every entry of A, A_,a, A_,ab is one of them), equilibrates A to unit diagonal,
factorises it by Cholesky, inverts it, and checks its 1-norm condition number against
``cond_max``.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import get_num_threads, njit, prange

from meshless import kernels as _kernels
from meshless import neighbors as _neighbors
from meshless.geometry import Box, as_positions

_STATUS_OK, _STATUS_FEW, _STATUS_SINGULAR, _STATUS_ILL = 0, 1, 2, 3


def basis_size(order: int, dim: int) -> int:
    """Number of monomials of total degree <= ``order`` in ``dim`` variables, C(order + dim, dim).

    Examples
    --------
    >>> [basis_size(k, 2) for k in range(4)]
    [1, 3, 6, 10]
    >>> basis_size(3, 3)
    20
    """
    _check_order_dim(order, dim)
    return math.comb(order + dim, dim)


def exponents(order: int, dim: int) -> np.ndarray:
    """Exponent table of the monomial basis, shape (m, dim), graded by total degree.

    Row k holds the exponents of p_k(s) = prod_a s_a^e_ka; row 0 is the constant, rows 1..dim the
    linear monomials s_0..s_{dim-1} (for order >= 1), then the quadratics, ...

    Examples
    --------
    >>> exponents(2, 2).tolist()
    [[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2]]
    """
    _check_order_dim(order, dim)
    return _exponent_table(order, dim)


def _exponent_table(degree, dim):
    rows = []
    for deg in range(degree + 1):
        for e in itertools.product(range(deg, -1, -1), repeat=dim):
            if sum(e) == deg:
                rows.append(e)
    return np.array(rows, dtype=np.int64).reshape(-1, dim)


def _check_order_dim(order, dim):
    if not isinstance(order, (int, np.integer)) or isinstance(order, bool) or not 0 <= order <= 3:
        raise ValueError(f"MLS order must be an integer 0..3, got {order!r}")
    if dim not in (1, 2, 3):
        raise ValueError(f"dimension must be 1, 2 or 3, got {dim!r}")


@dataclass
class ShapeFunctions:
    """MLS shape functions evaluated at a set of points.

    Attributes
    ----------
    phi : scipy.sparse.csr_matrix, (n_points, n_nodes)
        phi[p, I] = phi_I(x_p); row p is non-zero only for nodes whose support covers x_p.
    dphi : tuple of csr_matrix
        dphi[a][p, I] = d phi_I / d x_a at x_p, one matrix per axis (empty if derivatives=0).
    ddphi : dict or None
        {(a, b): csr_matrix} with a <= b, the second derivatives (derivatives=2 only).
    pairs : PairList
        The point-node pairs (``neighbors.cross_pairs``, each row sorted by node index): entry k of
        ``pairs.indices``, ``pairs.dx``, ``pairs.r`` is entry k of every matrix's ``data``. The
        matrices share this (read-only) index structure; ``.copy()`` one before changing its
        sparsity in place.
    order, kernel : the basis order and weight kernel name.
    cond : (n_points,) float
        1-norm condition number of the equilibrated moment matrix at each point.
    dilation : (n_points,) float
        The factor by which every node support was dilated at each point (1 everywhere unless
        ``grow=True`` found a point the given ``H`` cannot serve).
    """

    phi: sp.csr_matrix
    dphi: tuple
    ddphi: dict | None
    pairs: _neighbors.PairList
    order: int
    kernel: str
    cond: np.ndarray
    dilation: np.ndarray | None = None

    @property
    def n_points(self) -> int:
        return self.phi.shape[0]

    @property
    def n_nodes(self) -> int:
        return self.phi.shape[1]

    @property
    def dim(self) -> int:
        return self.pairs.dx.shape[1]


@njit(cache=True)
def _monomials(dx, j, ih, parent, axis, n, s, pv):
    """The first n monomials of s = -dx[j] / h (node relative to point): p_k = p_parent[k] s_axis[k]."""
    for a in range(dx.shape[1]):
        s[a] = -dx[j, a] * ih
    pv[0] = 1.0
    for k in range(1, n):
        pv[k] = pv[parent[k]] * s[axis[k]]


@njit(cache=True)
def _symv_sub(mom, row, prod, x, out):
    """out -= S x with S[k, l] = mom[row, prod[k, l]] (a moment matrix from its moment vector)."""
    m = out.size
    for k in range(m):
        v = 0.0
        for l in range(m):
            v += mom[row, prod[k, l]] * x[l]
        out[k] -= v


@njit(cache=True)
def _matvec(M, x, out):
    m = M.shape[0]
    for k in range(m):
        s = 0.0
        for l in range(m):
            s += M[k, l] * x[l]
        out[k] = s


@njit(cache=True)
def _sort_row(indices, dx, r, j0, j1, keys, sdx, sr):
    """Sort one CSR row by node index in place, moving dx and r along.

    Insertion sort of packed keys (index * 2^k + position) in a small scratch array, then one
    gather of dx and r; rows that are already sorted cost one comparison per entry.
    """
    n = j1 - j0
    ok = True
    for k in range(1, n):
        if indices[j0 + k] < indices[j0 + k - 1]:
            ok = False
            break
    if ok:
        return
    shift = 1
    while (1 << shift) < n:
        shift += 1
    mask = (1 << shift) - 1
    for k in range(n):
        key = (indices[j0 + k] << shift) | k
        i = k - 1
        while i >= 0 and keys[i] > key:
            keys[i + 1] = keys[i]
            i -= 1
        keys[i + 1] = key
    dim = dx.shape[1]
    for k in range(n):
        q = j0 + (keys[k] & mask)
        sr[k] = r[q]
        for a in range(dim):
            sdx[k, a] = dx[q, a]
    for k in range(n):
        indices[j0 + k] = keys[k] >> shift
        r[j0 + k] = sr[k]
        for a in range(dim):
            dx[j0 + k, a] = sdx[k, a]


@njit(parallel=True, cache=True)
def _mls_kernel(indptr, indices, dx, r, H, kid, sigma, m, parent, axis, prod, d1idx, d2idx, d2coef,
                hab_a, hab_b, nder, cond_max, nchunks, phi, dphi, ddphi, idx_out, cond, status):
    """Shape functions (and derivatives) of every point, over the CSR point-node pair list.

    Each row is first sorted by node index (canonical CSR). Pass 1 stores w_I, grad w_I and
    hess w_I in the output slots and accumulates the weighted moments sum_J w_J s_J^e (and with
    the weight derivatives) for every monomial of degree <= 2 order: every entry of A, A_,a, A_,ab
    is one of them, A[k, l] = mom[prod[k, l]]. The equilibrated A is Cholesky-factorised and
    inverted, gamma and its derivatives are formed, and pass 2 overwrites the slots with phi,
    dphi, ddphi.
    """
    npts = indptr.size - 1
    dim = dx.shape[1]
    m2 = parent.size
    nd2 = hab_a.size
    nc = 1
    if nder >= 1:
        nc += dim
    if nder == 2:
        nc += nd2
    for c in prange(nchunks):
        p_lo = c * npts // nchunks
        p_hi = (c + 1) * npts // nchunks
        nmax = 1
        for p in range(p_lo, p_hi):
            if indptr[p + 1] - indptr[p] > nmax:
                nmax = indptr[p + 1] - indptr[p]
        keys = np.empty(nmax, dtype=np.int64)
        sdx = np.empty((nmax, dim))
        sr = np.empty(nmax)
        Prow = np.empty((nmax, m))
        mom = np.empty((nc, m2))
        wv = np.empty(nc)
        P2 = np.empty(m2)
        s = np.empty(dim)
        M = np.empty((m, m))
        Li = np.empty((m, m))
        Ainv = np.empty((m, m))
        dvec = np.empty(m)
        gam = np.empty(m)
        dgam = np.empty((dim, m))
        ddgam = np.empty((nd2, m))
        rhs = np.empty(m)
        ca = np.empty(dim)
        for p in range(p_lo, p_hi):
            j0 = indptr[p]
            j1 = indptr[p + 1]
            _sort_row(indices, dx, r, j0, j1, keys, sdx, sr)
            h = 0.0
            for j in range(j0, j1):
                idx_out[j] = indices[j]
                if H[indices[j]] > h:
                    h = H[indices[j]]
            if j1 - j0 < m:
                status[p] = 1
                cond[p] = np.inf
                continue
            ih = 1.0 / h
            mom[:, :] = 0.0
            # ---- pass 1: weights and moments
            for j in range(j0, j1):
                iH = 1.0 / H[indices[j]]
                rj = r[j]
                q = rj * iH
                nrm = sigma
                for a in range(dim):
                    nrm *= iH
                w0, w1 = _kernels.shape(kid, dim, q)
                wv[0] = nrm * w0
                phi[j] = wv[0]
                if nder >= 1:
                    # gw = W'(r) / r, the factor of the weight gradient W' dx / r
                    if nder == 2 and q < 1e-3:
                        # w'(q)/q = (1/q) int_0^q w'' by Simpson's rule (exact for these
                        # piecewise polynomials up to O(q^4)): avoids the cancellation in w'/q
                        wq = (_kernels.shape_d2(kid, dim, 0.0) + 4.0 * _kernels.shape_d2(kid, dim, 0.5 * q)
                              + _kernels.shape_d2(kid, dim, q)) / 6.0
                        gw = nrm * iH * iH * wq
                    elif rj > 0.0:
                        gw = nrm * iH * w1 / rj
                    else:
                        gw = 0.0
                    for a in range(dim):
                        v = gw * dx[j, a]
                        wv[1 + a] = v
                        dphi[a, j] = v
                    if nder == 2:
                        wpp = nrm * iH * iH * _kernels.shape_d2(kid, dim, q)
                        f = (wpp - gw) / (rj * rj) if rj > 0.0 else 0.0
                        for u in range(nd2):
                            a = hab_a[u]
                            b = hab_b[u]
                            v = f * dx[j, a] * dx[j, b]
                            if a == b:
                                v += gw
                            wv[1 + dim + u] = v
                            ddphi[u, j] = v
                _monomials(dx, j, ih, parent, axis, m2, s, P2)
                for k in range(m):
                    Prow[j - j0, k] = P2[k]
                for cc in range(nc):
                    wc = wv[cc]
                    for t in range(m2):
                        mom[cc, t] += wc * P2[t]
            # ---- equilibrate, factorise, invert, estimate the condition number
            bad = False
            for k in range(m):
                dk = mom[0, prod[k, k]]
                if not dk > 0.0:
                    bad = True
                    break
                dvec[k] = 1.0 / np.sqrt(dk)
            if bad:
                status[p] = 2
                cond[p] = np.inf
                continue
            anorm = 0.0
            for l in range(m):
                sc = 0.0
                for k in range(m):
                    v = mom[0, prod[k, l]] * dvec[k] * dvec[l]
                    M[k, l] = v
                    sc += abs(v)
                if sc > anorm:
                    anorm = sc
            # Cholesky M = L L^T in the lower triangle of M
            for k in range(m):
                sc = M[k, k]
                for l in range(k):
                    sc -= M[k, l] * M[k, l]
                if not sc > 0.0:
                    bad = True
                    break
                sc = np.sqrt(sc)
                M[k, k] = sc
                for i in range(k + 1, m):
                    v = M[i, k]
                    for l in range(k):
                        v -= M[i, l] * M[k, l]
                    M[i, k] = v / sc
            if bad:
                status[p] = 2
                cond[p] = np.inf
                continue
            # Li = L^{-1} (lower triangular), then M^{-1} = Li^T Li
            for k in range(m):
                for i in range(m):
                    Li[i, k] = 0.0
                Li[k, k] = 1.0 / M[k, k]
                for i in range(k + 1, m):
                    v = 0.0
                    for l in range(k, i):
                        v -= M[i, l] * Li[l, k]
                    Li[i, k] = v / M[i, i]
            ainorm = 0.0
            for l in range(m):
                sc = 0.0
                for k in range(m):
                    v = 0.0
                    for i in range(max(k, l), m):
                        v += Li[i, k] * Li[i, l]
                    Ainv[k, l] = v
                    sc += abs(v)
                if sc > ainorm:
                    ainorm = sc
            cnum = anorm * ainorm
            cond[p] = cnum
            if not cnum <= cond_max:
                status[p] = 3
                continue
            status[p] = 0
            # undo the equilibration: A^{-1} = D Mtilde^{-1} D
            for k in range(m):
                for l in range(m):
                    Ainv[k, l] *= dvec[k] * dvec[l]
            for k in range(m):
                gam[k] = Ainv[k, 0]
            if nder >= 1:
                for a in range(dim):
                    rhs[:] = 0.0
                    if d1idx[a] >= 0:
                        rhs[d1idx[a]] = ih
                    _symv_sub(mom, 1 + a, prod, gam, rhs)
                    _matvec(Ainv, rhs, dgam[a])
            if nder == 2:
                for u in range(nd2):
                    a = hab_a[u]
                    b = hab_b[u]
                    rhs[:] = 0.0
                    if d2idx[u] >= 0:
                        rhs[d2idx[u]] = d2coef[u] * ih * ih
                    _symv_sub(mom, 1 + a, prod, dgam[b], rhs)
                    _symv_sub(mom, 1 + b, prod, dgam[a], rhs)
                    _symv_sub(mom, 1 + dim + u, prod, gam, rhs)
                    _matvec(Ainv, rhs, ddgam[u])
            # ---- pass 2: shape functions from gamma and the stored weights
            for j in range(j0, j1):
                pj = Prow[j - j0]
                bj = 0.0
                for k in range(m):
                    bj += gam[k] * pj[k]
                w = phi[j]
                phi[j] = w * bj
                if nder >= 1:
                    for a in range(dim):
                        sc = 0.0
                        for k in range(m):
                            sc += dgam[a, k] * pj[k]
                        ca[a] = sc
                        wv[1 + a] = dphi[a, j]
                        dphi[a, j] = w * sc + wv[1 + a] * bj
                if nder == 2:
                    for u in range(nd2):
                        a = hab_a[u]
                        b = hab_b[u]
                        sc = 0.0
                        for k in range(m):
                            sc += ddgam[u, k] * pj[k]
                        ddphi[u, j] = w * sc + wv[1 + a] * ca[b] + wv[1 + b] * ca[a] + ddphi[u, j] * bj


def _tables(order, dim):
    """Index tables for the kernel: monomials of degree <= 2 order (the moments) built by
    parent/axis recursion, the product table prod[k, l] (index of p_k p_l among the moments), and
    the positions of the linear and quadratic monomials (d1idx, d2idx, d2coef)."""
    m = basis_size(order, dim)
    exps2 = _exponent_table(2 * order, dim)
    m2 = exps2.shape[0]
    index = {tuple(e): k for k, e in enumerate(exps2.tolist())}
    parent = np.zeros(m2, dtype=np.int64)
    axis = np.zeros(m2, dtype=np.int64)
    for k in range(1, m2):
        e = exps2[k].copy()
        a = int(np.flatnonzero(e)[0])
        e[a] -= 1
        parent[k] = index[tuple(e)]
        axis[k] = a
    prod = np.array([[index[tuple(exps2[k] + exps2[l])] for l in range(m)] for k in range(m)],
                    dtype=np.int64).reshape(m, m)
    eye = np.eye(dim, dtype=np.int64)
    d1idx = np.array([index[tuple(eye[a])] if order >= 1 else -1 for a in range(dim)],
                     dtype=np.int64)
    hab = [(a, b) for a in range(dim) for b in range(a, dim)]
    d2idx = np.array([index[tuple(eye[a] + eye[b])] if order >= 2 else -1 for a, b in hab],
                     dtype=np.int64)
    d2coef = np.array([2.0 if a == b else 1.0 for a, b in hab])
    hab_a = np.array([a for a, _ in hab], dtype=np.int64)
    hab_b = np.array([b for _, b in hab], dtype=np.int64)
    return m, parent, axis, prod, d1idx, d2idx, d2coef, hab_a, hab_b, hab


def _node_H(H, n_nodes):
    Ha = np.asarray(H, dtype=float)
    if Ha.ndim > 1 or (Ha.ndim == 1 and Ha.size != n_nodes):
        raise ValueError(f"H must be a scalar or have one support radius per node ({n_nodes},), "
                         f"got shape {Ha.shape}")
    Hn = np.ascontiguousarray(np.broadcast_to(Ha, (n_nodes,)), dtype=float)
    ok = np.isfinite(Hn) & (Hn > 0)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"H[{i}] = {Hn[i]!r}: the support radius of every node must be positive and "
                         "finite")
    return Hn


def _rank(P, tol=1e-8):
    """Numerical rank of P with columns scaled to unit norm (relative singular-value cut)."""
    if P.shape[0] == 0:
        return 0
    nrm = np.linalg.norm(P, axis=0)
    P = P / np.where(nrm > 0, nrm, 1.0)
    sv = np.linalg.svd(P, compute_uv=False)
    return int(np.count_nonzero(sv > tol * sv[0])) if sv.size and sv[0] > 0 else 0


def _geometry_words(s, dim):
    """'a single point' / 'one line' / 'one plane' for centred coordinates s (k, dim), else None."""
    if s.shape[0] == 0:
        return None
    r = _rank(s - s.mean(axis=0)) if s.shape[0] > 1 else 0
    if r >= dim:
        return None
    return ["a single point", "one line", "one plane"][r]


def _degenerate_nodes(x, nodes, Hn, box, order, dim, m, d):
    """The diagnosis and fix for a failing point whose covering nodes coincide or are degenerate
    (rank-deficient for the basis), or None when neither holds.

    Error path of :func:`shape_functions` only (issue 11): a larger H cannot help when the whole
    node set is degenerate (all on a point, line or plane, or too few distinct nodes); when only
    the nodes covering this point are, it helps only by reaching nodes off that set.
    """
    exps = _exponent_table(order, dim)
    h = float(Hn.max())

    def basis(rel):                      # monomials of the node offsets x_I - x, scaled by h
        s = rel / h
        return np.prod(s[:, None, :] ** exps[None, :, :], axis=2)

    near = np.flatnonzero(np.sqrt((d * d).sum(axis=1)) < Hn)
    rel = -d[near]                       # x_I - x by minimum image
    words = []
    if near.size:
        _, first, inv, cnt = np.unique(rel, axis=0, return_index=True, return_inverse=True,
                                       return_counts=True)
        inv = np.asarray(inv).ravel()
        dup = np.flatnonzero(cnt > 1)
        if dup.size:
            g = near[np.flatnonzero(inv == dup[0])]
            words.append(f"nodes {', '.join(str(int(i)) for i in g[:6])}{' ...' if g.size > 6 else ''}"
                         f" coincide at {nodes[g[0]].tolist()} ({int((cnt - 1).sum())} duplicate "
                         f"node(s) among the {near.size} covering this point, {first.size} distinct)")
        if first.size >= m and _rank(basis(rel[first])) < m:
            geo = _geometry_words(rel[first], dim)
            shown = ", ".join(str(int(i)) for i in near[np.sort(first)][:8])
            shown += " ..." if first.size > 8 else ""
            words.append(f"the {first.size} distinct covering nodes ({shown}) lie on "
                         + (geo or f"a curve or surface on which the order-{order} basis is degenerate"))
    if not words:
        return None
    rel_all = np.unique(-d, axis=0)
    if rel_all.shape[0] > 20000:         # the rank of a sample is a lower bound: enough here
        rel_all = rel_all[np.linspace(0, rel_all.shape[0] - 1, 20000).astype(np.int64)]
    what = "; ".join(words)
    if rel_all.shape[0] < m or _rank(basis(rel_all)) < m:
        geo = _geometry_words(rel_all, dim)
        return (f"{what}; and all {nodes.shape[0]} nodes together "
                + (f"lie on {geo}" if geo else f"cannot determine an order-{order} polynomial")
                + ": a larger H cannot help; remove duplicate nodes (np.unique(nodes, axis=0)), "
                "add nodes off that set, or lower the order")
    return (f"{what}: a larger H helps only if it reaches nodes off that set; remove duplicate "
            "nodes (np.unique(nodes, axis=0)), add nodes so that every point sees a "
            "non-degenerate cloud, or lower the order")


def _raise_bad(status, cond, counts, points, nodes, Hn, box, order, dim, m, cond_max,
               dilation=None):
    bad = np.flatnonzero(status != _STATUS_OK)
    p = int(bad[0])
    others = f" ({bad.size - 1} other points fail too)" if bad.size > 1 else ""
    if dilation is not None:
        cap = ""
        if box is not None and box.periodic.any():
            cap = (f"; a support stops short of half the periodic box length "
                   f"({0.5 * float(box.length[box.periodic].min()):g})")
        raise ValueError(
            f"MLS order {order} in {dim}D, grow=True: point {p} at x = {points[p].tolist()} "
            f"could not be served{others}: with every support dilated {dilation[p]:.3g}x it saw "
            f"{int(counts[p])} nodes, and the order-{order} basis needs at least {m} not on a "
            f"line or plane{cap}. Add nodes near it or lower the order.")
    x = points[p]
    saw = int(counts[p])
    d = x[None, :] - nodes
    if box is not None:
        d = box.minimum_image(d)
    ratio = np.sort(np.sqrt((d * d).sum(axis=1)) / Hn)
    want = min(2 * m, nodes.shape[0])
    degenerate = _degenerate_nodes(x, nodes, Hn, box, order, dim, m, d)
    if degenerate is not None:
        fix = degenerate
    elif nodes.shape[0] < m:
        fix = (f"there are only {nodes.shape[0]} nodes in all, fewer than the {m} basis functions: "
               f"add nodes or lower the order")
    else:
        factor = max(1.05, 1.05 * ratio[want - 1])
        fix = (f"use a larger support H (multiplying H by about {factor:.3g} puts {want} node "
               f"supports over this point) or a lower order")
    st = int(status[p])
    if st == _STATUS_FEW:
        what = "has too few nodes"
    elif st == _STATUS_SINGULAR:
        what = "has a singular moment matrix (not positive definite)"
    else:
        what = (f"has an ill-conditioned moment matrix (condition number {cond[p]:.3g} > "
                f"cond_max = {cond_max:.3g})")
    raise ValueError(
        f"MLS order {order} in {dim}D: point {p} at x = {x.tolist()} {what}{others}: it saw {saw} "
        f"nodes whose support covers it, and the order-{order} basis needs at least {m} (not all on "
        f"a line or plane, in practice about {2 * m}); {fix}.")


def shape_functions(nodes, points, H, order: int = 1, kernel: str = "cubic", derivatives: int = 1,
                    box: Box | None = None, cond_max: float = 1e10,
                    grow: bool = False) -> ShapeFunctions:
    """MLS shape functions phi_I(x_p) and their derivatives at ``points``.

    Implements phi^T = p^T A^{-1} B and its first and second derivatives (Belytschko, Lu & Gu 1994,
    IJNME 37, 229, eqs. 6-10; Dolbow & Belytschko 1998, Arch. Comput. Meth. Eng. 5, 207, sec. 2)
    with the basis shifted to the evaluation point and scaled by the support, and the derivatives
    organised as A gamma = p (Belytschko et al. 1996); see the module docstring and docs/mls.md.

    Parameters
    ----------
    nodes : (N, dim) array
        Node positions x_I.
    points : (P, dim) array
        Evaluation points (quadrature points, particles, ...).
    H : float or (N,) array
        Support radius of each node's weight w_I(x) = W(|x - x_I|, H_I) (W = 0 for r >= H_I).
    order : {0, 1, 2, 3}
        Total degree of the polynomial basis (0 gives Shepard functions).
    kernel : str
        Weight function, any name of :mod:`meshless.kernels`.
    derivatives : {0, 1, 2}
        Highest derivative order computed. Second derivatives are returned for any order, but they
        reproduce second derivatives of polynomials only for order >= 2.
    box : Box, optional
        Domain with periodic axes (minimum image); nodes and points must lie inside it.
    cond_max : float
        Largest accepted 1-norm condition number of the equilibrated moment matrix.
    grow : bool
        Where the sample is sparse (a point that too few supports cover, or whose moment matrix
        is singular or ill-conditioned), dilate every node support at that point until the basis
        can be built there, instead of raising (:func:`support_dilation`; the condition check
        stays on). Every other point keeps its functions bitwise. Needs ``derivatives=0`` (a
        point-dependent dilation has derivatives the diffuse ones do not see).

    Returns
    -------
    ShapeFunctions
        ``phi`` (CSR, points x nodes), ``dphi`` (tuple of CSR per axis), ``ddphi`` ({(a, b): CSR},
        a <= b, when derivatives=2), ``pairs``, ``cond``, ``dilation``.

    Raises
    ------
    ValueError
        NaN/inf or mis-shaped inputs, nodes and points of different dimension, bad H, order or
        kernel; and a point whose moment matrix is singular or ill-conditioned (too few nodes, or
        nodes on a line/plane), naming the point, its coordinates, how many nodes it saw against
        how many the basis needs, and the fix (larger H or lower order).

    Examples
    --------
    >>> x = np.linspace(0.0, 1.0, 11)[:, None]
    >>> sf = shape_functions(x, [[0.33]], H=0.25, order=2)
    >>> round(float(sf.phi.sum()), 12), round(float(sf.dphi[0].sum()), 12)
    (1.0, 0.0)
    >>> round(float((sf.phi @ x[:, 0] ** 2)[0]), 12)   # reproduces x^2 at x = 0.33
    0.1089
    """
    if derivatives not in (0, 1, 2) or isinstance(derivatives, bool):
        raise ValueError(f"derivatives must be 0, 1 or 2, got {derivatives!r}")
    nodes = as_positions(nodes, "nodes")
    points = as_positions(points, "points")
    dim = nodes.shape[1]
    kernel = _kernels.name_of(kernel, dim)
    kid = _kernels.kernel_id(kernel)
    if points.shape[1] != dim:
        raise ValueError(f"points have dim {points.shape[1]} but nodes have dim {dim}: pass both as "
                         "(N, dim) arrays of the same dim")
    _check_order_dim(order, dim)
    if not cond_max > 1.0:
        raise ValueError(f"cond_max must exceed 1, got {cond_max!r}")
    if box is not None and box.dim != dim:
        raise ValueError(f"the box has dim {box.dim} but nodes have dim {dim}")
    n_nodes, n_points = nodes.shape[0], points.shape[0]
    Hn = _node_H(H, n_nodes)
    m, parent, axis, prod, d1idx, d2idx, d2coef, hab_a, hab_b, hab = _tables(order, dim)
    if n_nodes == 0:
        raise ValueError("nodes is empty: MLS needs at least as many nodes as basis functions "
                         f"({m})")
    if grow and derivatives != 0:
        raise ValueError(f"grow=True needs derivatives=0 (got {derivatives}): the dilated "
                         "supports of sparse points have derivatives the diffuse ones miss")
    out = _evaluate(nodes, points, Hn, box, order, dim, kid, derivatives, cond_max, m, parent,
                    axis, prod, d1idx, d2idx, d2coef, hab_a, hab_b, hab)
    dilation = np.ones(n_points)
    if grow:
        out, dilation = _grow(out, nodes, points, Hn, box, order, dim, kid, cond_max, m, parent,
                              axis, prod, d1idx, d2idx, d2coef, hab_a, hab_b, hab)
    pl, phi, dphi, ddphi, idx, cond, status = out
    if np.any(status != _STATUS_OK):
        _raise_bad(status, cond, pl.counts(), points, nodes, Hn, box, order, dim, m, cond_max,
                   dilation if grow else None)

    # The matrices share one canonical (rows sorted by node) index structure, made read-only so
    # an in-place structural change (eliminate_zeros, ...) of one cannot corrupt the others.
    npairs = pl.npairs
    small = max(npairs, n_nodes, n_points + 1) < np.iinfo(np.int32).max
    idt = np.int32 if small else np.int64
    indptr = pl.indptr.astype(idt)
    idx = idx.astype(idt, copy=False)
    for a in (idx, indptr):
        a.flags.writeable = False
    shape = (n_points, n_nodes)

    def csr(data):
        mat = sp.csr_matrix((data, idx, indptr), shape=shape)
        mat.has_canonical_format = True
        return mat

    sf_phi = csr(phi)
    sf_dphi = tuple(csr(dphi[a]) for a in range(dim)) if derivatives >= 1 else ()
    sf_ddphi = {ab: csr(ddphi[u]) for u, ab in enumerate(hab)} if derivatives == 2 else None
    return ShapeFunctions(sf_phi, sf_dphi, sf_ddphi, pl, int(order), kernel, cond, dilation)


def _evaluate(nodes, points, Hn, box, order, dim, kid, derivatives, cond_max, m, parent, axis,
              prod, d1idx, d2idx, d2coef, hab_a, hab_b, hab):
    """The pairs and the MLS kernel's output at every point (status per point, no raising)."""
    n_nodes, n_points = nodes.shape[0], points.shape[0]
    pl = _neighbors.cross_pairs(points, nodes, Hn, box=box)
    npairs = pl.npairs
    small = max(npairs, n_nodes, n_points + 1) < np.iinfo(np.int32).max
    idt = np.int32 if small else np.int64
    phi = np.empty(npairs)
    dphi = np.empty((dim, npairs)) if derivatives >= 1 else np.empty((0, 0))
    ddphi = np.empty((len(hab), npairs)) if derivatives == 2 else np.empty((0, 0))
    idx = np.empty(npairs, dtype=idt)
    cond = np.full(n_points, np.inf)
    status = np.zeros(n_points, dtype=np.int8)
    nchunks = max(1, min(n_points, 64 * get_num_threads()))
    if n_points:
        _mls_kernel(pl.indptr, pl.indices, pl.dx, pl.r, Hn, kid, float(_kernels.SIGMA[kid, dim - 1]),
                    m, parent, axis, prod, d1idx, d2idx, d2coef, hab_a, hab_b, int(derivatives),
                    float(cond_max), nchunks, phi, dphi, ddphi, idx, cond, status)
    return pl, phi, dphi, ddphi, idx, cond, status


#: rounds of dilation before shape_functions(grow=True) gives up and raises
GROW_ROUNDS = 4
#: a dilated point sits at this fraction of the support of its 2m-th closest node (relative to
#: its radius); the cubic spline's weight there is 1.6% of its peak
GROW_AT = 0.8
#: dilations are rounded up to powers of this factor (points sharing one are evaluated together)
GROW_STEP = 1.25


def support_dilation(nodes, points, H, box, want):
    """Per point, the factor f_p >= 1 by which every node support must be dilated for ``want``
    nodes to cover the point at no more than GROW_AT of their (dilated) radius.

    Among the point's 4 ``want`` nearest nodes (minimum image; scipy's cKDTree), f_p is the
    ``want``-th smallest of d_pI / H_I over GROW_AT. A common factor at a point leaves the MLS
    functions there those of the dilated weights W(r, f_p H_I): the kernel's normalisation
    f_p^-d multiplies every weight alike and cancels in A^-1 B, so the moment matrix stays as well
    conditioned as the geometry allows. (Growing each node's own radius instead would shrink
    that node's weight at every point, its own included, by the normalisation: measured on the
    Keplerian disc, Phi then became singular, sigma_min 7e-8.)
    """
    from scipy.spatial import cKDTree
    nodes = np.asarray(nodes, float)
    points = np.asarray(points, float)
    k = min(4 * int(want), nodes.shape[0])
    want = min(int(want), k)
    if points.shape[0] == 0 or k < 1:
        return np.ones(points.shape[0])
    if box is not None and box.periodic.any():
        size = np.where(box.periodic, box.length, 2.0 * box.length)
        top = np.nextafter(size, 0)
        tree = cKDTree(np.clip(nodes - box.lo, 0.0, top), boxsize=size)
        d, j = tree.query(np.clip(points - box.lo, 0.0, top), k=k)
    else:
        d, j = cKDTree(nodes).query(points, k=k)
    d = np.asarray(d).reshape(points.shape[0], k)
    j = np.asarray(j).reshape(points.shape[0], k)
    ratio = np.sort(d / H[j], axis=1)[:, want - 1]
    return np.maximum(1.0, ratio / GROW_AT)


def _grow(out, nodes, points, Hn, box, order, dim, kid, cond_max, m, parent, axis, prod, d1idx,
          d2idx, d2coef, hab_a, hab_b, hab):
    """Re-evaluate the points the kernel refused with dilated supports (support_dilation), in
    groups of one dilation (rounded up to powers of GROW_STEP), and splice their rows in."""
    pl, phi, _, _, idx, cond, status = out
    n_points = points.shape[0]
    dilation = np.ones(n_points)
    cap = np.inf
    if box is not None and box.periodic.any():
        cap = 0.5 * float(box.length[box.periodic].min()) * (1.0 - 1e-9)
    bad = np.flatnonzero(status != _STATUS_OK)
    if bad.size == 0:
        return out, dilation
    f = support_dilation(nodes, points[bad], Hn, box, 2 * m)
    rows = {}
    for _ in range(GROW_ROUNDS):
        f = GROW_STEP ** np.ceil(np.log(f) / np.log(GROW_STEP) - 1e-9)
        still = []
        for fk in np.unique(f):
            sel = bad[f == fk]
            sub = _evaluate(nodes, points[sel], np.minimum(Hn * fk, cap), box, order, dim, kid, 0,
                            cond_max, m, parent, axis, prod, d1idx, d2idx, d2coef, hab_a, hab_b,
                            hab)
            spl, sphi, _, _, sidx, scond, sstat = sub
            for q, pnt in enumerate(sel):
                a, b = spl.indptr[q], spl.indptr[q + 1]
                rows[int(pnt)] = (spl.indices[a:b], spl.dx[a:b], spl.r[a:b], sphi[a:b],
                                  sidx[a:b])
                cond[pnt], status[pnt], dilation[pnt] = scond[q], sstat[q], fk
            still.append(sel[sstat != _STATUS_OK])
        bad = np.concatenate(still)
        if bad.size == 0:
            break
        f = dilation[bad] * GROW_STEP ** 2
    # splice: rows in order, the grown ones from their own evaluation
    counts = np.diff(pl.indptr)
    grown = np.fromiter(rows, dtype=np.int64, count=len(rows))
    counts[grown] = [rows[g][0].size for g in grown.tolist()]
    indptr = np.zeros(n_points + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    keep = np.ones(n_points, dtype=bool)
    keep[grown] = False
    row_of = np.repeat(np.arange(n_points), np.diff(pl.indptr))
    kp = keep[row_of]
    parts = [(pl.indices[kp], pl.dx[kp], pl.r[kp], phi[kp], idx[kp], row_of[kp])]
    for g in grown.tolist():
        ind, dx, r, ph, ix = rows[g]
        parts.append((ind, dx, r, ph, ix, np.full(ind.size, g)))
    cols = [np.concatenate([p[c] for p in parts]) for c in range(6)]
    order_ = np.argsort(cols[5], kind="stable")
    ind, dx, r, ph, ix = (c[order_] for c in cols[:5])
    new = _neighbors.PairList(indptr, ind, dx, r)
    return (new, ph, np.empty((0, 0)), np.empty((0, 0)), ix.astype(idx.dtype, copy=False), cond,
            status), dilation


def approximate(sf: ShapeFunctions, values):
    """MLS approximation u^h(x_p) = sum_I phi_I(x_p) u_I and its gradient from nodal values.

    Parameters
    ----------
    sf : ShapeFunctions
    values : (n_nodes,) or (n_nodes, k) array of nodal coefficients u_I

    Returns
    -------
    u : (n_points,) or (n_points, k)
    grad : (n_points, dim) or (n_points, dim, k), d u^h / d x_a = sum_I phi_I,a u_I;
        None when the shape functions were computed with derivatives=0.
    """
    v = np.asarray(values, dtype=float)
    if v.shape[:1] != (sf.n_nodes,) or v.ndim > 2:
        raise ValueError(f"values must have shape ({sf.n_nodes},) or ({sf.n_nodes}, k), one per "
                         f"node, got {v.shape}")
    u = sf.phi @ v
    if not sf.dphi:
        return u, None
    grad = np.stack([d @ v for d in sf.dphi], axis=1)
    return u, grad
