"""Shear-flow noise: a cold Keplerian disc (Hopkins 2015, MNRAS 450, 53, the "Keplerian disk").

A pressure-free gas disc on circular orbits about a point mass must stay as it is forever; every
departure is numerical. The pressure is negligible (Mach ~ 1000), so the flow is pure
differential rotation: a lattice is sheared apart within an orbit, and what an SPH scheme does
with the disordered particles (the E0 error of Read, Hayfield & Agertz 2010; Imaeda & Inutsuka
2002's "shear-flow noise") is the whole story. Artificial viscosity in the shear moves angular
momentum and spreads or breaks the disc.

**Set-up** (2D; ``../shared/REFERENCES.md``): GM = 1 at the origin of a periodic box
[-4, 4)^2, surface density Sigma = 1 for 0.5 <= r <= 2 and no particles elsewhere (Hopkins'
particle runs drop the low-density floor and the smooth edges of his grid set-up: the profile
0.01 + (r/0.5)^3 inside and 0.01 + (1 + (r - 2)/0.1)^-3 outside is not built), uniform
p = 1e-6 (u = 1.5e-6 at gamma = 5/3), v = sqrt(GM/r) e_phi, and the Keplerian acceleration
-GM x / r^3 applied for 0.35 < r < 2.1 only (zero elsewhere: no singularity for particles thrown
inwards). Equal-mass particles on a square lattice of spacing 4/n over -2 < x, y < 2, cut to the
annulus (``n`` = "effective resolution", about 0.736 n^2 particles).

**Why this and not the Keplerian ring of Cullen & Dehnen (2010)**: the disc starts from a plain
lattice (no special ring placement, so the noise is the scheme's, not the initial condition's),
has uniform density (the only structure is the shear), has a break-up criterion of its own
(velocity and density errors at r = 1), and is the set-up MFM was shown on (Hopkins 2015), so the
SPH family and MFM meet on their published ground.

Metrics (:func:`disc_metrics`), over the particles with 0.5 <= r <= 2 at the time:

* ``dispersion`` = sqrt(mean_i |v_i - v_K(x_i)|^2 / v_K(r_i)^2): the velocity dispersion about the
  analytic flow (relative);
* ``l1_v_ring`` = mean |v_i - v_K(x_i)| / v_K(r_i) and ``l1_sigma_ring`` = mean |Sigma_i - 1| over
  the ring 0.9 < r < 1.1 (needs state.rho);
* ``e0_mean``, ``e0_rms``: |E0_i| (:func:`meshless.estimators.e0_error`, H for 32 neighbours of the
  cubic spline from the positions, V = 1/number density) over 0.75 < r < 1.75: the noise of the
  particle arrangement itself, the same definition for every scheme;
* ``broken`` = 1.0 once ``l1_v_ring`` > 0.01 or ``l1_sigma_ring`` > 0.25 (the thresholds a public
  implementation of this test reports from Hopkins 2015; see ``docs/problems-2d.md``), else 0.0;
  :func:`break_up_time` turns a time series into the break-up time;
* ``fraction_out`` = fraction of the particles outside 0.5 <= r <= 2 (spread or thrown out).
"""
from __future__ import annotations

import numpy as np

from meshless import estimators, neighbors
from meshless.geometry import Box
from meshless.problems import Problem, state_arrays

N_DEFAULT = 64
R_IN, R_OUT = 0.5, 2.0
#: radii between which the point-mass force acts
FORCE_RANGE = (0.35, 2.1)
#: break-up thresholds on l1_v_ring and l1_sigma_ring
V_BREAK, SIGMA_BREAK = 0.01, 0.25
#: window of the E0 noise measure
E0_WINDOW = (0.75, 1.75)


