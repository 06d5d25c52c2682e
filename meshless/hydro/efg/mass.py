r"""The per-step mass system of the EFG hydro scheme, solved through scipy.sparse.

With nodal integration (quadrature points = particles K with masses m_K) the consistent mass
matrix of the MLS shape functions is (Belytschko, Lu & Gu 1994 sec. 4; EFG_HYDRO.md)

    M = Phi^T diag(m) Phi,    Phi_KI = phi_I(x_K),

so the two linear problems of one evaluation are, in particle values,

    kinematics:  Phi c = v           (nodal coefficients c of the velocity field; equivalently
                                      M c = Phi^T m v)
    momentum:    Phi^T g = f         (g_K = m_K dv_K/dt from the Galerkin forces f_I;
                                      equivalently M a_hat = f, g = m Phi a_hat)

Every option below replaces M by an SPD operator M~ with the same row sums (M~ 1 = Phi^T m),
c = M~^-1 Phi^T m v and g = m Phi M~^-1 f; with that structure the semi-discrete energy
identity v . g = c . f holds exactly for any such M~ (docs/methods/efg-hydro.md):

============  ==================================================================================
``lu``        sparse LU of Phi (``scipy.sparse.linalg.splu``): Phi c = v, Phi^T g = f exactly
``cg``        preconditioned CG on M, matrix-free through Phi and Phi^T, Jacobi preconditioner
              diag(M)_I = sum_K m_K Phi_KI^2
``cg-ilu``    CG on M with the preconditioner (L U)^-1 m^-1 (L U)^-T, L U = ILU(Phi)
              (``spilu``, drop_tol 1e-6, fill_factor 10, in the reverse Cuthill-McKee order
              of :func:`ordering`): an approximate M^-1, reusable while
              the particles move (built from an earlier Phi)
``ilu``       iterative refinement on Phi itself with the same ILU: Phi c = v and Phi^T g = f
              each by c <- c + (L U)^-1 (v - Phi c) (transposed for g), one triangular pair a
              sweep where a CG iteration on M applies two; a contraction weaker than
              ``ILU_CONTRACTION`` a sweep (an ILU of an earlier Phi) hands the column to CG
``lumped``    row-sum lumping M~ = diag(Phi^T m): no solve
``particle``  Phi -> I (c = v, g = f): the naive nodal scheme, kept as the measured failure
============  ==================================================================================

Two projections make the inexact solves harmless for the invariants: the velocity is solved as
c = vbar + solve(v - vbar) with vbar the mass-weighted mean velocity (Phi 1 = 1, so a uniform
flow has c = vbar exactly: Galilean invariance at any tolerance), and the mass-weighted mean of
g is subtracted (sum_K g_K = 1^T f = 0 in exact arithmetic, -1^T r with a residual r otherwise:
the projection restores total momentum to round-off, EFG_HYDRO.md "residual projection").

The CG iterations also give a condition-number estimate for free: the Lanczos tridiagonal
matrix of the CG coefficients (Golub & Van Loan 2013 sec. 11.3.5, eq. 11.3.8) has the extreme
Ritz values of the preconditioned operator.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit, prange
from scipy.sparse.csgraph import reverse_cuthill_mckee

from meshless.errors import ConvergenceError, check_maxiter
from meshless.sparse import RowParallel

__all__ = ["METHODS", "MassSolver", "ilu", "pcg", "refine", "check_maxiter",
           "report_convergence", "HARD_RESIDUAL"]

METHODS = ("lu", "cg", "cg-ilu", "ilu", "lumped", "particle")
#: the methods that keep an ILU(Phi) (built here, or handed in as ``precond``)
ILU_METHODS = ("cg-ilu", "ilu")
#: the iterative solves, whose force solve takes a cancellation ``scale`` (MassSolver.forces)
ITERATIVE = ("cg", "cg-ilu", "ilu")
#: ``ilu``: a sweep must cut the residual by at least this factor, or the solve goes to CG
ILU_CONTRACTION = 0.1


@dataclass
class SolveStats:
    """What one (multi-column) solve cost: iterations summed over the columns, the number of
    columns (solves), the largest final relative residual, and the Lanczos condition estimate of
    the preconditioned operator."""

    iterations: int = 0
    residual: float = 0.0
    cond: float = float("nan")
    solves: int = 0
    #: columns that stopped at ``maxiter`` above their goal max(tol ||b||, atol)
    unconverged: int = 0
    #: the largest final residual relative to the column's scale max(||b||, atol / tol), the
    #: quantity compared with ``tol`` (converged: <= tol) and with :data:`HARD_RESIDUAL`
    scaled: float = 0.0


#: hard threshold of a CG mass solve: a final residual at or above this fraction of the
#: right-hand side's scale (1: no better than the zero start) is a ConvergenceError, not a warning
HARD_RESIDUAL = 1.0


def report_convergence(sim, stats, method, tol, maxiter, hard=HARD_RESIDUAL):
    """Say so when a step's CG mass solves stopped above their tolerance.

    ``stats["unconverged"]`` maps each solve that hit ``maxiter`` above its goal ("kinematics":
    Phi c = v, "forces": Phi^T g = f) to its largest final residual relative to the
    right-hand side's scale (``SolveStats.scaled``).  At or above ``hard`` the iterate is no
    better than no solve at all: a :class:`~meshless.errors.ConvergenceError`.  Otherwise a
    :class:`~meshless.errors.ConvergenceWarning` naming the solve, the residual, the step and
    the fix, once per solve and run (the run's ``info["warnings"]`` keeps one line per solve,
    updated with the count of steps and the worst residual:
    :func:`meshless.errors.warn_convergence` through ``sim.warn_convergence``, which the
    engine's Simulation and the scheme's Context both offer).
    """
    bad = stats.get("unconverged")
    if not bad:
        return
    where = f"step {sim.steps} (t={sim.t:.6g})"
    for solve, res in sorted(bad.items()):
        key = f"efg mass solve ({solve}, mass={method!r})"
        if not (res < hard):
            raise ConvergenceError(
                f"{key} stopped at maxiter={maxiter} with relative residual {res:.3g} >= "
                f"{hard:g} at {where}: the solve made no progress and its answer would be "
                "wrong; raise maxiter (default 2000) or use mass='lu'",
                t=sim.t, quantity="residual", value=float(res))
        msg = (f"{key} stopped at maxiter={maxiter} with relative residual {{res:.3g}} > "
               f"tol={tol:g} at {{first}} ({{count}} evaluation(s) so far, worst residual "
               "{worst:.3g}); the forces and rates are inexact: raise maxiter (default 2000) "
               "or use mass='lu'")
        sim.warn_convergence(key, msg, float(res), where)


@njit(parallel=True, cache=True)
def _ilu_solve(Lp, Li, Lx, Up, Ui, Ux, pr, pc, b, trans, out):
    """x = A^-1 b (``trans`` False) or A^-T b (True) for every column of b, from the factors of
    Pr A Pc = L U (SuperLU's convention: L unit lower with its diagonal first in each CSC
    column, U upper with its diagonal last; (Pr b)[pr[i]] = b[i], (Pc w)[i] = w[pc[i]]).
    A^-1 = Pc U^-1 L^-1 Pr by column-oriented (scatter) substitution, A^-T = Pr^T L^-T U^-T
    Pc^T by row-oriented (dot) substitution on the same CSC arrays. The columns run in
    parallel, each one sequential (the substitutions are a dependency chain)."""
    n, k = b.shape
    work = np.empty((k, n))
    for c in prange(k):
        y = work[c]
        if not trans:
            for i in range(n):
                y[pr[i]] = b[i, c]
            for j in range(n):
                yj = y[j]
                for p in range(Lp[j] + 1, Lp[j + 1]):
                    y[Li[p]] -= Lx[p] * yj
            for j in range(n - 1, -1, -1):
                e = Up[j + 1] - 1
                yj = y[j] / Ux[e]
                y[j] = yj
                for p in range(Up[j], e):
                    y[Ui[p]] -= Ux[p] * yj
            for i in range(n):
                out[i, c] = y[pc[i]]
        else:
            for i in range(n):
                y[pc[i]] = b[i, c]
            for j in range(n):
                s = y[j]
                e = Up[j + 1] - 1
                for p in range(Up[j], e):
                    s -= Ux[p] * y[Ui[p]]
                y[j] = s / Ux[e]
            for j in range(n - 1, -1, -1):
                s = y[j]
                for p in range(Lp[j] + 1, Lp[j + 1]):
                    s -= Lx[p] * y[Li[p]]
                y[j] = s
            for i in range(n):
                out[i, c] = y[pr[i]]


class ILU:
    """An incomplete LU of Phi (``scipy.sparse.linalg.spilu``, of Phi[p][:, p] for an order
    p) applied by compiled substitutions (:func:`_ilu_solve`). SuperLU's own ``solve`` runs
    one column at a time under the GIL; this runs the columns in parallel, 1.4-2x faster on
    two cores for two columns at N = 1e5 (measured 2026-12-21: 23-38 ms against 48-78 ms for
    a solve and a transposed solve), the same numbers to round-off (3e-16 relative)."""

    def __init__(self, superlu, p=None):
        L, U = superlu.L.tocsc(), superlu.U.tocsc()
        self.L, self.U = L, U
        pr, pc = superlu.perm_r, superlu.perm_c
        if p is not None:
            # factors of A[p][:, p]: A x = b is A_p x[p] = b[p], so the order p composes into
            # both of SuperLU's permutations (pr'[p] = pr, pc'[p] = pc)
            pr2, pc2 = np.empty_like(pr), np.empty_like(pc)
            pr2[p], pc2[p] = pr, pc
            pr, pc = pr2, pc2
        self._args = (L.indptr, L.indices, L.data, U.indptr, U.indices, U.data,
                      np.ascontiguousarray(pr), np.ascontiguousarray(pc))
        self.shape = superlu.shape
        self.nnz = superlu.nnz

    def solve(self, b, trans="N"):
        """A^-1 b, or A^-T b for ``trans="T"`` (b: (N,) or (N, k))."""
        b = np.asarray(b, dtype=float)
        if b.shape[0] != self.shape[0]:
            raise ValueError(f"ILU.solve: the factors are of a {self.shape[0]} x {self.shape[1]} "
                             f"matrix, the right-hand side has {b.shape[0]} rows")
        B = np.ascontiguousarray(b.reshape(b.shape[0], -1))
        out = np.empty_like(B)
        _ilu_solve(*self._args, B, trans == "T", out)
        return out.reshape(b.shape)


#: ILU(Phi) settings of the cg-ilu preconditioner (docs/methods/efg-hydro.md: drop 1e-4 / fill 4
#: gave cond(P M) ~ 6 and ~10 iterations per solve on a stirred 2D set, 1e-6 / 10 gives ~1)
ILU_DROP, ILU_FILL = 1e-6, 10.0


def ilu(phi, drop_tol=ILU_DROP, fill_factor=ILU_FILL):
    """Incomplete LU of Phi (``scipy.sparse.linalg.spilu``) as an :class:`ILU`, the cg-ilu
    preconditioner and the ilu approximate inverse.

    Raises
    ------
    ValueError
        When the factorisation finds Phi (numerically) singular: the MLS support does not suit
        the particle set (the message names the fix instead of SuperLU's "Factor is exactly
        singular").
    """
    phi = sp.csr_matrix(phi)
    p = ordering(phi)
    try:
        lu = spla.spilu(sp.csc_matrix(phi[p][:, p]), drop_tol=drop_tol, fill_factor=fill_factor,
                        permc_spec="NATURAL")
    except RuntimeError as exc:
        raise ValueError(f"efg mass='ilu' / 'cg-ilu': the incomplete LU finds Phi singular "
                         f"({exc}); the MLS support is too wide or too narrow for this particle "
                         "set: use kappa "
                         "about 2 (the default neighbour number of efg, not the SPH one)") from None
    return ILU(lu, p)


def ordering(phi):
    """The symmetric reverse Cuthill-McKee order of Phi's pattern |Phi| + |Phi|^T
    (``scipy.sparse.csgraph.reverse_cuthill_mckee``; George & Liu 1981 sec. 4.3), in which
    :func:`ilu` factorises Phi without SuperLU's own column ordering. Measured on the stirred
    2D set of 1e5 (``benchmarks/bench_efg.py``, drop 1e-6, fill 10): the factorisation 0.68-1.17
    s against 1.44-2.1 s with COLAMD, 40 non-zeros a row against 62, the two solves of an
    evaluation 64 against 96 ms, the same 2 sweeps a column. With SuperLU's NATURAL order
    on the set as it comes (lattice order) the factors were as sparse (41 a row) but the
    factorisation took 9.4 s."""
    a = abs(sp.csr_matrix(phi))
    return reverse_cuthill_mckee((a + a.T).tocsr(), symmetric_mode=True)


def _lanczos_cond(alphas, betas):
    """cond of the CG Lanczos matrix T_k (diag 1/a_j + b_{j-1}/a_{j-1}, off sqrt(b_j)/a_j)."""
    k = len(alphas)
    if k < 2:
        return float("nan")
    a = np.asarray(alphas)
    b = np.asarray(betas[: k - 1])
    d = 1.0 / a
    d[1:] += b / a[:-1]
    e = np.sqrt(np.maximum(b, 0.0)) / a[:-1]
    from scipy.linalg import eigvalsh_tridiagonal
    ev = eigvalsh_tridiagonal(d, e)
    return float(ev[-1] / ev[0]) if ev[0] > 0 else float("inf")


def _start(b, tol, atol):
    """(b, x = 0, ||b|| per column, the goal max(tol ||b||, atol), the column's scale
    goal / tol = max(||b||, atol / tol)) of an iterative solve of the columns of b."""
    b = np.asarray(b, dtype=float)
    bn = np.sqrt((b * b).sum(axis=0))
    goal = np.maximum(tol * bn, atol)
    return b, np.zeros_like(b), bn, goal, goal / tol


def pcg(matvec, precond, b, tol, maxiter, atol=0.0):
    """Preconditioned conjugate gradients for the SPD system A X = B, all columns at once.

    Hestenes & Stiefel 1952 (Saad 2003, Algorithm 9.1): each column runs its own recurrence
    (its own alpha, beta) and stops when ||r|| <= tol ||b|| (2-norm); converged columns are
    frozen.

    Parameters
    ----------
    matvec, precond : callables (N, k) -> (N, k)
    b : (N, k) right-hand sides
    tol : relative residual target
    atol : absolute residual floor per column ((k,) or scalar): a right-hand side that is
        round-off of a cancelling sum needs no more than that
    maxiter : iteration cap, an int >= 1 (a column that does not converge keeps its last
        iterate and is counted in ``stats.unconverged``)

    Returns
    -------
    x : (N, k)
    stats : SolveStats (iterations = summed over the columns, solves = the number of columns,
        residual = the largest final relative residual ||r|| / ||b||, cond = Lanczos estimate of
        the first column's operator, unconverged = columns above their goal at ``maxiter``,
        scaled = the largest ||r|| / max(||b||, atol / tol))
    """
    maxiter = check_maxiter(maxiter, "pcg maxiter")
    b, x, bn, goal, ref = _start(b, tol, atol)
    n, k = b.shape
    active = bn > goal
    r = b.copy()
    rel = np.zeros(k)
    if not active.any():
        return x, SolveStats(0, 0.0, float("nan"), k)
    z = precond(r)
    p = z.copy()
    rz = (r * z).sum(axis=0)
    its = np.zeros(k, dtype=np.int64)
    alphas, betas = [], []
    col = int(np.flatnonzero(active)[0])
    rel[active] = 1.0
    for it in range(maxiter):
        Ap = matvec(p)
        pAp = (p * Ap).sum(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            alpha = np.where(active & (pAp > 0), rz / pAp, 0.0)
        x += alpha * p
        r -= alpha * Ap
        its += active
        rn = np.sqrt((r * r).sum(axis=0))
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(bn > 0, rn / np.where(bn > 0, bn, 1.0), 0.0)
        done = active & (rn <= goal)
        if active[col]:
            alphas.append(float(alpha[col]))
        active = active & ~done
        if not active.any():
            break
        z = precond(r)
        rz_new = (r * z).sum(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            beta = np.where(active, rz_new / np.where(rz != 0, rz, 1.0), 0.0)
        if active[col]:
            betas.append(float(beta[col]))
        rz = np.where(active, rz_new, rz)
        p = np.where(active, z + beta * p, p)
    rn = np.sqrt((r * r).sum(axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        scaled = np.where(ref > 0, rn / np.where(ref > 0, ref, 1.0), 0.0)
    left = active & ~(rn <= goal)
    return x, SolveStats(int(its.sum()), float(rel.max()), _lanczos_cond(alphas, betas), k,
                         int(left.sum()), float(scaled.max()))


def refine(matvec, solve, b, tol, maxiter, atol=0.0, contraction=ILU_CONTRACTION):
    """Iterative refinement of A X = B with an approximate inverse, all columns at once.

    x_0 = 0, x_{k+1} = x_k + solve(b - A x_k) (Golub & Van Loan 2013 sec. 3.5.3, with an
    incomplete factorisation in place of the exact one), until ||r|| <= max(tol ||b||, atol)
    per column (2-norm), converged columns frozen. With solve = ILU(A)^-1 the error contracts
    by ||I - A ILU^-1|| a sweep: 7e-7 measured for Phi at drop_tol 1e-6 on a stirred 2D set of
    1e5 (2 sweeps to tol 1e-10).

    Returns (x, stats, slow): ``slow`` marks the columns whose residual fell by less than
    ``contraction`` in a sweep; they stop there, for the caller to hand to a Krylov solver,
    and are not counted in ``stats.unconverged`` (the Krylov solve reports its own).
    """
    maxiter = check_maxiter(maxiter, "refine maxiter")
    b, x, bn, goal, ref = _start(b, tol, atol)
    n, k = b.shape
    active = bn > goal
    slow = np.zeros(k, dtype=bool)
    rn = bn.copy()
    its = np.zeros(k, dtype=np.int64)
    r = b
    for it in range(maxiter):
        if not active.any():
            break
        cols = np.flatnonzero(active)
        x[:, cols] += solve(np.ascontiguousarray(r[:, cols]))
        its[cols] += 1
        r = b - matvec(x)
        new = np.sqrt((r * r).sum(axis=0))
        slow |= active & (new > contraction * rn) & (new > goal)
        rn = np.where(active, new, rn)
        active &= ~(rn <= goal) & ~slow
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(bn > 0, rn / np.where(bn > 0, bn, 1.0), 0.0)
        scaled = np.where(ref > 0, rn / np.where(ref > 0, ref, 1.0), 0.0)
    left = ~slow & ~(rn <= goal)
    return x, SolveStats(int(its.sum()), float(rel.max()), float("nan"), k, int(left.sum()),
                         float(scaled.max())), slow


class MassSolver:
    """The two solves of one evaluation for one Phi (see the module docstring).

    Parameters
    ----------
    phi : csr_matrix (N, N), Phi_KI = phi_I(x_K)
    m : (N,) particle masses
    method : one of METHODS
    tol, maxiter : CG settings
    precond : SuperLU from :func:`ilu` (``cg-ilu``: an ILU of this or an earlier Phi)
    """

    def __init__(self, phi, m, method="lu", tol=1e-10, maxiter=2000, precond=None):
        if method not in METHODS:
            raise ValueError(f"mass={method!r}: choose one of {', '.join(METHODS)}")
        self.method = method
        self.phi = sp.csr_matrix(phi)
        self.phiT = self.phi.T                                # a CSC view
        # the products with several columns, row-parallel (bitwise scipy's)
        self._phi = RowParallel(self.phi)
        self._phiT = RowParallel.transpose_of(self.phi)
        self.m = np.asarray(m, dtype=float)
        self.tol, self.maxiter = float(tol), check_maxiter(maxiter)
        self.cond = float("nan")
        self.lu = None
        if method == "lu":
            try:
                self.lu = spla.splu(sp.csc_matrix(self.phi))
            except RuntimeError as exc:
                raise ValueError(f"efg mass='lu': Phi is singular ({exc}); the MLS support is "
                                 "too wide or too narrow for this particle set: use kappa about 2 "
                                 "(fewer neighbours)") from None
        elif method == "cg":
            dM = self.phiT.multiply(self.phiT) @ self.m
            self._dinv = 1.0 / dM
        elif method in ILU_METHODS:
            if precond is None:
                precond = ilu(self.phi)
            self.ilu = precond
        elif method == "lumped":
            self.ml = self.phiT @ self.m
            if np.any(~(self.ml > 0)):
                i = int(np.flatnonzero(~(self.ml > 0))[0])
                raise ValueError(f"efg mass='lumped': the row-sum mass of node {i} is "
                                 f"{self.ml[i]!r} <= 0; use mass='lu' or a smaller kappa")

    # ------------------------------------------------------------------ operators
    def _M(self, X):
        return self._phiT @ (self.m[:, None] * (self._phi @ X))

    def _prec(self, R):
        if self.method == "cg":
            return self._dinv[:, None] * R
        Y = self.ilu.solve(np.ascontiguousarray(R), trans="T")
        return self.ilu.solve(np.ascontiguousarray(Y / self.m[:, None]))

    def _cg(self, b, atol=0.0):
        x, st = pcg(self._M, self._prec, b, self.tol, self.maxiter, atol)
        if np.isfinite(st.cond):
            self.cond = st.cond
        return x, st

    def _refine(self, b, trans, atol=0.0):
        """``ilu``: Phi x = b (trans "N") or Phi^T x = b ("T") by :func:`refine`; a column the
        ILU does not contract fast enough goes on from its iterate x_k by CG on M (``cg-ilu``)
        for the correction (M d = Phi^T m (b - Phi x_k), x = x_k + d; M a = b - Phi^T x_k,
        x = x_k + m Phi a), with the goal CG would have had from zero (atol = tol ||b_M||, b_M
        the right-hand side of the M system); a column whose correction's right-hand side is
        larger than b_M (the sweeps diverged) starts CG from zero instead. The CG iterations
        are added to the sweeps."""
        A = self._phi if trans == "N" else self._phiT
        x, st, slow = refine(lambda X: A @ X, lambda R: self.ilu.solve(R, trans=trans), b,
                             self.tol, self.maxiter, atol)
        if slow.any():
            cols = np.flatnonzero(slow)
            a = np.broadcast_to(np.asarray(atol, dtype=float), (b.shape[1],))[cols]
            lift = (lambda Y: self._phiT @ (self.m[:, None] * Y)) if trans == "N" else (lambda Y: Y)
            b0 = lift(b[:, cols])
            rhs = lift(b[:, cols] - A @ x[:, cols])
            fresh = np.linalg.norm(rhs, axis=0) > np.linalg.norm(b0, axis=0)
            rhs[:, fresh] = b0[:, fresh]
            xk = x[:, cols]
            xk[:, fresh] = 0.0
            d, sc = self._cg(rhs, np.maximum(self.tol * np.linalg.norm(b0, axis=0), a))
            x[:, cols] = xk + (d if trans == "N" else self.m[:, None] * (self._phi @ d))
            st = SolveStats(st.iterations + sc.iterations, max(st.residual, sc.residual),
                            sc.cond, st.solves, st.unconverged + sc.unconverged,
                            max(st.scaled, sc.scaled))
        return x, st

    # ------------------------------------------------------------------ the two solves
    def coefficients(self, v):
        """Nodal coefficients c with Phi c = v (columns of v), Galilean-exact (module doc).

        Returns (c - vbar, vbar, stats): the coefficients relative to the mass-weighted mean
        velocity vbar (a uniform flow gives exactly zero), since the divergence operator
        consistent with the momentum projection of :meth:`forces` acts on c - vbar."""
        v = np.asarray(v, dtype=float)
        vbar = (self.m @ v) / self.m.sum()
        w = v - vbar
        if self.method == "lu":
            c = self.lu.solve(np.ascontiguousarray(w))
            st = SolveStats(0, 0.0, self.cond, v.shape[1])
        elif self.method in ("cg", "cg-ilu"):
            c, st = self._cg(self._phiT @ (self.m[:, None] * w))
        elif self.method == "ilu":
            c, st = self._refine(w, "N")
        elif self.method == "lumped":
            c = (self.phiT @ (self.m[:, None] * w)) / self.ml[:, None]
            st = SolveStats(0, 0.0, float("nan"), 0)
        else:
            c = w.copy()
            st = SolveStats(0, 0.0, float("nan"), 0)
        return c, vbar, st

    def forces(self, f, scale=None):
        """Particle forces g (g_K = m_K dv_K/dt) from Phi^T g = f, with the momentum projection.

        ``scale`` (per column): the size f would have without cancellation (||B^T |p| ||); CG
        stops at a residual of tol * max(||f||, scale), so a force that is round-off (uniform
        pressure) costs no iterations."""
        f = np.asarray(f, dtype=float)
        if self.method == "lu":
            g = self.lu.solve(np.ascontiguousarray(f), trans="T")
            st = SolveStats(0, 0.0, self.cond, f.shape[1])
        elif self.method in ("cg", "cg-ilu"):
            ahat, st = self._cg(f, 0.0 if scale is None else self.tol * np.asarray(scale))
            g = self.m[:, None] * (self._phi @ ahat)
        elif self.method == "ilu":
            g, st = self._refine(f, "T", 0.0 if scale is None else self.tol * np.asarray(scale))
        elif self.method == "lumped":
            g = self.m[:, None] * (self.phi @ (f / self.ml[:, None]))
            st = SolveStats(0, 0.0, float("nan"), 0)
        else:
            g = f.copy()
            st = SolveStats(0, 0.0, float("nan"), 0)
        g -= self.m[:, None] * (g.sum(axis=0) / self.m.sum())
        return g, st

    def lu_cond(self):
        """1-norm condition estimate of Phi, ||Phi||_1 ||Phi^-1||_1 (Higham & Tisseur 2000,
        ``scipy.sparse.linalg.onenormest``), with the LU (``lu`` only)."""
        if self.lu is None:
            return float("nan")
        n = self.phi.shape[0]
        inv = spla.LinearOperator((n, n), matvec=lambda y: self.lu.solve(np.asarray(y, float).ravel()),
                                  rmatvec=lambda y: self.lu.solve(np.asarray(y, float).ravel(), trans="T"),
                                  dtype=float)
        self.cond = float(spla.onenormest(self.phi) * spla.onenormest(inv))
        return self.cond
