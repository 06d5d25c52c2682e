r"""A travelling linear sound wave in a periodic box (the convergence test of Hopkins 2015, sect. 4).

Background rho0 = 1, sound speed c0 = 1, gamma = 5/3 (so p0 = rho0 c0^2 / gamma = 3/5 and
u0 = c0^2 / (gamma (gamma - 1)) = 9/10), one wavelength in the periodic box [0, 1)^dim, and a
right-moving adiabatic wave of relative amplitude A (default 1e-6) with wave vector k
(|k| = 2 pi along x, or 2 pi (1, 1) along the diagonal):

    rho = rho0 (1 + A sin(k.x - w t)),   v = c0 A sin(k.x - w t) k^,
    p = p0 + c0^2 rho0 A sin(k.x - w t),  w = c0 |k|,

the exact solution of the linearised Euler equations (errors of the full equations are O(A^2)
relative, 1e-12 here; measured errors are O(A (k h)^2) and larger). The metric is relative to the
amplitude: ``l1_v_rel = mean_i |v_i - v(x_i, t)| / (c0 A)`` (and ``l1_rho_rel`` likewise), so
numbers do not depend on A.

Particles (choice, docs/problems.md): equal masses on a square lattice (``kind="hex"`` in 2D
for a hexagonal one) displaced along k^ so that the density follows exactly: a lattice point X
moves to the x with k^.X = k^.x - (A/|k|) cos(k.x) (mass between planes of constant phase is
conserved: d(k^.X)/d(k^.x) = 1 + A sin(k.x) = rho/rho0), solved by Newton to round-off; the
displacement is periodic. u follows the isentrope, u = u0 (rho/rho0)^(gamma - 1).
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.particles import lattice
from meshless.problems import Problem, state_arrays
from meshless.problems.measures import l1_errors

N_DEFAULT = {1: 64, 2: 32, 3: 16}
DIRECTIONS = ("x", "diagonal")


def _wave_vector(direction, dim):
    if direction not in DIRECTIONS:
        raise ValueError(f"direction={direction!r}: choose 'x' (along the x axis) or 'diagonal'")
    if direction != "x" and dim == 1:
        raise ValueError(f"direction={direction!r} needs dim >= 2; a 1D wave runs along x "
                         "(direction='x')")
    k = np.zeros(dim)
    if direction == "x":
        k[0] = 2.0 * np.pi
    else:
        k[:2] = 2.0 * np.pi
    return k


def wave_metric(problem, state, t):
    """``{"l1_v_rel", "l1_rho_rel"}``: L1 errors of the perturbation over its amplitude.

    l1_v_rel = mean_i |v_i - v_exact(x_i, t)| / (c0 A) (Euclidean norm of the difference),
    l1_rho_rel = mean_i |rho_i - rho_exact(x_i, t)| / (rho0 A).
    """
    s = state_arrays(state)
    for k in ("x", "v", "rho"):
        if k not in s:
            raise ValueError(f"the sound-wave metric needs state.{k}")
    pr = problem.params
    ref = problem.reference(s["x"], t)
    e = l1_errors(s, ref, None, ("rho", "v"))
    return {"l1_v_rel": e["v"] / (pr["c0"] * pr["amplitude"]),
            "l1_rho_rel": e["rho"] / (pr["rho0"] * pr["amplitude"])}


def build(dim=1, n=None, amplitude=1e-6, gamma=5.0 / 3.0, rho0=1.0, c0=1.0, t_end=1.0,
          direction="x", kind="square"):
    """Travelling linear sound wave, one wavelength in the periodic unit box (module docstring).

    Parameters
    ----------
    dim : int
        1, 2 or 3.
    n : int, optional
        Particles per unit length (per side in 2D/3D); default 64 (1D), 32 (2D), 16 (3D).
    amplitude : float
        Relative density amplitude A, 0 < A <= 1e-2 (1e-6 by default: linear to 1e-12).
    gamma, rho0, c0 : float
        Ratio of specific heats (5/3), background density (1) and sound speed (1).
    t_end : float
        Default end time (1: one period along x).
    direction : {"x", "diagonal"}
        Wave vector 2 pi x^ (default) or 2 pi (x^ + y^) (2D/3D; one wavelength per box side,
        wavelength 1/sqrt(2), not aligned with the lattice).
    kind : {"square", "hex"}
        Unperturbed lattice (2D/3D: ``meshless.particles.lattice`` kinds).

    Returns
    -------
    meshless.problems.Problem
        ``metrics`` holds ``wave`` (-> l1_v_rel, l1_rho_rel); ``params`` the amplitude, k, p0, u0.
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    n = N_DEFAULT[dim] if n is None else int(n)
    if n < 8:
        raise ValueError(f"n={n} is too small to resolve one wavelength; use n >= 8 (e.g. 64)")
    amplitude = float(amplitude)
    if not (0.0 < amplitude <= 1e-2):
        raise ValueError(f"amplitude={amplitude!r} must be in (0, 1e-2] (a linear wave; 1e-6 "
                         "is the standard)")
    gamma, rho0, c0 = float(gamma), float(rho0), float(c0)
    if not (gamma > 1 and rho0 > 0 and c0 > 0 and t_end > 0):
        raise ValueError(f"need gamma > 1, rho0 > 0, c0 > 0, t_end > 0; got {gamma}, {rho0}, "
                         f"{c0}, {t_end}")
    kvec = _wave_vector(direction, dim)
    kabs = float(np.linalg.norm(kvec))
    khat = kvec / kabs
    omega = c0 * kabs
    p0 = rho0 * c0 * c0 / gamma
    u0 = p0 / ((gamma - 1.0) * rho0)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    X = lattice(n if dim == 1 else (n,) * dim, box, kind=kind)
    # displace along k^: solve s - (A/|k|) cos(|k| s + phase0) = S for s = k^.x (Newton)
    S = X @ khat
    s = S.copy()
    for _ in range(50):
        f = s - (amplitude / kabs) * np.cos(kabs * s) - S
        ds = f / (1.0 + amplitude * np.sin(kabs * s))
        s -= ds
        if np.max(np.abs(ds)) < 1e-15:
            break
    x = box.wrap(X + (s - S)[:, None] * khat[None, :])
    N = x.shape[0]
    m = np.full(N, rho0 * box.volume / N)
    phase = x @ kvec
    rho = rho0 * (1.0 + amplitude * np.sin(phase))
    u = u0 * (rho / rho0) ** (gamma - 1.0)
    v = (c0 * amplitude * np.sin(phase))[:, None] * khat[None, :]

    def reference(xx, t):
        xx = np.asarray(xx, dtype=float).reshape(-1, dim)
        ph = np.sin(xx @ kvec - omega * float(t))
        return {"rho": rho0 * (1.0 + amplitude * ph),
                "v": (c0 * amplitude * ph)[:, None] * khat[None, :],
                "p": p0 + c0 * c0 * rho0 * amplitude * ph}

    params = dict(n=n, dim=dim, amplitude=amplitude, gamma=gamma, rho0=rho0, c0=c0, p0=p0,
                  u0=u0, k=kvec.tolist(), wavelength=2.0 * np.pi / kabs, direction=direction,
                  kind=kind, n_particles=int(N), mass=float(m[0]))
    return Problem(name="soundwave", dim=dim, box=box, x=x, v=v, m=m, u=u, gamma=gamma,
                   t_end=float(t_end), reference=reference, params=params, rho=rho,
                   metrics={"wave": wave_metric},
                   description=f"linear sound wave, amplitude {amplitude:g}, rho0 = {rho0:g}, "
                               f"c0 = {c0:g}, k = {np.round(kvec, 4).tolist()} "
                               "(Hopkins 2015 sect. 4)")