def kepler_velocity(x, GM=1.0):
    """v_K = sqrt(GM / r) e_phi at positions (N, 2) about the origin."""
    x = np.asarray(x, dtype=float)
    r = np.hypot(x[:, 0], x[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        vk = np.sqrt(GM / r)
        v = np.column_stack([-x[:, 1], x[:, 0]]) * (vk / r)[:, None]
    v[r == 0] = 0.0
    return v


def kepler_accel(GM=1.0, force_range=FORCE_RANGE):
    """accel(x, t) = -GM x / r^3 for r_min < r < r_max, 0 elsewhere (a compiled hook)."""
    from meshless.hydro.external import PointMass
    r_min, r_max = force_range
    return PointMass(GM=float(GM), r_min=float(r_min), r_max=float(r_max))


def e0_noise(x, box, window=E0_WINDOW, n_ngb=32.0, kernel="cubic"):
    """Mean and rms of |E0_i| over window[0] < r < window[1] (module docstring)."""
    H = neighbors.adaptive_H(x, n_ngb, box=box, kernel=kernel)
    pl = neighbors.pairs(x, H, box=box)
    V = estimators.volumes(pl, H, kernel)
    E0 = np.linalg.norm(estimators.e0_error(pl, V, H, kernel), axis=1)
    r = np.hypot(x[:, 0], x[:, 1])
    sel = (r > window[0]) & (r < window[1])
    if not sel.any():
        raise ValueError(f"no particle in the E0 window {window}")
    return float(E0[sel].mean()), float(np.sqrt(np.mean(E0[sel] ** 2)))


def disc_metrics(problem, state, t):
    """Keplerian-disc metrics (module docstring)."""
    s = state_arrays(state)
    for k in ("x", "v"):
        if k not in s:
            raise ValueError(f"the disc metrics need state.{k}")
    x, v = s["x"], s["v"]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise ValueError("the disc metrics got NaN or inf; the run blew up")
    GM = problem.params["GM"]
    r = np.hypot(x[:, 0], x[:, 1])
    vk = kepler_velocity(x, GM)
    rel = np.sqrt(np.sum((v - vk) ** 2, axis=1)) / np.sqrt(GM / np.maximum(r, 1e-300))
    disc = (r >= R_IN) & (r <= R_OUT)
    ring = (r > 0.9) & (r < 1.1)
    out = {"dispersion": float(np.sqrt(np.mean(rel[disc] ** 2))) if disc.any() else np.inf,
           "fraction_out": float(1.0 - disc.mean()),
           "l1_v_ring": float(rel[ring].mean()) if ring.any() else np.inf}
    if "rho" in s:
        out["l1_sigma_ring"] = float(np.abs(s["rho"][ring] - problem.params["sigma"]).mean()) \
            if ring.any() else np.inf
    out["e0_mean"], out["e0_rms"] = e0_noise(x, problem.box)
    out["broken"] = float(out["l1_v_ring"] > V_BREAK or out.get("l1_sigma_ring", 0.0) > SIGMA_BREAK)
    return out


def break_up_time(t, l1_v_ring, l1_sigma_ring=None, v_break=V_BREAK, sigma_break=SIGMA_BREAK):
    """First time at which ``l1_v_ring > v_break`` (or ``l1_sigma_ring > sigma_break``), linearly
    interpolated between the samples; ``inf`` when the disc never breaks in the series."""
    t = np.asarray(t, dtype=float)
    best = np.inf
    for series, thr in ((l1_v_ring, v_break), (l1_sigma_ring, sigma_break)):
        if series is None:
            continue
        a = np.asarray(series, dtype=float)
        k = np.flatnonzero(a > thr)
        if k.size == 0:
            continue
        k = int(k[0])
        if k == 0:
            tb = t[0]
        else:
            f = (thr - a[k - 1]) / (a[k] - a[k - 1])
            tb = t[k - 1] + f * (t[k] - t[k - 1])
        best = min(best, float(tb))
    return best


def build(dim=2, n=None, GM=1.0, sigma=1.0, pressure=1e-6, gamma=5.0 / 3.0, orbits=10.0,
          box_size=8.0, force_range=FORCE_RANGE, t_end=None):
    """Cold Keplerian disc (module docstring).

    Parameters
    ----------
    dim : int
        2 only.
    n : int, optional
        Lattice cells across -2 < x < 2 (spacing 4/n; default 64 -> 3016 particles).
    GM, sigma, pressure, gamma : float
        Central mass (1), surface density (1), uniform pressure (1e-6), gamma (5/3).
    orbits : float
        Default run length in orbits at r = 1 (period 2 pi / sqrt(GM)); ``t_end`` overrides it.
    box_size : float
        Side of the periodic box centred on the point mass (8).
    force_range : (float, float)
        Radii between which the point-mass force acts (0.35, 2.1).

    Returns
    -------
    meshless.problems.Problem
        ``accel`` = the point mass; ``reference`` = the initial (steady) state by position;
        ``metrics`` holds ``disc``; ``params["orbit"]`` is the period at r = 1.
    """
    if dim == 1:
        dim = 2
    if dim != 2:
        raise ValueError(f"dim={dim!r}: the Keplerian disc is 2D")
    n = N_DEFAULT if n is None else int(n)
    if n < 16:
        raise ValueError(f"n={n} must be >= 16 (lattice cells across the disc diameter 4)")
    if not (GM > 0 and sigma > 0 and pressure > 0 and gamma > 1 and box_size > 2 * FORCE_RANGE[1]):
        raise ValueError("need GM > 0, sigma > 0, pressure > 0, gamma > 1 and a box larger than "
                         "the disc (box_size > 4.2)")
    dx = 4.0 / n
    c = -2.0 + (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(c, c, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel()])
    r = np.hypot(x[:, 0], x[:, 1])
    x = x[(r >= R_IN) & (r <= R_OUT)]
    N = len(x)
    v = kepler_velocity(x, GM)
    m = np.full(N, sigma * dx * dx)
    u = np.full(N, pressure / ((gamma - 1.0) * sigma))
    half = 0.5 * box_size
    box = Box([-half, -half], [half, half], periodic=True)
    orbit = 2.0 * np.pi / np.sqrt(GM)

    def reference(xx, t):
        xx = np.asarray(xx, dtype=float).reshape(-1, 2)
        rr = np.hypot(xx[:, 0], xx[:, 1])
        ins = (rr >= R_IN) & (rr <= R_OUT)
        return {"rho": np.where(ins, sigma, 0.0), "v": kepler_velocity(xx, GM),
                "p": np.where(ins, pressure, 0.0)}

    params = dict(n=n, dim=2, GM=float(GM), sigma=float(sigma), pressure=float(pressure),
                  gamma=float(gamma), dx=dx, orbit=orbit, box_size=float(box_size),
                  force_range=list(force_range), n_particles=N, mass=float(m[0]),
                  mach_r1=float(np.sqrt(GM) / np.sqrt(gamma * pressure / sigma)))
    return Problem(name="shear", dim=2, box=box, x=x, v=v, m=m, u=u, gamma=float(gamma),
                   t_end=float(orbits * orbit if t_end is None else t_end),
                   accel=kepler_accel(GM, force_range), reference=reference, params=params,
                   rho=np.full(N, sigma),
                   metrics={"disc": disc_metrics},
                   description=f"cold Keplerian disc (Hopkins 2015), {N} particles, Mach "
                               f"{params['mach_r1']:.0f} at r = 1")
