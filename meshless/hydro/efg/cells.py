r"""Conforming nodal cells and the SCNI face operator of the EFG hydro scheme.

Stabilised conforming nodal integration (SCNI; Chen, Wu, Yoon & You 2001, IJNME 50, 435,
sec. 3, the strain smoothing; equation numbers not checked against the paper) replaces the
gradient of a shape function at node-integration point K by its average over a cell Omega_K of
a conforming partition (cells that tile the domain without gaps or overlaps), written as a
boundary integral (their smoothed gradient):

    b_IK = integral over the boundary of Omega_K of phi_I(y) n(y) dS         (vector, per axis)

so that the smoothed divergence of a field v^h = sum_I phi_I c_I over the cell is
D_K = sum_I c_I . b_IK = integral over the boundary of Omega_K of v^h . n.

The cells here are the 1D midpoint cells and the Voronoi cells of the particles (2D from
``scipy.spatial.Delaunay``, the Voronoi edges joining circumcentres; 3D from
``scipy.spatial.Voronoi``; periodic by image points). Each face f between cells K (owner) and L
(neighbour) carries quadrature points y_q with vector weights w_q n_q (summing to the face's
area vector |f| n_f, n_f from K to L); the operator is

    B_a = S_a Psi,   S_a[K_f, q] = + w_q n_q,a,   S_a[L_f, q] = - w_q n_q,a,   Psi[q, I] = phi_I(y_q).

Two identities follow whatever the quadrature (docs/methods/efg-hydro.md):

* sum_I b_IK = sum_{f of K} +-|f| n_f = 0 (a closed cell; sum_I phi_I = 1): exact momentum;
* sum_K b_IK = 0 (each column of S_a sums to zero bitwise: a face enters its two cells with
  opposite signs): uniform pressure exerts no force, on any disordered periodic set.

Linear fields are integrated exactly by the face rules used (1 point in 1D, 2-point Gauss on
2D edges, a fan of triangles with the 3-point edge-midpoint rule on 3D faces), so D_K of a
linear velocity is its exact divergence times |Omega_K| (the SCNI patch test).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["Faces", "SurfaceFaces", "cells", "face_operator", "vacuum_generators"]

#: free surfaces (2D; 3D below): a vacuum generator is put at x_K + l_K e for each of
#: ``VACUUM_DIRECTIONS`` directions e where no particle lies within ``VACUUM_CLEAR`` l_K of it (docs/methods/efg-hydro.md
#: sec. 7.1)
VACUUM_DIRECTIONS = 8
VACUUM_CLEAR = 0.9
#: 3D: 26 directions (to the neighbours of a cube) and a wider clearance, since the voids of a
#: 3D lattice are larger (its cube centres lie 0.87 spacings from the nearest particles; a
#: candidate along a body diagonal inside the fluid lies 0.73 spacings from one)
VACUUM_CLEAR_3D = 0.98
#: ... and a cell still reaching farther than ``VACUUM_OPEN`` l_K from its generator (a vertex at
#: the centre of an empty circle that large) gets one more, toward its farthest vertex (at most
#: ``VACUUM_ROUNDS`` rounds); a cell reaching beyond ``VACUUM_FAR`` l_K after them is refused
VACUUM_OPEN = 1.25
VACUUM_FAR = 2.0
VACUUM_ROUNDS = 4


@dataclass
class Faces:
    """The faces of a conforming periodic cell partition.

    Attributes
    ----------
    owner, neigh : (nf,) int64
        Cells (particles) on the two sides; the normal points from ``owner`` to ``neigh``.
    area : (nf,) float
        Face measure |f| (1 in 1D, edge length in 2D, polygon area in 3D).
    normal : (nf, dim) float
        Unit normal from owner to neighbour.
    sep : (nf,) float
        Distance between the two generators (minimum image): for Voronoi faces the face is
        their perpendicular bisector, at sep/2 from each.
    qp : (nq, dim) float
        Face quadrature points (wrapped into the box).
    qface : (nq,) int64
        Face of each quadrature point.
    qn : (nq, dim) float
        Quadrature weight times the outward normal of the owner's cell at each point (the
        weights of a face sum to its area vector |f| n_f; exact closure: the area vectors of a
        cell sum to zero up to round-off).
    volume : (N,) float
        Cell volumes |Omega_K| = sum_{f of K} |f| sep_f / (2 dim).
    vpts : (nv, dim) float or None
        2D only: the Voronoi vertices (circumcentres) that end the faces, wrapped into the box
        (the corners of the subcells, :mod:`meshless.hydro.efg.subcells`).
    fvert : (nf, 2) int64 or None
        2D only: the two vertices of each face (rows of ``vpts``).
    frel : (nf, 2, 2, dim) float or None
        2D only: ``frel[f, s, j]`` = vertex j of face f minus the generator of side s (0: owner,
        1: neighbour), in the frame where the face was built (no wrapping).
    surface : SurfaceFaces or None
        2D/3D with a free surface (``cells(..., free_surface=...)``): the faces between cells and
        vacuum generators, which ``owner``/``neigh`` do not list; None otherwise.
    """

    owner: np.ndarray
    neigh: np.ndarray
    area: np.ndarray
    normal: np.ndarray
    sep: np.ndarray
    qp: np.ndarray
    qface: np.ndarray
    qn: np.ndarray
    volume: np.ndarray
    vpts: np.ndarray | None = None
    fvert: np.ndarray | None = None
    frel: np.ndarray | None = None
    surface: "SurfaceFaces | None" = None
    #: 3D with a free surface: per cell, the distance to its farthest vertex and its direction
    farthest: tuple | None = None

    @property
    def n_faces(self) -> int:
        return self.owner.size


@dataclass
class SurfaceFaces:
    """The free-surface faces of a cell partition (2D, 3D): faces between a particle's cell and a
    vacuum generator (a point that is not a particle: the cell is cut there, and the region
    beyond is vacuum, p = 0). Each belongs to one cell only.

    Attributes as :class:`Faces` (``owner`` the cell, ``normal`` outward, ``sep`` twice the
    distance of the face from the generator, ``qp``/``qface``/``qn`` its quadrature), plus
    ``fvert`` (ns, 2) (rows of the parent's ``vpts``), ``frel`` (ns, 2, dim) (the two vertices
    relative to the owner; both empty in 3D, which has no subcells) and ``generators`` (nv,
    dim), the vacuum generators.
    """

    owner: np.ndarray
    area: np.ndarray
    normal: np.ndarray
    sep: np.ndarray
    qp: np.ndarray
    qface: np.ndarray
    qn: np.ndarray
    fvert: np.ndarray
    frel: np.ndarray
    generators: np.ndarray

    @property
    def n_faces(self) -> int:
        return self.owner.size


def _check_periodic(box, dim):
    if box is None or box.dim != dim or not np.all(box.periodic):
        raise ValueError("efg cells need a box periodic on every axis (the problems' mirrored "
                         "'periodic' boundary); walls and open boundaries are not supported: "
                         "use boundary='periodic'")


def _cells_1d(x, box, free=False):
    """Midpoint cells on a periodic line: faces between cyclically consecutive particles.

    ``free``: a gap wider than (1 + ``VACUUM_CLEAR``) times the larger nearest-neighbour
    distance l of its two particles is vacuum (the 2D rule of :func:`vacuum_generators` on a
    line): no face across it, and each of the two cells ends l/2 beyond its particle at a
    surface face (``Faces.surface``; generators at x_K +- l_K)."""
    n = x.shape[0]
    L = float(box.length[0])
    xw = box.wrap(x)[:, 0]
    order = np.argsort(xw, kind="stable")
    K = order
    R = np.roll(order, -1)
    sep = np.mod(xw[R] - xw[K], L)
    if n < 3 or np.any(sep <= 0.0):
        raise ValueError("efg 1D cells: two particles coincide (or fewer than 3 particles); the "
                         "flow collapsed particles onto each other: lower cfl or raise the viscosity")
    surface = None
    if free:
        # the nearest-neighbour distance of each particle (sorted order: the smaller gap)
        gap_left = np.roll(sep, 1)
        l_sorted = np.minimum(sep, gap_left)
        l = np.empty(n)
        l[order] = l_sorted
        vac = sep > (1.0 + VACUUM_CLEAR) * np.maximum(l[K], l[R])
        if vac.all():
            raise ValueError("efg 1D free surface: every gap is vacuum (no two particles "
                             "are neighbours); the particles are too sparse for cells")
        sK, sR = K[vac], R[vac]
        owner = np.concatenate([sK, sR]).astype(np.int64)
        nrm = np.concatenate([np.ones(sK.size), -np.ones(sR.size)])[:, None]
        ls = l[owner]
        gens = xw[owner] + nrm[:, 0] * ls
        ns = owner.size
        surface = SurfaceFaces(owner=owner, area=np.ones(ns), normal=nrm, sep=ls,
                               qp=box.wrap((xw[owner] + 0.5 * nrm[:, 0] * ls)[:, None]),
                               qface=np.arange(ns, dtype=np.int64), qn=nrm.copy(), fvert=None,
                               frel=None, generators=box.wrap(gens[:, None]))
        K, R, sep = K[~vac], R[~vac], sep[~vac]
    qp = box.wrap((xw[K] + 0.5 * sep)[:, None])
    nf = K.size
    vol = np.zeros(n)
    np.add.at(vol, K, 0.5 * sep)
    np.add.at(vol, R, 0.5 * sep)
    if surface is not None:
        np.add.at(vol, surface.owner, 0.5 * surface.sep)
    return Faces(owner=K.astype(np.int64), neigh=R.astype(np.int64), area=np.ones(nf),
                 normal=np.ones((nf, 1)), sep=sep, qp=qp, qface=np.arange(nf, dtype=np.int64),
                 qn=np.ones((nf, 1)), volume=vol, surface=surface)


def _images(x, box, margin):
    """Original points followed by their periodic images within ``margin`` of the box."""
    dim = x.shape[1]
    lo, hi, L = box.lo, box.hi, box.length
    pts, idx = [x], [np.arange(x.shape[0])]
    for s in itertools.product((-1, 0, 1), repeat=dim):
        if not any(s):
            continue
        y = x + np.asarray(s, float) * L
        keep = np.all((y >= lo - margin) & (y <= hi + margin), axis=1)
        pts.append(y[keep])
        idx.append(np.flatnonzero(keep))
    return np.concatenate(pts), np.concatenate(idx)


def _order_polygon(V, normal):
    """Vertices of a planar convex polygon sorted by angle around their centroid."""
    c = V.mean(axis=0)
    a = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, a)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    d = V - c
    return V[np.argsort(np.arctan2(d @ e2, d @ e1))]


def _keep_rule(ea, eb, n, orig):
    """Of the Delaunay edges / Voronoi ridges (ea, eb) between extended points, the ones to keep:
    each physical face once, seen from the cell of its lower-index original generator.

    Returns (index of kept entries, owner extended index, neighbour extended index)."""
    ia, ib = ea < n, eb < n
    oa, ob = orig[ea], orig[eb]
    if np.any((oa == ob) & (ia | ib)):
        raise ValueError("efg Voronoi cells: a particle neighbours its own periodic image; the "
                         "box holds too few particles across")
    fwd = ia & (oa < ob)
    bwd = ib & (ob < oa)
    keep = np.flatnonzero(fwd | bwd)
    pa = np.where(fwd[keep], ea[keep], eb[keep])
    pb = np.where(fwd[keep], eb[keep], ea[keep])
    return keep, pa, pb


def _inside(centres, R, box, margin):
    return bool(np.all(np.all(centres - R[:, None] >= box.lo - margin, axis=1)
                       & np.all(centres + R[:, None] <= box.hi + margin, axis=1)))


def _finish(x, box, P, orig, pa, pb, area, qp, qface, qn):
    n, dim = x.shape
    owner, neigh = orig[pa], orig[pb]
    dvec = P[pb] - P[pa]
    sep = np.linalg.norm(dvec, axis=1)
    vol = np.zeros(n)
    contrib = area * sep / (2.0 * dim)
    np.add.at(vol, owner, contrib)
    np.add.at(vol, neigh, contrib)
    return Faces(owner=owner.astype(np.int64), neigh=neigh.astype(np.int64), area=area,
                 normal=dvec / sep[:, None], sep=sep, qp=box.wrap(qp),
                 qface=qface.astype(np.int64), qn=qn, volume=vol)


def _cells_2d(x, box, vac=None):
    """Periodic Voronoi cells in 2D from the Delaunay triangulation (scipy.spatial.Delaunay) of
    the points and their images: the Voronoi edge dual to Delaunay edge (K, L) joins the
    circumcentres of the two triangles sharing it. ``vac`` (nv, 2): vacuum generators, points
    that take part in the triangulation but own no cell; the edges between a particle and one
    of them are the free-surface faces (``Faces.surface``)."""
    from scipy.spatial import Delaunay

    n = x.shape[0]
    xw = box.wrap(x)
    vw = None if vac is None or len(vac) == 0 else box.wrap(np.asarray(vac, float))
    margin = 4.0 * (box.volume / n) ** 0.5
    half = 0.5 * float(box.length.min())
    while True:
        margin = min(margin, half)
        P, orig = _images(xw, box, margin)
        nn = P.shape[0]                       # P[:nn]: particles and images; P[nn:]: vacuum
        if vw is not None:
            Pv, _ = _images(vw, box, margin)
            P = np.concatenate([P, Pv])
            orig = np.concatenate([orig, np.full(Pv.shape[0], -1)])
        try:
            tri = Delaunay(P)
        except Exception as exc:  # qhull errors (coincident points, ...)
            raise ValueError(f"efg Voronoi cells failed ({exc}); particles may coincide: lower "
                             "cfl or raise the viscosity") from None
        S = tri.simplices
        nb = tri.neighbors
        A, B, C = P[S[:, 0]], P[S[:, 1]], P[S[:, 2]]
        b, c = B - A, C - A
        d = 2.0 * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0])
        b2, c2 = (b * b).sum(1), (c * c).sum(1)
        with np.errstate(divide="ignore", invalid="ignore"):
            # flat triangles (collinear hull points of a lattice) only occur among images
            cc = A + np.stack([c[:, 1] * b2 - b[:, 1] * c2, b[:, 0] * c2 - c[:, 0] * b2],
                              axis=1) / d[:, None]
        touch = np.any(S < n, axis=1)
        R = np.linalg.norm(cc[touch] - A[touch], axis=1)
        if vw is None:
            hull = np.any(nb[touch] < 0)
        else:
            # the vacuum generators may be the hull: a cell is open only if its particle is on it
            hull = bool(np.any(tri.convex_hull < n))
        if not hull and _inside(cc[touch], R, box, margin):
            break
        if margin >= half:
            raise ValueError("efg Voronoi cells: the periodic images do not close every cell "
                             "even with a margin of half the box; too few particles")
        margin *= 2.0
    # Delaunay edges: in triangle t the edge opposite local vertex j, shared with nb[t, j]
    T = S.shape[0]
    t = np.repeat(np.arange(T), 3)
    j = np.tile(np.arange(3), T)
    s_ = nb[t, j]
    ea = S[t, (j + 1) % 3]
    eb = S[t, (j + 2) % 3]
    one = (s_ > t)                       # each interior edge once (hull edges only between images)
    t, s_, ea, eb = t[one], s_[one], ea[one], eb[one]
    if vw is not None:
        va, vb = ea >= nn, eb >= nn
        both = ~va & ~vb
        # a surface face: an original particle and a vacuum generator (or its image)
        sf = (va & (eb < n)) | (vb & (ea < n))
        ts, ss = t[sf], s_[sf]
        so = np.where(va[sf], eb[sf], ea[sf])
        sg = np.where(va[sf], ea[sf], eb[sf])
        t, s_, ea, eb = t[both], s_[both], ea[both], eb[both]
    keep, pa, pb = _keep_rule(ea, eb, n, orig)
    v0, v1 = cc[t[keep]], cc[s_[keep]]
    area, qp, qface, qn = _edges(v0, v1, P[pb] - P[pa])
    nf = keep.size
    fc = _finish(x, box, P, orig, pa, pb, area, qp, qface, qn)
    # the face end points (Voronoi vertices) for the subcells: unique triangles, and each
    # vertex relative to both generators in the face's own frame
    tri = [t[keep], s_[keep]]
    if vw is not None:
        tri += [ts, ss]
    uniq, inv = np.unique(np.concatenate(tri), return_inverse=True)
    fc.vpts = box.wrap(cc[uniq])
    fc.fvert = inv[:2 * nf].reshape(2, nf).T.astype(np.int64)
    frel = np.empty((nf, 2, 2, 2))
    for sd, gen in enumerate((P[pa], P[pb])):
        frel[:, sd, 0] = v0 - gen
        frel[:, sd, 1] = v1 - gen
    fc.frel = frel
    if vw is not None:
        ns = so.size
        w0, w1 = cc[ts], cc[ss]
        dvec = P[sg] - P[so]
        sep = np.linalg.norm(dvec, axis=1)
        sarea, sqp, sqface, sqn = _edges(w0, w1, dvec)
        owner = orig[so].astype(np.int64)
        np.add.at(fc.volume, owner, sarea * sep / 4.0)
        srel = np.stack([w0 - P[so], w1 - P[so]], axis=1)
        fc.surface = SurfaceFaces(owner=owner, area=sarea, normal=dvec / sep[:, None], sep=sep,
                                  qp=box.wrap(sqp), qface=sqface, qn=sqn,
                                  fvert=inv[2 * nf:].reshape(2, ns).T.astype(np.int64),
                                  frel=srel, generators=vw)
    return fc


def _edges(v0, v1, dvec):
    """Length, 2-point Gauss points, their faces and weighted normals (oriented along dvec) of
    the 2D faces from v0 to v1."""
    e = v1 - v0
    an = np.stack([e[:, 1], -e[:, 0]], axis=1)            # |e| times a unit normal of the edge
    an *= np.where((an * dvec).sum(1) < 0.0, -1.0, 1.0)[:, None]
    area = np.linalg.norm(e, axis=1)
    g = 0.5 / np.sqrt(3.0)
    nf = v0.shape[0]
    qp = np.concatenate([v0 + (0.5 - g) * e, v0 + (0.5 + g) * e])
    qface = np.concatenate([np.arange(nf), np.arange(nf)])
    qn = np.concatenate([0.5 * an, 0.5 * an])
    return area, qp, qface, qn


def _directions(dim):
    """The directions of the vacuum generators: ``VACUUM_DIRECTIONS`` angles in 2D, the 26
    directions to the neighbours of a cube in 3D."""
    if dim == 2:
        ang = 2.0 * np.pi * np.arange(VACUUM_DIRECTIONS) / VACUUM_DIRECTIONS
        return np.stack([np.cos(ang), np.sin(ang)], axis=1)
    e = np.array([s for s in itertools.product((-1.0, 0.0, 1.0), repeat=3) if any(s)])
    return e / np.linalg.norm(e, axis=1)[:, None]


def vacuum_generators(x, box, l):
    """The vacuum generators of a free surface (2D, 3D; docs/methods/efg-hydro.md sec. 7.1): for
    each particle K and each direction e (``VACUUM_DIRECTIONS`` in 2D, 26 in 3D), the point x_K + l_K e where
    no particle lies closer than ``VACUUM_CLEAR`` l_K (K itself is at l_K). The bisector of
    K and its generator cuts K's cell half a spacing beyond it. Duplicates (closer than l/2 to an
    earlier one) are dropped. Returns (nv, dim), wrapped into the box."""
    n, dim = x.shape
    e = _directions(dim)
    cand = (x[:, None, :] + l[:, None, None] * e[None]).reshape(-1, dim)
    lc = np.repeat(l, e.shape[0])
    return _clear(x, box, cand, lc, VACUUM_CLEAR if dim == 2 else VACUUM_CLEAR_3D)


def _clear(x, box, cand, lc, clear, existing=None):
    """The candidates with no particle closer than clear * lc, none closer than lc / 2 to an
    existing generator, and without near-duplicates among themselves (the first one kept)."""
    from scipy.spatial import cKDTree

    size = box.length
    top = np.nextafter(size, 0)
    tree = cKDTree(np.clip(box.wrap(x) - box.lo, 0.0, top), boxsize=size)
    cw = np.clip(box.wrap(cand) - box.lo, 0.0, top)
    d, _ = tree.query(cw)
    ok = d >= clear * lc
    if existing is not None and len(existing):
        d2, _ = cKDTree(np.clip(box.wrap(existing) - box.lo, 0.0, top), boxsize=size).query(cw)
        ok &= d2 >= 0.5 * lc
    ok = np.flatnonzero(ok)
    if ok.size == 0:
        return np.zeros((0, x.shape[1]))
    pts, lk = cw[ok], lc[ok]
    vt = cKDTree(pts, boxsize=size)
    drop = np.zeros(ok.size, bool)
    for i, js in enumerate(vt.query_ball_point(pts, 0.5 * lk)):
        if not drop[i]:
            for jj in js:
                if jj > i:
                    drop[jj] = True
    return pts[~drop] + box.lo


def _free_cells(x, box, l):
    """Cells cut by a free surface (2D, 3D): the Voronoi cells of the particles and their vacuum
    generators (:func:`vacuum_generators`). A cell with a vertex farther than ``VACUUM_OPEN``
    l_K from its particle (the centre of an empty circle that large: vacuum) gets a generator
    toward that vertex, for up to ``VACUUM_ROUNDS`` rounds; a cell still reaching beyond
    ``VACUUM_FAR`` l_K is refused."""
    dim = x.shape[1]
    l = nearest_distance(x, box, 1 if dim == 2 else 2 * dim) if l is None else np.asarray(l, float)
    vac = vacuum_generators(x, box, l)
    for _ in range(VACUUM_ROUNDS + 1):
        if x.shape[1] == 2:
            fc = _cells_2d(x, box, vac)
            far, fdir = _farthest_vertex(fc, x.shape[0])
        else:
            fc = _cells_3d(x, box, vac)
            far, fdir = fc.farthest
        open_ = np.flatnonzero(far > VACUUM_OPEN * l)
        if open_.size == 0:
            return fc
        cand = x[open_] + l[open_, None] * fdir[open_]
        more = _clear(x, box, cand, l[open_], 0.5, existing=vac)
        if more.size == 0:
            break
        vac = np.concatenate([vac, more])
    bad = np.flatnonzero(far > VACUUM_FAR * l)
    if bad.size == 0:
        return fc
    K = int(bad[np.argmax(far[bad] / l[bad])])
    raise ValueError(f"efg free surface: the cell of particle {K} (x = {x[K].tolist()}) still "
                     f"reaches {far[K] / l[K]:.3g} spacings from it after {VACUUM_ROUNDS} rounds "
                     "of vacuum generators; the particles are too sparse there (a spray): lower "
                     "cfl, or use a scheme without cells")


def nearest_distance(x, box, k=1):
    """Median distance from each particle to its ``k`` nearest neighbours (minimum image): the
    spacing l_K of the vacuum generators by default (k = 1 in 2D, the nearest distance; 6 in
    3D, where the nearest distance of a jittered lattice is too short a spacing and the
    generators then fall into the voids inside the fluid; the median is the lattice spacing at
    a lattice's faces and edges too)."""
    from scipy.spatial import cKDTree
    size = box.length
    tree = cKDTree(np.clip(box.wrap(x) - box.lo, 0.0, np.nextafter(size, 0)), boxsize=size)
    d = tree.query(tree.data, k=k + 1)[0][:, 1:]
    return d[:, 0] if k == 1 else np.median(d, axis=1)


def _farthest_vertex(fc, n):
    """Per cell: the largest distance from its generator to a vertex, and the unit direction."""
    rel = [fc.frel[:, 0].reshape(-1, 2), fc.frel[:, 1].reshape(-1, 2)]
    cell = [np.repeat(fc.owner, 2), np.repeat(fc.neigh, 2)]
    if fc.surface is not None:
        rel.append(fc.surface.frel.reshape(-1, 2))
        cell.append(np.repeat(fc.surface.owner, 2))
    return _farthest(np.concatenate(rel), np.concatenate(cell), n)


def _farthest(rel, cell, n):
    """Per cell, the largest |rel| over its rows (``cell`` the row's cell) and its direction."""
    dist = np.linalg.norm(rel, axis=1)
    order = np.lexsort((dist, cell))
    last = np.r_[cell[order][1:] != cell[order][:-1], True]
    far = np.zeros(n)
    fdir = np.zeros((n, rel.shape[1]))
    k = order[last]
    far[cell[k]] = dist[k]
    fdir[cell[k]] = rel[k] / np.maximum(dist[k], 1e-300)[:, None]
    return far, fdir


def _polygon_faces(vor, ridges, dvecs):
    """Area, quadrature points, their faces and weighted normals (oriented along dvec) of the 3D
    Voronoi ridges ``ridges``: a fan of triangles from the centroid, each with the edge-midpoint
    rule (exact for quadratics)."""
    area = np.zeros(len(ridges))
    qps, qfs, qns = [], [], []
    for f, (k, dvec) in enumerate(zip(ridges, dvecs)):
        poly = _order_polygon(vor.vertices[vor.ridge_vertices[k]], dvec / np.linalg.norm(dvec))
        c = poly.mean(axis=0)
        a, b = poly, np.roll(poly, -1, axis=0)
        tri_an = 0.5 * np.cross(a - c, b - c)                 # area vectors of the fan triangles
        tri_an *= np.where(tri_an @ dvec < 0.0, -1.0, 1.0)[:, None]
        area[f] = np.linalg.norm(tri_an.sum(axis=0))
        qps.append(np.concatenate([0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)]))
        qns.append(np.concatenate([tri_an, tri_an, tri_an]) / 3.0)
        qfs.append(np.full(3 * poly.shape[0], f))
    qp = np.concatenate(qps) if qps else np.zeros((0, 3))
    qn = np.concatenate(qns) if qns else np.zeros((0, 3))
    qface = np.concatenate(qfs) if qfs else np.zeros(0, np.int64)
    return area, qp, qface, qn


