"""A Verlet pair list with a skin, reused across steps, and the adaptive-H solve on it.

The list is built by :func:`meshless.neighbors.pairs` (symmetric mode) with search radii
Hs_i = (1 + skin) H_i.  After particles moved by at most d (minimum image), every pair with
r_ij < max(H_i, H_j) is still in the list as long as H_k + 2 d <= Hs_k for every k (a pair
missing from the list had r >= max(Hs_i, Hs_j) when it was built).  H is re-solved every step
from the target neighbour number, warm-started from the previous H; a Newton iterate that
leaves the trusted radius Hs_k - 2 d triggers a rebuild and a retry from the same start, so
the solution never depends on when the list was built (needed for bitwise restarts).
"""
from __future__ import annotations

import numba
import numpy as np
from numba import njit

from meshless import kernels as _kernels
from meshless import neighbors
from meshless.errors import Breakdown
from meshless.hydro.pairkernels import (_NO_MIR, Pairs, _box_arrays, _displacement2, _solve_h,
                                        pair_scratch)


@njit(cache=True)
def _sort_rows_and_transpose(indptr, indices):
    """Rows of a symmetric CSR pattern sorted by column, and its transpose map.

    Returns (sorted indices, tr) with tr[p] the position of the mirror entry: if entry p of
    row i is j, entry tr[p] of row j is i.  Both by counting passes in row order (the
    transpose of a symmetric pattern is the pattern with sorted rows), O(pairs).
    """
    n = indptr.shape[0] - 1
    out = np.empty_like(indices)
    fill = indptr[:-1].copy()
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if fill[j] >= indptr[j + 1]:
                raise ValueError("pair list is not symmetric (a row holds j whose row lacks i)")
            out[fill[j]] = i
            fill[j] += 1
    tr = np.empty_like(indices)                 # int32 while the list has < 2^31 entries
    fill[:] = indptr[:-1]
    for i in range(n):
        for p in range(indptr[i], indptr[i + 1]):
            j = out[p]
            tr[p] = fill[j]
            fill[j] += 1
    return out, tr


