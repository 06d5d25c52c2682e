"""Assertion helpers on hydro runs: invariance and reproducibility.

========================================  =================================================
``assert_galilean_invariant``             a run boosted by a uniform velocity is the run,
                                          boosted (the Euler equations are Galilean
                                          invariant; a scheme built on v_ij is, to round-off)
``assert_uniform_state_stays_uniform``    a uniform state on a lattice is an exact
                                          stationary (or uniformly moving) solution
``assert_restart_bitwise``                a run continued from a checkpoint is bit for bit
                                          the uninterrupted run (docs/reliability.md sec. 3)
``assert_engines_agree``                  the compiled step loop and the Python step give
                                          bitwise the same trajectory (docs/hydro.md sec. 3)
========================================  =================================================

Every helper takes a problem (``meshless.problems.get`` or any object with ``box, x, v, m, u,
gamma``), a scheme (a name of ``hydro.SCHEMES``, a Scheme class or instance) and keywords of
:func:`meshless.hydro.run`; each returns the measured number and raises ``AssertionError``
naming it, the bound and what to try.
"""
from __future__ import annotations

import copy
import pathlib
import tempfile

import numpy as np

from meshless.testing._report import fail, fmt

__all__ = ["assert_galilean_invariant", "assert_uniform_state_stays_uniform",
           "assert_restart_bitwise", "assert_engines_agree", "uniform_problem", "scheme_object",
           "restart_difference", "engines_difference"]

#: the state arrays compared bitwise by the reproducibility helpers
COMPARED = ("x", "v", "u", "H", "rho", "p", "Z", "y", "V", "alpha_visc", "a", "du")


def scheme_object(scheme):
    """A fresh Scheme object from a name, a Scheme class or a Scheme instance.

    An instance is deep-copied, so two runs of a helper never share the scheme's state."""
    from meshless.hydro.scheme import SCHEMES, Scheme, make

    if isinstance(scheme, Scheme):
        return copy.deepcopy(scheme)
    if isinstance(scheme, type) and issubclass(scheme, Scheme):
        return scheme()
    if isinstance(scheme, str):
        return make(scheme)
    raise TypeError(f"scheme={scheme!r}: pass a name of hydro.SCHEMES ({', '.join(SCHEMES)}), a "
                    "Scheme subclass or a Scheme instance")


def _run(problem, scheme, **kw):
    from meshless import hydro
    kw.setdefault("progress", False)
    return hydro.run(problem, scheme=scheme_object(scheme), **kw)


def _name(scheme):
    return getattr(scheme, "name", None) or str(scheme)


