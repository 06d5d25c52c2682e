"""The Gresho-Chan vortex: a steady, rotating flow in exact pressure balance.

Gresho & Chan (1990, Int. J. Numer. Meth. Fluids 11, 621); the compressible set-up of Liska &
Wendroff (2003, SIAM J. Sci. Comput. 25, 995) as run by SWIFT (gamma = 5/3, t = 1) and GIZMO
(Hopkins 2015, gamma = 1.4, t = 3): rho = 1 in the periodic unit box, the vortex centred at
(1/2, 1/2), r the distance from it,

===============  ==================  =========================================
r < 0.2          v_phi = 5 r         p = 5 + 12.5 r^2
0.2 <= r < 0.4   v_phi = 2 - 5 r     p = 9 + 12.5 r^2 - 20 r + 4 ln(5 r)
r >= 0.4         v_phi = 0           p = 3 + 4 ln 2
===============  ==================  =========================================

so that dp/dr = rho v_phi^2 / r everywhere (radial balance of the pressure gradient and the
centripetal acceleration; p is continuous, dp/dr has kinks at r = 0.2 and 0.4). The flow is an
exact steady solution: the reference at any t is the initial state.

**Particles**: equal masses on a square (default) or hexagonal lattice of ``n`` per side.
**Metric** (:func:`vphi_l1`): L1(v_phi) = (1/K) sum_k |<v_phi>_k - <v_phi,exact>_k| over K
radial bins of width 0.02 in [0, 0.5) (``binned``), where <.>_k is the mean over the particles in
bin k (both at the same particles, so the lattice's sampling of r does not bias it), and the
per-particle mean |v_phi,i - v_phi,exact(r_i)| over r < 0.5 (``particles``). 3D: the vortex
extruded into a periodic slab (a vortex tube) of ``layers`` layers.
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.particles import lattice
from meshless.problems import Problem, state_arrays

N_DEFAULT = 32
CENTER = (0.5, 0.5)
#: radial bins of the L1(v_phi) metric
BIN_WIDTH, R_MAX = 0.02, 0.5


def vphi_exact(r):
    """v_phi(r) of the Gresho vortex (module docstring)."""
    r = np.asarray(r, dtype=float)
    return np.where(r < 0.2, 5.0 * r, np.where(r < 0.4, 2.0 - 5.0 * r, 0.0))


def pressure_exact(r, p_offset=0.0):
    """p(r) of the Gresho vortex (module docstring), plus a constant ``p_offset``."""
    r = np.asarray(r, dtype=float)
    rs = np.maximum(r, 1e-300)
    mid = 9.0 + 12.5 * r * r - 20.0 * r + 4.0 * np.log(np.maximum(5.0 * rs, 1e-300))
    return p_offset + np.where(r < 0.2, 5.0 + 12.5 * r * r,
                               np.where(r < 0.4, mid, 3.0 + 4.0 * np.log(2.0)))


def polar(x, box, center=CENTER):
    """(r, e_phi) of positions about the vortex axis (minimum image in the periodic box)."""
    x = np.asarray(x, dtype=float)
    d = box.minimum_image(x[:, :2] - np.asarray(center)[None, :]) if box.dim == 2 else \
        box.minimum_image(np.column_stack([x[:, :2] - np.asarray(center)[None, :],
                                           np.zeros(len(x))]))[:, :2]
    r = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.column_stack([-d[:, 1], d[:, 0]]) / r[:, None]
    e[r == 0] = 0.0
    return r, e


def vphi_l1(x, v, box, bin_width=BIN_WIDTH, r_max=R_MAX):
    """L1(v_phi) in radial bins and per particle (module docstring).

    Returns
    -------
    dict
        ``l1_vphi`` (binned), ``l1_vphi_particles``, ``bins`` (edges), ``vphi_binned``,
        ``vphi_exact_binned`` (per bin; NaN for an empty bin).
    """
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)) or not np.all(np.isfinite(x)):
        raise ValueError("the Gresho metric got NaN or inf positions/velocities; the run blew up")
    r, e = polar(x, box)
    vphi = np.einsum("ij,ij->i", v[:, :2], e)
    ex = vphi_exact(r)
    sel = r < r_max
    edges = np.arange(0.0, r_max + 0.5 * bin_width, bin_width)
    k = np.digitize(r[sel], edges) - 1
    K = len(edges) - 1
    cnt = np.bincount(k, minlength=K)[:K]
    sv = np.bincount(k, weights=vphi[sel], minlength=K)[:K]
    se = np.bincount(k, weights=ex[sel], minlength=K)[:K]
    ok = cnt > 0
    mv = np.full(K, np.nan)
    me = np.full(K, np.nan)
    mv[ok], me[ok] = sv[ok] / cnt[ok], se[ok] / cnt[ok]
    return {"l1_vphi": float(np.mean(np.abs(mv[ok] - me[ok]))),
            "l1_vphi_particles": float(np.mean(np.abs(vphi[sel] - ex[sel]))),
            "bins": edges, "vphi_binned": mv, "vphi_exact_binned": me}


def vphi_metric(problem, state, t):
    """``{"l1_vphi", "l1_vphi_particles"}`` of a state (:func:`vphi_l1`)."""
    s = state_arrays(state)
    if "x" not in s or "v" not in s:
        raise ValueError("the Gresho metric needs state.x and state.v")
    out = vphi_l1(s["x"], s["v"], problem.box)
    return {k: out[k] for k in ("l1_vphi", "l1_vphi_particles")}


def build(dim=2, n=None, gamma=5.0 / 3.0, t_end=1.0, lattice_kind="square", layers=8,
          p_offset=0.0):
    """Gresho-Chan vortex (module docstring).

    Parameters
    ----------
    dim : int
        2, or 3 (a periodic slab of ``layers`` layers: a vortex tube).
    n : int, optional
        Particles per side (default 32; the issue's convergence study uses 32, 64, 128).
    gamma : float
        5/3 (SWIFT) or 1.4 (GIZMO).
    t_end : float
        1.0.
    lattice_kind : {"square", "hex"}
    layers : int
        z-layers in 3D (spacing 1/n).
    p_offset : float
        A constant added to p (0: the standard Mach ~ 0.3 at the velocity peak).

    Returns
    -------
    meshless.problems.Problem
        ``reference`` = the steady initial profile; ``metrics`` holds ``vphi`` (-> ``l1_vphi``,
        ``l1_vphi_particles``).
    """
    if dim not in (2, 3):
        raise ValueError(f"dim={dim!r}: the Gresho vortex is 2D (or a 3D tube, dim=3)")
    n = N_DEFAULT if n is None else int(n)
    if n < 8:
        raise ValueError(f"n={n} must be >= 8 particles per side (e.g. 32, 64, 128)")
    if not (gamma > 1 and t_end > 0 and p_offset >= 0):
        raise ValueError(f"need gamma > 1, t_end > 0, p_offset >= 0; got {gamma}, {t_end}, "
                         f"{p_offset}")
    box2 = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    x = lattice(n, box2, kind=lattice_kind)
    if dim == 3:
        z = (np.arange(layers) + 0.5) / n
        x = np.concatenate([np.column_stack([x, np.full(len(x), zk)]) for zk in z])
        box = Box([0.0] * 3, [1.0, 1.0, layers / n], periodic=True)
    else:
        box = box2
    N = len(x)
    m = box.volume / N
    r, e = polar(x, box)
    vphi = vphi_exact(r)
    v = np.zeros((N, dim))
    v[:, :2] = vphi[:, None] * e
    p = pressure_exact(r, p_offset)
    rho = np.ones(N)
    u = p / ((gamma - 1.0) * rho)

    def reference(xx, t):
        xx = np.asarray(xx, dtype=float).reshape(-1, dim)
        rr, ee = polar(xx, box)
        vv = np.zeros((len(xx), dim))
        vv[:, :2] = vphi_exact(rr)[:, None] * ee
        return {"rho": np.ones(len(xx)), "v": vv, "p": pressure_exact(rr, p_offset)}

    params = dict(n=n, dim=dim, gamma=float(gamma), lattice=lattice_kind, p_offset=p_offset,
                  layers=layers if dim == 3 else None, n_particles=N, mass=float(m),
                  bin_width=BIN_WIDTH, r_max=R_MAX, center=list(CENTER))
    return Problem(name="gresho", dim=dim, box=box, x=x, v=v, m=np.full(N, m), u=u,
                   gamma=float(gamma), t_end=float(t_end), reference=reference, params=params,
                   rho=rho, metrics={"vphi": vphi_metric},
                   description=f"Gresho-Chan vortex, {n}^2 particles, gamma {gamma:.4g} "
                               "(Gresho & Chan 1990; Liska & Wendroff 2003)")