def _cells_3d(x, box, vac=None):
    """Periodic Voronoi cells in 3D (scipy.spatial.Voronoi on the points and their images).
    ``vac`` (nv, 3): vacuum generators, as in :func:`_cells_2d`: the ridges between a particle
    and one of them are the free-surface faces, and ``Faces.farthest`` gives per cell the
    largest distance from its particle to a vertex and its direction."""
    from scipy.spatial import Voronoi

    n = x.shape[0]
    xw = box.wrap(x)
    vw = None if vac is None or len(vac) == 0 else box.wrap(np.asarray(vac, float))
    margin = 4.0 * (box.volume / n) ** (1.0 / 3.0)
    half = 0.5 * float(box.length.min())
    while True:
        margin = min(margin, half)
        P, orig = _images(xw, box, margin)
        nn = P.shape[0]                       # P[:nn]: particles and images; P[nn:]: vacuum
        if vw is not None:
            Pv, _ = _images(vw, box, margin)
            P = np.concatenate([P, Pv])
            orig = np.concatenate([orig, np.full(Pv.shape[0], -1)])
        try:
            vor = Voronoi(P)
        except Exception as exc:
            raise ValueError(f"efg Voronoi cells failed ({exc}); particles may coincide: lower "
                             "cfl or raise the viscosity") from None
        rp = vor.ridge_points
        touching = np.flatnonzero(np.any(rp < n, axis=1))
        lists = [vor.ridge_vertices[k] for k in touching]
        lens = np.fromiter((len(r) for r in lists), dtype=np.int64, count=len(lists))
        tv = np.fromiter(itertools.chain.from_iterable(lists), dtype=np.int64, count=int(lens.sum()))
        gen = np.repeat(np.where(rp[touching, 0] < n, rp[touching, 0], rp[touching, 1]), lens)
        if np.all(tv >= 0):
            Vv = vor.vertices[tv]
            if _inside(Vv, np.linalg.norm(Vv - P[gen], axis=1), box, margin):
                break
        if margin >= half:
            raise ValueError("efg Voronoi cells: the periodic images do not close every cell "
                             "even with a margin of half the box; too few particles")
        margin *= 2.0
    ea, eb = rp[:, 0], rp[:, 1]
    if vw is not None:
        va, vb = ea >= nn, eb >= nn
        sf = (va & (eb < n)) | (vb & (ea < n))
        sridge = np.flatnonzero(sf)
        so = np.where(va[sf], eb[sf], ea[sf])
        sg = np.where(va[sf], ea[sf], eb[sf])
        inner = np.flatnonzero(~va & ~vb)
    else:
        inner = np.arange(rp.shape[0])
    keep, pa, pb = _keep_rule(ea[inner], eb[inner], n, orig)
    area, qp, qface, qn = _polygon_faces(vor, inner[keep], P[pb] - P[pa])
    fc = _finish(x, box, P, orig, pa, pb, area, qp, qface, qn)
    if vw is not None:
        dvec = P[sg] - P[so]
        sep = np.linalg.norm(dvec, axis=1)
        sarea, sqp, sqface, sqn = _polygon_faces(vor, sridge, dvec)
        owner = orig[so].astype(np.int64)
        np.add.at(fc.volume, owner, sarea * sep / 6.0)
        ns = owner.size
        fc.surface = SurfaceFaces(owner=owner, area=sarea, normal=dvec / sep[:, None], sep=sep,
                                  qp=box.wrap(sqp), qface=sqface.astype(np.int64), qn=sqn,
                                  fvert=np.zeros((ns, 0), np.int64), frel=np.zeros((ns, 0, 3)),
                                  generators=vw)
        # per cell: the farthest vertex (the rounds of :func:`_free_cells`), from both sides
        side = [np.repeat(rp[touching, j], lens) for j in (0, 1)]
        own = [sd < n for sd in side]
        fc.farthest = _farthest(np.concatenate([Vv[o] - P[sd[o]] for sd, o in zip(side, own)]),
                                np.concatenate([sd[o] for sd, o in zip(side, own)]), n)
    return fc


