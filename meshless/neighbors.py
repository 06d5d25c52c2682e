"""Neighbour search by cell lists (numba), open or periodic per axis, in 1, 2 and 3 dimensions.

The result is a CSR pair list: row i holds every j (including i itself) with
r_ij = |x_i - x_j| < H_i ("gather") or r_ij < max(H_i, H_j) ("symmetric"), with dx = x_i - x_j
taken by the minimum-image convention on periodic axes.  One loop serves every dimension:
positions are padded to three axes, and a padded axis holds a single cell.
"""
from __future__ import annotations

import sys
import threading
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from meshless import kernels as _kernels
from meshless.kernels import SIGMA, shape
from meshless.geometry import Box, as_positions


@dataclass
class PairList:
    """CSR neighbour lists: the neighbours of i are ``indices[indptr[i]:indptr[i+1]]``.

    Attributes
    ----------
    indptr : (N+1,) int64
    indices : (npairs,) int64
    dx : (npairs, dim) float64, x_i - x_j by minimum image
    r : (npairs,) float64, |dx|
    """

    indptr: np.ndarray
    indices: np.ndarray
    dx: np.ndarray
    r: np.ndarray

    @property
    def n(self) -> int:
        return self.indptr.size - 1

    @property
    def npairs(self) -> int:
        return self.indices.size

    def counts(self) -> np.ndarray:
        """Number of neighbours of each particle (self included)."""
        return np.diff(self.indptr)

    def rows(self) -> np.ndarray:
        """Row index i of every pair (the CSR row expanded)."""
        return np.repeat(np.arange(self.n), self.counts())

    def to_sparse(self, values=None):
        """The pair list as a scipy.sparse CSR matrix (values default to r)."""
        import scipy.sparse as sp

        v = self.r if values is None else values
        return sp.csr_matrix((v, self.indices, self.indptr), shape=(self.n, self.n))


@njit(cache=True)
def _cell_ids(x3, lo, inv_cell, ncell):
    n = x3.shape[0]
    cid = np.empty(n, dtype=np.int64)
    for i in range(n):
        c = 0
        for a in range(3):
            k = int((x3[i, a] - lo[a]) * inv_cell[a])
            if k < 0:
                k = 0
            if k >= ncell[a]:
                k = ncell[a] - 1
            c = c * ncell[a] + k
        cid[i] = c
    return cid


@njit(cache=True)
def _build_cells(x3, lo, inv_cell, ncell):
    """Cell of every point, the points in cell order and the CSR start of every cell.

    A counting sort (O(N + cells), stable: points of one cell keep their input order, the order
    ``argsort(kind="mergesort")`` gave, at a fraction of its cost).
    """
    n = x3.shape[0]
    cid = _cell_ids(x3, lo, inv_cell, ncell)
    ntot = ncell[0] * ncell[1] * ncell[2]
    start = np.zeros(ntot + 1, dtype=np.int64)
    for p in range(n):
        start[cid[p] + 1] += 1
    for c in range(ntot):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, dtype=np.int64)
    for p in range(n):
        c = cid[p]
        order[fill[c]] = p
        fill[c] += 1
    return cid[order], order, start


@njit(cache=True)
def _axis_range(k, ncell, periodic, reach):
    """Cell offsets to visit along one axis: -reach..reach (clipped at open walls), or every
    cell once when a periodic axis has fewer than 2 reach + 1 cells."""
    if ncell < 2 * reach + 1:
        return -k, ncell - 1 - k
    lo = -reach
    hi = reach
    if not periodic:
        lo = max(-reach, -k)
        hi = min(reach, ncell - 1 - k)
    return lo, hi


@njit(cache=True)
def _pick(a, v0, v1, v2):
    """The value of axis ``a`` among three per-axis scalars."""
    if a == 0:
        return v0
    if a == 1:
        return v1
    return v2


@njit(cache=True)
def _wrap(c, n, length):
    """Cell index c (at most one period outside [0, n)) wrapped, and the shift of its images."""
    if c < 0:
        return c + n, -length
    if c >= n:
        return c - n, length
    return c, 0.0


