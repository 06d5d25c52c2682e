"""Noh (1987) implosion: cold gas streaming into the origin, planar (1D) or cylindrical (2D).

Gas of density rho0 = 1 and (almost) zero pressure moves with speed v0 = 1 towards the origin,
v = -v0 x / |x|. An infinitely strong shock leaves the origin at speed (gamma - 1) v0 / 2
(1/3 for gamma = 5/3); behind it the gas is at rest with (Noh 1987, J. Comput. Phys. 72, 78,
the solutions for planar, cylindrical and spherical symmetry, d = 1, 2, 3)

    rho = rho0 ((gamma + 1)/(gamma - 1))^d   (4 planar, 16 cylindrical, 64 spherical),
    u = v0^2 / 2,   p = (gamma - 1) rho u,

and ahead of it the cold gas is compressed by the convergence alone,
rho = rho0 (1 + v0 t / r)^(d - 1), v = -v0 x / r, p = p0 (rho / rho0)^gamma.

**Boundary treatment (our choice).** The periodic box [-L, L)^d is centred on the origin, so
the planar problem is its own mirror image about x = 0: the collision of the two streams at
x = 0 is the reflecting wall of the textbook setup, and no wall particles are needed. A
periodic box cannot hold a flow converging everywhere (the streams leaving the box edges would
collide with those entering), so the inflow speed is tapered to zero over a band of width w at
the box edge: v = -v0 f(r) x / r with f = 1 for r <= L - w and the C1 ramp
f = (1 + cos(pi (r - L + w) / w)) / 2 down to f(L) = 0 (and f = 0 beyond, in the 2D corners).
The cold gas there streams ballistically (no pressure), r = r0 - v0 t f(r0), so the exact
solution is known everywhere: rho = rho0 (r0 / r)^(d-1) / (1 - v0 t f'(r0)) until the shock
reaches the ramped gas, at t = 3 (L - w) / (4 v0) (0.75 for the defaults L = 1.25, w = 0.25),
later than the default t_end = 0.6. The metric window 0.05 <= r <= 0.35 (Spheral's, at
t = 0.6) holds gas from r0 <= 0.95 < L - w only.

Particles: a square lattice of spacing 1/n (n per unit length) filling the box, symmetric about
the origin (no particle on it), equal masses rho0 / n^d.
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.particles import lattice
from meshless.problems import Problem, state_arrays

N_DEFAULT = {1: 100, 2: 30, 3: 12}


def _ramp(r, L, w):
    """f(r) and f'(r) of the velocity taper (module docstring)."""
    s = np.clip((r - (L - w)) / w, 0.0, 1.0)
    f = 0.5 * (1.0 + np.cos(np.pi * s))
    df = np.where((s > 0.0) & (s < 1.0), -0.5 * np.pi / w * np.sin(np.pi * s), 0.0)
    return f, df


def exact(r, t, dim, gamma=5.0 / 3.0, v0=1.0, rho0=1.0, p0=1e-6, L=1.25, w=0.25):
    """Noh (1987) solution with the box-edge taper: (rho, v_r, p) at radii r, time t.

    Valid for t < 3 (L - w) / (4 v0) (before the shock meets the tapered gas, for gamma = 5/3;
    generally (L - w) / (v0 (1 + (gamma - 1)/2))).

    Returns
    -------
    rho, vr, p : arrays like r (vr is the radial velocity, <= 0)
    """
    r = np.asarray(r, dtype=float)
    t = float(t)
    rs = 0.5 * (gamma - 1.0) * v0 * t
    # ballistic pre-shock gas: solve r = r0 - v0 t f(r0) for r0 in [r, r + v0 t] by bisection
    # (r0 -> r0 - v0 t f(r0) is increasing: f' <= 0); r0 = r + v0 t wherever f(r0) = 1
    r0 = r + v0 * t
    ramped = r0 > L - w
    if ramped.any():
        rr = r[ramped]
        lo, hi = rr.copy(), rr + v0 * t
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            g = mid - v0 * t * _ramp(mid, L, w)[0] - rr
            lo = np.where(g < 0.0, mid, lo)
            hi = np.where(g < 0.0, hi, mid)
        r0[ramped] = 0.5 * (lo + hi)
    f, df = _ramp(r0, L, w)
    with np.errstate(divide="ignore", invalid="ignore"):
        geo = np.where(r > 0, (r0 / np.where(r > 0, r, 1.0)) ** (dim - 1), 1.0)
    rho = rho0 * geo / (1.0 - v0 * t * df)
    vr = -v0 * f
    p = p0 * (rho / rho0) ** gamma
    post = r < rs
    rho_post = rho0 * ((gamma + 1.0) / (gamma - 1.0)) ** dim
    rho = np.where(post, rho_post, rho)
    vr = np.where(post, 0.0, vr)
    p = np.where(post, (gamma - 1.0) * rho_post * 0.5 * v0 * v0, p)
    return rho, vr, p