def assert_galilean_invariant(problem, scheme, boost, tol=1e-9, **run_kw):
    """The run of ``problem`` with every velocity raised by ``boost`` is the run, moved.

    Runs twice to the same time and compares x' - boost t (minimum image in a periodic box)
    with x (relative to the mean spacing), v' - boost with v (relative to max(|v|, c)) and u'
    with u (relative).  Exact for the Euler equations (Landau & Lifshitz, Fluid Mechanics,
    sec. 2); a scheme whose pair terms depend only on v_j - v_i (and a viscosity on w_ij) is
    invariant to round-off.

    Parameters
    ----------
    problem, scheme : the run (``**run_kw`` go to ``hydro.run``: t_end, neighbours, ...)
    boost : (dim,) velocity, or a number (along x)
    tol : float
        Bound on the largest of the three relative differences.

    Returns
    -------
    float : the largest relative difference.

    Examples
    --------
    >>> from meshless import problems
    >>> wave = problems.get("soundwave", dim=1, n=32, amplitude=1e-3)
    >>> assert_galilean_invariant(wave, "ssph", boost=0.5, t_end=0.05) < 1e-9
    True
    """
    x0 = np.asarray(problem.x, dtype=float)
    dim = 1 if x0.ndim == 1 else x0.shape[1]
    b = np.zeros(dim)
    bb = np.atleast_1d(np.asarray(boost, dtype=float))
    if bb.size == 1:
        b[0] = bb[0]
    elif bb.size == dim:
        b[:] = bb
    else:
        raise ValueError(f"boost={boost!r}: give a number (along x) or {dim} components")
    if not np.any(b != 0):
        raise ValueError("boost is zero: give a non-zero velocity, e.g. boost=0.5")
    base = _run(problem, scheme, **run_kw)
    moved = copy.copy(problem)
    moved.v = np.asarray(problem.v, dtype=float).reshape(-1, dim) + b[None, :]
    if getattr(problem, "name", None):
        moved.name = problem.name
    res = _run(moved, scheme, **run_kw)
    if res.t != base.t:
        raise ValueError(f"the runs ended at different times ({base.t} and {res.t}); give t_end")
    s0, s1 = base.state, res.state
    x1 = s1.x - b[None, :] * res.t
    box = getattr(problem, "box", None)
    dx = x1 - s0.x
    if box is not None:
        dx = box.minimum_image(dx)
    spacing = float(np.mean(s0.H)) / 2.0
    vscale = max(float(np.max(np.abs(s0.v))), float(np.max(s0.c)))
    d = {"x (/ H/2)": float(np.max(np.abs(dx))) / spacing,
         "v (/ max(|v|, c))": float(np.max(np.abs(s1.v - b[None, :] - s0.v))) / vscale,
         "u (relative)": float(np.max(np.abs(s1.u - s0.u) / s0.u))}
    worst_k = max(d, key=d.get)
    worst = d[worst_k]
    if not worst <= tol:
        fail(f"scheme {_name(scheme)!r} is not Galilean invariant: the run boosted by "
             f"{b.tolist()} differs from the run",
             f"max difference of {worst_k} = {fmt(worst)} at t = {fmt(res.t)}", fmt(tol),
             "pair terms must depend on v_j - v_i only (viscosity on w_ij = v_ij . r_ij / r_ij, "
             "a Riemann problem solved in the face frame); a term in v_i alone (an absolute "
             "velocity in a limiter or a switch) breaks it",
             all_differences=", ".join(f"{k} {fmt(v)}" for k, v in d.items()),
             steps=f"{base.steps} and {res.steps}")
    return worst


def uniform_problem(dim, n=None, rho=1.0, u=1.0, velocity=0.0, gamma=5.0 / 3.0, kind="square"):
    """A uniform state on a lattice of the periodic unit box: rho, u and a uniform velocity.

    Returns a :class:`meshless.problems.Problem` named ``"uniform"`` (t_end 0.1, ``rho`` the
    nominal density)."""
    from meshless.geometry import Box
    from meshless.particles import lattice
    from meshless.problems import Problem

    if dim not in (1, 2, 3):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    # 8 per side in 3D: 6^3 = 216 particles cannot hold the SPH family's default 113 neighbours
    # of the quintic in the periodic unit box (H would exceed half the box)
    n = {1: 32, 2: 12, 3: 8}[dim] if n is None else int(n)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    x = lattice(n if dim == 1 else (n,) * dim, box, kind=kind)
    N = x.shape[0]
    v = np.zeros((N, dim))
    vel = np.atleast_1d(np.asarray(velocity, dtype=float))
    v[:] = vel[0] if vel.size == 1 else vel
    return Problem(name="uniform", dim=dim, box=box, x=x, v=v, m=np.full(N, rho / N),
                   u=np.full(N, float(u)), gamma=gamma, t_end=0.1, rho=np.full(N, float(rho)),
                   params=dict(n=n, dim=dim, rho0=rho, u0=u, velocity=vel.tolist(), kind=kind),
                   description="uniform state on a lattice")


