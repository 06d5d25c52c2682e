"""Shock-tube geometry shared by ``sod`` and ``strong_shock``.

One copy of the tube is x in [-L_L, L_R] with the discontinuity at x = 0 (L_L, L_R = 0.5 up to
the rounding of the lattice counts: every particle has the same mass and each side's density is
exact, so the side lengths follow from the counts). Two boundary treatments:

``periodic`` (default)
    A periodic box [-L_L, 2 L_R + L_L) holding the tube and its mirror image: left state on
    [-L_L, 0) and [2 L_R, 2 L_R + L_L), right state on [0, 2 L_R). The second interface at
    x = 2 L_R launches the mirrored waves; the exact solution there is the mirror image about
    x = L_R (velocities reversed). No wall particles, so no wall heating; the box holds 2 n
    particles (layers) for resolution n.
``walls``
    A non-periodic box: the tube [-L_L, L_R] plus ``wall`` (default 0.1) of extra lattice layers
    at each end whose particles are ``fixed``.

The cross-section (2D/3D) is periodic with square cells on the dense side, and ``n_cross``
particles across on the sparse side (the dense side gets round(n_cross * s), s the spacing ratio).
"""
from __future__ import annotations

import math

import numpy as np

from meshless.geometry import Box
from meshless.particles import lattice
from meshless.problems import Problem
from meshless.reference import riemann

DEFAULT_N_CROSS = {2: 12, 3: 8}


def _check_state(name, s):
    try:
        rho, v, p = (float(q) for q in s)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (rho, v, p) tuple, got {s!r}") from None
    if not (rho > 0 and p > 0 and math.isfinite(v)):
        raise ValueError(f"{name} = {s!r} needs rho > 0, p > 0 and a finite v")
    return rho, v, p


def _is_int(s):
    return abs(s - round(s)) < 1e-9


def _layout(dim, n, L, R, n_cross):
    """Layer counts, spacings and cross counts of both sides (no arrays: also the particle count)."""
    q = L[0] / R[0]                      # density ratio
    s = q ** (1.0 / dim)                 # spacing ratio dx_R / dx_L on square-ish cells
    dense_left = q >= 1.0
    sd = s if dense_left else 1.0 / s    # >= 1
    # layers along x on each side
    n_sparse = max(1, int(round(n / (1.0 + sd))))
    n_dense = int(round(sd * n_sparse)) if _is_int(sd) else n - n_sparse
    n_dense = max(1, n_dense)
    dx_dense = 0.5 / n_dense
    rho_dense, rho_sparse = (L[0], R[0]) if dense_left else (R[0], L[0])
    if dim == 1:
        ny_dense = ny_sparse = 1
        width = 1.0
    else:
        ny_sparse = DEFAULT_N_CROSS[dim] if n_cross is None else int(n_cross)
        if ny_sparse < 1:
            raise ValueError(f"n_cross={n_cross!r} must be >= 1")
        ny_dense = max(1, int(round(ny_sparse * sd)))
        width = ny_dense * dx_dense
    m = rho_dense * dx_dense * (width / ny_dense) ** (dim - 1)
    dx_sparse = m / (rho_sparse * (width / ny_sparse) ** (dim - 1))
    n_sparse = max(1, int(round(0.5 / dx_sparse)))
    if dense_left:
        nL, nR, dxL, dxR, nyL, nyR = n_dense, n_sparse, dx_dense, dx_sparse, ny_dense, ny_sparse
    else:
        nL, nR, dxL, dxR, nyL, nyR = n_sparse, n_dense, dx_sparse, dx_dense, ny_sparse, ny_dense
    return nL, nR, dxL, dxR, nyL, nyR, dense_left, dx_dense, width, m


def count(dim, n, left, right, boundary="periodic", n_cross=None, wall=0.1):
    """The particle count :func:`build_tube` gives, from the layer arithmetic alone."""
    L, R = _check_state("left", left), _check_state("right", right)
    nL, nR, dxL, dxR, nyL, nyR, *_ = _layout(dim, int(n), L, R, n_cross)
    cross = 1 if dim == 1 else dim - 1
    if boundary == "periodic":
        return int(2 * nL * nyL ** cross + 2 * nR * nyR ** cross) if dim > 1 else int(2 * nL + 2 * nR)
    kL, kR = int(math.ceil(wall / dxL)), int(math.ceil(wall / dxR))
    if dim == 1:
        return int(nL + kL + nR + kR)
    return int((nL + kL) * nyL ** cross + (nR + kR) * nyR ** cross)