def grid_l1(r, err, window=(0.05, 0.35)):
    """Spheral's "grid p-norm" (p = 1) of a 1D error profile: sum_i w_i |err_i| / sum_i w_i.

    w_i is the length of the cell [(r_{i-1} + r_i)/2, (r_i + r_{i+1})/2] of the sorted positions
    (the first and last cells end at the particle) clipped to ``window``: Spheral's
    ``Pnorm.gridpnorm(1, rmin, rmax)`` (src/SimulationControl/Pnorm.py, the norm of the
    regression values of its tests/functional/Hydro/Noh/Noh-planar-1d.py). Unlike the particle
    mean (:func:`meshless.problems.measures.l1_errors`), it weights the post-shock gas (4x denser)
    by length, not by particle count.
    """
    r = np.asarray(r, dtype=float).ravel()
    e = np.abs(np.asarray(err, dtype=float).ravel())
    if r.size < 2 or not (np.all(np.isfinite(r)) and np.all(np.isfinite(e))):
        raise ValueError("grid_l1 needs at least two finite positions and errors")
    o = np.argsort(r, kind="stable")
    rs, es = r[o], e[o]
    mid = 0.5 * (rs[1:] + rs[:-1])
    lo = np.clip(np.concatenate([rs[:1], mid]), *window)
    hi = np.clip(np.concatenate([mid, rs[-1:]]), *window)
    w = hi - lo
    if not w.sum() > 0:
        raise ValueError(f"no particle cell overlaps the window {window}")
    return float(np.sum(w * es) / w.sum())


def post_shock_metric(problem, state, t):
    """``{"post_shock_rho": mean rho over post_window x r_shock, "center_rho": mean rho of the
    particles inside the inner window edge (the wall-heating dip)}``, and in 1D
    ``l1_rho_grid``, ``l1_v_grid``, ``l1_p_grid`` (p = (gamma - 1) rho u): Spheral's
    grid-weighted L1 in the window (:func:`grid_l1`)."""
    s = state_arrays(state)
    for k in ("x", "rho"):
        if k not in s:
            raise ValueError(f"the Noh metric needs state.{k}")
    pr = problem.params
    r = np.sqrt((problem.box.wrap(s["x"]) ** 2).sum(axis=1))
    rs = 0.5 * (pr["gamma"] - 1.0) * pr["v0"] * float(t)
    a, b = pr["post_window"]
    sel = (r >= a * rs) & (r <= b * rs)
    if not sel.any():
        raise ValueError(f"no particle between {a} and {b} of the shock radius {rs:.3g} at t={t}: "
                         "run longer or use more particles")
    inner = r < pr["window"][0]
    out = {"post_shock_rho": float(np.mean(s["rho"][sel])),
           "center_rho": float(np.mean(s["rho"][inner])) if inner.any() else float("nan")}
    if pr["dim"] == 1:
        # Spheral's norm in its window, over the half x > 0 (its wall is our mirror plane x = 0)
        x = problem.box.wrap(s["x"]).ravel()
        half = x > 0
        ref = problem.reference(s["x"], t)
        got = {"rho": s["rho"], "v": np.asarray(s["v"]).ravel(),
               "p": (pr["gamma"] - 1.0) * s["rho"] * np.asarray(s["u"]).ravel()
               if "u" in s else None}
        for q, a in got.items():
            if a is not None:
                out[f"l1_{q}_grid"] = grid_l1(x[half], a[half] - np.asarray(ref[q]).ravel()[half],
                                              tuple(pr["window"]))
    return out


