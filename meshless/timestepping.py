"""Theta-scheme time stepping for semi-discrete parabolic problems ``M du/dt + K u = f(t)``.

A module below both the Galerkin code (:mod:`meshless.galerkin.timestep`, EFG heat equation)
and the FEM reference (:mod:`meshless.reference.fem`): it imports neither.

Works on plain sparse matrices, so the same stepper runs EFG matrices (MLS shape functions,
Nitsche terms already added to ``K``) and scikit-fem matrices (Dirichlet rows condensed out).

The scheme (e.g. Quarteroni & Valli 1994, *Numerical Approximation of Partial Differential
Equations*, sect. 11.3; Thomee 2006, *Galerkin FEM for Parabolic Problems*, ch. 7)::

    (M + theta dt K) u^{n+1} = (M - (1 - theta) dt K) u^n + dt (theta f^{n+1} + (1 - theta) f^n)

``theta = 1/2`` is Crank-Nicolson (second order in dt), ``theta = 1`` backward Euler (first
order), ``theta = 0`` forward Euler (explicit; with a lumped mass no linear solve at all).

Mass options
------------
``mass="consistent"``
    the Galerkin mass matrix ``M_IJ = int phi_I phi_J``: for EFG it is not diagonal and must be
    solved every step (the talk's "even when we use explicit time stepping, just to obtain the
    time derivative, we need to solve an implicit equation").
``mass="lumped"``
    the row-sum lumped mass ``M_L = diag(sum_J M_IJ)`` (Hinton, Rock & Zienkiewicz 1976 row-sum
    rule): cheap, but it loses the consistency of the mass term (an O(H^2) error with the MLS
    support H, larger than the P1 finite element lumping error).

Solvers for ``A = M + theta dt K``
----------------------------------
``solver="lu"``
    ``scipy.sparse.linalg.splu`` once, then two triangular solves per step;
``solver="cg"``
    conjugate gradients with a Jacobi preconditioner, warm-started from the last step's solution
    (``A`` must be symmetric positive definite: symmetric Nitsche with a large enough penalty, or
    condensed Dirichlet rows); ``A`` diagonal (lumped mass with ``theta = 0``) is divided directly.

Examples
--------
One-dimensional P1 heat equation ``u_t = u_xx`` with ``u = e^{-pi^2 t} sin(pi x)``:

>>> import numpy as np, scipy.sparse as sp
>>> n = 64; h = 1.0 / n; x = np.linspace(0, 1, n + 1)[1:-1]
>>> e = np.ones(n - 1)
>>> K = sp.diags([-e[1:], 2 * e, -e[1:]], [-1, 0, 1]) / h
>>> M = sp.diags([e[1:], 4 * e, e[1:]], [-1, 0, 1]) * (h / 6)
>>> res = theta_scheme(M, K, np.sin(np.pi * x), dt=1e-3, t_end=0.1)
>>> bool(np.abs(res.u - np.exp(-np.pi**2 * 0.1) * np.sin(np.pi * x)).max() < 1e-3)
True
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["ThetaResult", "lumped_mass", "theta_scheme", "l2_projection"]


@dataclasses.dataclass
class ThetaResult:
    """What :func:`theta_scheme` returns.

    Attributes
    ----------
    u : ndarray (n,)
        Coefficients at ``t_end``.
    t : float
        Final time reached (``n_steps * dt``).
    dt : float
        The step actually used (``t_end / n_steps``).
    n_steps : int
    history : list of (t, value)
        ``callback(t, u)`` results (if a callback was given), including t = 0.
    setup_s, step_s : float
        CPU seconds for building/factorising ``A`` and for all the steps.
    cg_iterations : int
        Total CG iterations (0 for ``solver="lu"``).
    """
    u: np.ndarray
    t: float
    dt: float
    n_steps: int
    history: list
    setup_s: float
    step_s: float
    cg_iterations: int = 0


def lumped_mass(M):
    """Row-sum lumped mass ``M_L = diag(sum_J M_IJ)`` (Hinton, Rock & Zienkiewicz 1976).

    Parameters
    ----------
    M : sparse or dense (n, n)
        Consistent mass matrix.

    Returns
    -------
    scipy.sparse.dia_matrix (n, n)

    Raises
    ------
    ValueError
        If a row sum is not positive (MLS shape functions can be negative; a non-positive lumped
        mass makes the scheme meaningless) -- use ``mass="consistent"`` or a larger support.
    """
    d = np.asarray(M.sum(axis=1)).ravel()
    bad = np.flatnonzero(~(d > 0.0))
    if bad.size:
        raise ValueError(f"lumped mass: row {bad[0]} has row sum {d[bad[0]]!r} <= 0 ({bad.size} "
                         "such rows); row-sum lumping needs positive row sums: use "
                         "mass='consistent' or a larger support / lower MLS order")
    return sp.diags(d)


def _check_square(name, A, n=None):
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"{name} must be a square matrix, got shape {A.shape}")
    if n is not None and A.shape[0] != n:
        raise ValueError(f"{name} has shape {A.shape} but u0 has {n} entries; pass matching sizes")


def _is_diagonal(A):
    A = sp.csr_matrix(A)
    return A.nnz == np.count_nonzero(A.diagonal()) and (abs(A - sp.diags(A.diagonal())).sum() == 0)


def theta_scheme(M, K, u0, dt, t_end, theta=0.5, load=None, mass="consistent", solver="lu",
                 cg_rtol=1e-12, callback=None):
    """Integrate ``M du/dt + K u = f(t)`` from ``u(0) = u0`` to ``t_end`` by the theta-scheme.

    ``(M + theta dt K) u^{n+1} = (M - (1-theta) dt K) u^n + dt (theta f^{n+1} + (1-theta) f^n)``
    (Quarteroni & Valli 1994, eq. 11.3.3; Thomee 2006 ch. 7). The system matrix is built and
    factorised once (``splu``) or solved by Jacobi-CG warm-started from ``u^n``.

    Parameters
    ----------
    M, K : scipy.sparse (n, n)
        Mass and stiffness (incl. Nitsche/penalty terms) matrices.
    u0 : ndarray (n,)
        Initial coefficients. For EFG these come from an L2 projection (:func:`l2_projection`),
        not from nodal values (MLS shape functions do not interpolate).
    dt, t_end : float
        Requested step and end time; ``n_steps = ceil(t_end / dt)`` (to 1e-9) steps of
        ``t_end / n_steps`` are taken.
    theta : float in [0, 1]
        1/2 Crank-Nicolson, 1 backward Euler, 0 forward Euler.
    load : callable ``f(t) -> (n,)``, optional
        Load vector at time t (None: zero).
    mass : {"consistent", "lumped"}
    solver : {"lu", "cg"}
    cg_rtol : float
        Relative residual tolerance of CG.
    callback : callable ``(t, u) -> value``, optional
        Called at t = 0 and after every step; the values are collected in ``history``.

    Returns
    -------
    ThetaResult

    Raises
    ------
    ValueError
        For bad theta / dt / t_end / mass / solver values, mismatched shapes, a non-positive lumped
        row sum, or CG failing to converge.
    """
    if not (0.0 <= float(theta) <= 1.0):
        raise ValueError(f"theta={theta!r} must be in [0, 1] (1/2 Crank-Nicolson, 1 backward Euler)")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt={dt!r} must be a finite positive number")
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end={t_end!r} must be a finite positive number")
    if mass not in ("consistent", "lumped"):
        raise ValueError(f"mass={mass!r}: use 'consistent' or 'lumped'")
    if solver not in ("lu", "cg"):
        raise ValueError(f"solver={solver!r}: use 'lu' (splu once) or 'cg' (warm-started CG)")
    u = np.array(u0, dtype=np.float64).ravel()
    if not np.all(np.isfinite(u)):
        raise ValueError("u0 contains NaN or inf; pass finite initial coefficients")
    M = sp.csr_matrix(M, dtype=np.float64)
    K = sp.csr_matrix(K, dtype=np.float64)
    _check_square("M", M, u.size)
    _check_square("K", K, u.size)
    theta = float(theta)
    n_steps = max(1, int(np.ceil(t_end / dt - 1e-9)))
    dt = float(t_end) / n_steps

    t0 = time.process_time()
    Mu = lumped_mass(M) if mass == "lumped" else M
    A = sp.csr_matrix(Mu + (theta * dt) * K)
    B = sp.csr_matrix(Mu - ((1.0 - theta) * dt) * K)
    diag_A = A.diagonal()
    if _is_diagonal(A):
        if np.any(diag_A == 0):
            raise ValueError("the system matrix M + theta dt K has a zero diagonal entry")
        solve = lambda rhs, x0: (rhs / diag_A, 0)
    elif solver == "lu":
        lu = spla.splu(A.tocsc())
        solve = lambda rhs, x0: (lu.solve(rhs), 0)
    else:
        if np.any(diag_A <= 0):
            raise ValueError("solver='cg' needs a positive diagonal of M + theta dt K (SPD); "
                             "use solver='lu' or a larger Nitsche penalty")
        jac = spla.LinearOperator(A.shape, matvec=lambda v: v / diag_A, dtype=np.float64)

        def solve(rhs, x0):
            count = [0]

            def cb(_xk):
                count[0] += 1
            cap = 10 * A.shape[0]
            x, info = spla.cg(A, rhs, x0=x0, rtol=cg_rtol, atol=0.0, M=jac, maxiter=cap,
                              callback=cb)
            if info != 0 or not np.all(np.isfinite(x)):
                res = float(np.linalg.norm(rhs - A @ x) / max(np.linalg.norm(rhs), 1e-300))
                _cg_stopped(f"theta-scheme CG of M + theta dt K (size {A.shape[0]})", res,
                            cg_rtol, cap, f"at step {step[0]} (t={step[0] * dt:.4g})")
            return x, count[0]
    setup_s = time.process_time() - t0

    history = [(0.0, callback(0.0, u.copy()))] if callback is not None else []
    f_old = None if load is None else np.asarray(load(0.0), dtype=np.float64)
    iters = 0
    t1 = time.process_time()
    step = [0]
    for k in range(1, n_steps + 1):
        step[0] = k
        t = k * dt
        with np.errstate(over="ignore", invalid="ignore"):   # caught just below, never silent
            rhs = B @ u
            if load is not None:
                f_new = np.asarray(load(t), dtype=np.float64)
                rhs += dt * (theta * f_new + (1.0 - theta) * f_old)
                f_old = f_new
            u, it = solve(rhs, u)
        iters += it
        if not np.all(np.isfinite(u)):
            raise ValueError(f"non-finite coefficients at step {k} (t={t:.4g}); with theta < 1/2 "
                             "the scheme is only conditionally stable: reduce dt")
        if callback is not None:
            history.append((t, callback(t, u.copy())))
    step_s = time.process_time() - t1
    return ThetaResult(u=u, t=n_steps * dt, dt=dt, n_steps=n_steps, history=history,
                       setup_s=setup_s, step_s=step_s, cg_iterations=iters)


def l2_projection(M, rhs, solver="lu"):
    """Coefficients of the L2 projection: solve ``M c = int phi u0``.

    The initial condition of an EFG run must be projected, not interpolated: MLS shape functions
    are not interpolating, so ``c_I = u0(x_I)`` would put an O(H^2) error (order 1) or worse into
    ``u(0)`` (Belytschko, Lu & Gu 1994 discuss the same for essential boundary values).

    Parameters
    ----------
    M : sparse (n, n)
        Consistent mass matrix.
    rhs : ndarray (n,)
        ``F_I = int phi_I u0`` (``meshless.galerkin.assembly.load(sf, w, u0(points))``).
    solver : {"lu", "cg"}

    Returns
    -------
    ndarray (n,)
    """
    M = sp.csr_matrix(M)
    rhs = np.asarray(rhs, dtype=np.float64)
    if solver == "lu":
        return spla.splu(M.tocsc()).solve(rhs)
    x, info = spla.cg(M, rhs, rtol=1e-13, atol=0.0, maxiter=10 * M.shape[0])
    if info != 0 or not np.all(np.isfinite(x)):
        res = float(np.linalg.norm(rhs - M @ x) / max(np.linalg.norm(rhs), 1e-300))
        _cg_stopped("CG of the L2 projection", res, 1e-13, 10 * M.shape[0])
    return x


#: a CG here that stops at a relative residual at or above this is a ConvergenceError; between
#: its rtol and this, a ConvergenceWarning (as meshless.galerkin.boundary.HARD_RESIDUAL)
HARD_RESIDUAL = 1e-5


def _cg_stopped(solve, res, rtol, maxiter, where=""):
    """A ConvergenceWarning naming the solve, the residual and ``where`` (the step), or a
    ConvergenceError at or above :data:`HARD_RESIDUAL` (the matrix may be indefinite)."""
    import warnings

    from meshless.errors import ConvergenceError, ConvergenceWarning
    at = f" {where}" if where else ""
    if not res < HARD_RESIDUAL:
        raise ConvergenceError(f"{solve} did not converge{at}: relative residual {res:.3g} >= "
                               f"{HARD_RESIDUAL:g} after maxiter={maxiter}; the matrix may be "
                               "indefinite: increase the Nitsche penalty or use solver='lu'",
                               quantity="residual", value=res)
    if res > rtol:
        warnings.warn(ConvergenceWarning(f"{solve} stopped at maxiter={maxiter} with relative "
                                         f"residual {res:.3g} > rtol={rtol:g}{at}; the solution "
                                         "is inexact: use solver='lu'"), stacklevel=4)


# ------------------------------------------------------------------------------------ heat problem