def cells(x, box, free_surface=None) -> Faces:
    """Conforming cells of the particles ``x`` in a fully periodic ``box``.

    1D: midpoint cells (faces halfway between cyclically consecutive particles). 2D/3D: Voronoi
    cells from ``scipy.spatial.Voronoi`` of the points and their periodic images within a margin
    (4 mean spacings, doubled until every cell of an original point is closed and each of its
    Delaunay circumcircles lies inside the image region). Each face is listed once: from the
    left cell in 1D, from the cell of the lower particle index in 2D/3D.

    Parameters
    ----------
    x : (N, dim) positions
    box : Box, periodic on every axis
    free_surface : True, (N,) float or None
        Cut the cells by a free surface where the particles end (``Faces.surface``). 2D and 3D:
        by vacuum generators (:func:`vacuum_generators`) at the spacings l_K given, or with True
        at each particle's nearest-neighbour distance in 2D, the median distance to its 6
        nearest in 3D (:func:`nearest_distance`). 1D: a gap wider than 1.9 times its
        particles' spacing is vacuum (:func:`_cells_1d`).

    Returns
    -------
    Faces

    Raises
    ------
    ValueError
        For a non-periodic box, coincident particles, or too few particles across the box.
    """
    x = np.ascontiguousarray(x, dtype=float)
    dim = x.shape[1]
    _check_periodic(box, dim)
    if free_surface is not None and free_surface is not False:
        if dim == 1:
            return _cells_1d(x, box, free=True)
        return _free_cells(x, box, None if free_surface is True else free_surface)
    if dim == 1:
        return _cells_1d(x, box)
    if dim == 2:
        return _cells_2d(x, box)
    return _cells_3d(x, box)