def build(dim=1, n=None, gamma=5.0 / 3.0, v0=1.0, rho0=1.0, p0=1e-6, L=1.25, w=0.25,
          t_end=0.6, window=(0.05, 0.35), post_window=(0.25, 0.75)):
    """Noh (1987) planar (dim=1), cylindrical (2) or spherical (3) implosion.

    Parameters
    ----------
    dim : int
        1 (planar), 2 (cylindrical), 3 (spherical).
    n : int, optional
        Particles per unit length (lattice spacing 1/n); default 100 (1D), 30 (2D), 12 (3D).
        The box holds (2 L n)^dim particles.
    gamma : float
        5/3.
    v0, rho0, p0 : float
        Inflow speed, density and the (small) initial pressure.
    L : float
        Half-width of the periodic box [-L, L)^dim (1.25).
    w : float
        Width of the velocity taper at the box edge (0.25); see the module docstring.
    t_end : float
        0.6 (the shock at r = 0.2).
    window : (float, float)
        Radii whose particles enter the L1 metrics (Spheral's 0.05 <= r <= 0.35).
    post_window : (float, float)
        Fractions of the shock radius over which ``post_shock_rho`` averages the density.

    Returns
    -------
    meshless.problems.Problem
        ``metrics`` holds ``noh`` (-> post_shock_rho, center_rho).
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"dim={dim!r} must be 1 (planar), 2 (cylindrical) or 3 (spherical)")
    n = N_DEFAULT[dim] if n is None else int(n)
    if n < 8:
        raise ValueError(f"n={n} is too small; use n >= 8 particles per unit length (e.g. 100)")
    if not (gamma > 1 and v0 > 0 and rho0 > 0 and p0 > 0):
        raise ValueError(f"need gamma > 1, v0 > 0, rho0 > 0, p0 > 0; got {gamma}, {v0}, {rho0}, {p0}")
    if not (0 < w < L):
        raise ValueError(f"need 0 < w < L; got w={w}, L={L}")
    t_valid = (L - w) / (v0 * (1.0 + 0.5 * (gamma - 1.0)))
    if not 0 < t_end < t_valid:
        raise ValueError(f"t_end={t_end} must be in (0, {t_valid:.3g}): after that the shock meets "
                         "the tapered inflow and the reference is no longer exact; enlarge L")
    a, b = (float(q) for q in window)
    if not 0 <= a < b:
        raise ValueError(f"window={window!r} must be (r_min, r_max) with 0 <= r_min < r_max")
    n_side = 2 * int(round(L * n))             # even: the lattice is symmetric, no particle at 0
    L = n_side / (2.0 * n)
    box = Box([-L] * dim, [L] * dim, periodic=True)
    x = lattice((n_side,) * dim, box)
    r = np.sqrt((x * x).sum(axis=1))
    f, _ = _ramp(r, L, w)
    v = -v0 * f[:, None] * x / r[:, None]
    m = np.full(x.shape[0], rho0 / float(n) ** dim)
    u = np.full(x.shape[0], p0 / ((gamma - 1.0) * rho0))
    ex = dict(gamma=gamma, v0=v0, rho0=rho0, p0=p0, L=L, w=w)

    def reference(xx, t):
        xx = box.wrap(np.asarray(xx, dtype=float).reshape(-1, dim))
        rr = np.sqrt((xx * xx).sum(axis=1))
        rho, vr, p = exact(rr, t, dim, **ex)
        with np.errstate(divide="ignore", invalid="ignore"):
            rhat = np.where(rr[:, None] > 0, xx / np.where(rr > 0, rr, 1.0)[:, None], 0.0)
        return {"rho": rho, "v": vr[:, None] * rhat, "p": p}

    def window_mask(xx):
        xx = box.wrap(np.asarray(xx, dtype=float).reshape(-1, dim))
        rr = np.sqrt((xx * xx).sum(axis=1))
        return (rr >= a) & (rr <= b)

    geometry = {1: "planar", 2: "cylindrical", 3: "spherical"}[dim]
    params = dict(n=n, dim=dim, gamma=float(gamma), v0=float(v0), rho0=float(rho0),
                  p0=float(p0), L=float(L), w=float(w), window=[a, b],
                  post_window=[float(q) for q in post_window], geometry=geometry,
                  rho_post=float(rho0 * ((gamma + 1.0) / (gamma - 1.0)) ** dim),
                  n_particles=int(x.shape[0]), t_valid=float(t_valid))
    return Problem(name="noh", dim=dim, box=box, x=x, v=v, m=m, u=u, gamma=float(gamma),
                   t_end=float(t_end), reference=reference, params=params,
                   rho=np.full(x.shape[0], float(rho0)), window=window_mask,
                   metrics={"noh": post_shock_metric},
                   description=f"Noh (1987) {geometry} implosion, gamma {gamma:.4g}, v0 = {v0:g}, "
                               f"mirrored periodic box [-{L:g}, {L:g})^{dim} with a tapered inflow")
