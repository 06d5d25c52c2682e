"""Air on water: two ideal-gas layers at rest under uniform gravity, the dense one below.

The vertical axis is the last one (y in 2D, z in 3D, x in 1D), gravity a = -g e_vert. Each layer
is isothermal, p = rho c_T^2 with c_T^2 = (gamma - 1) u constant in the layer, so

    p(y) = p0 e^{-(y - y_i)/h_k},  rho(y) = rho_k e^{-(y - y_i)/h_k},  h_k = c_T,k^2 / g,

with the interface at y_i, p0 the pressure there (continuous) and rho_k the density of layer k
just at the interface: rho_lower = ``rho_lower`` (1), rho_upper = rho_lower / ``ratio``
(10, 100, 1000; ``ratio=1`` is one isothermal column). dp/dy = -rho g holds in each layer; at the
interface rho and u jump by ``ratio`` and dp/dy has a kink (the "pressure-gradient kink" of
the talk). The layers are convectively stable (isothermal, gamma > 1).

**Particles** (``particles="lattice"``): one square (cubic) lattice of spacing dx = 1/n in both
layers, rows at y = (j + 1/2) dx, the interface midway between two rows; each particle's mass is
the exact mass of its cell, m = dx^(d-1) int_cell rho dy (so the masses follow rho and the sum is
the analytic column mass). Equal masses across a density ratio of 100-1000 would leave the air a
few particles thick; the equal-spacing, unequal-mass set-up is the usual one for multiphase SPH
(e.g. Hu & Adams 2006, JCP 213, 844).

**Walls** (reflecting, top and bottom): ``wall_rows`` rows of ``fixed`` ghost particles continue
the lattice beyond each wall (below y = 0 and above the top) with the hydrostatic state of the
adjacent layer continued (same exponential, masses from the same cell integrals). The engine keeps
their x, v, u constant but they enter every sum, so a fluid particle near a wall sees the same
neighbourhood as in an infinite column: the wall supplies exactly the pressure the column above
needs. The default thickness (9, 8, 6 rows in 1D, 2D, 3D) exceeds twice the kernel support at the
engine's default neighbour numbers (8, 32, 64 for the cubic spline: H = 4, 3.2, 2.5 dx), so every
wall particle within one support of the fluid has a full support itself. The cross-section is
periodic.

Metrics (:func:`column_metrics`): ``mach_rms`` = sqrt(mean_i |v_i|^2 / c_i^2) over the moving
particles (c_i the exact adiabatic sound speed of the particle's layer; equal volumes, so this is
v_rms / c_s volume-weighted), ``mach_rms_lower`` / ``mach_rms_upper`` per layer,
``interface_displacement`` (max |y_i(t) - y_i(0)| of the two rows next to the interface, also in
units of dx), ``l1_p_rel`` = mean |p_i - p_hs(y_i)| / p_hs(y_i) (p_hs of the particle's layer at
its current height) and ``p_err_interface`` (the same over the 4 rows nearest the interface).
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.problems import Problem, state_arrays

N_DEFAULT = {1: 100, 2: 32, 3: 16}
#: ghost rows per wall (more than twice the kernel support at the default neighbour numbers)
WALL_ROWS = {1: 9, 2: 8, 3: 6}


# ------------------------------------------------------------------ shared column geometry

def column_lattice(dim, n, width, y_lo, y_hi, wall_lo, wall_hi):
    """Lattice of spacing 1/n filling [y_lo - wall_lo/n, y_hi + wall_hi/n] vertically.

    Rows at y_lo + (j + 1/2)/n (j from -wall_lo to rows - 1 + wall_hi), the cross-section
    (dim - 1 periodic axes of length ``width``) a square lattice of round(width n) per axis.

    Returns
    -------
    x : (N, dim) array
    row : (N,) int array (row index j; j < 0 below y_lo, j >= rows above y_hi)
    info : dict (dx, rows, n_cross, width)
    """
    dx = 1.0 / n
    rows = int(round((y_hi - y_lo) * n))
    if abs(rows * dx - (y_hi - y_lo)) > 1e-9 * max(1.0, y_hi - y_lo):
        raise ValueError(f"the column height {y_hi - y_lo} is not a whole number of spacings "
                         f"1/n = {dx}; choose n so that n x height is an integer")
    j = np.arange(-wall_lo, rows + wall_hi)
    yv = y_lo + (j + 0.5) * dx
    if dim == 1:
        return yv[:, None].copy(), j.copy(), dict(dx=dx, rows=rows, n_cross=1, width=1.0)
    nc = int(round(width * n))
    if nc < 1 or abs(nc * dx - width) > 1e-9 * width:
        raise ValueError(f"width={width} is not a whole number of spacings 1/n = {dx}")
    c = (np.arange(nc) + 0.5) * dx
    grids = np.meshgrid(*([c] * (dim - 1) + [yv]), indexing="ij")
    x = np.stack([g.ravel() for g in grids], axis=1)
    row = np.broadcast_to(j, grids[0].shape).ravel().copy()
    return np.ascontiguousarray(x), row, dict(dx=dx, rows=rows, n_cross=nc, width=width)


def gravity(dim, g):
    """accel(x, t) = -g along the last axis (a compiled hook: the step loop evaluates it)."""
    from meshless.hydro.external import UniformGravity
    return UniformGravity(dim=dim, g=float(g))


def _check_common(dim, n, g, gamma):
    if dim not in (1, 2, 3):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    if n < 8:
        raise ValueError(f"n={n} must be >= 8 rows per unit height (e.g. 32)")
    if not (np.isfinite(g) and g >= 0):
        raise ValueError(f"g={g!r} must be finite and >= 0")
    if not gamma > 1:
        raise ValueError(f"gamma={gamma!r} must be > 1")


# ------------------------------------------------------------------ two isothermal layers

class Layers:
    """Two isothermal layers (module docstring): rho, p, c, cell masses by layer."""

    def __init__(self, g, gamma, p0, rho_lower, ratio, y_i):
        self.g, self.gamma, self.p0, self.y_i = float(g), float(gamma), float(p0), float(y_i)
        self.rho_k = np.array([rho_lower, rho_lower / ratio], dtype=float)
        self.cT2 = p0 / self.rho_k                               # isothermal c_T^2 = p/rho
        self.h = np.where(self.g > 0, self.cT2 / max(self.g, 1e-300), np.inf)

    def _e(self, y, k):
        h = self.h[k]
        return np.exp(-(np.asarray(y, float) - self.y_i) / h) if np.all(np.isfinite(h)) else \
            np.ones_like(np.asarray(y, float))

    def rho(self, y, k):
        return self.rho_k[k] * self._e(y, k)

    def p(self, y, k):
        return self.p0 * self._e(y, k)

    def dpdy(self, y, k):
        return -self.p(y, k) / self.h[k] if np.all(np.isfinite(self.h[k])) else 0.0 * y

    def u(self, k):
        return self.cT2[k] / (self.gamma - 1.0)

    def c(self, k):
        """Adiabatic sound speed sqrt(gamma p / rho) of layer k (uniform in an isothermal layer)."""
        return np.sqrt(self.gamma * self.cT2[k])

    def cell_mass_density(self, y, dy, k):
        """(1/dy) int_{y - dy/2}^{y + dy/2} rho dy' of layer k (exact)."""
        y = np.asarray(y, float)
        h = self.h[k]
        if not np.all(np.isfinite(h)):
            return self.rho(y, k)
        return self.rho(y, k) * (2.0 * h / dy) * np.sinh(0.5 * dy / h)