def build_tube(name, dim, n, left, right, gamma, t_end, boundary="periodic", n_cross=None,
               wall=0.1, window=0.4, smooth=0.0, description=""):
    """Equal-mass shock tube with a Riemann problem at x = 0 (see the module docstring).

    Parameters
    ----------
    name : str
        Problem name.
    dim : int
        1, 2 or 3.
    n : int
        Particles (1D) / particle layers along x (multi-D) in one copy of the tube.
    left, right : (rho, v, p)
        Initial states for x < 0 and x > 0.
    gamma : float
        Ratio of specific heats.
    t_end : float
        Default end time.
    boundary : {"periodic", "walls"}
        Mirrored periodic box, or fixed wall particles at both ends.
    n_cross : int, optional
        Particles across the tube on its sparse side (multi-D); default 12 (2D), 8 (3D).
    wall : float
        Thickness of the fixed layers (``boundary="walls"``); must exceed the kernel support.
    window : float
        Metrics use particles with |x| < window in the tube's coordinate (and the mirror
        image): "away from the boundaries".
    smooth : float
        Width, in dense-side spacings, of a logistic smoothing of the initial u (through p and
        rho) across the interface; 0 (default) keeps it sharp. Positions stay on the lattices.
    """
    if dim not in (1, 2, 3):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    n = int(n)
    if n < 8:
        raise ValueError(f"n={n} is too small for a shock tube; use n >= 8 (e.g. 700 in 1D)")
    if boundary not in ("periodic", "walls"):
        raise ValueError(f"boundary={boundary!r}: choose 'periodic' (mirrored box) or 'walls'")
    gamma = float(gamma)
    if not gamma > 1:
        raise ValueError(f"gamma={gamma!r} must be > 1")
    L, R = _check_state("left", left), _check_state("right", right)
    if not (window > 0 and smooth >= 0 and wall > 0):
        raise ValueError(f"need window > 0, smooth >= 0, wall > 0; got {window}, {smooth}, {wall}")
    nL, nR, dxL, dxR, nyL, nyR, dense_left, dx_dense, width, m = _layout(dim, n, L, R, n_cross)
    LL, LR = nL * dxL, nR * dxR
    cross_lo, cross_hi = [0.0] * (dim - 1), [width] * (dim - 1)

    def slab(x0, layers, dx, ny):
        if layers <= 0:
            return np.zeros((0, dim))
        b = Box([x0] + cross_lo, [x0 + layers * dx] + cross_hi)
        return lattice((layers,) + (ny,) * (dim - 1), b)

    if boundary == "periodic":
        xm = 2.0 * LR                              # second (mirrored) interface
        parts = [slab(-LL, nL, dxL, nyL), slab(0.0, 2 * nR, dxR, nyR), slab(xm, nL, dxL, nyL)]
        side = np.concatenate([np.zeros(len(parts[0]), int), np.ones(len(parts[1]), int),
                               np.zeros(len(parts[2]), int)])
        x = np.concatenate(parts)
        box = Box([-LL] + cross_lo, [xm + LL] + cross_hi, periodic=True)
        fixed = None
        mirror = LR
    else:
        kL, kR = int(math.ceil(wall / dxL)), int(math.ceil(wall / dxR))
        parts = [slab(-LL - kL * dxL, nL + kL, dxL, nyL), slab(0.0, nR + kR, dxR, nyR)]
        side = np.concatenate([np.zeros(len(parts[0]), int), np.ones(len(parts[1]), int)])
        x = np.concatenate(parts)
        box = Box([-LL - kL * dxL] + cross_lo, [LR + kR * dxR] + cross_hi,
                  periodic=[False] + [True] * (dim - 1))
        fixed = (x[:, 0] < -LL) | (x[:, 0] > LR)
        mirror = None

    def tube_coordinate(xx):
        """(xs, sign): position in the first tube's frame and +-1 for mirrored points."""
        xx = np.asarray(xx, dtype=float).reshape(-1, dim)
        if mirror is None:
            return xx[:, 0].copy(), np.ones(xx.shape[0])
        xw = box.wrap(xx)[:, 0]
        flip = xw > mirror
        return np.where(flip, 2.0 * mirror - xw, xw), np.where(flip, -1.0, 1.0)

    def reference(xx, t):
        xs, sgn = tube_coordinate(xx)
        sol = riemann.sample(L, R, gamma, xs, float(t), x0=0.0)
        v = np.zeros((xs.size, dim))
        v[:, 0] = sgn * sol["v"]
        return {"rho": sol["rho"], "v": v, "p": sol["p"]}

    def window_mask(xx):
        xs, _ = tube_coordinate(xx)
        return np.abs(xs) < window

    xs, sgn = tube_coordinate(x)
    rho0 = np.where(side == 0, L[0], R[0])
    p0 = np.where(side == 0, L[2], R[2])
    vx = sgn * np.where(side == 0, L[1], R[1])
    if smooth > 0:
        w = smooth * dx_dense
        f = 1.0 / (1.0 + np.exp(np.clip(xs / w, -700, 700)))   # 1 on the left, 0 on the right
        rho_s = R[0] + (L[0] - R[0]) * f
        p_s = R[2] + (L[2] - R[2]) * f
        u = p_s / ((gamma - 1.0) * rho_s)
    else:
        u = p0 / ((gamma - 1.0) * rho0)
    v = np.zeros_like(x)
    v[:, 0] = vx
    params = dict(n=n, dim=dim, left=list(L), right=list(R), gamma=gamma, boundary=boundary,
                  n_cross=None if dim == 1 else (nyR if dense_left else nyL), wall=wall, window=window,
                  smooth=smooth, layers_left=nL, layers_right=nR, dx_left=dxL, dx_right=dxR,
                  cross_left=nyL, cross_right=nyR, width=width, length_left=LL,
                  length_right=LR, mass=m, mirror_plane=mirror, n_particles=int(len(x)))
    return Problem(name=name, dim=dim, box=box, x=x, v=v, m=np.full(len(x), m), u=u,
                   gamma=gamma, t_end=float(t_end), fixed=fixed, accel=None,
                   reference=reference, params=params, rho=rho0, window=window_mask,
                   description=description)