@njit(cache=True)
def _search_row(p, xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, small, order,
                start, indptr, indices, dxo, ro, dimtag):
    """Count (fill=False) or write (fill=True) the pairs of query point ``p`` (see _search).

    The cells along the last real axis m = dim - 1 are consecutive in the cell order (the
    padded axes after it hold one cell), so the 2 reach + 1 cells of a row along m are visited
    as at most three contiguous spans of sources (below the periodic seam, inside, above it:
    each with one image shift) instead of cell by cell; candidates come in the same order as a
    cell-by-cell loop, so the pair lists are unchanged.

    The count pass gets ``indices=None`` and a pass without geometry ``dxo=ro=None``: numba
    compiles a version per None-ness with the dead stores pruned, and ``dim = len(dimtag)`` (a
    tuple of dim entries) is a compile-time constant, so 1D / 2D skip the padded axes
    (measured: the dead store branch and the padded coordinate each cost ~1.5x in the candidate
    loop).
    """
    dim = len(dimtag)
    m = dim - 1
    u = 1 if m == 0 else 0
    w = 1 if m == 2 else 2
    i = qrow[p]
    c = qcell[p]
    kz = c % ncell[2]
    ky = (c // ncell[2]) % ncell[1]
    kx = c // (ncell[2] * ncell[1])
    ku = _pick(u, kx, ky, kz)
    kw = _pick(w, kx, ky, kz)
    km = _pick(m, kx, ky, kz)
    nu = ncell[u]
    nw = ncell[w]
    nm = ncell[m]
    lu0, lu1 = _axis_range(ku, nu, periodic[u], reach)
    lw0, lw1 = _axis_range(kw, nw, periodic[w], reach)
    lm0, lm1 = _axis_range(km, nm, periodic[m], reach)
    Hi = Hq[p]
    xi0 = xq[p, 0]
    xi1 = xq[p, 1]
    xi2 = xq[p, 2]
    # loop invariants as scalars (array loads in the inner loop cost ~5x: they may alias the
    # output arrays, so the compiler reloads them every candidate)
    sm0 = small[0]
    sm1 = small[1]
    sm2 = small[2]
    L0 = L[0]
    L1 = L[1]
    L2 = L[2]
    own = crit == 0
    cnt = 0 if indices is None else indptr[i]
    for ou in range(lu0, lu1 + 1):
        cu, su = _wrap(ku + ou, nu, L[u])
        for ow in range(lw0, lw1 + 1):
            cw, sw = _wrap(kw + ow, nw, L[w])
            for piece in range(3):
                if piece == 0:          # offsets whose cell lies below the periodic seam
                    oa = lm0
                    ob = min(lm1, -km - 1)
                    sm = -L[m]
                    off = nm
                elif piece == 1:        # inside the box
                    oa = max(lm0, -km)
                    ob = min(lm1, nm - 1 - km)
                    sm = 0.0
                    off = 0
                else:                   # above the seam
                    oa = max(lm0, nm - km)
                    ob = lm1
                    sm = L[m]
                    off = -nm
                if oa > ob:
                    continue
                cm = km + oa + off      # first cell of the span along m (wrapped)
                # per-axis cell and image shift (u is axis 0 or 1, w axis 1 or 2, m = dim - 1)
                c0 = cu if u == 0 else (cm if m == 0 else cw)
                c1 = cu if u == 1 else (cw if w == 1 else cm)
                c2 = cw if w == 2 else cm
                s0 = su if u == 0 else (sm if m == 0 else sw)
                s1 = su if u == 1 else (sw if w == 1 else sm)
                s2 = sw if w == 2 else sm
                cc0 = (c0 * ncell[1] + c1) * ncell[2] + c2
                cc1 = cc0 + (ob - oa)
                for q in range(start[cc0], start[cc1 + 1]):
                    d0 = xi0 - xs[q, 0] - s0
                    if sm0:
                        d0 -= L0 * np.floor(d0 / L0 + 0.5)
                    r2 = d0 * d0
                    d1 = 0.0
                    d2 = 0.0
                    if dim > 1:
                        d1 = xi1 - xs[q, 1] - s1
                        if sm1:
                            d1 -= L1 * np.floor(d1 / L1 + 0.5)
                        r2 += d1 * d1
                    if dim > 2:
                        d2 = xi2 - xs[q, 2] - s2
                        if sm2:
                            d2 -= L2 * np.floor(d2 / L2 + 0.5)
                        r2 += d2 * d2
                    h = Hi
                    if not own:
                        hq = Hs[q]
                        if crit == 2 or hq > h:
                            h = hq
                    if r2 < h * h:
                        if indices is not None:
                            indices[cnt] = order[q]
                            if dxo is not None:
                                dxo[cnt, 0] = d0
                                if dim > 1:
                                    dxo[cnt, 1] = d1
                                if dim > 2:
                                    dxo[cnt, 2] = d2
                                ro[cnt] = np.sqrt(r2)
                        cnt += 1
    if indices is None:
        indptr[i + 1] = cnt


@njit(cache=True)
def _small_axes(ncell, reach, periodic):
    # periodic axes with fewer than 2 reach + 1 cells visit every cell once: minimum image per
    # pair there
    small = np.zeros(3, dtype=np.bool_)
    for a in range(3):
        small[a] = periodic[a] and ncell[a] < 2 * reach + 1
    return small


@njit(parallel=True, cache=True)
def _search_par(xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, order, start,
                indptr, indices, dxo, ro, dimtag):
    small = _small_axes(ncell, reach, periodic)
    for p in prange(xq.shape[0]):
        _search_row(p, xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, small,
                    order, start, indptr, indices, dxo, ro, dimtag)


@njit(cache=True)
def _search_ser(xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, order, start,
                indptr, indices, dxo, ro, dimtag):
    small = _small_axes(ncell, reach, periodic)
    for p in range(xq.shape[0]):
        _search_row(p, xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, small,
                    order, start, indptr, indices, dxo, ro, dimtag)


#: below this many query points the search runs serially: a parallel region costs a thread
#: wake-up and a barrier, measured at ~30 ms per call on a loaded 2-core machine (a 484-point
#: 2D glass spent 0.79 of its 0.9 s there), far more than the serial search of a few thousand
#: points
PARALLEL_MIN_QUERIES = 20_000


def _search(xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, order, start, indptr,
            indices, dxo, ro, fill, geom):
    """Count (fill=False) or write (fill=True) the pairs of every query point.

    Sources ``xs``, ``Hs`` are in cell order (``order`` maps back to input indices), so the inner
    loop reads contiguous memory; query p (cell ``qcell[p]``) writes row ``qrow[p]``.  ``crit``
    selects the cut: 0 r < Hq_p (gather), 1 r < max(Hq_p, Hs_q) (symmetric), 2 r < Hs_q (scatter).
    Parallel over the query points from ``PARALLEL_MIN_QUERIES`` on (the same arithmetic).
    """
    fn = _search_par if xq.shape[0] >= PARALLEL_MIN_QUERIES else _search_ser
    dim = int(dxo.shape[1])
    fn(xq, Hq, qcell, qrow, xs, Hs, crit, ncell, reach, L, periodic, order, start, indptr,
       indices if fill else None, dxo if fill and geom else None, ro if fill and geom else None,
       (0,) * dim)


def _setup(x, H, box, name="H", what="particle"):
    x = as_positions(x, "x" if what == "particle" else "nodes")
    n, dim = x.shape
    H = _support_radii(H, n, name, what)
    if box is not None:
        if box.dim != dim:
            raise ValueError(f"positions have dim {dim} but the box has dim {box.dim}")
        box.check(x)
        x = box.wrap(x)
        Hmax = float(H.max()) if n else 0.0
        for a in np.flatnonzero(box.periodic):
            if Hmax >= 0.5 * box.length[a]:
                raise ValueError(f"H = {Hmax!r} is not smaller than half the periodic box length "
                                 f"{box.length[a]!r} on axis {a}: use a smaller H (fewer neighbours) or a larger box")
        lo = box.lo.copy()
        hi = box.hi.copy()
        periodic = box.periodic.copy()
    else:
        lo = x.min(axis=0) if n else np.zeros(dim)
        hi = x.max(axis=0) if n else np.ones(dim)
        periodic = np.zeros(dim, dtype=bool)
    _check_extent(hi - lo, "positions" if box is None else "the box")
    x3 = np.zeros((n, 3))
    x3[:, :dim] = x
    lo3, L3, per3 = np.zeros(3), np.ones(3), np.zeros(3, dtype=np.bool_)
    lo3[:dim], L3[:dim], per3[:dim] = lo, np.maximum(hi - lo, 1e-300), periodic
    return x, H, x3, lo3, L3, per3, dim


#: support radii and coordinate extents must lie inside (1/_SCALE_MAX, _SCALE_MAX): the search
#: compares squared distances with H^2, which under- or overflows in double precision beyond
_SCALE_MAX = 1e150


def _support_radii(H, n, name, what="particle"):
    """H as a float (n,) array; a ValueError naming the value and the fix for anything else."""
    Ha = np.asarray(H, dtype=float)
    if Ha.ndim > 1 or (Ha.ndim == 1 and Ha.size != n):
        raise ValueError(f"{name} has shape {Ha.shape}, expected a scalar or one support radius per "
                         f"{what}, shape ({n},): pass a float or an array of length {n}")
    if not n:
        return np.zeros(0)
    Ha = np.broadcast_to(Ha, (n,)).astype(float)
    ok = np.isfinite(Ha) & (Ha > 0)
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        raise ValueError(f"{name}[{bad}] = {float(Ha[bad])!r}: the support radius must be positive and finite")
    lo, hi = Ha.min(), Ha.max()
    if lo <= 1.0 / _SCALE_MAX or hi >= _SCALE_MAX:
        bad = int(np.argmin(Ha)) if lo <= 1.0 / _SCALE_MAX else int(np.argmax(Ha))
        raise ValueError(f"{name}[{bad}] = {float(Ha[bad])!r} is outside ({1.0 / _SCALE_MAX:g}, {_SCALE_MAX:g}): "
                         "squared distances under- or overflow in double precision; rescale the "
                         "coordinates (and H) to order one")
    return Ha


def _check_extent(ext, what):
    ext = np.asarray(ext, dtype=float)
    if ext.size and not np.max(ext) < _SCALE_MAX:   # also catches inf (hi - lo overflowed)
        a = int(np.argmax(np.where(np.isfinite(ext), ext, np.inf)))
        raise ValueError(f"{what} span {float(ext[a])!r} along axis {a}, not below {_SCALE_MAX:g}: squared "
                         "distances overflow in double precision; rescale the coordinates to order one")


def _cell_counts(L, Hmax, reach, dim, max_cells, n):
    """Cells per axis, at least ``H/reach`` wide, with a product of at most
    ``min(max_cells, max(64, 16 n))``; computed in floating point so no count can wrap.

    Cells coarser than H/reach only make the search visit more candidates, never miss one (the
    reach cells on either side still span at least H), so capping the count is always safe; the
    cap by ``16 n`` keeps the cell table (one int64 per cell) small when H is tiny compared with the
    extent, where finer cells would be empty anyway.
    """
    cap = float(max(1, min(int(max_cells), max(64, 16 * int(n)))))
    nc = np.ones(3)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        nc[:dim] = np.floor(reach * L[:dim] / Hmax)
    nc = np.where(np.isfinite(nc), nc, cap)
    nc = np.clip(nc, 1.0, cap)
    while np.prod(nc) > cap:
        nc[:dim] = np.maximum(1.0, np.floor(nc[:dim] / 2))
    return nc.astype(np.int64)


# --------------------------------------------------------- 1D: sort and scan
@njit(cache=True, inline="always")
def _dist_1d(xa, xb, L, periodic):
    """|xa - xb| by minimum image; exactly symmetric in (xa, xb), so both rows of a pair agree."""
    d = abs(xa - xb)
    if periodic and d > 0.5 * L:
        d = L - d
    return d


@njit(cache=True)
def _symmetric_pairs_1d(x, Hs, L, periodic):
    """The symmetric list (row i: every j with r_ij < max(Hs_i, Hs_j), self included) in 1D.

    Sort by position; row i's own part {j : r_ij < Hs_i} is a scan to either side of i in
    the sorted order (across the seam of a periodic axis, Hs < L/2), and i also enters the
    row of each such j with r_ij >= Hs_j.  O(N log N + pairs), whatever the spread of Hs
    (the cell search scans cells of the largest Hs everywhere: at Sod's contact, where H
    jumps 2x, that is ~10x the candidates).  Every membership test uses the one symmetric
    distance :func:`_dist_1d`.  Rows come out sorted by j (insertion sort).
    """
    n = x.shape[0]
    o = np.argsort(x, kind="mergesort")
    xs = x[o]
    hs = Hs[o]
    left = np.zeros(n, dtype=np.int64)      # own part: sorted neighbours to the left / right
    right = np.zeros(n, dtype=np.int64)
    for a in range(n):
        h = hs[a]
        k = 1
        while k < n:
            b = a + k
            if b >= n:
                if not periodic:
                    break
                b -= n
            if _dist_1d(xs[a], xs[b], L, periodic) >= h:
                break
            k += 1
        right[a] = k - 1
        k = 1
        while k < n - right[a]:
            b = a - k
            if b < 0:
                if not periodic:
                    break
                b += n
            if _dist_1d(xs[a], xs[b], L, periodic) >= h:
                break
            k += 1
        left[a] = k - 1
    cnt = np.empty(n, dtype=np.int64)
    for a in range(n):
        cnt[a] = left[a] + right[a] + 1
    for a in range(n):
        for k in range(-left[a], right[a] + 1):
            b = a + k
            if b >= n:
                b -= n
            elif b < 0:
                b += n
            if k != 0 and _dist_1d(xs[a], xs[b], L, periodic) >= hs[b]:
                cnt[b] += 1
    ptr = np.zeros(n + 1, dtype=np.int64)          # in sorted order first
    for a in range(n):
        ptr[a + 1] = ptr[a] + cnt[a]
    col = np.empty(ptr[n], dtype=np.int32)
    fill = ptr[:-1].copy()
    for a in range(n):
        for k in range(-left[a], right[a] + 1):
            b = a + k
            if b >= n:
                b -= n
            elif b < 0:
                b += n
            col[fill[a]] = o[b]
            fill[a] += 1
            if k != 0 and _dist_1d(xs[a], xs[b], L, periodic) >= hs[b]:
                col[fill[b]] = o[a]
                fill[b] += 1
    indptr = np.zeros(n + 1, dtype=np.int64)        # rows back in particle order
    for a in range(n):
        indptr[o[a] + 1] = cnt[a]
    for i in range(n):
        indptr[i + 1] += indptr[i]
    indices = np.empty(ptr[n], dtype=np.int32)
    for a in range(n):
        i = o[a]
        q0 = indptr[i]
        for q in range(ptr[a], ptr[a + 1]):         # insertion sort into place
            j = col[q]
            r = q0 + (q - ptr[a]) - 1
            while r >= q0 and indices[r] > j:
                indices[r + 1] = indices[r]
                r -= 1
            indices[r + 1] = j
    return indptr, indices


@njit(cache=True)
def _geometry_1d(x, indptr, indices, L, periodic, dx, r):
    """dx = x_i - x_j by minimum image and r = |dx| of every pair of a 1D list."""
    for i in range(indptr.shape[0] - 1):
        for p in range(indptr[i], indptr[i + 1]):
            d = x[i] - x[indices[p]]
            if periodic:
                d -= L * np.rint(d / L)
            dx[p, 0] = d
            r[p] = abs(d)


def _pairs_1d_sorted(x, H, box, geometry):
    """The symmetric 1D list by :func:`_symmetric_pairs_1d` (strategy "sort" of :func:`pairs`)."""
    L = float(box.length[0]) if box is not None else 1.0
    periodic = bool(box.periodic[0]) if box is not None else False
    x1 = np.ascontiguousarray(x[:, 0])
    indptr, indices = _symmetric_pairs_1d(x1, H, L, periodic)
    indices = indices.astype(np.int64)
    dx = r = None
    if geometry:
        dx = np.empty((indices.shape[0], 1))
        r = np.empty(indices.shape[0])
        _geometry_1d(x1, indptr, indices, L, periodic, dx, r)
    return PairList(indptr, indices, dx, r)


@njit(cache=True)
def _scatter_1d(xp, xn, Hn, L, periodic, indptr, indices, dx, r, fill):
    """Count (fill=False) or write (fill=True) the scatter pairs |x_p - x_I| < H_I in 1D.

    The points are sorted once; node I's pairs are a scan of the sorted points to either side
    of x_I, across the seam of a periodic axis (H_I < L/2, so the two scans never meet), that
    stops at the first point outside the support: O(P log P + N log P + pairs) whatever the
    spread of H (the cell search scans cells of the largest H everywhere). Nodes are visited in
    index order, so every row comes out sorted by node index. The separation is formed as the
    cell search forms it, dx = (x_p - x_I) - s with s the image shift, and a pair is kept when
    dx^2 < H_I^2.
    """
    P = xp.shape[0]
    o = np.argsort(xp, kind="mergesort")
    sp = xp[o]
    nxt = indptr[:-1].copy()
    for I in range(xn.shape[0]):
        xI = xn[I]
        H2 = Hn[I] * Hn[I]
        k0 = np.searchsorted(sp, xI)
        for side in range(2):
            step = 1 if side == 0 else -1
            k = k0 if side == 0 else k0 - 1
            for _ in range(P):
                s = 0.0
                kk = k
                if kk >= P:
                    if not periodic:
                        break
                    kk -= P
                    s = -L
                elif kk < 0:
                    if not periodic:
                        break
                    kk += P
                    s = L
                d = (sp[kk] - xI) - s
                d2 = d * d
                if not d2 < H2:
                    break
                q = o[kk]
                if fill:
                    w = nxt[q]
                    indices[w] = I
                    dx[w, 0] = d
                    r[w] = np.sqrt(d2)
                    nxt[q] = w + 1
                else:
                    indptr[q + 1] += 1
                k += step


def _cross_pairs_1d_sorted(points, nodes, Hn, box):
    """The 1D scatter list by :func:`_scatter_1d` (strategy "sort" of :func:`cross_pairs`)."""
    L = float(box.length[0]) if box is not None else 1.0
    periodic = bool(box.periodic[0]) if box is not None else False
    xp = np.ascontiguousarray(points[:, 0], dtype=float)
    xn = np.ascontiguousarray(nodes[:, 0], dtype=float)
    Hn = np.ascontiguousarray(Hn, dtype=float)
    indptr = np.zeros(xp.shape[0] + 1, dtype=np.int64)
    none_i, none_x, none_r = np.zeros(0, np.int64), np.zeros((0, 1)), np.zeros(0)
    _scatter_1d(xp, xn, Hn, L, periodic, indptr, none_i, none_x, none_r, False)
    np.cumsum(indptr, out=indptr)
    npairs = int(indptr[-1])
    indices, dx, r = _output_arrays(npairs, 1, True)
    _scatter_1d(xp, xn, Hn, L, periodic, indptr, indices, dx, r, True)
    return PairList(indptr, indices, dx, r)


def pairs(x, H, box: Box | None = None, mode: str = "gather", max_cells: int = 1 << 24,
          geometry: bool = True, strategy: str = "auto") -> PairList:
    """Find all pairs within the support radius: a cell list, or in 1D a sort-and-scan.

    Parameters
    ----------
    x : (N, dim) array
        Positions; must be finite, and inside ``box`` on its non-periodic axes.
    H : float or (N,) array
        Support radius (W = 0 for r >= H).
    box : Box, optional
        Domain with periodic axes (minimum image); ``None`` means open boundaries.
    mode : {"gather", "symmetric"}
        ``gather``: j with r_ij < H_i; ``symmetric``: r_ij < max(H_i, H_j), so i sees j iff j sees i.
    geometry : bool
        ``False`` skips storing ``dx`` and ``r`` (they are then ``None``): a cheaper build for
        callers that recompute separations themselves, such as a Verlet list.
    strategy : {"auto", "cells", "sort"}
        ``cells``: the cell list (any dimension, either mode); ``sort`` (1D, symmetric mode):
        sort by position and scan each row to either side, O(N log N + pairs) whatever the
        spread of H (the cell search scans cells of the largest H everywhere: at Sod's contact,
        where H jumps 2x, that is ~10x the candidates), rows sorted by j; ``auto``: ``sort``
        where it applies.  Both give the same rows.

    Returns
    -------
    PairList
        CSR lists including the self pair, dx = x_i - x_j.

    Raises
    ------
    ValueError
        NaN/inf positions, a particle outside a non-periodic box, H >= half a periodic length,
        H of the wrong shape (not a scalar or (N,)), H or a coordinate extent outside
        (1e-150, 1e150) (squared distances would under- or overflow).

    Notes
    -----
    The cell grid has cells at least H/reach wide and at most ``min(max_cells, max(64, 16 N))``
    cells in all (counted in floating point, so no count can overflow); when H is tiny compared
    with the extent the cells are coarser than H, which costs candidates, never pairs.
    """
    if mode not in ("gather", "symmetric"):
        raise ValueError(f"mode must be 'gather' or 'symmetric', got {mode!r}")
    if strategy not in ("auto", "cells", "sort"):
        raise ValueError(f"strategy must be 'auto', 'cells' or 'sort', got {strategy!r}")
    x, H, x3, lo3, L3, per3, dim = _setup(x, H, box)
    sortable = dim == 1 and mode == "symmetric" and x.shape[0] < 2**31
    if strategy == "sort" and not sortable:
        raise ValueError(f"strategy='sort' builds 1D symmetric lists only (dim={dim}, "
                         f"mode={mode!r}); use 'cells' or 'auto'")
    if sortable and strategy != "cells":
        return _pairs_1d_sorted(x, H, box, geometry)
    crit = {"gather": 0, "symmetric": 1}[mode]
    return _run_search(x3, H, x3, H, crit, lo3, L3, per3, dim, max_cells, same=True, geom=geometry)


def _run_search(xq3, Hq, xs3, Hs, crit, lo3, L3, per3, dim, max_cells, same, geom=True):
    nq, ns = xq3.shape[0], xs3.shape[0]
    hs = [Hq.max() if nq and crit < 2 else 0.0, Hs.max() if ns and crit > 0 else 0.0]
    Hmax = max(hs) or 1.0
    # cells of H/reach: a finer grid visits fewer candidates ((2 reach + 1)^d cells of (H/reach)^d)
    reach = 2 if dim < 3 else 1
    ncell = _cell_counts(L3, Hmax, reach, dim, max_cells, max(nq, ns))
    inv_cell = ncell / L3
    cid, order, start = _build_cells(xs3, lo3, inv_cell, ncell)
    xs = np.ascontiguousarray(xs3[order])
    Hss = np.ascontiguousarray(Hs[order])
    if same:
        xq, Hqs, qcell, qrow = xs, Hss, cid, order
    else:
        qcell = _cell_ids(xq3, lo3, inv_cell, ncell)
        qrow = np.argsort(qcell, kind="mergesort")
        qcell = qcell[qrow]
        xq, Hqs = np.ascontiguousarray(xq3[qrow]), np.ascontiguousarray(Hq[qrow])
    indptr = np.zeros(nq + 1, dtype=np.int64)
    args = (xq, Hqs, qcell, qrow, xs, Hss, crit, ncell, reach, L3, per3, order, start, indptr)
    _search(*args, np.zeros(0, dtype=np.int64), np.zeros((0, dim)), np.zeros(0), False, False)
    np.cumsum(indptr, out=indptr)
    npairs = int(indptr[-1])
    indices, dx, r = _output_arrays(npairs, dim, geom)
    _search(*args, indices, dx, r, True, geom)
    if not geom:
        dx = r = None
    return PairList(indptr, indices, dx, r)


# ---------------------------------------------------------------------- output buffers
#: pair lists of at least this many pairs take their arrays from a small pool of buffers that
#: earlier pair lists no longer use: 1e6 points in 2D give 5.1e7 pairs, 1.6 GB of indices, dx
#: and r, and fresh memory costs the kernel a page fault and a zero-fill per page (system time
#: was half the wall time of neighbors.pairs at that size)
POOL_MIN_PAIRS = 1 << 20
#: buffers kept for reuse (the newest ones); a hydro run's Verlet list needs two: the list in
#: use while its successor is built. 0 disables the pool (every list gets fresh memory)
POOL_SIZE = 2
_POOL = []
_POOL_LOCK = threading.Lock()


def _drop(entry):
    """Remove ``entry`` from the pool by identity (``list.remove`` would compare the arrays)."""
    for k, e in enumerate(_POOL):
        if e is entry:
            del _POOL[k]
            return


def _unused(entry):
    """True if no array (or view) outside the pool refers to the entry's buffers."""
    # one reference from the entry's dict, one from getrefcount's argument (no local name may
    # hold the array here: it would count too)
    return all(entry[k] is None or sys.getrefcount(entry[k]) <= 2 for k in ("indices", "dx", "r"))


def _set_hugepage(flag):
    """numpy's madvise(MADV_HUGEPAGE) switch for new large arrays; returns the old setting
    (None where this numpy has no such switch).

    The pooled pair buffers are allocated with it off: where transparent huge pages are in
    ``madvise`` mode the kernel compacts memory on the first touch of an advised array, measured
    at 2.2-2.8 s of system time for 1.6 GB (a 1e6-point 2D list) on the loaded 2-core machine
    against 0.45 s with ordinary pages; the pair arrays are streamed row by row, so huge pages
    buy nothing there.
    """
    try:
        from numpy._core.multiarray import _set_madvise_hugepage
    except ImportError:
        try:
            from numpy.core.multiarray import _set_madvise_hugepage
        except ImportError:
            return None
    return _set_madvise_hugepage(flag)


def _output_arrays(npairs, dim, geom):
    """indices (npairs,), dx (npairs, dim), r (npairs,) (empty when not ``geom``): fresh arrays,
    or views of a pooled buffer no pair list uses any more (same contents semantics: every
    entry is overwritten by the fill pass). A pair list the caller still holds (or any view of
    its arrays) keeps its buffer out of the pool."""
    if npairs < POOL_MIN_PAIRS:
        return (np.empty(npairs, dtype=np.int64), np.empty((npairs if geom else 0, dim)),
                np.empty(npairs if geom else 0))
    if POOL_SIZE < 1:                            # pool disabled: fresh ordinary pages
        with _POOL_LOCK:
            old = _set_hugepage(False)
            try:
                return (np.empty(npairs, dtype=np.int64),
                        np.empty((npairs if geom else 0, dim)), np.empty(npairs if geom else 0))
            finally:
                if old is not None:
                    _set_hugepage(old)
    with _POOL_LOCK:
        best = None
        for entry in _POOL:
            cap = entry["indices"].size
            if (npairs <= cap <= 2 * npairs and (entry["dx"] is not None) == geom
                    and (not geom or entry["dx"].shape[1] == dim) and _unused(entry)):
                if best is None or cap < best["indices"].size:
                    best = entry
        if best is None:
            cap = npairs + npairs // 16          # headroom: the next list is a bit larger
            old = _set_hugepage(False)
            try:
                best = {"indices": np.empty(cap, dtype=np.int64),
                        "dx": np.empty((cap, dim)) if geom else None,
                        "r": np.empty(cap) if geom else None}
            finally:
                if old is not None:
                    _set_hugepage(old)
            _POOL.append(best)
            while len(_POOL) > POOL_SIZE:
                old = next((e for e in _POOL if e is not best and _unused(e)), None)
                if old is None:
                    break
                _drop(old)
        else:                                    # most recently used last
            _drop(best)
            _POOL.append(best)
        indices = best["indices"][:npairs]
        dx = best["dx"][:npairs] if geom else np.empty((0, dim))
        r = best["r"][:npairs] if geom else np.empty(0)
    return indices, dx, r


def release_buffers():
    """Drop the pooled pair-list buffers nobody uses (frees their memory); returns how many."""
    with _POOL_LOCK:
        free = [e for e in _POOL if _unused(e)]
        for e in free:
            _drop(e)
    return len(free)


def cross_pairs(points, nodes, H_nodes, box: Box | None = None, max_cells: int = 1 << 24,
                strategy: str = "auto") -> PairList:
    """For every point, the nodes whose support covers it: |x_p - x_I| < H_I (scatter).

    This is the point-node connectivity of moving-least-squares shape functions, whose weight
    w_I(x) = W(|x - x_I|, H_I) belongs to the node (Belytschko, Lu & Gu 1994).

    Parameters
    ----------
    points : (P, dim) evaluation points
    nodes : (N, dim) node positions
    H_nodes : float or (N,) support radius of each node
    box : Box, optional (periodic axes use the minimum image)
    strategy : {"auto", "cells", "sort"}
        ``cells``: the cell list (any dimension); ``sort`` (1D): sort the points and scan each
        node's support to either side, O((N + P) log P + pairs) whatever the spread of H (the
        cell list scans cells of the largest H at every point: 5.8x slower on a 1D Sod's
        particles and face points, where H varies 8x); ``auto``: ``sort`` in 1D. Both give the
        same pairs and separations.

    Returns
    -------
    PairList
        One row per point; ``indices`` are node indices, ``dx = x_p - x_I``; the ``sort`` rows
        are sorted by node index.
    """
    if strategy not in ("auto", "cells", "sort"):
        raise ValueError(f"strategy must be 'auto', 'cells' or 'sort', got {strategy!r}")
    nodes, Hn, xs3, lo3, L3, per3, dim = _setup(nodes, H_nodes, box, "H_nodes", "node")
    if strategy == "sort" and dim != 1:
        raise ValueError(f"strategy='sort' builds 1D lists only (dim={dim}); use 'cells' or "
                         "'auto'")
    points = as_positions(points, "points")
    if points.shape[1] != dim:
        raise ValueError(f"points have dim {points.shape[1]} but nodes have dim {dim}")
    if box is not None:
        box.check(points, "points")
        points = box.wrap(points)
    else:
        if points.shape[0]:
            lo = np.minimum(points.min(axis=0), lo3[:dim])
            hi = np.maximum(points.max(axis=0), lo3[:dim] + L3[:dim])
            _check_extent(hi - lo, "points and nodes")
            lo3[:dim], L3[:dim] = lo, np.maximum(hi - lo, 1e-300)
    if dim == 1 and strategy != "cells":
        return _cross_pairs_1d_sorted(points, nodes, Hn, box)
    xq3 = np.zeros((points.shape[0], 3))
    xq3[:, :dim] = points
    levels = _support_levels(Hn)
    if len(levels) == 1:
        return _run_search(xq3, np.zeros(points.shape[0]), xs3, Hn, 2, lo3, L3, per3, dim,
                           max_cells, same=False)
    parts = []
    for sel in levels:
        pl = _run_search(xq3, np.zeros(points.shape[0]), np.ascontiguousarray(xs3[sel]),
                         np.ascontiguousarray(Hn[sel]), 2, lo3, L3, per3, dim, max_cells,
                         same=False)
        parts.append((sel, pl))
    return _merge_rows(parts, points.shape[0], dim)


#: the scatter search splits the nodes into levels of support radius (within a factor 2 of one
#: another) once the radii spread more than this: one cell grid per level, each as fine as its
#: radii allow (one grid of the largest radius visits ~4^d times the candidates per halving of
#: H; the efg sharp KH at contrast 10, H spread 3.2: 4.5x faster)
LEVEL_SPREAD = 2.0
#: at most this many levels (smaller radii share the last one)
MAX_LEVELS = 6


def _support_levels(H):
    """Node index sets of the support levels H in (Hmax / 2^(k+1), Hmax / 2^k] (one set when the
    radii spread less than LEVEL_SPREAD)."""
    if H.size == 0:
        return [np.arange(0)]
    hmax, hmin = float(H.max()), float(H.min())
    if not hmax < LEVEL_SPREAD * hmin:
        k = np.minimum(np.floor(np.log2(hmax / H)).astype(np.int64), MAX_LEVELS - 1)
        sets = [np.flatnonzero(k == lev) for lev in range(int(k.max()) + 1)]
        sets = [s_ for s_ in sets if s_.size]
        if len(sets) > 1:
            return sets
    return [np.arange(H.size)]


def _merge_rows(parts, n_rows, dim):
    """One PairList from per-level lists of the same rows ((node subset, list) pairs, indices
    local to the subset): row p holds the pairs of every level, level by level."""
    counts = np.zeros(n_rows, dtype=np.int64)
    for _, pl in parts:
        counts += np.diff(pl.indptr)
    indptr = np.zeros(n_rows + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    npairs = int(indptr[-1])
    indices, dx, r = _output_arrays(npairs, dim, True)
    fill = indptr[:-1].copy()
    for sel, pl in parts:
        _append_rows(fill, pl.indptr, pl.indices, pl.dx, pl.r, sel, indices, dx, r)
    return PairList(indptr, indices, dx, r)


@njit(cache=True)
def _append_rows(fill, indptr, indices, dx, r, sel, out_i, out_dx, out_r):
    """Append each row of one level's list at ``fill[row]`` (advanced), node ids through sel."""
    dim = dx.shape[1]
    for p in range(indptr.shape[0] - 1):
        w = fill[p]
        for k in range(indptr[p], indptr[p + 1]):
            out_i[w] = sel[indices[k]]
            for a in range(dim):
                out_dx[w, a] = dx[k, a]
            out_r[w] = r[k]
            w += 1
        fill[p] = w


# ------------------------------------------------ pair primitives and the H solver
@njit(cache=True, inline="always")
def _sep(x, i, j, L, iL, per, dim):
    """Minimum-image separation x_i - x_j padded to three components (antisymmetric in i, j)."""
    d0 = x[i, 0] - x[j, 0]
    if per[0]:
        d0 -= L[0] * np.rint(d0 * iL[0])
    d1 = 0.0
    d2 = 0.0
    if dim > 1:
        d1 = x[i, 1] - x[j, 1]
        if per[1]:
            d1 -= L[1] * np.rint(d1 * iL[1])
    if dim > 2:
        d2 = x[i, 2] - x[j, 2]
        if per[2]:
            d2 -= L[2] * np.rint(d2 * iL[2])
    return d0, d1, d2


@njit(cache=True, inline="always")
def _vdiff(v, i, j, dim):
    v0 = v[i, 0] - v[j, 0]
    v1 = 0.0
    v2 = 0.0
    if dim > 1:
        v1 = v[i, 1] - v[j, 1]
    if dim > 2:
        v2 = v[i, 2] - v[j, 2]
    return v0, v1, v2


@njit(cache=True, inline="always")
def _powd(h, dim):
    p = h
    for _ in range(dim - 1):
        p *= h
    return p


@njit(parallel=True, cache=True)
def _solve_h(x, H0, Hok, Zt, target, indptr, indices, L, per, kid, vol, tol, maxit, Hout, status, hmax,
             retry=False):
    """Per particle: V_d h^d sum_j Zt_j W(r_ij, h) = target_i by safeguarded Newton from H0_i.

    Stops after the Newton step that is below sqrt(tol) h (quadratic convergence leaves a
    relative error ~ tol).

    With W = sigma h^-d w(r/h) the condition reads V_d sigma sum_j Zt_j w(q_j) = target_i and
    its h-derivative is -(V_d sigma / h) sum_j Zt_j q_j w'(q_j).  hmax_i: the largest iterate
    tried.  status: 0 converged, 1 an iterate left the trusted radius Hok_i (caller rebuilds
    the pair list and retries from the same start, so the iterates never depend on the list),
    2 no convergence in maxit iterations.  ``retry``: solve again only the particles whose
    status is not 0 (after a rebuild: a converged particle's iterates all had their
    neighbours, so its H would come out the same).
    """
    n, dim = x.shape
    iL = 1.0 / L
    c = vol * SIGMA[kid, dim - 1]
    stol = np.sqrt(tol)
    for i in prange(n):
        if retry and status[i] == 0:
            continue
        h = H0[i]
        hmax[i] = h
        lo = 0.0
        hi = np.inf
        st = 2
        for it in range(maxit):
            if h > Hok[i]:
                st = 1
                break
            s = 0.0
            ds = 0.0
            h2 = h * h
            ih = 1.0 / h
            for p in range(indptr[i], indptr[i + 1]):
                j = indices[p]
                d0, d1, d2 = _sep(x, i, j, L, iL, per, dim)
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                if r2 < h2:
                    q = np.sqrt(r2) * ih
                    w, dw = shape(kid, dim, q)
                    s += Zt[j] * w
                    ds += Zt[j] * q * dw
            f = c * s - target[i]
            df = -c * ds * ih
            if f > 0.0:
                hi = min(hi, h)
            else:
                lo = max(lo, h)
            # Newton is quadratic here: a step below sqrt(tol) h leaves an error ~ tol h
            if df > 0.0 and abs(f) <= stol * h * df:
                h = h - f / df
                st = 0
                break
            hn = h - f / df if df > 0.0 else 2.0 * h
            if hn > 2.0 * h:
                hn = 2.0 * h
            if hn < 0.5 * h:
                hn = 0.5 * h
            if not (hn > lo and hn < hi):
                hn = 2.0 * h if hi == np.inf else 0.5 * (lo + hi)
            h = hn
            if h > hmax[i]:
                hmax[i] = h
        if st == 0 and h > Hok[i]:
            st = 1
        Hout[i] = h
        status[i] = st



def _check_coincident(pl, x, n_ngb, own):
    """ValueError naming the first pair of distinct particles at zero separation (O(npairs))."""
    rows = pl.rows()
    same = (pl.r == 0.0) & (rows != pl.indices)
    if same.any():
        k = int(np.flatnonzero(same)[0])
        i, j = int(rows[k]), int(pl.indices[k])
        ngroup = int(np.count_nonzero(same[pl.indptr[i]:pl.indptr[i + 1]])) + 1
        nall = int(np.count_nonzero(same)) // 2
        if ngroup * own >= n_ngb:
            why = (f"together they count {ngroup * own:.4g} >= n_ngb = {n_ngb} at every H, so H "
                   "would shrink towards zero")
        else:
            why = "a duplicate is one point counted twice in every kernel sum"
        raise ValueError(
            f"adaptive_H: particles {i} and {j} coincide at x = {x[i].tolist()} ({ngroup} "
            f"particles at that point, {nall} coincident pairs in all): {why}; remove the "
            "duplicates (e.g. np.unique(x, axis=0)) or displace them")


def adaptive_H(x, n_ngb: float, box: Box | None = None, kernel: str = "cubic", H0=None,
               max_iter: int = 20) -> np.ndarray:
    """Support radii H_i giving each particle ``n_ngb`` kernel-weighted neighbours.

    Solves, per particle, the smooth neighbour-number condition of Springel & Hernquist 2002
    (eq. 6, with H the support radius)

        V_d H_i^d  sum_j W(r_ij, H_i) = N_ngb,

    V_d the unit-ball volume (2, pi, 4 pi/3), i.e. the kernel-weighted number of neighbours inside H_i.

    Parameters
    ----------
    x : (N, dim) positions
    n_ngb : target neighbour number (> 1)
    box : Box, optional
    kernel : kernel name
    H0 : initial guess (scalar or (N,)); default from the mean number density

    Raises
    ------
    ValueError
        ``n_ngb`` not above the kernel's self-count V_d sigma_d w(0) (a lone particle's own
        contribution, e.g. 5.71 for the 2D cubic spline: no H reaches a smaller count), or not
        below N; exactly coincident particles (they would otherwise get H -> 0 silently: the
        message names them; remove duplicates first); no convergence.
    """
    x = as_positions(x)
    n, dim = x.shape
    try:
        ok_ngb = bool(n_ngb > 1) and np.isfinite(n_ngb)
    except TypeError:
        ok_ngb = False
    if not ok_ngb:
        raise ValueError(f"n_ngb must be a finite number above 1, got {n_ngb!r}")
    if n_ngb >= n:
        raise ValueError(f"n_ngb = {n_ngb} needs more than {n} particles")
    kernel = _kernels.name_of(kernel, dim)
    kid = _kernels.kernel_id(kernel)
    vol = _kernels.unit_ball_volume(dim)
    own = float(vol * _kernels.SIGMA[kid, dim - 1] * _kernels.shape(kid, dim, 0.0)[0])
    if not n_ngb > own:
        raise ValueError(f"n_ngb = {n_ngb} is not above {own:.4g}, what a lone particle contributes "
                         f"to its own kernel-weighted count ({kernel}, {dim}D) at any H: no H can "
                         f"give it; use n_ngb > {own:.4g}")
    if H0 is None:
        if box is not None:
            V = box.volume
        else:
            ext = np.ptp(x, axis=0)
            V = float(np.prod(np.where(ext > 0, ext, 1.0)))
        H0 = (n_ngb * V / (n * vol)) ** (1.0 / dim)
    H = _support_radii(H0, n, "H0").copy()
    Hs = 1.3 * H
    if box is not None:
        Hs = np.minimum(Hs, 0.499 * box.length[box.periodic].min()) if box.periodic.any() else Hs
    L = np.ones(3)
    per = np.zeros(3, dtype=np.bool_)
    if box is not None:
        L[:dim], per[:dim] = box.length, box.periodic
    target = np.full(n, float(n_ngb))
    ones = np.ones(n)
    Hout, hmax = np.empty(n), np.empty(n)
    status = np.zeros(n, dtype=np.int64)
    for it in range(max_iter):
        pl = pairs(x, Hs, box=box, mode="gather", geometry=it == 0)
        if it == 0:
            _check_coincident(pl, x, n_ngb, own)
        # the engine's H solver (meshless.hydro uses it too), Newton to a relative step of 1e-13
        _solve_h(x, H, Hs, ones, target, pl.indptr, pl.indices, L, per, kid, vol, 1e-26, 60,
                 Hout, status, hmax, it > 0)
        if np.any(status == 2):
            raise ValueError(f"adaptive_H did not converge for {int((status == 2).sum())} "
                             "particles; check for isolated or coincident particles")
        bad = status == 1
        if not bad.any():
            return Hout
        Hs = np.where(bad, np.maximum(1.5 * Hs, 1.1 * hmax), Hs)
        if box is not None and box.periodic.any():
            lim = 0.499 * box.length[box.periodic].min()
            if np.any(Hs[bad] > lim):
                raise ValueError(f"n_ngb = {n_ngb} needs H larger than half the periodic box ({lim:.4g}); "
                                 "use fewer neighbours or more particles")
            Hs = np.minimum(Hs, lim)
    raise ValueError(f"adaptive_H did not converge for {int(bad.sum())} particles after {max_iter} "
                     "search enlargements; check for isolated particles")
