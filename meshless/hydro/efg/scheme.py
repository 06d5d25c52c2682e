r"""Element-free Galerkin hydrodynamics: moving MLS nodes, SCNI cells, the mass system every step.

The ``efg`` flavour of the engine (derivation, sources and choices: docs/methods/efg-hydro.md).
Nodes are the particles and move with the flow. With MLS shape functions phi_I (order 1 by
default; Belytschko, Lu & Gu 1994, IJNME 37, 229, eqs. 6-10) of support H_I = kappa l_I,
l_I = V_I^(1/d), nodal integration on conforming cells Omega_K (SCNI, Chen, Wu, Yoon & You 2001,
IJNME 50, 435, sec. 3: b_IK = boundary integral over Omega_K of phi_I n) and Phi_KI = phi_I(x_K),
the semi-discrete equations are (docs/methods/efg-hydro.md eqs. E1-E6; vbar the mass-weighted
mean velocity, the projections make the invariants exact for inexact solves)

    Phi c = v                                  nodal coefficients of the velocity       (E1)
    D_K = sum_I (c_I - vbar) . b_IK,  dV_K/dt = D_K    smoothed volume rate of cell K    (E2)
    f_I = sum_K p_K b_IK                       Galerkin pressure force, p = p(m/V, u) (E3)
    Phi^T g = f,  g -= m <g>,  m_K dv_K/dt = g_K + sum_L F_KL   consistent mass          (E4)
    m_K du_K/dt = -p_K D_K + 1/2 sum_L q_KL A_KL (v_K - v_L) . n_KL                       (E5)
    dx_K/dt = v_K                                                                        (E6)

with the pairwise edge viscosity F_KL = -q_KL A_KL n_KL on the faces of the cells,
q_KL = rho_bar (c_Q w^2 + c_L c_bar |w|) for w = (v_L - v_K) . n_KL < 0 (a Lagrangian edge
viscosity in the manner of Caramana, Shashkov & Whalen 1998, JCP 144, 70, sec. 3, without the
limiter; c_L = ``av.alpha``, c_Q = ``av.beta``, 1 and 2 by default). Total momentum is exact
because Phi 1 = 1 and sum_I b_IK = 0; total energy because the force (E3-E4) and the volume
rate (E2) come from the same b_IK and the same Phi; uniform pressure gives no force because
sum_K b_IK = 0 on a periodic set.

Time stepping: the RK2-average scheme of Laghos (``RK2AvgSolver`` in laghos_timeinteg.cpp, the
miniapp of Dobrev, Kolev & Rieben 2012, SIAM J. Sci. Comput. 34, B606), which conserves the
total energy exactly in the fully discrete sense:

    stage 1 at S0:       a0 = a(S0),  vb1 = v0 + dt/2 a0,  S_half = S0 + dt/2 (vb1, a0, du(S0; vb1), D(S0; vb1))
    stage 2 at S_half:   ah = a(S_half),  vb2 = v0 + dt/2 ah,
                         x1 = x0 + dt vb2,  v1 = v0 + dt ah,  u1 = u0 + dt du(S_half; vb2),  V1 = V0 + dt D(S_half; vb2)

Frames: ``frame="updated"`` rebuilds cells, shape functions and the mass operator at every
evaluation (two per step; the talk's setting); with ``rebuild_every=k`` the operators are rebuilt
at the start of every k-th step and frozen in between (the volume is then linear in the
positions within a window: a conservative, stable system); ``frame="total"`` keeps the reference
of t = 0 for the whole run with total-Lagrangian kinematics (deformation gradient
F_K = I + (1/|Omega0_K|) sum_I u_hat_I (x) b0_IK, current face vectors b_IK = cof(F_K) b0_IK).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from meshless import kernels as _kernels
from meshless import mls

from meshless.hydro.efg import cells as efg_cells, edge_viscosity as efg_visc, \
    limiter as efg_limiter, mass as efg_mass, subcells as efg_subcells, \
    volume_coupling as efg_vcoup
from meshless.errors import Breakdown
from meshless.geometry import Box
from meshless.hydro.defaults import liquid
from meshless.hydro.pairkernels import threads_for
from meshless.hydro.scheme import Evaluation, Scheme, register
from meshless.sparse import RowParallel

__all__ = ["EFG", "check_support", "Operators"]

_NO_FACES = np.empty(0)

#: default rebuild interval (steps) of the ``updated`` frame: 0 = every evaluation (1D), k (2D/3D)
REBUILD_DEFAULT = {1: 0, 2: 10, 3: 10}
#: ... and earlier, as soon as some volume has changed by more than this fraction since the
#: last rebuild (frozen operators are first-order wrong in the deformation: strong compression)
REBUILD_STRAIN = 0.05
#: ... or as soon as some pair of face neighbours has moved by more than this fraction of its
#: distance relative to each other (shear: the volumes do not see it)
REBUILD_SHEAR = 0.05
#: default support of the order-2 basis (order 1: kappa = 2, from the default neighbours)
ORDER2_KAPPA = 2.5
#: the smallest singular value of Phi below which the initial set is rejected
MIN_SINGULAR = 1e-3
#: merit factor k of the subzonal (hourglass) pressures (subcells.py, S2) and the reference of xi,
#: per dimension (docs/methods/efg-hydro.md sec. 11); k = 0 switches them off
HOURGLASS_DEFAULT = {1: 1.0, 2: 0.3, 3: 0.0}
HOURGLASS_REF_DEFAULT = {1: "evolved", 2: "geometric", 3: "geometric"}
#: with a free surface in 2D the defaults are the evolved reference relaxed on this many l / c
#: (docs/methods/efg-hydro.md sec. 7.1: the geometric xi disorders the rows below a moving
#: surface, the unrelaxed evolved xi stiffens the standing wave)
SURFACE_HOURGLASS = {"hourglass_ref": "evolved", "hourglass_tau": 5.0}


#: limiters of the edge viscosity's linear reconstruction ("none": the raw jump, issue 9)
LIMITERS = tuple(efg_limiter.LIMITERS)
LIMITER_DEFAULT = "vanleer"
#: the shock switch of the reconstruction: none below a compression -div v l / c of the first
#: value, full viscosity above the second (linear in between)
SHOCK_ON = (0.02, 0.1)
#: the linear term of the edge viscosity outside compressions, as a fraction of c_L, by
#: dimension (``shear_alpha``; docs/methods/efg-hydro.md sec. 11.4). 2D keeps a quarter: with
#: the 2D volume coupling (VOLUME_COUPLING) it meets the Gresho floors (L1 0.0653 at 32^2,
#: order 1.11 over 16..32) and carries KH 128^2 to t = 2 (M/grid(1) 0.869); alone it broke
#: KH 128^2 down at t = 1.33 (sec. 11.5), and Gresho 64^2 in the total frame at t = 0.98, so
#: it is the default only where the coupling is on (VOLUME_COUPLING > 0: 2D, updated frame, not
#: a liquid); 1D, 3D and the uncoupled runs keep the full term
SHEAR_ALPHA = {1: 1.0, 2: 0.25, 3: 1.0}
#: stiffness k of the geometric-volume pressure by dimension (``volume_coupling``; sec. 11.5).
#: 2D: 0.1, the disorder control of the stirred flows (KH 128^2 to t = 2 at cfl 0.3, Gresho
#: E0 halved). 1D has no disorder mode the subcells leave; 3D is unmeasured. Off in the total
#: frame, whose t = 0 cells do not follow the particles, and for a liquid (its c is the
#: stiffness's: a gravity wave's rearrangement is resisted, sec. 11.5)
VOLUME_COUPLING = {1: 0.0, 2: 0.1, 3: 0.0}
#: the compression (-div v l / c, the larger of the face's two cells) from which the linear term
#: returns to full strength: none below the first value, full above the second (linear in
#: between). Above SHOCK_ON's: the particle noise of a vortex compresses its cells by 0.02-0.1
#: (with SHOCK_ON as the gate, Gresho's order over 16..32 was 0.78)
SHEAR_GATE = (0.1, 0.5)
#: below eta = s / l = ETA_CRIT the reconstruction fades (full viscosity for close pairs)
ETA_CRIT, ETA_FOLD = 0.5, 0.2
#: a step whose half or end state breaks down is retaken as two half steps, down to
#: dt / 2**RETRY_DEPTH (updated frame; sec. 7 "Retaken steps")
RETRY_DEPTH = 4
#: the state arrays one step writes (restored when a retaken step still breaks down)
_STEP_FIELDS = ("x", "v", "u", "V", "H", "rho", "p", "c", "Z", "y", "a", "du", "dV")


def _kappa_from_neighbours(n_ngb, dim):
    """kappa with V_d kappa^d = n_ngb: the support that holds n_ngb particles of a lattice."""
    return float((n_ngb / _kernels.unit_ball_volume(dim)) ** (1.0 / dim))


class Operators:
    """Cells, shape functions and the mass solver of one (reference) configuration.

    Attributes: ``x`` (positions it was built at), ``H`` (supports), ``faces``
    (:class:`~meshless.hydro.efg.cells.Faces`), ``phi`` (CSR, Phi_KI), ``B`` (tuple of CSR,
    b_IK per axis, row K), ``vol`` (|Omega_K|), ``solver``
    (:class:`~meshless.hydro.efg.mass.MassSolver`), ``times`` (seconds per phase).
    """

    @property
    def Bsub(self):
        """The subcell operator B_sub,a = S_a Psi_all (formed on demand: the scheme applies S_a
        and Psi_all separately)."""
        return None if self.sub is None else self.sub.operator(self.psi_all)

    def face_max(self, values, floor):
        """max(floor_K, max over the faces f of cell K of values_f), per particle (floor_K alone
        for a cell without interior faces: a particle cut off by a free surface)."""
        v2 = np.concatenate([values, values])[self._inc_order]
        if self._inc_empty is None:
            return np.maximum(floor, np.maximum.reduceat(v2, self._inc_start))
        if v2.size == 0:
            return np.array(floor, dtype=float, copy=True)
        red = np.maximum.reduceat(v2, np.minimum(self._inc_start, v2.size - 1))
        return np.maximum(floor, np.where(self._inc_empty, -np.inf, red))

    def __init__(self, x, H, box, m, order, kernel, mass, tol, maxiter, precond=None,
                 cond=False, subcells=False, grow=False, surface=None, material=None):
        n = x.shape[0]
        self.x = x
        self.H = H
        tm = {}
        t0 = time.perf_counter()
        self.faces = efg_cells.cells(x, box, free_surface=surface)
        t1 = time.perf_counter()
        tm["cells"] = t1 - t0
        # one MLS call for the particles (rows 0..n-1: Phi), the face points (Psi: the interior
        # faces', then the free surface's) and, with the subcells, the Voronoi vertices (2D)
        nq = self.faces.qp.shape[0]
        parts = [x, self.faces.qp]
        if self.faces.surface is not None:
            parts.append(self.faces.surface.qp)
            nq += self.faces.surface.qp.shape[0]
        if subcells and self.faces.vpts is not None:
            parts.append(self.faces.vpts)
        pts = np.concatenate(parts)
        # beside a free surface a face point may lie beyond all but one support (a 1D end
        # after a jitter): its supports are dilated there (grow), the others are unchanged
        if material is None:
            sf = mls.shape_functions(x, pts, H, order=order, kernel=kernel, derivatives=0,
                                     box=box, grow=grow or self.faces.surface is not None)
            both = sf.phi
            self.dilation = sf.dilation
        else:
            both, self.dilation = _cut_shape_functions(x, pts, H, box, order, kernel,
                                                       self.faces, material,
                                                       subcells and self.faces.vpts is not None)
        self.phi = both[:n]
        psi = both[n:n + nq]
        t2 = time.perf_counter()
        tm["shape"] = t2 - t1
        self.B = efg_cells.face_operator(self.faces, psi, n)
        self.sub = self.psi_all = self.psi_all_mv = self.psi_allT = None
        tm["subcells"] = 0.0
        if subcells:
            ts = time.perf_counter()
            self.sub = efg_subcells.Subcells(self.faces, n)
            self.psi_all = sp.csr_matrix(both)
            # Psi_all chat (dim columns) row-parallel; Psi_all^T stays scipy's CSC view (an
            # explicit transpose for the parallel product cost more per window, ~150 ms at
            # N = 1e5, than it saved, ~6 ms a product)
            self.psi_all_mv = RowParallel(self.psi_all)
            self.psi_allT = self.psi_all.T                  # CSC view, no copy
            tm["subcells"] = time.perf_counter() - ts
        self.BT = tuple(b.T for b in self.B)                 # CSC views, no copies
        self.absBT = tuple(abs(b).T for b in self.B) if mass in efg_mass.ITERATIVE else None
        self.vol = self.faces.volume
        self.vgrad = None            # the geometric-volume derivatives, on demand (volume_coupling)
        # per-particle maxima over the adjacent faces (signal speeds): sorted incidence
        inc = np.concatenate([self.faces.owner, self.faces.neigh])
        self._inc_order = np.argsort(inc, kind="stable")
        self._inc_start = np.searchsorted(inc[self._inc_order], np.arange(n))
        empty = np.bincount(inc, minlength=n) == 0
        self._inc_empty = empty if empty.any() else None
        t3 = time.perf_counter()
        tm["operator"] = t3 - t2 - tm["subcells"]          # exclusive of the subcells
        if mass in efg_mass.ILU_METHODS and precond is None:
            precond = efg_mass.ilu(self.phi)
        self.solver = efg_mass.MassSolver(self.phi, m, mass, tol, maxiter, precond=precond)
        if mass == "lu" and cond:
            self.solver.lu_cond()
        tm["precond"] = time.perf_counter() - t3
        self.times = tm


def point_weights(faces, material, n, vertices, labels):
    """(P, n_labels) weights of each material at each evaluation point of :class:`Operators`:
    equal over the materials of the cells the point touches (a particle: its own; a face
    quadrature point: its two cells'; a free-surface point: its one cell's; a Voronoi vertex of
    the subcells: the cells of the faces that end at it). Weighting by the cells' densities
    instead was tried and broke down on air on water (docs/methods/efg-hydro.md sec. 7.2)."""
    mat = np.searchsorted(labels, np.asarray(material))
    sf = faces.surface
    pt, cm = [np.arange(n)], [mat]
    nq = faces.qface.size
    off = n
    for cell in (faces.owner, faces.neigh):
        pt.append(off + np.arange(nq))
        cm.append(mat[cell[faces.qface]])
    off += nq
    if sf is not None:
        pt.append(off + np.arange(sf.qface.size))
        cm.append(mat[sf.owner[sf.qface]])
        off += sf.qface.size
    total = off
    if vertices:
        total += faces.vpts.shape[0]
        ends = [(faces.fvert, faces.owner), (faces.fvert, faces.neigh)]
        if sf is not None:
            ends.append((sf.fvert, sf.owner))
        for fv, cell in ends:
            for j in (0, 1):
                pt.append(off + fv[:, j])
                cm.append(mat[cell])
    W = np.zeros((total, labels.size))
    W[np.concatenate(pt), np.concatenate(cm)] = 1.0
    return W / W.sum(axis=1, keepdims=True)


def _cut_shape_functions(x, pts, H, box, order, kernel, faces, material, vertices):
    """Shape functions cut at a contact (the talk's "discontinuous shape functions"; issue 19,
    Deliver 4): at each evaluation point, the mean over the materials of the cells it touches
    (:func:`point_weights`) of the MLS functions built from that material's nodes only (docs/methods/efg-hydro.md sec. 7.2). Each material's functions are a
    partition of unity that reproduces linear fields, so the mean is too (momentum, the patch
    test); a face keeps one set of functions for its two cells (uniform pressure exerts no
    force; the energy identity)."""
    n = x.shape[0]
    H = np.broadcast_to(np.asarray(H, float), (n,))
    mat = np.asarray(material)
    labels = np.unique(mat)
    W = point_weights(faces, mat, n, vertices, labels)
    rows, cols, vals = [], [], []
    dil = np.ones(pts.shape[0])
    for j, a in enumerate(labels):
        nodes = np.flatnonzero(mat == a)
        need = np.flatnonzero(W[:, j] > 0.0)
        sf = mls.shape_functions(x[nodes], pts[need], H[nodes], order=order, kernel=kernel,
                                 derivatives=0, box=box, grow=True)
        c = sf.phi.tocoo()
        rows.append(need[c.row])
        cols.append(nodes[c.col])
        vals.append(c.data * W[need[c.row], j])
        if sf.dilation is not None:
            dil[need] = np.maximum(dil[need], np.asarray(sf.dilation, float))
    phi = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                        shape=(pts.shape[0], n))
    return phi, dil


def _vacuum_point(x, H, box):
    """(position, distance to the nearest particle, that distance over its support) of the
    cell-face point farthest outside every support, or None when every face point is covered
    (the basis failed for another reason: too small a support for the order)."""
    from meshless import neighbors
    pts = efg_cells.cells(x, box).qp
    counts = neighbors.cross_pairs(pts, x, H, box=box).counts()
    out = np.flatnonzero(counts == 0)
    if out.size == 0:
        return None
    from scipy.spatial import cKDTree
    size = box.length
    tree = cKDTree(np.clip(x - box.lo, 0.0, np.nextafter(size, 0)), boxsize=size)
    d, j = tree.query(np.clip(pts[out] - box.lo, 0.0, np.nextafter(size, 0)))
    k = int(np.argmax(d / H[j]))
    return pts[out[k]].tolist(), float(d[k]), float(d[k] / H[j[k]])


def smallest_singular_value(phi, iterations=40):
    """sigma_min(Phi) by inverse iteration on Phi^T Phi with a sparse LU of Phi (0 when the LU
    finds Phi singular). The Rayleigh quotient approaches sigma_min^2 from above, so an estimate
    can only err on the side of accepting; a (nearly) singular Phi converges in a few steps."""
    import scipy.sparse.linalg as spla
    n = phi.shape[0]
    try:
        lu = spla.splu(phi.tocsc())
    except RuntimeError:
        return 0.0
    y = np.random.default_rng(0).standard_normal(n)
    y /= np.linalg.norm(y)
    lam = np.inf
    for _ in range(iterations):
        z = lu.solve(lu.solve(y, trans="T"))
        nz = np.linalg.norm(z)
        if not np.isfinite(nz) or nz == 0:
            return 0.0
        lam_new = 1.0 / nz
        y = z / nz
        if abs(lam_new - lam) < 1e-3 * lam_new:
            lam = lam_new
            break
        lam = lam_new
    return float(np.sqrt(lam))


def check_support(phi, kappa, n_ngb_equiv, dim, order, limit=MIN_SINGULAR):
    """Raise ValueError when sigma_min(Phi) < ``limit`` (the basis is singular or too
    ill-conditioned for the mass solve: cond(M) ~ sigma_min^-2). Returns sigma_min."""
    s = smallest_singular_value(phi)
    if not s >= limit:
        raise ValueError(
            f"efg: the MLS interpolation matrix Phi of the initial particles is singular or "
            f"ill-conditioned (smallest singular value {s:.3g} < {limit:g}; cond(M) ~ "
            f"{(1.0 / max(s, 1e-300)) ** 2:.3g}) at kappa = H / spacing = {kappa:.3g} "
            f"(about {n_ngb_equiv:.3g} neighbours in {dim}D, order {order}). EFG needs its own "
            f"support: use kappa about 2 (the default; neighbours={2 ** dim * _kernels.unit_ball_volume(dim):.3g}), "
            f"not the SPH neighbour number")
    return s


def _shear_settings(alpha, gate, dim):
    """(shear_alpha, shear_gate) from the parameters (None: :data:`SHEAR_ALPHA` of ``dim``,
    :data:`SHEAR_GATE`), checked; ``dim`` is 1 (the full term) when the coupling is off."""
    a = SHEAR_ALPHA[dim] if alpha is None else alpha
    try:
        a = float(a)
    except (TypeError, ValueError):
        a = float("nan")
    if not 0.0 <= a <= 1.0:
        raise ValueError(f"efg shear_alpha={alpha!r} must be in [0, 1]: the fraction of the "
                         f"edge viscosity's linear term kept outside compressions (default "
                         f"1, the full term everywhere; 0.25 in 2D with the volume coupling)")
    g = SHEAR_GATE if gate is None else gate
    try:
        g = (float(g[0]), float(g[1])) if len(g) == 2 else None
    except (TypeError, ValueError):
        g = None
    if g is None or not (np.isfinite(g[0]) and np.isfinite(g[1]) and g[0] < g[1]):
        raise ValueError(f"efg shear_gate={gate!r} must be two compressions C0 < C1 "
                         f"(-div v l / c at which the linear term starts and ends returning to "
                         f"full strength; default {SHEAR_GATE})")
    return a, g


def _cofactor(F):
    """cof(F) = det(F) F^-T per cell, F of shape (N, d, d)."""
    d = F.shape[1]
    if d == 1:
        return np.ones_like(F)
    if d == 2:
        C = np.empty_like(F)
        C[:, 0, 0] = F[:, 1, 1]
        C[:, 0, 1] = -F[:, 1, 0]
        C[:, 1, 0] = -F[:, 0, 1]
        C[:, 1, 1] = F[:, 0, 0]
        return C
    C = np.empty_like(F)
    C[:, 0] = np.cross(F[:, 1], F[:, 2])
    C[:, 1] = np.cross(F[:, 2], F[:, 0])
    C[:, 2] = np.cross(F[:, 0], F[:, 1])
    return C


@register
class EFG(Scheme):
    """Element-free Galerkin Lagrangian hydrodynamics (module docstring; docs/methods/efg-hydro.md).

    Parameters (keywords of ``hydro.run``)
    --------------------------------------
    kappa : float or None
        Support H_I = kappa V_I^(1/d). None: from the engine's neighbour number, V_d kappa^d =
        neighbours (the default neighbours give kappa = 2, 2.5 for order 2; SPH's 8 / 32 give
        4 / 3.19 and are rejected by the singular-value check).
    order : 1 or 2
        MLS basis order.
    frame : "updated" or "total"
    rebuild_every : int or None
        ``updated`` only: 0 rebuilds at every evaluation, k >= 1 at the start of every k-th step,
        the operators frozen in between (docs/methods/efg-hydro.md sec. 4). None: 0 in 1D, 10 in
        2D/3D.
    rebuild_strain : float
        With ``rebuild_every`` = k >= 1: rebuild earlier, at the start of the first step where
        max_K |V_K / V_ref,K - 1| exceeds it (0.05).
    mass : "lu", "cg", "cg-ilu", "ilu", "lumped", "particle" or None
        The mass solve (:mod:`meshless.hydro.efg.mass`). None: "lu" in 1D, "ilu" in 2D/3D.
    tol, maxiter : relative tolerance (1e-10) and iteration cap (2000) of the iterative
        solves (CG iterations, ``ilu`` sweeps).
    ilu_every : int
        ``cg-ilu`` and ``ilu`` in the every-evaluation frame: the ILU(Phi) is rebuilt every
        this many steps (10) and reused in between.
    min_singular : float
        The initial set is rejected when sigma_min(Phi) is below it (1e-3).
    rebuild_shear : float or None
        With windows: rebuild also at the first step where some pair of face neighbours has
        moved relative to each other by more than this fraction of its distance (0.05; None
        off).
    hourglass : float or None
        Merit factor k of the subzonal pressures on the subcells (:mod:`~meshless.hydro.efg.
        subcells`, docs/methods/efg-hydro.md sec. 11.2); None: 1 in 1D, 0.3 in 2D, 0 in 3D
        (no subcells there); 0 switches them off.
    hourglass_ref : "evolved", "geometric" or None
        What xi (the particle's offset relative to its subzones) is: integrated from the
        subcell fluxes (1D default, and 2D with a free surface), or the offset from the cell
        centroid relative to the initial one, re-read at every rebuild (2D default).
    hourglass_tau : float or None
        Optional relaxation of xi on tau l / c (None: none; 5 in 2D with a free surface,
        ``SURFACE_HOURGLASS``, docs/methods/efg-hydro.md sec. 7.1).
    limiter : "vanleer", "minmod" or "none"
        The edge viscosity acts on the jump left by a limited linear reconstruction of the
        velocities (:mod:`~meshless.hydro.efg.limiter`, sec. 11.3); "none": the raw jump.
    limit_quadratic : bool
        The quadratic term uses the limited jump too (True).
    shear_alpha : float or None
        The fraction of the linear term c_L kept where the flow does not compress (a cell
        compression -div v l / c below ``shear_gate[0]``; full c_L above ``shear_gate[1]``,
        linear in between; sec. 11.4). None: 0.25 where the volume coupling is on (2D: with
        it, the Gresho floors and KH 128^2 to t = 2, sec. 11.5), else 1, the full term (1D,
        3D, the total frame, a liquid, ``volume_coupling=0``).
    shear_gate : (C0, C1) or None
        The compressions of that switch (None: ``SHEAR_GATE`` = (0.1, 0.5)).
    grow : bool
        Where the particles are sparse (a vacuum-bordered flow: the Keplerian disc's empty
        centre and corners), a face point that too few supports cover sees every support
        dilated until its basis can be built (``meshless.mls.shape_functions(grow=True)``); a
        set that needs no dilation is unchanged. False (the default) refuses such a set: the
        shape functions are then built, but the Voronoi cells of the edge particles still reach
        into the vacuum and their volume rates are extrapolated there (measured on the disc
        at n = 32: a negative volume in the first step; docs/methods/efg-hydro.md).
    free_surface : None, True or False
        Cut the cells at a free surface (vacuum beyond the last particles, p = 0) with
        vacuum generators (:func:`meshless.hydro.efg.cells.vacuum_generators`,
        docs/methods/efg-hydro.md sec. 7.1). None (default): on where a non-periodic axis ends
        in fluid rather than in a ghost wall, or where the initial particles leave a periodic
        box so empty that the uncut cells cannot be built (the Keplerian disc's corners);
        True forces it on; False refuses a free end, or with ``grow=True`` leaves the cells
        uncut, reaching across the vacuum (the control of the cut).
    materials : None, "density" or (N,) int
        Cut the shape functions at a contact (sec. 7.2): each material's MLS functions are
        built from its own nodes, and a point on the cells of two materials takes their mean.
        None (default): one material; "density": two, split by the initial density; or one
        label per particle (kept by a restart).
    volume_coupling : float or None
        Stiffness k of the pressure on the cells' geometric volumes
        (:mod:`~meshless.hydro.efg.volume_coupling`, docs/methods/efg-hydro.md sec. 11.5):
        q_K = k rho c^2 (V_K - W_K) / W_K, W_K the cell volume scaled by its t = 0 ratio to V,
        acting through d|Omega_K|/dx (momentum and energy exact); ``frame="updated"`` only.
        None: ``VOLUME_COUPLING`` of the dimension, 0.1 in 2D (KH 128^2 to t = 2 at the default
        cfl, the Gresho E0 halved), 0 (off) in 1D, 3D, the total frame and for a liquid (Tait,
        stiffened gas: the standing wave). 1 brings E0 to SPH's level, at the price of the
        vortex's L1.
    """

    name = "efg"
    claims = frozenset({"momentum", "mass", "energy", "energy_identity", "uniform", "contact", "restart", "errors"})
    adaptive_h = False
    evolves_volume = True
    general_eos = True          # p and c from sim.eos; the energy identity holds for any p(rho, u)
    default_neighbours = {d: (2.0 ** d) * _kernels.unit_ball_volume(d) for d in (1, 2, 3)}
    #: a liquid's (Tait, stiffened gas) edge viscosity in 1D and 2D: the quadratic term only.
    #: rho c_L c times the limiter's O(l^2) jump is of the order of the flow's own pressures
    #: when c is the stiffness's, not the flow's (docs/methods/efg-hydro.md sec. 7.1, the
    #: standing wave). 3D keeps the linear term: it has no subcells, and the viscosity is its
    #: only damping (the 3D column at rest: max |v|/c0 2.4e-4 without it, 2.2e-6 with it)
    liquid_av = {1: {"alpha": 0.0, "beta": 2.0}, 2: {"alpha": 0.0, "beta": 2.0}}
    #: the defaults table's viscosity column (meshless.hydro.defaults.table) where it is not
    #: the constant alpha = 1: the 2D quarter term outside compressions (SHEAR_ALPHA)
    viscosity_text = {2: "its own (alpha = 1 in compressions, 0.25 outside, beta = 2 on its edges; "
                         "with the geometric-volume pressure k = 0.1)"}
    defaults = {"kappa": None, "order": 1, "frame": "updated", "rebuild_every": None,
                "mass": None, "tol": 1e-10, "maxiter": 2000, "ilu_every": 10,
                "rebuild_strain": REBUILD_STRAIN, "rebuild_shear": REBUILD_SHEAR, "min_singular": MIN_SINGULAR,
                "hourglass": None, "hourglass_tau": None, "hourglass_ref": None,
                "limiter": None, "limit_quadratic": True, "shear_alpha": None, "shear_gate": None,
                "grow": False, "free_surface": None, "materials": None, "volume_coupling": None}

    # ------------------------------------------------------------------ setup
    def _configure(self, sim):
        p = self.params
        dim = sim.dim
        self.dim = dim
        order = p["order"]
        if isinstance(order, bool) or order not in (1, 2):
            raise ValueError(f"efg order={order!r}: the MLS basis order must be 1 (default) or 2")
        self.order = int(order)
        kappa = p["kappa"]
        if kappa is None:
            self.kappa = _kappa_from_neighbours(sim.n_ngb, dim)
            if self.order == 2 and sim.n_ngb == self.default_neighbours[dim]:
                # order 2 needs more nodes per point: 2.5 (order 1 at kappa 2 sees 4-5 nodes in
                # 1D, too few for 3 quadratic coefficients at a 8:1 spacing jump)
                self.kappa = ORDER2_KAPPA
        else:
            self.kappa = float(kappa)
        if not (np.isfinite(self.kappa) and self.kappa > 0):
            raise ValueError(f"efg kappa={kappa!r} must be a positive number (about 2)")
        frame = p["frame"]
        if frame not in ("updated", "total"):
            raise ValueError(f"efg frame={frame!r}: choose 'updated' or 'total'")
        self.frame = frame
        k = p["rebuild_every"]
        if frame == "total" and k is not None:
            raise ValueError("efg rebuild_every applies to frame='updated' only (frame='total' "
                             "keeps the t = 0 reference); drop rebuild_every")
        if k is None:
            k = REBUILD_DEFAULT[dim] if frame == "updated" else -1
        if frame == "updated" and not (isinstance(k, (int, np.integer)) and k >= 0):
            raise ValueError(f"efg rebuild_every={k!r} must be an integer >= 0 (0: every "
                             "evaluation)")
        self.rebuild_every = int(k)
        self.rebuild_strain = float(p["rebuild_strain"])
        if not self.rebuild_strain > 0:
            raise ValueError(f"efg rebuild_strain={p['rebuild_strain']!r} must be > 0 (e.g. 0.05)")
        rs = p["rebuild_shear"]
        if not (rs is None or (np.isfinite(rs) and rs > 0)):
            raise ValueError(f"efg rebuild_shear={rs!r} must be None (off) or > 0 (e.g. 0.05)")
        self.rebuild_shear = None if rs is None else float(rs)
        mass = p["mass"]
        self.mass = ("lu" if dim == 1 else "ilu") if mass is None else mass
        if self.mass not in efg_mass.METHODS:
            raise ValueError(f"efg mass={mass!r}: choose one of {', '.join(efg_mass.METHODS)}")
        self.tol, self.maxiter = float(p["tol"]), efg_mass.check_maxiter(p["maxiter"], "efg maxiter")
        if not (0 < self.tol < 1):
            raise ValueError(f"efg tol={p['tol']!r} must be in (0, 1), e.g. 1e-10")
        self.ilu_every = int(p["ilu_every"])
        if self.ilu_every < 1:
            raise ValueError(f"efg ilu_every={p['ilu_every']!r} must be >= 1")
        if sim.box is None:
            raise ValueError("efg needs a box (periodic axes, or walls made of fixed ghost rows)")
        self.fixed = np.asarray(sim.state.fixed, bool)
        self.box = sim.box
        fs = p["free_surface"]
        if fs not in (None, True, False):
            raise ValueError(f"efg free_surface={fs!r} must be None (a free surface where a "
                             "non-periodic axis ends in fluid), True or False")
        self.free_surface = bool(fs)
        if not np.all(sim.box.periodic):
            # walls: the ghost rows of fixed particles continue the lattice beyond each wall
            # (the hydrostatic problems); the cells and the shape functions are built in the
            # box made periodic on every axis, so the outermost ghost rows of the two walls face
            # each other across the wrap, as far from the fluid as the ghost rows are thick
            # (docs/methods/efg-hydro.md sec. 7). An end of fluid particles is a free surface
            # (1D, 2D, 3D): the cells are cut there by vacuum generators (sec. 7.1)
            x = sim.state.x
            if np.any(x < sim.box.lo) or np.any(x >= sim.box.hi):
                raise ValueError("efg walls: every particle (ghost rows included) must lie inside "
                                 "the box [lo, hi)")
            for a in np.flatnonzero(~np.asarray(sim.box.periodic)):
                for end, sel in (("lower", np.argsort(x[:, a])[:max(1, len(x) // 50)]),
                                 ("upper", np.argsort(x[:, a])[-max(1, len(x) // 50):])):
                    if self.fixed[sel].all():
                        continue
                    if fs is None:
                        self.free_surface = True
                        continue
                    if fs is False and p["grow"] is True:
                        continue      # uncut cells reaching into the vacuum (the cut's control)
                    raise ValueError(f"efg: the {end} end of axis {a} is not a wall of fixed "
                                     f"ghost particles (a free surface or an open boundary), and "
                                     f"free_surface=False; use walls, a periodic axis, or "
                                     "free_surface=None (docs/methods/efg-hydro.md sec. 7.1)")
            self.box = Box(sim.box.lo, sim.box.hi, periodic=True)
        hg = p["hourglass"]
        if hg is None:
            hg = HOURGLASS_DEFAULT[dim]
        if not (isinstance(hg, (int, float, np.floating)) and np.isfinite(hg) and hg >= 0):
            raise ValueError(f"efg hourglass={hg!r} must be a number >= 0 (the subzonal "
                             f"pressure's merit factor k; {HOURGLASS_DEFAULT[dim]} by default in {dim}D, 0 off)")
        if hg > 0 and not efg_subcells.supported(dim):
            raise ValueError(f"efg hourglass={hg!r}: the subcells are built in 1D and 2D only; "
                             "use hourglass=0 in 3D")
        self.hourglass = float(hg)
        tau = p["hourglass_tau"]
        if tau is not None and not (np.isfinite(tau) and tau > 0):
            raise ValueError(f"efg hourglass_tau={tau!r} must be None (no relaxation) or > 0 "
                             "(relaxation time of xi in units of l / c)")
        self.hourglass_tau = None if tau is None else float(tau)
        ref = p["hourglass_ref"]
        if ref is None:
            ref = HOURGLASS_REF_DEFAULT[dim]
        if ref not in ("geometric", "evolved"):
            raise ValueError(f"efg hourglass_ref={ref!r}: choose 'geometric' (xi from the cells at "
                             "every rebuild, evolved in between) or 'evolved' (xi integrated only)")
        self.hourglass_ref = ref
        self._surface_hourglass()
        lim = p["limiter"]
        if lim is None:
            lim = LIMITER_DEFAULT
        if lim not in LIMITERS:
            raise ValueError(f"efg limiter={lim!r}: choose one of {', '.join(map(repr, LIMITERS))}"
                             " (the edge viscosity on the velocity jump left by a limited linear "
                             "reconstruction; 'none': the raw jump)")
        self.limiter = lim
        m = np.asarray(sim.state.m, float)
        self._mass_contrast = bool(m.max() > 1.5 * m.min())
        self.limit_quadratic = bool(p["limit_quadratic"])
        if not isinstance(p["grow"], (bool, np.bool_)):
            raise ValueError(f"efg grow={p['grow']!r} must be True or False (dilate the MLS "
                             "supports at face points no support covers)")
        self.cL, self.cQ = float(sim.av.alpha), float(sim.av.beta)
        self.balsara = bool(sim.av.balsara)
        if sim.av.switch is not None:
            raise ValueError(f"efg: the viscosity switch {sim.av.switch!r} is not implemented for "
                             "the edge viscosity; use av=None (c_L = alpha, c_Q = beta) or "
                             "{'balsara': True}")
        vk = p["volume_coupling"]
        if vk is None:
            # off for a liquid (Tait, stiffened gas): k rho c^2 with the stiffness's c resists
            # the rearrangement of a gravity wave (the standing wave's rms deviation from the
            # linear theory 0.053 -> 0.444 at k = 0.1; docs/methods/efg-hydro.md sec. 11.5)
            vk = VOLUME_COUPLING[dim] if frame == "updated" and not liquid(sim.eos) else 0.0
        if not (isinstance(vk, (int, float, np.floating)) and not isinstance(vk, bool)
                and np.isfinite(vk) and vk >= 0):
            raise ValueError(f"efg volume_coupling={vk!r} must be a number >= 0 (the stiffness k "
                             "of the geometric-volume pressure; 0 off, 0.1 the measured 2D setting)")
        if vk > 0 and frame != "updated":
            raise ValueError(f"efg volume_coupling={vk!r} needs frame='updated' (the total frame "
                             "keeps the t = 0 cells, whose volumes do not follow the particles)")
        self.volume_k = float(vk)
        # the quarter linear term is the 2D default only with the coupling, which keeps it
        # stable (alone: KH 128^2 breaks down at t = 1.33, Gresho 64^2 in the total frame at
        # t = 0.98); without the coupling the full term is the default
        self.shear_alpha, self.shear_gate = _shear_settings(
            p["shear_alpha"], p["shear_gate"], dim if self.volume_k > 0 else 1)
        self.history = []
        self.timers = {}

    def setup(self, sim):
        with threads_for(sim.state.n):
            self._setup(sim)

    def _setup(self, sim):
        self._configure(sim)
        st = sim.state
        ex = st.extra
        self._ops = None
        self._ilu = None
        if not sim.restarted:
            rho0 = getattr(sim.problem, "rho", None)
            if rho0 is not None:
                st.V = st.m / np.asarray(rho0, dtype=float)
            elif self.free_surface:
                st.V = efg_cells.cells(st.x, self.box, free_surface=True).volume.copy()
            else:
                st.V = efg_cells.cells(st.x, self.box).volume.copy()
            st.H = self._support(st.V)
            self.material = self._materials(sim)
            if self.material is not None:
                ex["efg_material"] = self.material.copy()
            try:
                ops = self._build(sim, st.x, st.V)
            except ValueError as exc:
                gap = _vacuum_point(st.x, st.H, self.box) \
                    if "MLS order" in str(exc) and not self.free_surface else None
                if gap is None:
                    raise
                if self.params["free_surface"] is None:
                    # the particles leave vacuum inside a periodic box (the Keplerian disc's
                    # corners): its borders are free surfaces
                    self.free_surface = True
                    self._surface_hourglass()
                    ops = self._build(sim, st.x, st.V)
                else:
                    raise ValueError(
                        f"efg: the particles do not fill the box. The Voronoi cells tile the "
                        f"whole periodic box, so a cell face reaches x = {gap[0]} ({gap[1]:.3g} "
                        f"from the nearest particle, {gap[2]:.3g} supports away), where no "
                        f"support covers it and the MLS basis cannot be built. Cut the cells "
                        f"there with free_surface=None or True, fill the box, or use "
                        f"another scheme (grow=True dilates the supports there, but the cells "
                        f"still reach into the vacuum). The MLS error: {exc}") from None
            ex["efg_free_surface"] = np.array([self.free_surface], dtype=np.int64)
            if self.hourglass > 0:
                ex["efg_xi"] = np.zeros_like(st.x)
                # the initial arrangement is the reference of the subzonal strains: xi = 0 at t = 0
                ex["efg_xi_ref"] = ops.sub.offset.copy()
            if self.volume_k > 0:
                # the initial volumes and cells are the reference of the geometric volumes (G1)
                ex["efg_v0"] = np.array(st.V, dtype=float)
                ex["efg_g0"] = np.array(ops.vol, dtype=float)
            self.sigma_min = check_support(ops.phi, self.kappa, self.default_equiv(), self.dim,
                                           self.order, float(self.params["min_singular"]))
            if self.rebuild_every != 0:
                self._set_reference(sim, st.x, st.V, 0, ops)
        else:
            self.material = np.array(ex["efg_material"]) if "efg_material" in ex else None
            if "efg_free_surface" in ex:
                self.free_surface = bool(ex["efg_free_surface"][0])
                self._surface_hourglass()
            if self.rebuild_every != 0:
                # recompute the reference operators deterministically from the stored reference
                self._ops = self._build(sim, ex["efg_X"], ex["efg_Vref"])
        if self.hourglass > 0 and "efg_xi" not in ex:
            raise ValueError("efg restart: the checkpoint has no hourglass state (efg_xi); it was "
                             "written with hourglass=0: restart with hourglass=0")
        if self.volume_k > 0 and "efg_v0" not in ex:
            raise ValueError("efg restart: the checkpoint has no geometric-volume reference "
                             "(efg_v0, efg_g0); it was written with volume_coupling=0 (before "
                             "2026-12-22 the 2D default) or before the reference was stored "
                             "as (V0, G0): restart with volume_coupling=0")
        if self.mass in efg_mass.ILU_METHODS and self.rebuild_every == 0 and sim.restarted:
            self._ilu = self._ilu_from_extra(sim)

    material = None

    def _materials(self, sim):
        """The materials of the contact cut (``materials``): None (one material, no cut),
        "density" (two, split at the geometric mean of the initial densities' extremes; refused
        without a contrast of at least 1.5) or one integer label per particle."""
        spec = self.params["materials"]
        st = sim.state
        if spec is None:
            return None
        if isinstance(spec, str):
            if spec != "density":
                raise ValueError(f"efg materials={spec!r}: use None, 'density' or one integer "
                                 "label per particle")
            rho = st.m / st.V
            lo, hi = float(rho.min()), float(rho.max())
            if not hi >= 1.5 * lo:
                raise ValueError(f"efg materials='density': the initial densities span "
                                 f"{lo:.4g}..{hi:.4g}, no contact to cut (a contrast of at "
                                 "least 1.5 is needed); pass the labels instead")
            return (rho > np.sqrt(lo * hi)).astype(np.int64)
        lab = np.asarray(spec)
        if lab.shape != (st.n,) or not np.issubdtype(lab.dtype, np.integer):
            raise ValueError(f"efg materials: one integer label per particle is needed (got "
                             f"shape {lab.shape}, dtype {lab.dtype}, for {st.n} particles)")
        return lab.astype(np.int64)

    def _surface_hourglass(self):
        """The 2D free-surface defaults of the subzonal reference (SURFACE_HOURGLASS) where
        the user left hourglass_ref / hourglass_tau at None."""
        if self.dim == 2 and self.free_surface:
            if self.params["hourglass_ref"] is None:
                self.hourglass_ref = SURFACE_HOURGLASS["hourglass_ref"]
            if self.params["hourglass_tau"] is None:
                self.hourglass_tau = SURFACE_HOURGLASS["hourglass_tau"]

    def default_equiv(self):
        return _kernels.unit_ball_volume(self.dim) * self.kappa ** self.dim

    def _support(self, V):
        return self.kappa * np.asarray(V, float) ** (1.0 / self.dim)

    def _build(self, sim, x, V, precond=None, cond=True):
        ops = Operators(np.array(x), self._support(V), self.box, sim.state.m, self.order,
                        sim.kernel_name, self.mass, self.tol, self.maxiter, precond=precond,
                        cond=cond, subcells=self.hourglass > 0, grow=bool(self.params["grow"]),
                        surface=True if self.free_surface else None, material=self.material)
        for k, v in ops.times.items():
            self.timers[k] = self.timers.get(k, 0.0) + v
        self._builds += 1
        return ops

    _builds = 0

    def _set_reference(self, sim, x, V, step, ops=None):
        ex = sim.state.extra
        ex["efg_X"] = np.array(x)
        ex["efg_Vref"] = np.array(V)
        if self.frame == "total":
            ex["efg_uhat"] = np.zeros_like(np.asarray(x))
        ex["efg_refstep"] = np.array([step], dtype=np.int64)
        self._ops = ops if ops is not None else self._build(sim, x, V)

    def _ilu_from_extra(self, sim):
        """The ILU of the every-evaluation frame, rebuilt from the configuration it was made at."""
        ex = sim.state.extra
        if self.mass not in efg_mass.ILU_METHODS or "efg_ilu_x" not in ex:
            return None
        x, V = ex["efg_ilu_x"], ex["efg_ilu_V"]
        phi = mls.shape_functions(x, x, self._support(V), order=self.order,
                                  kernel=sim.kernel_name, derivatives=0, box=self.box).phi
        return efg_mass.ilu(phi)

    # ------------------------------------------------------------------ one evaluation
    def _stage(self, sim, ops, x, v, u, V, uhat, acc, fresh, xi=None):
        """Forces at one state: returns a dict with the particle force g + F_visc, the
        divergence closure and what the time step needs. ``uhat``: None (the operators are
        used as they are: built at x, or frozen since the last rebuild) or the displacement
        coefficients of the total-Lagrangian frame (current face vectors cof(F) b0). ``fresh``:
        the operators were built at x (their face normals are current)."""
        st = sim.state
        m = st.m
        dim = self.dim
        t0 = time.perf_counter()
        rho = m / V
        P = sim.eos.pressure(rho, u)
        c = sim.eos.sound_speed(rho, u)
        B, BT = ops.B, ops.BT
        merged = self.hourglass > 0 and uhat is None
        if merged:
            cof = None
            f = None          # cell and subzonal pressures in one pass below
        elif uhat is None:
            cof = None
            f = np.stack([BT[a] @ P for a in range(dim)], axis=1)
        else:
            F = np.empty((x.shape[0], dim, dim))
            ud = uhat - (m @ uhat) / m.sum()         # a rigid translation gives F = I exactly
            for a in range(dim):
                for b in range(dim):
                    F[:, a, b] = (B[b] @ ud[:, a]) / ops.vol + (1.0 if a == b else 0.0)
            cof = _cofactor(F)
            f = np.stack([sum(BT[b] @ (P * cof[:, a, b]) for b in range(dim))
                          for a in range(dim)], axis=1)
        dp = None
        if self.hourglass > 0:
            # subzonal pressures (subcells.py, S2) through the subcell operator
            th = time.perf_counter()
            dp = ops.sub.pressures(xi, rho, c, self.hourglass)
            if merged:
                # the cell operator is the sum of its subcells' (the internal sides cancel), so
                # B^T p + B_sub^T dp = B_sub^T (p[cell] + dp): one pass through Psi_all
                f = ops.sub.force(ops.psi_allT, P[ops.sub.cell] + dp)
            else:
                f = f + ops.sub.force(ops.psi_allT, dp)
            self._t["hourglass"] += time.perf_counter() - th
        scale = None
        if ops.solver.method in efg_mass.ITERATIVE:
            aP = np.abs(P)
            scale = [np.linalg.norm(ops.absBT[a] @ aP) for a in range(dim)]
        t1 = time.perf_counter()
        g, sf = ops.solver.forces(f, scale)
        t2 = time.perf_counter()
        # pairwise edge viscosity on the faces (current normals)
        fc = ops.faces
        K, L = fc.owner, fc.neigh
        if fresh:
            nrm = fc.normal
        else:
            d = self.box.minimum_image(x[L] - x[K])
            nrm = d / np.sqrt((d * d).sum(axis=1))[:, None]
        nrm = np.ascontiguousarray(nrm, dtype=float)
        w = efg_visc.normal_jump(K, L, nrm, np.ascontiguousarray(v, dtype=float))
        comp = np.minimum(w, 0.0)
        tl = time.perf_counter()
        # the linear term at shear_alpha outside compressions (sec. 11.4): the gate is the
        # compression switch at SHEAR_GATE's thresholds, computed in the limiter's face loop
        gate = self.shear_alpha < 1.0 and self.limiter != "none" and self.cL != 0.0
        if self.limiter == "none":
            wq = comp
        else:
            lj = self._limited_jump(self.box, fc, K, L, x, v, V, c, w, gate)
            if gate:
                lj, sw = lj
            wq = np.where(w < 0.0, np.minimum(lj, 0.0), 0.0)
        self._t["limiter"] += time.perf_counter() - tl
        wQ = comp if self.limit_quadratic is False else wq
        if gate:
            wq = wq * (self.shear_alpha + (1.0 - self.shear_alpha) * sw)
        bal = self._balsara(fc, K, L, nrm, v, c, V, x.shape[0]) if self.balsara and dim > 1 \
            else _NO_FACES
        Fv, qa = efg_visc.forces(K, L, nrm, np.ascontiguousarray(fc.area, dtype=float),
                                 np.ascontiguousarray(rho, dtype=float),
                                 np.ascontiguousarray(c, dtype=float),
                                 np.ascontiguousarray(wQ, dtype=float),
                                 np.ascontiguousarray(wq, dtype=float), self.cQ, self.cL,
                                 np.ascontiguousarray(bal, dtype=float), x.shape[0])
        Ftot = g + Fv
        vq = None
        if self.volume_k > 0:
            tg = time.perf_counter()
            Fg, vq = self._geometric_pressure(sim, ops, x, rho, c, V)
            Ftot = Ftot + Fg
            self._t["volume"] += time.perf_counter() - tg
        if acc is not None:
            Ftot = Ftot + m[:, None] * acc
        if self.fixed.any():
            Ftot[self.fixed] = 0.0                  # the wall rows do not move
        tot = np.abs(g).sum()
        mom = float(np.abs(Ftot.sum(axis=0)).max() / tot) \
            if (acc is None and tot > 0 and not self.fixed.any()) else 0.0
        self._t["force"] += t1 - t0 + (time.perf_counter() - t2)
        self._t["solve"] += t2 - t1
        self._acc_stats(sf, "forces")
        return dict(F=Ftot, P=P, rho=rho, c=c, qa=qa, nrm=nrm, cof=cof, comp=comp, mom=mom,
                    dp=dp, xi=xi, V=V, merged=merged, vq=vq)

    def _geometric_pressure(self, sim, ops, x, rho, c, V):
        """(F, q r) of the geometric-volume pressure (volume_coupling.py, G1-G3) at x: the
        cells' volumes and face derivatives of the operators, linearised from their build
        positions when they are frozen."""
        if ops.vgrad is None:
            ops.vgrad = efg_vcoup.face_gradients(ops.faces, ops.x, self.box)
        eKL, eLK = ops.vgrad
        K, L = ops.faces.owner, ops.faces.neigh
        n = x.shape[0]
        G = ops.vol + efg_vcoup.volume_change(K, L, eKL, eLK, self.box.minimum_image(x - ops.x), n)
        V0, G0 = sim.state.extra["efg_v0"], sim.state.extra["efg_g0"]
        q = efg_vcoup.pressures(self.volume_k, rho, c, V, V0, G0, G)
        qr = q * (V0 / G0)
        if self.fixed.any():
            qr = np.where(self.fixed, 0.0, qr)
        return efg_vcoup.forces(K, L, eKL, eLK, qr, n), qr

    def _limited_jump(self, box, fc, K, L, x, v, V, c, w, with_switch=False):
        """The normal velocity jump across each face left by a limited linear reconstruction
        (:mod:`meshless.hydro.efg.limiter`; docs/methods/efg-hydro.md sec. 11.3): a linear field
        gives 0, a smooth wave O(l^2), a step or a strong compression the full jump."""
        d = box.minimum_image(x[L] - x[K])
        return efg_limiter.limited_jump(K, L, d, fc.area, v, V, c, self.limiter,
                                        (ETA_CRIT, ETA_FOLD), SHOCK_ON, with_switch,
                                        self.shear_gate)

    def _balsara(self, fc, K, L, nrm, v, c, V, n):
        """Face factor (f_K + f_L)/2 with the Balsara (1995) shear switch per cell,
        f = |div v| / (|div v| + |curl v| + 1e-4 c / l), div and curl by Green-Gauss over the
        cell faces with the face value (v_K + v_L)/2."""
        dim = self.dim
        an = fc.area[:, None] * nrm
        vf = 0.5 * (v[K] + v[L])
        div_f = (vf * an).sum(axis=1)
        div = (np.bincount(K, weights=div_f, minlength=n)
               - np.bincount(L, weights=div_f, minlength=n)) / V
        if dim == 2:
            cf = an[:, 0] * vf[:, 1] - an[:, 1] * vf[:, 0]
            curl = np.abs(np.bincount(K, weights=cf, minlength=n)
                          - np.bincount(L, weights=cf, minlength=n)) / V
        else:
            cf = np.cross(an, vf)
            cv = np.stack([np.bincount(K, weights=cf[:, a], minlength=n)
                           - np.bincount(L, weights=cf[:, a], minlength=n) for a in range(3)], 1)
            curl = np.sqrt((cv * cv).sum(axis=1)) / V
        ad = np.abs(div)
        f = ad / (ad + curl + 1e-4 * c / V ** (1.0 / dim))
        return 0.5 * (f[K] + f[L])

    def _rates(self, sim, ops, ev, vb):
        """du/dt, dV/dt and the velocity coefficients for the transport velocity vb (E1, E2, E5)."""
        t0 = time.perf_counter()
        # D = B Phi^-1 P v with P v = v - vbar: the transpose of the force operator with the
        # momentum projection (docs/methods/efg-hydro.md, "exact invariants"); chat = c - vbar
        chat, vbar, sc = ops.solver.coefficients(vb)
        t1 = time.perf_counter()
        dim = self.dim
        B = ops.B
        Dsub = None
        if ev["merged"]:
            # the transpose of the merged force: D_K = sum over the subcells of K of D_r
            Dsub = ops.sub.flux(ops.psi_all_mv, chat)
            D = np.bincount(ops.sub.cell, weights=Dsub, minlength=chat.shape[0])
        elif ev["cof"] is None:
            D = sum(B[a] @ chat[:, a] for a in range(dim))
        else:
            cof = ev["cof"]
            D = sum(cof[:, a, b] * (B[b] @ chat[:, a]) for a in range(dim) for b in range(dim))
        fc = ops.faces
        K, L = fc.owner, fc.neigh
        n = vb.shape[0]
        # the viscous work q_f A_f w_f (<= 0 when compressing), half to each side as heat
        heat = efg_visc.heating(K, L, ev["nrm"], ev["qa"], np.ascontiguousarray(vb, dtype=float), n)
        dU = -ev["P"] * D + heat
        if ev["vq"] is not None:
            # the work of the geometric-volume pressure is heat (G3)
            tg = time.perf_counter()
            eKL, eLK = ops.vgrad
            dU = dU - ev["vq"] * efg_vcoup.volume_change(K, L, eKL, eLK, vb, n)
            self._t["volume"] += time.perf_counter() - tg
        dxi = None
        th = time.perf_counter()
        if self.hourglass > 0:
            # subcell fluxes (S1): the work of the subzonal pressures is heat, and xi follows (S3)
            sub = ops.sub
            if Dsub is None:
                Dsub = ops.sub.flux(ops.psi_all_mv, chat)
            dU = dU - np.bincount(sub.cell, weights=ev["dp"] * Dsub, minlength=n)
            dxi = sub.xi_rate(Dsub)
            if self.hourglass_tau is not None:
                dxi = dxi - ev["xi"] * (ev["c"] / (self.hourglass_tau * ev["V"] ** (1.0 / dim)))[:, None]
            self._t["hourglass"] += time.perf_counter() - th
        if self.fixed.any():
            dU[self.fixed] = 0.0
            D = np.where(self.fixed, 0.0, D)
            if dxi is not None:
                dxi[self.fixed] = 0.0
        self._t["solve"] += t1 - t0
        self._t["force"] += time.perf_counter() - t1
        self._acc_stats(sc, "kinematics")
        self._dxi = dxi
        return dU, D, chat + vbar

    def _face_strain(self, sim, x, X):
        """max over the faces of the frozen operators of |(x_L - x_K) - (X_L - X_K)| / s_KL:
        the deformation (shear included) of the particle pairs since the window's rebuild."""
        fc = self._ops.faces
        K, L = fc.owner, fc.neigh
        dd = self.box.minimum_image(x[L] - x[K]) - self.box.minimum_image(X[L] - X[K])
        return float(np.sqrt(np.max((dd * dd).sum(axis=1) / fc.sep ** 2)))

    def _xi_geometric(self, sim, ops):
        """xi of operators built at the current positions: the generators' offsets from their
        cells' centroids relative to the initial ones (subcells.py, "reference")."""
        return ops.sub.offset - sim.state.extra["efg_xi_ref"]

    def _acc_stats(self, s, solve="mass"):
        self._stats["iterations"] += s.iterations
        self._stats["solves"] += s.solves
        self._stats["residual"] = max(self._stats["residual"], s.residual)
        if s.unconverged:                      # efg_mass.report_convergence says so per step
            bad = self._stats.setdefault("unconverged", {})
            bad[solve] = max(bad.get(solve, 0.0), s.scaled)

    def _reset_counters(self):
        self._t = {"force": 0.0, "solve": 0.0, "integrate": 0.0, "hourglass": 0.0, "limiter": 0.0,
                   "volume": 0.0}
        self._stats = {"iterations": 0, "solves": 0, "residual": 0.0}

    def _fresh_ops(self, sim, x, V, step, first=True):
        """Operators at x for the every-evaluation frame (``cg-ilu``: the ILU(Phi) of an
        earlier configuration is reused for ``ilu_every`` steps; its positions and volumes are
        kept in ``state.extra`` so a restart rebuilds the same preconditioner)."""
        if self.mass not in efg_mass.ILU_METHODS:
            # the LU's 1-norm condition estimate costs ~20 solves: every ilu_every steps
            return self._build(sim, x, V, cond=(step % self.ilu_every == 0 and first))
        ex = sim.state.extra
        last = int(ex["efg_ilu_step"][0]) if "efg_ilu_step" in ex else None
        if self._ilu is not None and last is not None and step - last < self.ilu_every:
            return self._build(sim, x, V, precond=self._ilu)
        ops = self._build(sim, x, V)
        self._ilu = ops.solver.ilu
        ex["efg_ilu_x"] = np.array(x)
        ex["efg_ilu_V"] = np.array(V)
        ex["efg_ilu_step"] = np.array([step], dtype=np.int64)
        return ops

    # ------------------------------------------------------------------ engine hooks
    def evaluate(self, sim, x, v, u, V, alpha, t):
        """Semi-discrete rates at (x, v, u, V) with operators built at x (E1-E6)."""
        self._reset_counters()
        ops = self._build(sim, x, V, precond=self._ilu if self.mass in efg_mass.ILU_METHODS else None)
        xi = None
        if self.hourglass > 0:
            xi = self._xi_geometric(sim, ops) if self.hourglass_ref == "geometric" \
                else sim.state.extra["efg_xi"]
        ev = self._stage(sim, ops, x, v, u, V, None, None, True, xi)
        dU, D, _ = self._rates(sim, ops, ev, v)
        efg_mass.report_convergence(sim, self._stats, self.mass, self.tol, self.maxiter)
        fc = ops.faces
        c = ev["c"]
        vsig = ops.face_max(np.maximum(c[fc.owner], c[fc.neigh]) - self.cQ * ev["comp"], c)
        h = V ** (1.0 / self.dim)
        return Evaluation(F=ev["F"], dU=dU, rho=ev["rho"], P=ev["P"], c=c, vsig=vsig,
                          h=h, V=V, dV=D, Z=sim.state.m.copy(), y=ev["rho"],
                          info={"momentum_rate": ev["mom"], "cond": ops.solver.cond})

    def step(self, sim, dt):
        """One RK2-average step (module docstring), all frames; returns the step diagnostics.

        A step of the updated frame whose half or end state fails (u or V not positive) is
        retaken as two half steps with the operators built at every evaluation, halving down
        to dt / 2**RETRY_DEPTH; only then is the breakdown raised, with the state of the step's
        start (docs/methods/efg-hydro.md sec. 7, "Retaken steps")."""
        with threads_for(sim.state.n):
            if self.frame != "updated":
                return self._step(sim, dt, sim.t)
            st = sim.state
            keep = {k: getattr(st, k) for k in _STEP_FIELDS}
            extra, ops, ilu = dict(st.extra), self._ops, self._ilu
            try:
                info, parts = self._step_or_retry(sim, dt, sim.t, 0)
            except Breakdown as exc:
                if not getattr(exc, "retaken", False):
                    raise
                for k, val in keep.items():
                    setattr(st, k, val)
                st.extra.clear()
                st.extra.update(extra)
                self._ops, self._ilu = ops, ilu
                raise
            if parts > 1:
                if self.rebuild_every != 0:
                    # the window restarts at the end state (the next step is its first)
                    self._set_reference(sim, st.x, st.V, sim.steps + 1)
                info["substeps"] = parts
                self.history[-1]["substeps"] = parts
            return info

    def _step_or_retry(self, sim, dt, t, depth):
        """(info, number of steps taken): one step of dt, or its halves if it breaks down."""
        try:
            return self._step(sim, dt, t), 1
        except Breakdown as exc:
            if depth >= RETRY_DEPTH:
                if depth == 0:
                    raise
                err = Breakdown(f"{exc} (the step was retaken down to dt/{2 ** depth} with "
                                "the operators rebuilt at every evaluation)", t=exc.t,
                                particle=exc.particle, quantity=exc.quantity, value=exc.value)
                err.retaken = True
                raise err from None
        every = self.rebuild_every
        self.rebuild_every = 0
        try:
            _, n1 = self._step_or_retry(sim, 0.5 * dt, t, depth + 1)
            info, n2 = self._step_or_retry(sim, 0.5 * dt, t + 0.5 * dt, depth + 1)
        finally:
            self.rebuild_every = every
        return info, n1 + n2

    def _step(self, sim, dt, t):
        st = sim.state
        ex = st.extra
        m = st.m
        self._reset_counters()
        timers0 = dict(self.timers)
        builds0 = self._builds
        tt = time.perf_counter()
        x0, v0, u0, V0 = st.x, st.v, st.u, st.V
        acc = None
        if sim.accel is not None:
            acc = np.asarray(sim.accel(x0, t), float).reshape(x0.shape)
        step = sim.steps
        window = self.rebuild_every != 0
        if window:
            if self.frame == "updated":
                ref = int(ex["efg_refstep"][0])
                strain = float(np.max(np.abs(V0 / ex["efg_Vref"] - 1.0)))
                shear = self._face_strain(sim, x0, ex["efg_X"]) if self.rebuild_shear else None
                if step - ref >= self.rebuild_every or strain > self.rebuild_strain \
                        or (shear is not None and shear > self.rebuild_shear):
                    self._set_reference(sim, x0, V0, step)
            ops1 = ops2 = self._ops
            fresh1 = int(ex["efg_refstep"][0]) == step
            uh0 = ex["efg_uhat"] if self.frame == "total" else None
        else:
            ops1 = self._fresh_ops(sim, x0, V0, step)
            fresh1 = True
            uh0 = None
        # ---- stage 1 at S0
        hg = self.hourglass > 0
        xi0 = None
        if hg:
            xi0 = self._xi_geometric(sim, ops1) if fresh1 and self.hourglass_ref == "geometric" \
                else ex["efg_xi"]
        e1 = self._stage(sim, ops1, x0, v0, u0, V0, uh0, acc, fresh1, xi0)
        a0 = e1["F"] / m[:, None]
        vb1 = v0 + 0.5 * dt * a0
        dU1, D1, ch1 = self._rates(sim, ops1, e1, vb1)
        ti = time.perf_counter()
        xh = self.box.wrap(x0 + 0.5 * dt * vb1)
        uh = u0 + 0.5 * dt * dU1 / m
        Vh = V0 + 0.5 * dt * D1
        xih = xi0 + 0.5 * dt * self._dxi if hg else None     # (windows; rebuilt below otherwise)
        self._check(sim, uh, Vh, xh, vb1, t + 0.5 * dt)
        self._t["integrate"] += time.perf_counter() - ti
        # ---- stage 2 at S_half
        if window:
            uhh = None if uh0 is None else uh0 + 0.5 * dt * ch1
        else:
            ops2 = self._fresh_ops(sim, xh, Vh, step, first=False)
            uhh = None
        if sim.accel is not None:
            acc = np.asarray(sim.accel(xh, t + 0.5 * dt), float).reshape(x0.shape)
        if hg and not window and self.hourglass_ref == "geometric":
            xih = self._xi_geometric(sim, ops2)
        e2 = self._stage(sim, ops2, xh, vb1, uh, Vh, uhh, acc, not window, xih)
        ah = e2["F"] / m[:, None]
        vb2 = v0 + 0.5 * dt * ah
        dU2, D2, ch2 = self._rates(sim, ops2, e2, vb2)
        ti = time.perf_counter()
        x1 = self.box.wrap(x0 + dt * vb2)
        v1 = v0 + dt * ah
        u1 = u0 + dt * dU2 / m
        V1 = V0 + dt * D2
        self._check(sim, u1, V1, x1, v1, t + dt)
        if uh0 is not None:
            ex["efg_uhat"] = uh0 + dt * ch2
        if hg:
            ex["efg_xi"] = xi0 + dt * self._dxi
        st.x, st.v, st.u, st.V = x1, v1, u1, V1
        st.H = ops2.H if window else self._support(V1)
        st.rho, st.p, st.c = e2["rho"], e2["P"], e2["c"]
        st.Z, st.y = m.copy(), e2["rho"]
        st.a, st.du, st.dV = ah, dU2 / m, D2
        # next time step from the end state on the last faces: dt = cfl l / v_sig
        c1 = sim.eos.sound_speed(m / V1, u1)
        fc = ops2.faces
        K, L = fc.owner, fc.neigh
        d = self.box.minimum_image(x1[L] - x1[K])
        nrm = d / np.sqrt((d * d).sum(axis=1))[:, None]
        comp = np.minimum(((v1[L] - v1[K]) * nrm).sum(axis=1), 0.0)
        vsig = ops2.face_max(np.maximum(c1[K], c1[L]) - self.cQ * comp, c1)
        if self.hourglass > 0 and self._mass_contrast:
            # the Galerkin force reaches a particle's neighbours whatever their masses (Phi^-T
            # does not see m): a light particle beside a heavy one feels the subzonal stiffness of
            # the heavy one's subcells, a frequency sqrt(k m_L / m_K) times its own (measured:
            # air on water at ratio 100 broke down in 15 steps without this)
            mr = np.maximum(st.m[L] / st.m[K], st.m[K] / st.m[L])
            vsig = vsig * np.sqrt(np.maximum(1.0, ops2.face_max(self.hourglass * mr, 1.0)))
        self._t["integrate"] += time.perf_counter() - ti
        total = time.perf_counter() - tt
        efg_mass.report_convergence(sim, self._stats, self.mass, self.tol, self.maxiter)
        info = {"iterations": self._stats["iterations"], "residual": self._stats["residual"],
                "solves": self._stats["solves"], "cond": self._cond_of(ops1, ops2),
                "momentum_rate": max(e1["mom"], e2["mom"]), "builds": self._builds - builds0,
                "t_step": total}
        for key in ("cells", "shape", "operator", "subcells", "precond"):
            info[f"t_{key}"] = self.timers.get(key, 0.0) - timers0.get(key, 0.0)
        for key, val in self._t.items():
            info[f"t_{key}"] = val
        # force is exclusive of the issue-19 terms timed inside it
        info["t_force"] = self._t["force"] - self._t["hourglass"] - self._t["limiter"] \
            - self._t["volume"]
        self.history.append(info)
        # the engine takes the next time step from the end state's lengths and signal speeds
        return {**info, "h": V1 ** (1.0 / self.dim), "vsig": vsig}

    _cond_last = float("nan")

    def _cond_of(self, *opss):
        """The latest condition estimate: CG's Lanczos value of this step, else the LU's
        1-norm estimate of the last factorisation that computed one."""
        for ops in reversed(opss):
            if np.isfinite(ops.solver.cond):
                self._cond_last = float(ops.solver.cond)
                break
        return self._cond_last

    def _check(self, sim, u, V, x, v, t):
        bad = ~(u > 0) | ~(V > 0) | ~np.isfinite(u) | ~np.isfinite(V)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise Breakdown(f"efg: particle {i} has u={float(u[i])!r}, V={float(V[i])!r} at t={float(t)!r} "
                            f"(x={x[i].tolist()}, v={v[i].tolist()}); the time step is too "
                            "large for this flow: lower cfl, or raise the viscosity", t=t,
                            particle=i, quantity="u" if not u[i] > 0 else "V",
                            value=float(u[i] if not u[i] > 0 else V[i]))

    def output(self, sim):
        st = sim.state
        rho = st.m / st.V
        return {"Z": st.m.copy(), "y": rho, "rho": rho, "V": st.V.copy()}
