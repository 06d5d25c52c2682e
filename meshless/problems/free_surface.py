"""A liquid layer at rest under gravity with zero pressure above it (a free surface).

The liquid follows a stiffened-gas equation of state (default) or the Tait equation
(:mod:`meshless.hydro.eos`); the problem carries it as ``problem.eos`` and ``problem.gamma`` is
its gamma. The layer is isentropic: p + p_inf = K rho^gamma with the surface at y = D where
p = 0 and rho = rho_s, so K = p_inf / rho_s^gamma and, from dp/dy = -rho g,

    rho(y)^(gamma-1) = rho_s^(gamma-1) + (gamma - 1) g (D - y) / (gamma K),
    p(y) = K rho(y)^gamma - p_inf.

The stiffness is set by the surface sound speed c0 (default 10 sqrt(g D), the weakly
compressible rule of Monaghan 1994): p_inf = rho_s c0^2 / gamma. The Tait equation
p = B[(rho/rho0)^gamma - 1] (p_b = 0) with B = p_inf and rho0 = rho_s is the barotropic form of
the same isentrope, so both give the same rho(y) and p(y); they differ in u (stiffened gas:
u = (p + gamma p_inf)/((gamma - 1) rho); Tait: the isentropic compression energy).

**Particles**: a square (cubic) lattice of spacing 1/n, rows at y = (j + 1/2)/n, the surface half
a spacing above the top row; masses m = dx^(d-1) int_cell rho dy (exact cell masses, nearly equal
for a liquid). Nothing above the surface (vacuum, p = 0). **Bottom wall**: ``wall_rows`` rows of
fixed ghost particles continuing the hydrostatic state below y = 0 (as in
:mod:`meshless.problems.hydrostatic`); the cross-section is periodic; the box extends ``headroom``
above the surface.

**Standing wave** (``wave`` > 0, 2D): the layer starts at its rest positions with the velocity
of a linear standing gravity wave of amplitude a = ``wave`` spacings and wavelength
width / ``wave_mode`` (Lamb 1932, Hydrodynamics, sec. 228-229; the floor at y = 0 is rigid):
potential phi = (a omega / k) cos(k x) cosh(k y) / sinh(k D) cos(omega t) shifted to start at
eta = 0, i.e. v_x = -a omega sin(k x) cosh(k y) / sinh(k D), v_y = a omega cos(k x) sinh(k y) /
sinh(k D), the surface eta = a cos(k x) sin(omega t), omega^2 = g k tanh(k D) (incompressible;
the liquid's c0 = 10 sqrt(g D) moves omega by O((omega / (k c0))^2) < 1e-3). The metric
``wave`` returns ``wave_amplitude``, the top row's cos(k x) displacement over the linear
theory's at that row, f a with f = sinh(k (D - dx/2)) / sinh(k D) (so 1 at a quarter period),
``wave_exact`` = sin(omega t), and ``wave_noise_dx``, the rms of what the mode leaves of the
top row's displacement, in spacings.

Metrics (:func:`surface_metrics`): ``mach_max`` = max_i |v_i| / c0 and ``mach_rms`` (spurious
velocities, moving particles), ``surface_displacement`` = max |y_i(t) - y_i(0)| over the top row
(also ``surface_displacement_dx`` in spacings) and ``surface_mean`` = mean displacement of the top
row (a net rise or fall of the surface), ``l1_p_surface`` = mean |p_i - p_hs(y_i)| / (rho_s g D)
over the top 4 rows (the pressure error where p -> 0).
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.hydro.eos import StiffenedGas, Tait
from meshless.problems import Problem, state_arrays
from meshless.problems.hydrostatic import N_DEFAULT, WALL_ROWS, _check_common, column_lattice, \
    gravity


class IsentropicLayer:
    """rho(y), p(y) of the isentropic liquid layer (module docstring)."""

    def __init__(self, gamma, p_inf, rho_s, g, depth):
        self.gamma, self.p_inf, self.rho_s = float(gamma), float(p_inf), float(rho_s)
        self.g, self.D = float(g), float(depth)
        self.K = self.p_inf / self.rho_s ** self.gamma

    def rho(self, y):
        gm = self.gamma
        q = self.rho_s ** (gm - 1.0) + (gm - 1.0) * self.g * (self.D - np.asarray(y, float)) / \
            (gm * self.K)
        if np.any(q <= 0):
            raise ValueError("the isentropic layer has no density this far above the surface")
        return q ** (1.0 / (gm - 1.0))

    def p(self, y):
        return self.K * self.rho(y) ** self.gamma - self.p_inf

    def cell_mass_density(self, y, dy, order=8):
        """(1/dy) int_{y-dy/2}^{y+dy/2} rho (Gauss-Legendre, exact to round-off for a liquid)."""
        xi, w = np.polynomial.legendre.leggauss(order)
        y = np.asarray(y, float)
        return sum(0.5 * wk * self.rho(y + 0.5 * dy * xk) for xk, wk in zip(xi, w))


def surface_metrics(problem, state, t, layer, top, c0):
    """Free-surface metrics (module docstring); ``top`` marks the top row, ``c0`` the surface
    sound speed."""
    s = state_arrays(state)
    for k in ("x", "v"):
        if k not in s:
            raise ValueError(f"the free-surface metrics need state.{k}")
    x, v = s["x"], s["v"]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise ValueError("the free-surface metrics got NaN or inf; the run blew up")
    mv = problem.mask()
    speed = np.sqrt(np.sum(v * v, axis=1))[mv]
    par = problem.params
    dy = x[:, -1] - problem.x[:, -1]
    out = {"mach_max": float(speed.max() / c0), "mach_rms": float(np.sqrt(np.mean(speed ** 2)) / c0),
           "surface_displacement": float(np.abs(dy[top]).max()),
           "surface_mean": float(dy[top].mean())}
    out["surface_displacement_dx"] = out["surface_displacement"] / par["dx"]
    if "p" in s:
        near = mv & (problem.x[:, -1] > par["depth"] - 4 * par["dx"])
        phs = layer.p(np.minimum(x[:, -1], par["depth"]))
        out["l1_p_surface"] = float(np.mean(np.abs(s["p"] - phs)[near]) /
                                    (layer.rho_s * max(layer.g, 1e-300) * par["depth"]))
    return out


def wave_metrics(problem, state, t, top):
    """The standing wave's mode amplitude, the linear theory's and the rest (module docstring)."""
    s = state_arrays(state)
    if "x" not in s or not np.all(np.isfinite(s["x"])):
        raise ValueError("the wave metrics need finite state.x; the run blew up")
    par = problem.params
    k, om, a, dx = par["wave_k"], par["wave_omega"], par["wave"] * par["dx"], par["dx"]
    x0 = problem.x[top]
    dy = s["x"][top, -1] - x0[:, -1]
    mode = np.cos(k * x0[:, 0])
    amp = 2.0 * np.mean(dy * mode)
    return {"wave_amplitude": float(amp / (par["wave_row_factor"] * a)),
            "wave_exact": float(np.sin(om * t)),
            "wave_noise_dx": float(np.sqrt(np.mean((dy - amp * mode) ** 2)) / dx)}


def build(dim=2, n=None, eos="stiffened", gamma=7.0, c0=None, g=1.0, depth=1.0, rho_s=1.0,
          width=0.5, wall_rows=None, headroom=None, t_end=1.0, wave=0.0, wave_mode=1):
    """Liquid layer with a free surface (module docstring).

    Parameters
    ----------
    dim : int
        1, 2 or 3 (vertical = last axis).
    n : int, optional
        Rows per unit height (default 100, 32, 16 in 1D, 2D, 3D); depth and width must be whole
        numbers of spacings.
    eos : {"stiffened", "tait"}
        :class:`~meshless.hydro.eos.StiffenedGas` or :class:`~meshless.hydro.eos.Tait`.
    gamma : float
        7 (Monaghan's Tait exponent; use e.g. 4.4 for the stiffened-gas water of Saurel & Abgrall).
    c0 : float, optional
        Sound speed at the surface (default 10 sqrt(g depth); 10 if g = 0).
    g, depth, rho_s, width : float
        Gravity (1), layer depth (1), surface density (1), periodic cross-section (0.5).
    wall_rows : int, optional
        Fixed ghost rows below the floor (default as :mod:`~meshless.problems.hydrostatic`).
    headroom : float, optional
        Empty space above the surface in the box (default = depth).
    t_end : float
        1.0.
    wave : float
        Amplitude of a standing gravity wave in spacings (0: at rest; 2D only).
    wave_mode : int
        Its wavelength is width / wave_mode.

    Returns
    -------
    meshless.problems.Problem
        with the extra attribute ``eos``; ``metrics`` holds ``surface``.
    """
    n = N_DEFAULT.get(dim, 32) if n is None else int(n)
    _check_common(dim, n, g, gamma)
    if not (depth > 0 and rho_s > 0 and width > 0):
        raise ValueError(f"depth={depth}, rho_s={rho_s}, width={width} must be positive")
    c0 = (10.0 * np.sqrt(g * depth) if g > 0 else 10.0) if c0 is None else float(c0)
    if not c0 > 0:
        raise ValueError(f"c0={c0!r} must be positive")
    p_inf = rho_s * c0 ** 2 / gamma
    if eos == "stiffened":
        law = StiffenedGas(gamma, p_inf)
    elif eos == "tait":
        law = Tait(gamma, rho0=rho_s, c0=c0)
    else:
        raise ValueError(f"eos={eos!r}: choose 'stiffened' or 'tait'")
    kw = WALL_ROWS[dim] if wall_rows is None else int(wall_rows)
    if kw < 1:
        raise ValueError(f"wall_rows={wall_rows!r} must be >= 1")
    headroom = depth if headroom is None else float(headroom)
    if not headroom > 0:
        raise ValueError(f"headroom={headroom!r} must be positive")
    x, row, info = column_lattice(dim, n, width, 0.0, depth, kw, 0)
    dx = info["dx"]
    y = x[:, -1]
    layer = IsentropicLayer(gamma, p_inf, rho_s, g, depth)
    rho = layer.rho(y)
    p = layer.p(y)
    m = layer.cell_mass_density(y, dx) * dx ** dim
    u = np.asarray(law.internal_energy(rho, p), dtype=float)
    fixed = row < 0
    top = row == info["rows"] - 1
    lo = [0.0] * (dim - 1) + [-kw * dx]
    hi = [width] * (dim - 1) + [depth + headroom]
    box = Box(lo, hi, periodic=[True] * (dim - 1) + [False])

    def reference(xx, t):
        xx = np.asarray(xx, dtype=float).reshape(-1, dim)
        yy = np.minimum(xx[:, -1], depth)
        return {"rho": layer.rho(yy), "v": np.zeros_like(xx), "p": layer.p(yy)}

    v = np.zeros_like(x)
    wave = float(wave)
    wk = {}
    if wave != 0.0:
        if dim != 2:
            raise ValueError(f"wave={wave!r}: the standing wave is built in 2D (got dim={dim})")
        if not (isinstance(wave_mode, (int, np.integer)) and wave_mode >= 1):
            raise ValueError(f"wave_mode={wave_mode!r} must be an integer >= 1")
        if not (np.isfinite(wave) and wave > 0 and g > 0):
            raise ValueError(f"wave={wave!r} must be a positive amplitude in spacings, with g > 0")
        k = 2.0 * np.pi * wave_mode / width
        om = float(np.sqrt(g * k * np.tanh(k * depth)))
        amp = wave * dx
        move = row >= 0
        yy = x[move, -1]
        v[move, 0] = -amp * om * np.sin(k * x[move, 0]) * np.cosh(k * yy) / np.sinh(k * depth)
        v[move, -1] = amp * om * np.cos(k * x[move, 0]) * np.sinh(k * yy) / np.sinh(k * depth)
        wk = dict(wave=wave, wave_mode=int(wave_mode), wave_k=float(k), wave_omega=om,
                  wave_period=float(2.0 * np.pi / om),
                  wave_row_factor=float(np.sinh(k * (depth - 0.5 * dx)) / np.sinh(k * depth)))
    params = dict(n=n, dim=dim, eos=eos, gamma=float(gamma), c0=c0, p_inf=float(p_inf), g=float(g),
                  depth=float(depth), rho_s=float(rho_s), width=float(width), wall_rows=kw, dx=dx,
                  headroom=headroom, rho_bottom=float(layer.rho(0.0)), p_bottom=float(layer.p(0.0)),
                  n_particles=int(len(x)), n_fixed=int(fixed.sum()), **wk)
    metrics = {"surface": lambda pr, st, t: surface_metrics(pr, st, t, layer, top, c0)}
    if wk:
        metrics["wave"] = lambda pr, st, t: wave_metrics(pr, st, t, top)
    prob = Problem(name="free_surface", dim=dim, box=box, x=x, v=v, m=m, u=u,
                   gamma=float(gamma), t_end=float(t_end), fixed=fixed, accel=gravity(dim, g),
                   reference=reference, params=params, rho=rho,
                   metrics=metrics,
                   description=f"liquid layer with a free surface ({eos} EOS, gamma {gamma:g}, "
                               f"c0 = {c0:.3g}), {kw} fixed ghost rows at the floor")
    prob.eos = law
    return prob