def column_metrics(problem, state, t, lay, label, near):
    """Air-on-water metrics of a state (module docstring); ``lay`` the :class:`Layers`, ``label``
    the layer (0 lower, 1 upper) of every particle, ``near`` the 4 rows nearest the interface."""
    s = state_arrays(state)
    for k in ("x", "v"):
        if k not in s:
            raise ValueError(f"the hydrostatic metrics need state.{k}")
    par = problem.params
    mv = problem.mask()
    v = s["v"]
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(s["x"]))):
        raise ValueError("the hydrostatic metrics got NaN or inf; the run blew up")
    c = np.where(label == 0, lay.c(0), lay.c(1))
    mach2 = np.sum(v * v, axis=1) / c ** 2
    out = {"mach_rms": float(np.sqrt(np.mean(mach2[mv]))),
           "v_rms": float(np.sqrt(np.mean(np.sum(v * v, axis=1)[mv])))}
    for k, nm in ((0, "lower"), (1, "upper")):
        sel = mv & (label == k)
        if sel.any():
            out[f"mach_rms_{nm}"] = float(np.sqrt(np.mean(mach2[sel])))
    y0 = problem.x[:, -1]
    y = s["x"][:, -1]
    rows2 = near & (np.abs(y0 - lay.y_i) < par["dx"])
    disp = np.abs(y - y0)[rows2 & mv]
    if disp.size:
        out["interface_displacement"] = float(disp.max())
        out["interface_displacement_dx"] = float(disp.max() / par["dx"])
    if "p" in s:
        p = s["p"]
        if not np.all(np.isfinite(p)):
            raise ValueError("the hydrostatic metrics got a NaN or inf pressure")
        phs = np.where(label == 0, lay.p(y, 0), lay.p(y, 1))
        rel = np.abs(p - phs) / phs
        out["l1_p_rel"] = float(np.mean(rel[mv]))
        if (near & mv).any():
            out["p_err_interface"] = float(np.mean(rel[near & mv]))
    return out


