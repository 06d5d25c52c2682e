"""The square test (Saitoh & Makino 2013 sect. 4.2, Fig. 6-7): a dense square in pressure balance.

Periodic box [-1/2, 1/2)^2, rho = 4 for |x|, |y| < 1/4 and 1 outside, uniform p = 2.5,
gamma = 5/3, uniform velocity (0 or a bulk flow), equal-mass particles on square lattices with
spacings 1/n outside and 1/(2n) inside. The exact solution is the initial square advected with the
flow; standard SPH rounds it off (the surface-tension-like force at the contact), DISPH keeps it.
Hopkins (2015) sect. 4.1.4 uses the moving variant (v = (142.3, -31.4)) to test Galilean
invariance.
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.particles import two_density
from meshless.problems import Problem, state_arrays
from meshless.problems.contact import _velocity, advected
from meshless.problems.measures import pressure_blip, shape_error

N_DEFAULT = 32
#: Hopkins (2015) bulk velocity of the moving square
HOPKINS_VELOCITY = (142.3, -31.4)


def shape_metric(problem, state, t):
    """``{"shape_error": ..., "blip": ...}``: area-weighted L1 of rho against the advected square
    (:func:`meshless.problems.measures.shape_error`) and max |p - p0|/p0."""
    s = state_arrays(state)
    for k in ("x", "rho", "m", "p"):
        if k not in s:
            raise ValueError(f"the square metric needs state.{k}")
    ref = problem.reference(s["x"], t)
    vol = s["m"] / s["rho"]
    return {"shape_error": shape_error(s["rho"], ref["rho"], vol),
            "blip": pressure_blip(s["p"], problem.params["p0"])[0]}


def build(dim=2, n=None, contrast=4.0, p0=2.5, velocity=(0.0, 0.0), gamma=5.0 / 3.0, t_end=8.0,
          side=0.5):
    """Saitoh & Makino (2013) square test (sect. 4.2).

    Parameters
    ----------
    dim : int
        2 (the test is two-dimensional; any other dim is a ValueError).
    n : int, optional
        Outer (rho = 1) particles per side of the box, a multiple of 4 so the square's edges fall
        midway between lattice rows; default 32. The square holds n x n particles (spacing
        1/(2n)), so Saitoh & Makino's 64 per side inside is n = 64.
    contrast : float
        Square density over the outer density (4).
    p0 : float
        Uniform pressure (2.5).
    velocity : (vx, vy) or "hopkins"
        Bulk velocity; ``"hopkins"`` gives Hopkins' (142.3, -31.4).
    gamma : float
        5/3.
    t_end : float
        8 (Saitoh & Makino's final time).
    side : float
        Side of the square (0.5).

    Returns
    -------
    meshless.problems.Problem
        ``metrics`` holds ``square`` (-> shape_error, blip).
    """
    if dim != 2:
        raise ValueError(f"the square test is 2D; got dim={dim!r}")
    n = N_DEFAULT if n is None else int(n)
    if n < 4 or n % 4:
        raise ValueError(f"n={n} must be a positive multiple of 4 (outer particles per side) so "
                         "the square's edges fall between lattice rows; e.g. 32")
    if isinstance(velocity, str):
        if velocity != "hopkins":
            raise ValueError(f"velocity={velocity!r}: give (vx, vy) or 'hopkins'")
        velocity = HOPKINS_VELOCITY
    v0 = _velocity(velocity, 2)
    if not (p0 > 0 and gamma > 1 and contrast > 0 and 0 < side < 1):
        raise ValueError(f"need p0 > 0, gamma > 1, contrast > 0, 0 < side < 1; got "
                         f"{p0}, {gamma}, {contrast}, {side}")
    box = Box([-0.5, -0.5], [0.5, 0.5], periodic=True)
    half = 0.5 * float(side)

    def inside(xx):
        return (np.abs(xx[:, 0]) < half) & (np.abs(xx[:, 1]) < half)

    x, m, info = two_density(n, box, float(contrast), 1.0, inside, kind="square")
    ins = info["inside"]
    rho_in, rho_out = float(info["rho_in"]), float(info["rho_out"])
    rho0 = np.where(ins, rho_in, rho_out)
    u = p0 / ((gamma - 1.0) * rho0)
    v = np.tile(v0, (x.shape[0], 1))

    def reference(xx, t):
        xx = np.asarray(xx, dtype=float).reshape(-1, 2)
        r = np.where(advected(xx, t, box, v0, inside), rho_in, rho_out)
        return {"rho": r, "v": np.tile(v0, (xx.shape[0], 1)), "p": np.full(xx.shape[0], float(p0))}

    params = dict(n=n, dim=2, contrast=float(contrast), p0=float(p0), velocity=v0.tolist(),
                  gamma=float(gamma), side=float(side), rho_in=rho_in, rho_out=rho_out,
                  n_particles=int(x.shape[0]), n_inside=int(ins.sum()), mass=float(m[0]))
    return Problem(name="square", dim=2, box=box, x=x, v=v, m=m, u=u, gamma=float(gamma),
                   t_end=float(t_end), reference=reference, params=params, rho=rho0,
                   metrics={"square": shape_metric},
                   description=f"square test: rho {contrast:g} | 1, p = {p0:g}, gamma "
                               f"{gamma:.4g}, v = {v0.tolist()} (Saitoh & Makino 2013 sect. 4.2)")