def assert_uniform_state_stays_uniform(scheme, dim, n=None, velocity=0.3, steps=20, tol=1e-10,
                                       **run_kw):
    """A uniform state (rho, u, v all constant, a lattice) stays exactly uniform.

    The semi-discrete forces on a lattice cancel by symmetry, so every particle keeps v0 and
    u0 to round-off; a scheme that pushes a uniform state has a zeroth-order error (the E0 term
    of the talk, eq. 13, is zero only on a lattice and for exact volumes).

    Parameters
    ----------
    scheme : name, Scheme class or instance
    dim : 1, 2 or 3
    n : particles per side (default 32 / 12 / 8)
    velocity : the uniform velocity (a number: along x; a vector)
    steps : number of time steps (CFL)
    tol : bound on max_k,i |v_i - v0| / c0 and |u_i - u0| / u0 over the run's end state

    Returns
    -------
    float : the largest relative deviation.

    Examples
    --------
    >>> assert_uniform_state_stays_uniform("ssph", dim=1) < 1e-10
    True
    """
    prob = uniform_problem(dim, n, velocity=velocity)
    run_kw.setdefault("t_end", 10.0)
    res = _run(prob, scheme, max_steps=steps, **run_kw)
    st = res.state
    c0 = float(np.sqrt(prob.gamma * (prob.gamma - 1.0) * prob.u[0]))
    dv = float(np.max(np.abs(st.v - prob.v))) / c0
    du = float(np.max(np.abs(st.u - prob.u) / prob.u))
    worst = max(dv, du)
    if not worst <= tol:
        which = "velocity" if dv >= du else "internal energy"
        k = int(np.argmax(np.max(np.abs(st.v - prob.v), axis=1) if dv >= du else
                          np.abs(st.u - prob.u)))
        fail(f"scheme {_name(scheme)!r} does not keep a uniform state uniform ({dim}D lattice, "
             f"{st.n} particles, {res.steps} steps)",
             f"max |v - v0| / c0 = {fmt(dv)}, max |u - u0| / u0 = {fmt(du)} (worst: {which} "
             f"of particle {k})", fmt(tol),
             "on a lattice every pair term has a mirror partner: a force that does not cancel "
             "there is one-sided (H_i only, a missing grad-h factor) or the volumes are not "
             "equal; also check that the pair list sees every neighbour across the periodic box")
    return worst


def _first_difference(a, b, keys):
    for k in keys:
        x, y = getattr(a, k, None), getattr(b, k, None)
        if x is None or y is None:
            continue
        x, y = np.asarray(x), np.asarray(y)
        if x.shape != y.shape or not np.array_equal(x, y):
            if x.shape != y.shape:
                return k, np.inf, -1, x.size
            diff = np.abs(x.astype(float) - y.astype(float)).reshape(x.shape[0], -1).max(axis=1)
            return k, float(diff.max()), int(np.argmax(diff)), int(np.sum(diff > 0))
    return None


def restart_difference(problem, scheme, fraction=0.5, tmpdir=None, stop=None, **run_kw):
    """(first difference or None, whole-run steps, interrupted at step) of the restart check
    of :func:`assert_restart_bitwise`; a difference is (field, max |difference|, particle,
    number of particles that differ)."""
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"fraction={fraction!r} must be in (0, 1)")
    with tempfile.TemporaryDirectory() as tmp:
        d = pathlib.Path(tmpdir if tmpdir is not None else tmp)
        full = _run(problem, scheme, checkpoint=d / "full.npz", **run_kw)
        if stop is None:
            k = max(1, int(full.steps * fraction))
        else:
            k = int(stop(full.steps) if callable(stop) else stop)
        if full.steps < 2:
            raise ValueError(f"the run takes {full.steps} step(s): too few to interrupt; give a "
                             "longer t_end")
        if not 1 <= k < full.steps:
            raise ValueError(f"stop={k} must lie in [1, {full.steps}) (the whole run's steps)")
        _run(problem, scheme, checkpoint=d / "part.npz", max_steps=k, **run_kw)
        rest = _run(problem, scheme, restart=d / "part.npz", **run_kw)
    diff = _first_difference(full.state, rest.state, COMPARED)
    if diff is None and not np.array_equal(full.log["energy"], rest.log["energy"]):
        e1, e2 = full.log["energy"], rest.log["energy"]
        j = int(np.flatnonzero(e1 != e2)[0]) if e1.shape == e2.shape else -1
        diff = ("log energy", float(np.max(np.abs(e1 - e2))) if j >= 0 else np.inf, j, 0)
    if diff is None and rest.steps != full.steps:
        diff = ("steps", float(abs(rest.steps - full.steps)), -1, 0)
    return diff, int(full.steps), k