def build(dim=2, n=None, ratio=10.0, g=1.0, gamma=1.4, p0=2.0, rho_lower=1.0, depth_lower=0.5,
          depth_upper=0.5, width=0.5, wall_rows=None, t_end=1.0):
    """Air on water (module docstring).

    Parameters
    ----------
    dim : int
        1, 2 or 3 (vertical = last axis).
    n : int, optional
        Particles per unit length (rows per unit height); default 100 (1D), 32 (2D), 16 (3D).
        depth_lower, depth_upper and width must be whole numbers of spacings 1/n.
    ratio : float
        Density ratio lower / upper at the interface (10, 100, 1000; 1 = single fluid).
    g : float
        Gravity (1).
    gamma : float
        Ratio of specific heats of both ideal-gas layers (1.4).
    p0 : float
        Pressure at the interface (2: scale height of the lower layer h = p0 / (rho_lower g) = 2).
    rho_lower : float
        Density of the lower layer at the interface (1).
    depth_lower, depth_upper : float
        Layer thicknesses (0.5 each); the interface is at y = depth_lower.
    width : float
        Length of the periodic cross-section (0.5).
    wall_rows : int, optional
        Fixed ghost rows per wall (default :data:`WALL_ROWS`).
    t_end : float
        1.0.

    Returns
    -------
    meshless.problems.Problem
        ``accel`` = gravity; ``fixed`` = the wall rows; ``reference`` = the hydrostatic state
        (v = 0) by height; ``metrics`` holds ``column`` (:func:`column_metrics`).
    """
    n = N_DEFAULT.get(dim, 32) if n is None else int(n)
    _check_common(dim, n, g, gamma)
    ratio = float(ratio)
    if not (np.isfinite(ratio) and ratio >= 1):
        raise ValueError(f"ratio={ratio!r} must be >= 1 (lower over upper density; 1 = one fluid)")
    if not (p0 > 0 and rho_lower > 0 and depth_lower > 0 and depth_upper > 0 and width > 0):
        raise ValueError("p0, rho_lower, depth_lower, depth_upper and width must be positive")
    kw = WALL_ROWS[dim] if wall_rows is None else int(wall_rows)
    if kw < 1:
        raise ValueError(f"wall_rows={wall_rows!r} must be >= 1 (twice the kernel support is safe)")
    top = depth_lower + depth_upper
    x, row, info = column_lattice(dim, n, width, 0.0, top, kw, kw)
    dx = info["dx"]
    y = x[:, -1]
    lay = Layers(g, gamma, p0, rho_lower, ratio, depth_lower)
    label = (y > depth_lower).astype(np.int64)
    rho = np.where(label == 0, lay.rho(y, 0), lay.rho(y, 1))
    cellrho = np.where(label == 0, lay.cell_mass_density(y, dx, 0), lay.cell_mass_density(y, dx, 1))
    m = cellrho * dx ** dim
    u = np.where(label == 0, lay.u(0), lay.u(1))
    fixed = (row < 0) | (row >= info["rows"])
    near = np.abs(y - depth_lower) < 2.0 * dx
    lo = [0.0] * (dim - 1) + [-kw * dx]
    hi = [width] * (dim - 1) + [top + kw * dx]
    box = Box(lo, hi, periodic=[True] * (dim - 1) + [False])

    def reference(xx, t):
        xx = np.asarray(xx, dtype=float).reshape(-1, dim)
        yy = xx[:, -1]
        k = (yy > depth_lower).astype(int)
        return {"rho": np.where(k == 0, lay.rho(yy, 0), lay.rho(yy, 1)),
                "v": np.zeros_like(xx),
                "p": np.where(k == 0, lay.p(yy, 0), lay.p(yy, 1))}

    params = dict(n=n, dim=dim, ratio=ratio, g=float(g), gamma=float(gamma), p0=float(p0),
                  rho_lower=float(rho_lower), rho_upper=float(rho_lower / ratio),
                  depth_lower=float(depth_lower), depth_upper=float(depth_upper),
                  interface=float(depth_lower), width=float(width), wall_rows=kw, dx=dx,
                  scale_height_lower=float(lay.h[0]), scale_height_upper=float(lay.h[1]),
                  c_lower=float(lay.c(0)), c_upper=float(lay.c(1)),
                  n_particles=int(len(x)), n_fixed=int(fixed.sum()),
                  column_mass=float(m[~fixed].sum()))
    desc = (f"two isothermal layers at rest under gravity, density ratio {ratio:g}, "
            f"{kw} fixed ghost rows per wall" if ratio != 1 else
            f"isothermal column at rest under gravity, {kw} fixed ghost rows per wall")
    return Problem(name="hydrostatic", dim=dim, box=box, x=x, v=np.zeros_like(x), m=m, u=u,
                   gamma=float(gamma), t_end=float(t_end), fixed=fixed, accel=gravity(dim, g),
                   reference=reference, params=params, rho=rho,
                   metrics={"column": lambda pr, st, t: column_metrics(pr, st, t, lay, label, near)},
                   description=desc)
