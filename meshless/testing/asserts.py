"""Assertion helpers on arrays: reproduction, conservation, antisymmetry, convergence orders.

Each ``assert_*`` returns the measured number when the check holds (so a test can print or pin
it) and raises ``AssertionError`` otherwise, with a message in numpy.testing's style that names
the measured value, the bound and what to try. None of them imports pytest.

========================================  =================================================
``assert_reproduces_polynomials``         shape functions reproduce every monomial of total
                                          degree <= p, values and first derivatives
                                          (Belytschko, Lu & Gu 1994 eq. 11; Liu 2003 sec. 5)
``assert_partition_of_unity``             sum_j psi_j(x_i) = 1 (talk eq. 17)
``assert_linear_gradient``                a gradient estimator is exact for linear fields
``assert_conserves``                      momentum, energy, mass of a run from its log/states
``assert_antisymmetric_pairwise``         f_ij = -f_ji for pair forces and fluxes
``convergence_order``, ``assert_order``   least-squares slope of log e against log h, its
                                          spread, and a band around the expected order
========================================  =================================================
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from meshless.testing._report import fail, fmt

__all__ = ["assert_reproduces_polynomials", "assert_partition_of_unity",
           "assert_linear_gradient", "assert_conserves", "assert_antisymmetric_pairwise",
           "convergence_order", "Order", "assert_order"]


# ------------------------------------------------------------------ reproduction
def _as_matrix(m, what):
    import scipy.sparse as sp
    if sp.issparse(m):
        return m.tocsr()
    a = np.asarray(m, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"{what} has shape {a.shape}; pass an (n_points, n_nodes) matrix "
                         "(dense or scipy.sparse), a ShapeFunctions or a callable")
    return a


def _operators(approximation, n_nodes):
    """(values, derivatives or None) callables f_nodes -> at points, from the three forms."""
    if hasattr(approximation, "phi"):
        phi = _as_matrix(approximation.phi, "approximation.phi")
        d = getattr(approximation, "dphi", None) or None
        dmats = None if d is None else [_as_matrix(m, "approximation.dphi") for m in d]
        val = (lambda f: phi @ f)
        der = None if dmats is None else (lambda f: np.stack([m @ f for m in dmats], axis=-1))
        return val, der, phi.shape
    if callable(approximation):
        def val(f):
            out = approximation(f)
            return out[0] if isinstance(out, tuple) else out

        def der(f):
            out = approximation(f)
            return out[1] if isinstance(out, tuple) else None
        return val, der, None
    phi = _as_matrix(approximation, "approximation")
    return (lambda f: phi @ f), None, phi.shape


def assert_reproduces_polynomials(approximation, nodes, degree, points=None, derivatives=True,
                                  tol=1e-10):
    """Shape functions reproduce every monomial of total degree <= ``degree`` (and its gradient).

    For each monomial p(x) = prod_a ((x_a - c_a)/L)^e_a with sum e_a <= degree (c the centre and
    L the extent of the nodes, so the check is scale-free), the approximation of the nodal
    values p(x_I) must equal p at the points, sum_I phi_I(x) p(x_I) = p(x), and with
    ``derivatives`` sum_I d phi_I/dx_a p(x_I) = dp/dx_a (the consistency conditions of
    Belytschko, Lu & Gu 1994, IJNME 37, 229, eq. 11; Liu 2003, "Mesh Free Methods", sec. 5.3).

    Parameters
    ----------
    approximation : ShapeFunctions (``phi``, ``dphi``), an (n_points, n_nodes) matrix, or a
        callable ``f_nodes -> values`` or ``-> (values, gradients (n_points, dim))``
    nodes : (N, dim) array
    degree : int
        Highest total degree that must be reproduced (0: partition of unity).
    points : (P, dim) array, optional (default the nodes)
    derivatives : bool
        Also check the first derivatives (when the approximation supplies them).
    tol : float
        Bound on max |error| / max |p| (and the derivative error over max |grad p|).

    Returns
    -------
    float : the largest relative error found.

    Examples
    --------
    >>> import numpy as np
    >>> from meshless import mls
    >>> x = np.linspace(0.0, 1.0, 21)[:, None]
    >>> sf = mls.shape_functions(x, x, H=0.2, order=2)
    >>> assert_reproduces_polynomials(sf, x, degree=2) < 1e-10
    True
    >>> sf.phi.data[7] *= 1.01                       # one perturbed weight
    >>> assert_reproduces_polynomials(sf, x, degree=0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: approximation does not reproduce the monomial 1 (degree 0)
     measured: max |error| / max |p| = 0.0003487 at point 1 (x = [0.05])
    ...
    """
    from meshless.mls import exponents

    nodes = np.asarray(nodes, dtype=float)
    nodes = nodes[:, None] if nodes.ndim == 1 else nodes
    pts = nodes if points is None else np.asarray(points, dtype=float).reshape(-1, nodes.shape[1])
    dim = nodes.shape[1]
    if not (isinstance(degree, (int, np.integer)) and 0 <= degree <= 3):
        raise ValueError(f"degree={degree!r} must be an integer 0..3")
    val, der, shape = _operators(approximation, nodes.shape[0])
    if shape is not None and shape != (pts.shape[0], nodes.shape[0]):
        raise ValueError(f"the approximation maps {shape[1]} nodes to {shape[0]} points, but "
                         f"nodes has {nodes.shape[0]} rows and points {pts.shape[0]}; pass the "
                         "nodes and points it was built on")
    c = 0.5 * (nodes.min(axis=0) + nodes.max(axis=0))
    L = float(np.max(np.ptp(nodes, axis=0))) or 1.0
    yn, yp = (nodes - c) / L, (pts - c) / L
    worst = 0.0
    for e in exponents(degree, dim):
        e = np.asarray(e)
        name = "1" if e.sum() == 0 else " ".join(f"{'xyz'[a]}^{k}" if k > 1 else "xyz"[a]
                                                  for a, k in enumerate(e) if k)
        pn = np.prod(yn ** e, axis=1)
        pp = np.prod(yp ** e, axis=1)
        scale = max(float(np.max(np.abs(pp))), 1e-300)
        got = np.asarray(val(pn), dtype=float).reshape(-1)
        err = np.abs(got - pp)
        k = int(np.argmax(err))
        rel = float(err[k] / scale)
        worst = max(worst, rel)
        if not rel <= tol:
            fail(f"approximation does not reproduce the monomial {name} (degree {int(e.sum())})",
                 f"max |error| / max |p| = {fmt(rel)} at point {k} (x = {pts[k].tolist()})",
                 f"{fmt(tol)}",
                 "a shape function whose weights do not solve the moment equations (a perturbed "
                 "or dropped weight, a wrong basis shift), or too few nodes in the support: "
                 "check sum_I phi_I = 1 first (degree=0)",
                 value=f"{fmt(got[k])} against p = {fmt(pp[k])}")
        if derivatives and der is not None:
            g = der(pn)
            if g is None:
                continue
            g = np.asarray(g, dtype=float).reshape(pts.shape[0], dim)
            exact = np.zeros_like(g)
            for a in range(dim):
                if e[a]:
                    ea = e.copy()
                    ea[a] -= 1
                    exact[:, a] = e[a] * np.prod(yp ** ea, axis=1) / L
            gscale = max(float(np.max(np.abs(exact))), 1.0 / L)
            gerr = np.abs(g - exact)
            k, a = np.unravel_index(int(np.argmax(gerr)), gerr.shape)
            rel = float(gerr[k, a] / gscale)
            worst = max(worst, rel)
            if not rel <= tol:
                fail(f"derivative d/d{'xyz'[a]} of the approximation does not reproduce that of "
                     f"the monomial {name} (degree {int(e.sum())})",
                     f"max |error| / max |grad p| = {fmt(rel)} at point {k} "
                     f"(x = {pts[k].tolist()})", f"{fmt(tol)}",
                     "the derivative weights must satisfy the differentiated moment equations: "
                     "check that dphi comes from the same moment matrix as phi",
                     value=f"{fmt(g[k, a])} against dp/dx = {fmt(exact[k, a])}")
    return worst


def _row_sums(psi, pairs):
    if pairs is None:
        m = _as_matrix(psi, "psi")
        return np.asarray(m.sum(axis=1)).reshape(-1)
    indptr = np.asarray(pairs.indptr)
    psi = np.asarray(psi, dtype=float).reshape(-1)
    if psi.size != indptr[-1]:
        raise ValueError(f"psi has {psi.size} values but the pair list has {int(indptr[-1])} "
                         "pairs; pass one value per pair, aligned with pairs.indices")
    rows = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
    return np.bincount(rows, weights=psi, minlength=indptr.size - 1)    # row by row, no
    # differences of a running sum (those lose ~N ulps)


def assert_partition_of_unity(psi, pairs=None, tol=1e-12):
    """sum_j psi_j(x_i) = 1 at every point (talk eq. 17; Hopkins 2015 eq. 5).

    Parameters
    ----------
    psi : (n_points, n_nodes) matrix (dense or scipy.sparse, e.g. ``ShapeFunctions.phi``), or
        one value per pair aligned with ``pairs`` (``estimators.partition_of_unity``)
    pairs : PairList, optional (with per-pair ``psi``)
    tol : float
        Bound on max_i |sum_j psi_j(x_i) - 1|.

    Returns
    -------
    float : max_i |sum_j psi_j(x_i) - 1|.

    Examples
    --------
    >>> import numpy as np
    >>> from meshless import estimators, neighbors, particles
    >>> from meshless.geometry import Box
    >>> box = Box([0, 0], [1, 1], periodic=True)
    >>> x = particles.perturbed(particles.lattice(12, box), 0.2, box, seed=1)
    >>> pl = neighbors.pairs(x, 0.25, box=box)
    >>> psi = estimators.partition_of_unity(pl, 0.25)
    >>> assert_partition_of_unity(psi, pl) < 1e-13
    True
    >>> assert_partition_of_unity(psi * 1.001, pl)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: not a partition of unity: sum_j psi_j(x_i) != 1
     measured: max_i |sum_j psi_j(x_i) - 1| = 0.001 at point ...
    """
    s = _row_sums(psi, pairs)
    err = np.abs(s - 1.0)
    k = int(np.argmax(err))
    worst = float(err[k])
    if not worst <= tol:
        fail("not a partition of unity: sum_j psi_j(x_i) != 1",
             f"max_i |sum_j psi_j(x_i) - 1| = {fmt(worst)} at point {k}", fmt(tol),
             "normalise by omega_i = sum_j W_ij (psi_j = W_ij / omega_i); check that every "
             "neighbour within H is in the list (a gather list, not a half list)",
             points_failing=f"{int(np.sum(err > tol))} of {s.size}")
    return worst


def assert_linear_gradient(gradient, x, tol=1e-10, inner=None, fields=3, seed=0):
    """A gradient estimator is exact for linear fields: grad (a . x + b) = a at every point.

    Parameters
    ----------
    gradient : callable ``f (N, k) -> (N, k, dim)`` (or ``f (N,) -> (N, dim)``, then it is
        called once per field), the estimator at the points ``x``
    x : (N, dim) array
    tol : float
        Bound on max |grad f - a| / max |a|.
    inner : (N,) bool array, optional
        Points that enter the check (a linear field is not periodic: exclude particles whose
        support wraps around a periodic box).
    fields : int
        Number of random linear fields (seeded by ``seed``).

    Returns
    -------
    float : the largest relative error.

    Examples
    --------
    >>> import numpy as np
    >>> from meshless import estimators, neighbors, particles
    >>> from meshless.geometry import Box
    >>> box = Box([0, 0], [1, 1])
    >>> x = particles.perturbed(particles.lattice(16, box), 0.2, box, seed=2)
    >>> pl = neighbors.pairs(x, 0.2)
    >>> psi = estimators.partition_of_unity(pl, 0.2)
    >>> inner = np.all((x > 0.2) & (x < 0.8), axis=1)
    >>> lv = lambda f: estimators.lanson_vila_gradient(pl, f, psi)
    >>> assert_linear_gradient(lv, x, inner=inner) < 1e-10
    True
    >>> V = estimators.volumes(pl, 0.2)
    >>> sph = lambda f: estimators.sph_gradient(pl, f, V, 0.2)
    >>> assert_linear_gradient(sph, x, inner=inner)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: gradient estimator is not exact for linear fields
     measured: max |grad f - a| / max |a| = ...
    """
    x = np.asarray(x, dtype=float)
    x = x[:, None] if x.ndim == 1 else x
    n, dim = x.shape
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(fields, dim))
    b = rng.normal(size=fields)
    f = x @ a.T + b
    try:
        g = np.asarray(gradient(f), dtype=float)
        if g.shape != (n, fields, dim):
            raise ValueError
    except (ValueError, TypeError, IndexError):
        g = np.stack([np.asarray(gradient(f[:, k]), dtype=float).reshape(n, dim)
                      for k in range(fields)], axis=1)
    sel = np.ones(n, bool) if inner is None else np.asarray(inner, bool)
    if not sel.any():
        raise ValueError("inner selects no point; pass a mask with some interior points")
    err = np.abs(g - a[None, :, :])
    err[~sel] = 0.0
    idx = np.unravel_index(int(np.argmax(err)), err.shape)
    rel = float(err[idx] / np.max(np.abs(a)))
    if not rel <= tol:
        fail("gradient estimator is not exact for linear fields",
             f"max |grad f - a| / max |a| = {fmt(rel)} at point {idx[0]} "
             f"(x = {x[idx[0]].tolist()}), field {idx[1]}, axis {'xyz'[idx[2]]}", fmt(tol),
             "a renormalised (corrected) or least-squares gradient is exact for linear fields; "
             "the plain SPH gradient is not (talk eq. 13: an O(1) error on an irregular set)",
             points_checked=f"{int(sel.sum())} of {n}")
    return rel


# ------------------------------------------------------------------ conservation
def _series(result, initial):
    """(m0, P (T, dim), E (T,), m_end, Pscale) from a Result, a list of states or a dict."""
    def arrays(s):
        m = np.asarray(s.m, dtype=float)
        v = np.asarray(s.v, dtype=float).reshape(m.size, -1)
        u = np.asarray(s.u, dtype=float).reshape(m.size)
        return m, v, u

    def totals(s):
        m, v, u = arrays(s)
        return (np.sum(m[:, None] * v, axis=0), float(np.sum(m * (0.5 * np.sum(v * v, 1) + u))),
                float(np.sum(m * np.linalg.norm(v, axis=1))))

    if hasattr(result, "log") and hasattr(result, "state"):
        log = result.log
        P = np.asarray(log["momentum"], dtype=float)
        E = np.asarray(log["energy"], dtype=float)
        m_end = np.asarray(result.state.m, dtype=float)
        if initial is not None:
            P0, E0, scale = totals(initial)
            P, E = np.vstack([P0[None, :], P]), np.concatenate([[E0], E])
            m0 = arrays(initial)[0]
        else:
            m0 = m_end
            scale = float(np.sum(m_end * np.linalg.norm(result.state.v, axis=1)))
        return m0, P, E, m_end, scale
    states = list(result)
    if initial is not None:
        states = [initial] + states
    if len(states) < 2:
        raise ValueError("assert_conserves needs a run: a Result (hydro.run) or at least two "
                         "states (objects with m, v, u)")
    tot = [totals(s) for s in states]
    P = np.array([t[0] for t in tot])
    E = np.array([t[1] for t in tot])
    return arrays(states[0])[0], P, E, arrays(states[-1])[0], tot[0][2]


def assert_conserves(result, momentum=None, energy=None, mass=None, initial=None):
    """Total momentum, energy and mass of a run stay at their initial values within bounds.

    momentum: max_k |P_k - P_0| / sum_i m_i |v_i| (the momentum scale of the first state);
    energy: max_k |E_k - E_0| / |E_0| with E = sum_i m_i (v_i^2 / 2 + u_i); mass:
    max_i |m_i(end) - m_i(0)| / max m (0 demands the masses bitwise unchanged).

    Parameters
    ----------
    result : a :class:`meshless.hydro.Result` (its ``log`` momentum and energy per step), or a
        sequence of states (objects with ``m``, ``v``, ``u``), first the initial one
    momentum, energy, mass : float or None
        Relative bounds; None skips that quantity.
    initial : the initial state or problem (``m``, ``v``, ``u``), optional: a Result's log
        starts after the first step, so pass the problem to include t = 0.

    Returns
    -------
    dict : the measured drifts of the quantities checked.

    Examples
    --------
    >>> import numpy as np
    >>> from types import SimpleNamespace as S
    >>> m, v, u = np.ones(2), np.array([[1.0], [-1.0]]), np.ones(2)
    >>> good = [S(m=m, v=v, u=u), S(m=m, v=-v, u=u)]
    >>> assert_conserves(good, momentum=1e-12, energy=1e-12, mass=0)
    {'momentum': 0.0, 'energy': 0.0, 'mass': 0.0}
    >>> bad = [S(m=m, v=v, u=u), S(m=m, v=np.array([[1.0], [1.0]]), u=u)]
    >>> assert_conserves(bad, momentum=1e-12)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: total momentum not conserved
     measured: max_k |P_k - P_0| / sum_i m_i |v_i| = 1 (at record 1)
    ...
    """
    if momentum is None and energy is None and mass is None:
        raise ValueError("assert_conserves: give at least one bound (momentum=, energy=, mass=)")
    m0, P, E, m_end, scale = _series(result, initial)
    out = {}
    if momentum is not None:
        dev = np.linalg.norm(P - P[0], axis=1)
        k = int(np.argmax(dev))
        if not scale > 0:
            raise ValueError("the run is at rest (sum_i m_i |v_i| = 0): a relative momentum drift "
                             "is undefined; give the particles a velocity")
        d = float(dev[k] / scale)
        out["momentum"] = d
        if not d <= momentum:
            fail("total momentum not conserved",
                 f"max_k |P_k - P_0| / sum_i m_i |v_i| = {fmt(d)} (at record {k})",
                 fmt(momentum),
                 "the pair forces must be antisymmetric, F_ij = -F_ji (check with "
                 "assert_antisymmetric_pairwise); an external force or a fixed particle adds "
                 "momentum legitimately",
                 P_0=np.array2string(P[0], precision=4), P_k=np.array2string(P[k], precision=4))
    if energy is not None:
        dev = np.abs(E - E[0])
        k = int(np.argmax(dev))
        d = float(dev[k] / abs(E[0]))
        out["energy"] = d
        if not d <= energy:
            fail("total energy not conserved",
                 f"max_k |E_k - E_0| / |E_0| = {fmt(d)} (at record {k})", fmt(energy),
                 "the heating must be the work of the pair forces (sum_i m_i (v_i.a_i + du_i/dt) "
                 "= 0); a time-integration error falls as dt^2 with the KDK leapfrog: halve dt "
                 "and see whether it drops 4x", E_0=fmt(E[0]), E_k=fmt(E[k]))
    if mass is not None:
        if m0.shape != m_end.shape:
            raise ValueError(f"the run changed the particle number ({m0.size} -> {m_end.size})")
        d = float(np.max(np.abs(m_end - m0)) / np.max(np.abs(m0)))
        out["mass"] = d
        if not d <= mass:
            i = int(np.argmax(np.abs(m_end - m0)))
            fail("particle masses not conserved",
                 f"max_i |m_i - m_i(0)| / max m = {fmt(d)} (particle {i})", fmt(mass),
                 "a Lagrangian scheme never changes m_i; a scheme that moves mass must "
                 "conserve sum_i m_i", total_mass=f"{fmt(m0.sum())} -> {fmt(m_end.sum())}")
    return out


def _pair_index(pairs):
    if hasattr(pairs, "indptr"):
        indptr = np.asarray(pairs.indptr)
        j = np.asarray(pairs.indices)
        i = np.repeat(np.arange(indptr.size - 1), np.diff(indptr))
        return i, j
    ij = np.asarray(pairs)
    if ij.ndim != 2 or ij.shape[1] != 2:
        raise ValueError(f"pairs has shape {ij.shape}; pass a PairList (indptr, indices) or an "
                         "(n_pairs, 2) array of (i, j)")
    return ij[:, 0].astype(np.int64), ij[:, 1].astype(np.int64)


def assert_antisymmetric_pairwise(values, pairs, tol=1e-12):
    """Pair terms are antisymmetric, f_ij = -f_ji, for every pair listed both ways.

    This is what makes sum_i F_i = 0 (momentum) or sum_i dM_i = 0 (a conserved flux) exact,
    Newton's third law (Monaghan 1992, ARA&A 30, 543, sec. 2.3).

    Parameters
    ----------
    values : (n_pairs,) or (n_pairs, k) array, the term of row i for column j, aligned with
        ``pairs``; or a callable ``(i, j) -> (n_pairs, ...)`` evaluating the terms of given pairs
    pairs : PairList (symmetric: j in row i iff i in row j) or (n_pairs, 2) int array
    tol : float
        Bound on max |f_ij + f_ji| / max |f|.

    Returns
    -------
    float : max |f_ij + f_ji| / max |f|.

    Examples
    --------
    >>> import numpy as np
    >>> ij = np.array([[0, 1], [1, 0], [1, 2], [2, 1]])
    >>> x = np.array([0.0, 0.4, 1.0])
    >>> force = lambda i, j: (x[i] - x[j]) * 3.0               # central, antisymmetric
    >>> assert_antisymmetric_pairwise(force, ij)
    0.0
    >>> f = force(ij[:, 0], ij[:, 1]); f[2] = -f[2]                # one sign flipped
    >>> assert_antisymmetric_pairwise(f, ij)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: pair terms not antisymmetric: f_ij + f_ji != 0
     measured: max |f_ij + f_ji| / max |f| = 2 at pair (1, 2)
    ...
    """
    i, j = _pair_index(pairs)
    f = values(i, j) if callable(values) else values
    f = np.asarray(f, dtype=float)
    if f.shape[0] != i.size:
        raise ValueError(f"values has {f.shape[0]} rows but there are {i.size} pairs")
    f = f.reshape(i.size, -1)
    n = int(max(i.max(), j.max())) + 1
    key = i * n + j
    rkey = j * n + i
    order = np.argsort(key)
    pos = np.searchsorted(key[order], rkey)
    pos = np.minimum(pos, key.size - 1)
    found = key[order][pos] == rkey
    if not found.all():
        k = int(np.flatnonzero(~found)[0])
        raise ValueError(f"pair ({i[k]}, {j[k]}) is listed but ({j[k]}, {i[k]}) is not: pass a "
                         "symmetric pair list (neighbors.pairs(..., mode='symmetric'))")
    mirror = f[order][pos]
    s = np.abs(f + mirror).max(axis=1)
    scale = float(np.max(np.abs(f))) or 1.0
    k = int(np.argmax(s))
    rel = float(s[k] / scale)
    if not rel <= tol:
        fail("pair terms not antisymmetric: f_ij + f_ji != 0",
             f"max |f_ij + f_ji| / max |f| = {fmt(rel)} at pair ({i[k]}, {j[k]})", fmt(tol),
             "write the pair term from symmetric ingredients (a kernel gradient averaged over "
             "i and j, or the grad-h form) times an antisymmetric vector x_i - x_j; a "
             "one-sided term (H_i only) breaks Newton's third law",
             f_ij=np.array2string(f[k], precision=4), f_ji=np.array2string(mirror[k], precision=4),
             pairs_failing=f"{int(np.sum(s > tol * scale))} of {i.size}")
    return rel


# ------------------------------------------------------------------ convergence
@dataclass(frozen=True)
class Order:
    """A fitted convergence order: the least-squares slope, its standard error and the
    orders between successive resolutions (``float(order)`` is the slope)."""

    order: float
    stderr: float
    pairwise: tuple
    h: tuple
    errors: tuple

    def __float__(self):
        return float(self.order)

    @property
    def spread(self) -> tuple:
        """(min, max) of the pairwise orders."""
        return (min(self.pairwise), max(self.pairwise))

    def __str__(self):
        lo, hi = self.spread
        return (f"{self.order:.3f} +- {self.stderr:.2g} (pairwise {lo:.3f} .. {hi:.3f}, "
                f"{len(self.h)} resolutions)")


def _resolutions(h_or_n, kind):
    a = np.asarray(h_or_n, dtype=float).reshape(-1)
    if kind not in ("auto", "h", "n"):
        raise ValueError(f"kind={kind!r}: choose 'auto', 'h' (spacings) or 'n' (particles per "
                         "side)")
    if kind == "auto":
        kind = "n" if np.all(a >= 2) and np.all(a == np.round(a)) else "h"
    if np.any(~(a > 0)):
        raise ValueError(f"h_or_n={a.tolist()} must be positive")
    return a if kind == "h" else 1.0 / a


def convergence_order(h_or_n, errors, kind="auto"):
    """Least-squares convergence order of ``errors`` against the resolution, with its spread.

    Fits log e_k = q log h_k + c (:func:`meshless.metrics.convergence_order`); the standard
    error of q is sqrt(sum_k r_k^2 / (K - 2) / sum_k (log h_k - mean)^2) (0 for two points), and
    the pairwise orders are log(e_{k+1}/e_k) / log(h_{k+1}/h_k).

    Parameters
    ----------
    h_or_n : spacings h, or particle numbers per side n (h = 1/n): integer values >= 2 are read
        as n unless ``kind="h"``
    errors : positive errors, one per resolution
    kind : "auto", "h" or "n"

    Returns
    -------
    Order (``float(result)`` is the order; ``.stderr``, ``.pairwise``, ``.spread``)

    Examples
    --------
    >>> o = convergence_order([16, 32, 64], [4e-3, 1e-3, 2.5e-4])
    >>> round(float(o), 12), o.stderr < 1e-12
    (2.0, True)
    """
    from meshless import metrics

    h = _resolutions(h_or_n, kind)
    e = np.asarray(errors, dtype=float).reshape(-1)
    q = metrics.convergence_order(h, e)
    x, y = np.log(h), np.log(e)
    pw = tuple(float(p) for p in metrics.pairwise_orders(h, e))
    if h.size > 2:
        xc = x - x.mean()
        r = y - y.mean() - q * xc
        se = float(np.sqrt(np.sum(r * r) / (h.size - 2) / np.sum(xc * xc)))
    else:
        se = 0.0
    return Order(order=float(q), stderr=se, pairwise=pw, h=tuple(h.tolist()),
                 errors=tuple(e.tolist()))


def assert_order(h_or_n, errors, expected, band=0.1, kind="auto"):
    """The fitted convergence order lies within ``band`` of ``expected``.

    Parameters
    ----------
    h_or_n, errors, kind : as :func:`convergence_order`
    expected : float
    band : float or (below, above)
        The order must lie in [expected - below, expected + above] (a float: both);
        ``(0.2, numpy.inf)`` asks for "at least expected - 0.2".

    Returns
    -------
    Order

    Examples
    --------
    >>> n = [16, 32, 64]
    >>> float(assert_order(n, [1 / k ** 2 for k in n], expected=2))
    2.0
    >>> assert_order(n, [1 / k for k in n], expected=2)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    AssertionError: convergence order 1 outside [1.9, 2.1] (expected 2)
     measured: order 1.000 +- 0 (pairwise 1.000 .. 1.000, 3 resolutions)
    ...
    """
    o = convergence_order(h_or_n, errors, kind)
    below, above = (band, band) if np.isscalar(band) else band
    lo, hi = expected - below, expected + above
    if not (lo <= o.order <= hi):
        fail(f"convergence order {fmt(o.order)} outside [{fmt(lo)}, {fmt(hi)}] (expected "
             f"{fmt(expected)})", f"order {o}", f"[{fmt(lo)}, {fmt(hi)}]",
             "if the pairwise orders approach the expected one, the coarse sizes are not yet "
             "asymptotic (drop them or add a finer one); if the order is that of a lower "
             "degree, a term of the scheme is inconsistent (e.g. an O(1) SPH gradient error "
             "or a first-order limiter)",
             h=", ".join(fmt(v) for v in o.h), errors=", ".join(fmt(v) for v in o.errors))
    return o