def assert_restart_bitwise(problem, scheme, fraction=0.5, tmpdir=None, stop=None, **run_kw):
    """A run stopped part way, checkpointed and restarted is bit for bit the whole run.

    Runs ``problem`` to its end with a checkpoint, then to ``fraction`` of its steps, then
    restarts from that checkpoint, and compares every state array (``COMPARED``) and the energy
    log bitwise (docs/reliability.md, promise 3).

    Parameters
    ----------
    problem, scheme : the run; ``**run_kw`` go to ``hydro.run`` (t_end, neighbours, ...)
    fraction : where to stop the interrupted run, as a fraction of the whole run's steps
    tmpdir : folder for the checkpoints (``full.npz``, ``part.npz``; default a temporary
        folder, removed afterwards)
    stop : int, or a callable (whole run's steps) -> int: the step to stop at (overrides
        ``fraction``)

    Returns
    -------
    int : the number of steps compared.

    Examples
    --------
    >>> from meshless import problems
    >>> wave = problems.get("soundwave", dim=1, n=32)
    >>> assert_restart_bitwise(wave, "ssph", t_end=0.1)
    15

    (15 CFL steps at ssph's 1D default, the quintic at 6 neighbours; 11 with the cubic at 8.)
    """
    diff, steps, k = restart_difference(problem, scheme, fraction, tmpdir, stop, **run_kw)
    if diff is not None:
        k_name, size, i, count = diff
        fail(f"scheme {_name(scheme)!r}: the restarted run is not bitwise the uninterrupted run "
             f"(stopped at step {k} of {steps})",
             f"{k_name} differs by up to {fmt(size)} (particle {i}, {count} differ)",
             "0 (bitwise)",
             "everything a step reads must be in the checkpoint: draw random numbers from a "
             "numpy.random.Generator kept in state.extra, not the global numpy.random; keep "
             "per-scheme history in state.extra (not on the scheme object); rebuild caches "
             "in setup() when sim.restarted")
    return steps


def engines_difference(problem, scheme, **run_kw):
    """(first difference or None, steps) between the compiled and the Python engine (see
    :func:`assert_engines_agree`)."""
    compiled = _run(problem, scheme, engine="compiled", **run_kw)
    python = _run(problem, scheme, engine="python", **run_kw)
    diff = _first_difference(compiled.state, python.state, COMPARED)
    if diff is None and compiled.steps != python.steps:
        diff = ("steps", float(abs(compiled.steps - python.steps)), -1, 0)
    return diff, int(compiled.steps)


def assert_engines_agree(problem, scheme, **run_kw):
    """The compiled step loop and the Python step give bitwise the same run.

    Raises ``ValueError`` when the compiled loop does not apply to the scheme (the reason from
    :func:`meshless.hydro.steploop.unsupported`): nothing to compare.

    Returns
    -------
    int : the number of steps compared.

    Examples
    --------
    >>> from meshless import problems
    >>> sod = problems.get("sod", n=100)
    >>> assert_engines_agree(sod, "disph", t_end=0.02) > 10
    True
    """
    diff, steps = engines_difference(problem, scheme, **run_kw)
    if diff is not None:
        k_name, size, i, count = diff
        fail(f"scheme {_name(scheme)!r}: the compiled step loop and the Python step differ",
             f"{k_name} differs by up to {fmt(size)} (particle {i}, {count} differ)",
             "0 (bitwise)",
             "the two engines must call the same hooks in the same operand order: a changed "
             "equation in one copy only, or a sum reordered (pairs in another order)",
             steps=str(steps))
    return steps