def face_operator(faces: Faces, psi, n: int):
    """The SCNI operators B_a = S_a Psi (one CSR matrix (N, N) per axis; row K, column I: b_IK,a).

    Parameters
    ----------
    faces : Faces
    psi : csr_matrix (nq + nsq, N)
        Shape functions at the face quadrature points, Psi[q, I] = phi_I(y_q): the interior
        faces' points, then the free-surface faces' (``faces.surface``), if any.
    n : int
        Number of cells (particles).

    Returns
    -------
    tuple of csr_matrix
        B_a with B_a[K, I] = integral over the boundary of Omega_K of phi_I n_a
        (Chen et al. 2001, sec. 3); a surface face enters its one cell only.
    """
    nq = faces.qface.size
    K = faces.owner[faces.qface]
    L = faces.neigh[faces.qface]
    rows = [K, L]
    cols = [np.arange(nq), np.arange(nq)]
    sf = faces.surface
    if sf is not None:
        rows.append(sf.owner[sf.qface])
        cols.append(nq + np.arange(sf.qface.size))
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    out = []
    for a in range(faces.normal.shape[1]):
        wn = faces.qn[:, a]
        vals = [wn, -wn] + ([sf.qn[:, a]] if sf is not None else [])
        S = sp.csr_matrix((np.concatenate(vals), (rows, cols)), shape=(n, psi.shape[0]))
        out.append((S @ psi).tocsr())
    return tuple(out)
