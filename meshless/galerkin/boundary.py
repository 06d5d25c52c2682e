"""Boundary conditions for EFG: Nitsche (default), Lagrange multipliers, penalty; natural loads.

MLS shape functions do not interpolate (phi_I(x_J) != delta_IJ), so u = g cannot be imposed by
fixing nodal values; strong imposition at nodes breaks the patch test (Hillman & Lin). Three
weak methods are offered, chosen by one parameter ``bc``:

``"nitsche"`` (default; Nitsche 1971; Fernandez-Mendez & Huerta 2004, CMAME 193:1257, eq. 9)
    symmetric Nitsche: adds, on the Dirichlet boundary Gamma_D,
    ``- int v k du/dn - int k dv/dn (u - g) + int beta_h v (u - g)``, beta_h = beta k / h.
    Consistent (the exact solution satisfies the discrete equations), symmetric, and coercive
    for beta above a threshold set by the inverse inequality of the basis. Default
    ``beta = 100 * order**2`` with ``h`` the local facet size (see docs/galerkin.md for the
    measured threshold). For elasticity the flux is the traction sigma(u).n and beta_h =
    beta * max(diag D) / h.
``"lagrange"`` (Belytschko, Lu & Gu 1994, eq. 15; Dolbow & Belytschko 1998, eqs. 47-52)
    a multiplier field lambda on Gamma_D, piecewise constant on the background mesh's boundary
    facets (one value per facet and constrained component): constraint rows
    G_fJ = int_f phi_J ds, q_f = int_f g ds, saddle-point system [[K, G^T], [G, 0]]. P0
    multipliers represent the exact multiplier -k du/dn of a linear field (which jumps at
    corners) exactly, so the patch test passes.
``"penalty"`` (Zhu & Atluri 1998, Comput. Mech. 21:211)
    ``int alpha v (u - g)``, alpha = beta k / h, default ``beta = 10**(2 + 2 order)``. Not
    consistent: the error is O(1/beta), and a huge beta over-constrains (locks) the boundary
    shape functions (u_h = g at every boundary Gauss point), so beta is moderate; beta >= 1e8
    gives a RuntimeWarning that names beta and suggests Nitsche. With VCI test
    gradients built from the natural boundary only (``solve(..., vci=True)``) the penalty form
    becomes variationally consistent for linear fields and passes the patch test to round-off.

Each function returns a :class:`BoundaryTerms`; add them up and hand them to
:func:`assemble_system`.  Vector versions take ``components`` (axis-aligned constraints, e.g.
symmetry planes u_y = 0): only the chosen components are constrained, the others keep their
natural (traction) condition.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from meshless.galerkin.assembly import (
    _dw_operator,
    row_scale,
    strain_matrix,
    voigt_pairs,
)

__all__ = [
    "BC_METHODS",
    "BoundaryTerms",
    "assemble_system",
    "default_beta",
    "dirichlet",
    "dirichlet_elastic",
    "flux_load",
    "solve_linear",
    "traction_load",
    "traction_operator",
]

BC_METHODS = ("nitsche", "lagrange", "penalty")


@dataclass
class BoundaryTerms:
    """Additive boundary contributions to a linear system K u = f.

    Attributes
    ----------
    K : csr_matrix or None, added to the stiffness (Nitsche, penalty)
    f : ndarray or None, added to the load
    G : csr_matrix or None, constraint rows G u = q (Lagrange multipliers)
    q : ndarray or None
    """

    K: sp.csr_matrix | None = None
    f: np.ndarray | None = None
    G: sp.csr_matrix | None = None
    q: np.ndarray | None = None

    def __add__(self, other: BoundaryTerms) -> BoundaryTerms:
        def add(a, b):
            if a is None:
                return b
            return a if b is None else a + b

        def stack(a, b, vec):
            if a is None:
                return b
            if b is None:
                return a
            return np.concatenate([a, b]) if vec else sp.vstack([a, b], format="csr")

        return BoundaryTerms(add(self.K, other.K), add(self.f, other.f),
                             stack(self.G, other.G, False), stack(self.q, other.q, True))


def _check_bc(bc):
    if bc not in BC_METHODS:
        raise ValueError(f"bc={bc!r}; choose one of {BC_METHODS}")


def default_beta(bc: str, order: int = 1) -> float:
    """Default dimensionless stabilisation: Nitsche 100 order^2, penalty 10^(2 + 2 order) capped
    at 1e6 (1e4 for order 1, 1e6 for order 2 and up; Lagrange: unused). The cap: at order 3,
    1e8 loses accuracy (poisson-sine, n = 8, L2 1.9e-4 at 1e4, 8.3e-4 at 1e6, 7.7e-3 at 1e8).
    See docs/galerkin.md for the scans.

    Parameters
    ----------
    bc : "nitsche", "lagrange" or "penalty"
    order : MLS basis order

    Returns
    -------
    float
    """
    _check_bc(bc)
    return {"nitsche": 100.0 * max(order, 1) ** 2, "penalty": min(10.0 ** (2 + 2 * max(order, 1)), 1e6),
            "lagrange": 0.0}[bc]


#: penalty parameters at or above this lose accuracy (the boundary locks): a RuntimeWarning
PENALTY_BETA_WARN = 1e8


def _warn_large_penalty(bc, beta):
    """RuntimeWarning for a penalty beta >= 1e8 (docs/galerkin.md, "penalty"; issue 11).

    Measured (poisson-sine, order 1, n = 8): L2 error 8.9e-3 at beta = 1e4, 0.16 at 1e8, 0.76 at
    1e10; order 3, n = 8: 1.9e-4 at 1e4, 7.7e-3 at 1e8.
    """
    if bc == "penalty" and beta >= PENALTY_BETA_WARN:
        import warnings

        warnings.warn(f"penalty beta={beta:.3g} >= {PENALTY_BETA_WARN:.0e}: the penalty form "
                      "over-constrains (locks) the boundary and loses accuracy (Poisson order 1, "
                      "n = 8: L2 error 0.16 at beta = 1e8 against 8.9e-3 at 1e4); use "
                      "bc='nitsche' (consistent at any beta, the default) or a smaller beta "
                      "(1e4..1e6)", RuntimeWarning, stacklevel=3)


def _arr(name, v, P, shape_tail=()):
    a = np.asarray(v, dtype=np.float64)
    try:
        a = np.broadcast_to(a, (P,) + shape_tail)
    except ValueError:
        raise ValueError(f"{name} has shape {a.shape}; pass a scalar or shape "
                         f"{(P,) + shape_tail}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or inf; pass finite values")
    return np.ascontiguousarray(a)


def _normal_derivative(sf_b, normals):
    P = sf_b.phi.shape[0]
    n = _arr("normals", normals, P, (len(sf_b.dphi),))
    out = row_scale(sf_b.dphi[0], n[:, 0])
    for a in range(1, len(sf_b.dphi)):
        out = out + row_scale(sf_b.dphi[a], n[:, a])
    return sp.csr_matrix(out)


def _facet_sum(weights, facet_of_point, rows_mask=None):
    """Sparse S (n_facets_used x P) with S[f, p] = w_p for the points of facet f."""
    P = weights.size
    if facet_of_point is None:
        raise ValueError("bc='lagrange' needs facet_of_point (from quadrature.facet_quadrature) "
                         "to build the piecewise-constant multipliers")
    fo = np.asarray(facet_of_point, dtype=np.int64)
    if fo.shape != (P,):
        raise ValueError(f"facet_of_point has shape {fo.shape}, expected ({P},)")
    uniq, row = np.unique(fo, return_inverse=True)
    return sp.csr_matrix((weights, (row, np.arange(P))), shape=(uniq.size, P))


def dirichlet(sf_b, weights_b, normals, g, bc: str = "nitsche", k=1.0, h=None, beta=None,
              facet_of_point=None, order: int = 1) -> BoundaryTerms:
    """Scalar essential condition u = g on boundary quadrature points (weak imposition).

    Nitsche (symmetric; Fernandez-Mendez & Huerta 2004, eq. 9; beta_h = beta k / h):
    K += -Phi^T W k dPhi_n - dPhi_n^T W k Phi + Phi^T W beta_h Phi,
    f += -dPhi_n^T W k g + Phi^T W beta_h g.
    Lagrange (P0 on facets): G = S Phi, q = S g with S the facet-sum of weights.
    Penalty: K += Phi^T W alpha Phi, f += Phi^T W alpha g, alpha = beta k / h.

    Parameters
    ----------
    sf_b : ShapeFunctions-like at the Dirichlet boundary points (with derivatives for Nitsche)
    weights_b : (P,) boundary weights
    normals : (P, dim) outward unit normals
    g : float or (P,) prescribed values
    bc : "nitsche" | "lagrange" | "penalty"
    k : float or (P,) conductivity on the boundary
    h : float or (P,) local mesh size (needed by Nitsche and penalty)
    beta : float, dimensionless stabilisation (default :func:`default_beta`)
    facet_of_point : (P,) int, facet index of every point (Lagrange only)
    order : int, basis order (sets the default beta)

    Returns
    -------
    BoundaryTerms
    """
    _check_bc(bc)
    w = np.asarray(weights_b, dtype=np.float64)
    P = w.size
    Phi = sp.csr_matrix(sf_b.phi)
    if Phi.shape[0] != P:
        raise ValueError(f"sf_b has {Phi.shape[0]} points but weights_b has {P}")
    g = _arr("g", g, P)
    if bc == "lagrange":
        S = _facet_sum(w, facet_of_point)
        return BoundaryTerms(G=sp.csr_matrix(S @ Phi), q=S @ g)
    if h is None:
        raise ValueError(f"bc={bc!r} needs the local mesh size h (scalar or one per point)")
    h = _arr("h", h, P)
    if np.any(h <= 0):
        raise ValueError("h must be > 0 at every boundary point")
    k = _arr("k", k, P)
    beta = default_beta(bc, order) if beta is None else float(beta)
    if not beta > 0:
        raise ValueError(f"beta={beta!r} must be > 0")
    _warn_large_penalty(bc, beta)
    a = beta * k / h
    K = Phi.T @ row_scale(Phi, w * a)
    f = np.asarray(Phi.T @ (w * a * g)).ravel()
    if bc == "nitsche":
        Dn = _normal_derivative(sf_b, normals)
        C = Phi.T @ row_scale(Dn, w * k)
        K = K - C - C.T
        f = f - np.asarray(Dn.T @ (w * k * g)).ravel()
    return BoundaryTerms(K=sp.csr_matrix(K), f=f)


def _vector_phi(Phi, dim):
    return sp.block_diag([Phi] * dim, format="csr")


def traction_operator(sf_b, normals, D):
    """Sparse T with (T u)_{iP+p} = sigma_ij(u)(x_p) n_j(x_p), shape (dim*P, dim*N).

    Built as T = Nn (D (x) I) B: B the Voigt strain operator, Nn the (dim*P, ns*P) normal
    matrix [[n_x, 0, n_y], [0, n_y, n_x]] (2D) per point (Dolbow & Belytschko 1998, eq. 52).

    Parameters
    ----------
    sf_b : ShapeFunctions-like at boundary points (with derivatives)
    normals : (P, dim)
    D : (ns, ns) or (P, ns, ns)

    Returns
    -------
    csr_matrix
    """
    dim = len(sf_b.dphi)
    P = sf_b.phi.shape[0]
    n = _arr("normals", normals, P, (dim,))
    pairs = voigt_pairs(dim)
    blocks = [[None] * len(pairs) for _ in range(dim)]
    for s, (i, j) in enumerate(pairs):
        blocks[i][s] = sp.diags(n[:, j])
        if i != j:
            blocks[j][s] = sp.diags(n[:, i])
    for i in range(dim):
        for s in range(len(pairs)):
            if blocks[i][s] is None:
                blocks[i][s] = sp.csr_matrix((P, P))
    Nn = sp.bmat(blocks, format="csr")
    return sp.csr_matrix(Nn @ (_dw_operator(D, np.ones(P)) @ strain_matrix(sf_b.dphi)))


def _components(components, dim):
    if components is None:
        return list(range(dim))
    comps = sorted({int(c) for c in np.atleast_1d(components)})
    if not comps or comps[0] < 0 or comps[-1] >= dim:
        raise ValueError(f"components={components!r} must be a non-empty subset of "
                         f"0..{dim - 1}")
    return comps


def dirichlet_elastic(sf_b, weights_b, normals, g, D, bc: str = "nitsche", h=None, beta=None,
                      components=None, facet_of_point=None, order: int = 1) -> BoundaryTerms:
    """Vector essential condition u_c = g_c (c in ``components``) on boundary points.

    With M the 0/1 mask of constrained components and T the traction operator
    (:func:`traction_operator`), Nitsche (Fernandez-Mendez & Huerta 2004, section 4;
    Griebel & Schweitzer 2003) adds
    K += -Phi^T M W T - T^T M W Phi + Phi^T M W beta_h Phi, f += -T^T M W g + Phi^T M W beta_h g
    with beta_h = beta max(diag D) / h. Lagrange: one P0 multiplier per facet and constrained
    component (Dolbow & Belytschko 1998, eqs. 47-52 with a piecewise-constant multiplier).
    Penalty: K += alpha Phi^T M W Phi, alpha = beta max(diag D) / h.
    The traction of the unconstrained components is a natural condition: add it with
    :func:`traction_load` (``solve`` does this from the exact stress).

    Parameters
    ----------
    sf_b : ShapeFunctions-like at the boundary points
    weights_b : (P,) boundary weights
    normals : (P, dim) outward unit normals
    g : (P, dim) prescribed displacement (unconstrained components ignored)
    D : (ns, ns) or (P, ns, ns) material matrix
    bc : "nitsche" | "lagrange" | "penalty"
    h : float or (P,) local mesh size (Nitsche, penalty)
    beta : float, dimensionless stabilisation (default :func:`default_beta`)
    components : None (all) or iterable of axis indices
    facet_of_point : (P,) int (Lagrange)
    order : int

    Returns
    -------
    BoundaryTerms (blocked DOF order, dof c*N + I)
    """
    _check_bc(bc)
    w = np.asarray(weights_b, dtype=np.float64)
    P = w.size
    dim = len(sf_b.dphi) if sf_b.dphi else np.asarray(normals).shape[1]
    Phi = sp.csr_matrix(sf_b.phi)
    N = Phi.shape[1]
    g = _arr("g", g, P, (dim,))
    comps = _components(components, dim)
    mask = np.zeros(dim)
    mask[comps] = 1.0
    if bc == "lagrange":
        S = _facet_sum(w, facet_of_point)
        Z = sp.csr_matrix((S.shape[0], N))
        G = sp.vstack([sp.hstack([S @ Phi if c == cc else Z for cc in range(dim)])
                       for c in comps], format="csr")
        return BoundaryTerms(G=G, q=np.concatenate([S @ g[:, c] for c in comps]))
    if h is None:
        raise ValueError(f"bc={bc!r} needs the local mesh size h (scalar or one per point)")
    h = _arr("h", h, P)
    if np.any(h <= 0):
        raise ValueError("h must be > 0 at every boundary point")
    Dm = np.asarray(D, dtype=np.float64)
    modulus = np.diagonal(Dm, axis1=-2, axis2=-1).max(axis=-1)
    beta = default_beta(bc, order) if beta is None else float(beta)
    if not beta > 0:
        raise ValueError(f"beta={beta!r} must be > 0")
    _warn_large_penalty(bc, beta)
    a = beta * modulus / h
    Pv = _vector_phi(Phi, dim)
    mw = np.concatenate([mask[c] * w for c in range(dim)])        # M W, blocked (dim*P,)
    gv = g.T.ravel()
    av = np.tile(a, dim)
    K = Pv.T @ row_scale(Pv, mw * av)
    f = np.asarray(Pv.T @ (mw * av * gv)).ravel()
    if bc == "nitsche":
        T = traction_operator(sf_b, normals, D)
        C = Pv.T @ row_scale(T, mw)
        K = K - C - C.T
        f = f - np.asarray(T.T @ (mw * gv)).ravel()
    return BoundaryTerms(K=sp.csr_matrix(K), f=f)


def flux_load(sf_b, weights_b, qn):
    """Natural condition k du/dn = qn: load F_I = int phi_I qn ds.

    Parameters
    ----------
    sf_b : ShapeFunctions-like at boundary points
    weights_b : (P,) weights
    qn : float or (P,) prescribed normal flux

    Returns
    -------
    (N,) ndarray
    """
    w = np.asarray(weights_b, dtype=np.float64)
    return np.asarray(sf_b.phi.T @ (w * _arr("qn", qn, w.size))).ravel()


def traction_load(sf_b, weights_b, t):
    """Natural condition sigma.n = t: load F_{cN+I} = int phi_I t_c ds (Dolbow & Belytschko
    1998, eq. 45, the Gamma_t term).

    Parameters
    ----------
    sf_b : ShapeFunctions-like at boundary points
    weights_b : (P,) weights
    t : (P, dim) tractions

    Returns
    -------
    (dim*N,) ndarray, blocked.
    """
    w = np.asarray(weights_b, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 2 or t.shape[0] != w.size:
        raise ValueError(f"t has shape {t.shape}; pass ({w.size}, dim)")
    return np.asarray(sf_b.phi.T @ (w[:, None] * t)).T.ravel()


def assemble_system(K, f, terms):
    """Add boundary terms to K u = f; append Lagrange rows as a saddle-point system.

    A = [[K + sum K_b, G^T], [G, 0]], rhs = [f + sum f_b, q] (Belytschko, Lu & Gu 1994,
    eq. 17).

    Parameters
    ----------
    K : (n, n) sparse
    f : (n,) array
    terms : BoundaryTerms or iterable of them

    Returns
    -------
    A : csr_matrix, rhs : ndarray, n_mult : int (number of multipliers appended)
    """
    if isinstance(terms, BoundaryTerms):
        terms = [terms]
    total = BoundaryTerms()
    for t in terms:
        total = total + t
    A = sp.csr_matrix(K)
    rhs = np.array(f, dtype=np.float64)
    if total.K is not None:
        A = sp.csr_matrix(A + total.K)
    if total.f is not None:
        rhs = rhs + total.f
    if total.G is None:
        return A, rhs, 0
    G = sp.csr_matrix(total.G)
    A = sp.bmat([[A, G.T], [G, None]], format="csr")
    return A, np.concatenate([rhs, total.q]), G.shape[0]


def solve_linear(A, rhs, method: str = "direct", x0=None, rtol: float = 1e-10, maxiter=None,
                 amg=None):
    """Solve A x = rhs: sparse direct (SuperLU via spsolve), CG, or CG preconditioned by AMG.

    ``"cg-amg"`` uses pyamg's smoothed aggregation (Vanek, Mandel & Brezina 1996) as the CG
    preconditioner; pyamg is an optional extra (``pip install meshless[amg]``). CG needs a
    symmetric positive definite A (Nitsche or penalty with a symmetric Galerkin form, not the
    Lagrange saddle point or VCI).

    Parameters
    ----------
    A : sparse (n, n)
    rhs : (n,)
    method : "direct" | "cg" | "cg-amg"
    x0 : (n,) initial guess for the iterative methods (warm start)
    rtol : relative residual tolerance of the iterative methods
    maxiter : int, optional
    amg : a prebuilt pyamg multilevel solver to reuse (optional)

    Returns
    -------
    x : (n,) ndarray

    Raises
    ------
    ValueError
        Unknown method, missing pyamg, ``maxiter`` < 1 or not an integer, ``rtol`` outside
        (0, 1); :class:`~meshless.errors.ConvergenceError` (a ValueError) when CG stops at a
        relative residual >= :data:`HARD_RESIDUAL`.

    Warns
    -----
    ConvergenceWarning
        When CG stops at ``maxiter`` above ``rtol`` but below :data:`HARD_RESIDUAL` (the
        message names the solve and the residual).
    """
    import scipy.sparse.linalg as spla

    if method == "direct":
        # symmetric equilibration by the row max-norms (keeps symmetry; helps the stiff penalty
        # rows and the zero multiplier block), then SuperLU with COLAMD ordering
        A = sp.csr_matrix(A)
        rmax = np.sqrt(abs(A).max(axis=1).toarray().ravel())
        s = 1.0 / np.where(rmax > 0, rmax, 1.0)
        S = sp.diags(s)
        x = s * spla.spsolve(sp.csc_matrix(S @ A @ S), s * np.asarray(rhs, dtype=np.float64))
        if not np.all(np.isfinite(x)):
            raise ValueError("the sparse direct solve returned NaN/inf: the system is singular "
                             "(too few multipliers' support, beta too small, or a node whose "
                             "support misses every quadrature point)")
        return x
    if method not in ("cg", "cg-amg"):
        raise ValueError(f"method={method!r}; choose 'direct', 'cg' or 'cg-amg'")
    if maxiter is not None:
        from meshless.errors import check_maxiter
        maxiter = check_maxiter(maxiter, "solve_linear maxiter")
    if not (isinstance(rtol, (int, float, np.floating)) and 0 < rtol < 1):
        raise ValueError(f"rtol={rtol!r} must be a number in (0, 1), e.g. 1e-10")
    A = sp.csr_matrix(A)
    if method == "cg-amg":
        if amg is None:
            try:
                import pyamg
            except ImportError:
                raise ValueError("method='cg-amg' needs pyamg: pip install pyamg (or the "
                                 "'amg' extra of meshless)") from None
            amg = pyamg.smoothed_aggregation_solver(A)
        M = amg.aspreconditioner(cycle="V")
    else:
        d = A.diagonal()
        M = sp.diags(1.0 / np.where(d != 0, d, 1.0))
    x, info = spla.cg(A, rhs, x0=x0, rtol=rtol, atol=0.0, maxiter=maxiter, M=M)
    if info != 0 or not np.all(np.isfinite(x)):
        res = float(np.linalg.norm(rhs - A @ x) / max(np.linalg.norm(rhs), 1e-300))
        check_cg_residual(f"Galerkin CG ({method})", res, rtol,
                          maxiter if maxiter is not None else 10 * A.shape[0])
    return x


#: a CG of a Galerkin system that stops at a relative residual above this is an error, below
#: it (and above its rtol) a ConvergenceWarning: the solution error is bounded by cond(A) times
#: the residual, and cond(A) is 1.3e3 / 2.1e3 for poisson-sine at n = 8 / 16 (measured), so
#: 1e-5 already allows a 1-2 % error
HARD_RESIDUAL = 1e-5


def check_cg_residual(solve, res, rtol, maxiter, where="", hard=HARD_RESIDUAL):
    """After a CG that stopped above its tolerance: a ConvergenceWarning naming the solve, the
    residual (and ``where``, e.g. the time step), or a ConvergenceError (a ValueError) at or
    above ``hard`` or for a non-finite residual."""
    import warnings

    from meshless.errors import ConvergenceError, ConvergenceWarning
    at = f" {where}" if where else ""
    if not (res < hard):
        raise ConvergenceError(f"{solve} did not converge{at}: relative residual {res:.3g} >= "
                               f"{hard:g} after maxiter={maxiter} (rtol={rtol:g}); raise maxiter, "
                               "use the direct solver, or check that the system is symmetric "
                               "positive definite", quantity="residual", value=res)
    if res > rtol:
        warnings.warn(ConvergenceWarning(
            f"{solve} stopped at maxiter={maxiter} with relative residual {res:.3g} > "
            f"rtol={rtol:g}{at}; the solution is inexact: raise maxiter or use the direct "
            "solver"), stacklevel=3)