class VerletList:
    """Symmetric CSR pair list with skin for a fixed box and dimension.

    Parameters
    ----------
    box : Box or None
    dim : int
    skin : float
        Relative search margin, Hs = (1 + skin) H.
    """

    def __init__(self, box, dim, skin=0.15):
        if not skin >= 0:
            raise ValueError(f"skin = {skin!r} must be >= 0 (e.g. 0.15)")
        self.box = box
        self.dim = dim
        self.skin = float(skin)
        self.L, self.per = _box_arrays(box, dim)
        self.indptr = None
        self.indices = None
        self.tr = None          # transpose map: entry tr[p] of row j mirrors entry p (j) of row i
        self._dw = np.empty(0)  # per-pair w'(r/H_i) of the last density pass (compiled passes)
        self.x0 = None
        self.Hs = None
        self.builds = 0
        if box is not None and box.periodic.any():
            self.Hcap = 0.499 * float(box.length[box.periodic].min())
        else:
            self.Hcap = np.inf

    # -------------------------------------------------------------- state for checkpoints
    def get_state(self):
        if self.indptr is None:
            return None
        return {"indptr": self.indptr, "indices": self.indices, "x0": self.x0, "Hs": self.Hs,
                "builds": self.builds}

    def set_state(self, st):
        if st is None:
            return
        self.indptr, self.indices = st["indptr"], st["indices"]
        self.x0, self.Hs, self.builds = st["x0"], st["Hs"], int(st["builds"])
        self.indices, self.tr = _sort_rows_and_transpose(self.indptr, self.indices)

    def compiled(self, mirror=None, stored=False):
        """The list as the compiled passes take it (:data:`meshless.hydro.pairkernels.Pairs`):
        the per-pair kernel-derivative buffer grown with the list, and the each-pair-once
        scratch when numba runs one thread (``mirror``: force it on or off). ``stored``: the
        buffer holds two entries per pair (the kernel value and its derivative of a first
        density pass, which ydisph's relaxation reuses in its last pass;
        :func:`meshless.hydro.sph.volume_element._density`)."""
        npairs = self.indices.shape[0]
        need = 2 * npairs if stored else npairs
        if self._dw.shape[0] < need:
            self._dw = np.empty(int(1.25 * need) + 16)
        if mirror is None:
            mirror = numba.get_num_threads() == 1
        tr = self.tr if self.tr is not None else np.empty(0, dtype=np.int32)
        return Pairs(self.indptr, self.indices, tr, self._dw[:need],
                     pair_scratch(npairs) if mirror and tr.shape[0] else _NO_MIR, self.L, self.per)

    # -------------------------------------------------------------------------- building
    def build(self, x, H):
        Hs = np.minimum((1.0 + self.skin) * np.asarray(H, float), self.Hcap)
        pl = neighbors.pairs(x, Hs, box=self.box, mode="symmetric", geometry=False)
        self.indptr = pl.indptr
        self.indices = pl.indices.astype(np.int32) if pl.indices.size < 2**31 else pl.indices
        self.indices, self.tr = _sort_rows_and_transpose(self.indptr, self.indices)
        self.x0 = np.array(x)
        self.Hs = Hs
        self.builds += 1

    def max_displacement(self, x):
        if self.x0 is None or self.x0.shape != x.shape:
            return np.inf
        return float(np.sqrt(np.max(_displacement2(x, self.x0, self.L, self.per)))) if x.size else 0.0

    def trusted(self, x):
        """Radii within which the list is complete for each particle: Hs_i - d_i - d_max.

        d_i is particle i's displacement since the build, d_max the largest.  A pair missing
        from the list had r0 >= max(Hs_i, Hs_j), so now r >= r0 - d_i - d_j >= Hs_i - d_i -
        d_max: every iterate H_i below the trusted radius sees all its neighbours, and so does
        every pass over pairs with r < max(H_i, H_j) (the same bound from j's side).  A particle
        at rest keeps twice the margin of the bound Hs_i - 2 d_max.
        """
        if self.x0 is None or self.x0.shape != x.shape:
            return np.full(x.shape[0], -np.inf)
        if not x.size:
            return self.Hs.copy()
        d2 = _displacement2(x, self.x0, self.L, self.per)
        return self.Hs - np.sqrt(d2) - float(np.sqrt(np.max(d2)))

    def ensure(self, x, H):
        """Make the list complete for supports H (rebuild when needed). Returns True if rebuilt."""
        if self.indptr is None or np.any(H > self.trusted(x)):
            self.build(x, H)
            return True
        return False

    # ------------------------------------------------------------------------- adaptive H
    def rebuild_radii(self, status, hmax, Hout):
        """Supports to rebuild around after a solve whose iterates (largest ``hmax``, last
        ``Hout``) left the trusted radius (``status`` 1): every iterate tried, and half as much
        again where they left the old search radius itself (H is growing fast there; a
        particle that only ran out of margin because particles moved gets the usual skin, so
        a rebuild does not inflate the whole list)."""
        grow = (status == 1) & (hmax > self.Hs)
        return np.where(grow, 1.5 * hmax, np.maximum(hmax, Hout))

    def solve_H(self, x, H0, n_ngb, kid, Zt=None, tol=1e-10, maxit=60, max_rebuilds=30):
        """H_i with V_d H_i^d sum_j Zt_j W(r_ij, H_i) = n_ngb Zt_i.

        The h-constraint of Springel & Hernquist 2002 (sec. 2) with H the support radius.

        ``Zt=None`` means Zt = 1 (the number-density definition of
        :func:`meshless.neighbors.adaptive_H`).  Newton from ``H0``; the pair list is rebuilt
        (larger search radii where needed) until every iterate stayed inside the trusted radius.
        """
        n, dim = x.shape
        if Zt is None:
            Zt = np.ones(n)
            target = np.full(n, float(n_ngb))
        else:
            target = float(n_ngb) * Zt
        vol = _kernels.unit_ball_volume(dim)
        H0 = np.asarray(H0, dtype=float)
        Hout = np.empty(n)
        status = np.empty(n, dtype=np.int64)
        if self.indptr is None:
            self.build(x, H0)
        hmax = np.empty(n)
        for attempt in range(max_rebuilds):
            Hok = self.trusted(x)
            _solve_h(x, H0, Hok, Zt, target, self.indptr, self.indices, self.L, self.per, kid,
                     vol, tol, maxit, Hout, status, hmax, attempt > 0)
            if np.any(status == 2):
                i = int(np.flatnonzero(status == 2)[0])
                raise Breakdown(f"smoothing-length iteration did not converge for particle {i} "
                                f"(x={x[i].tolist()}, H0={H0[i]!r}, last H={Hout[i]!r}); check for "
                                "isolated or coincident particles", particle=i, quantity="H",
                                value=float(Hout[i]))
            bad = status == 1
            if not bad.any():
                return Hout
            # rebuild around every iterate tried (so the same iterates fit next time), with
            # extra room for the particles that left their trusted radius
            if np.all(self.Hs[bad] >= self.Hcap * 0.999):
                i = int(np.flatnonzero(bad)[0])
                raise Breakdown(f"particle {i} needs H larger than half the periodic box "
                                f"({self.Hcap:.4g}) for {n_ngb} neighbours: use fewer neighbours "
                                "or more particles", particle=i, quantity="H",
                                value=float(Hout[i]))
            self.build(x, self.rebuild_radii(status, hmax, Hout))
        i = int(np.flatnonzero(status == 1)[0])
        raise Breakdown(f"could not bracket H for particle {i} after {max_rebuilds} pair-list "
                        f"rebuilds (x={x[i].tolist()}, H={Hout[i]!r}); is it isolated?",
                        particle=i, quantity="H", value=float(Hout[i]))
