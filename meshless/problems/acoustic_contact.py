"""A small-amplitude sound pulse crossing a contact discontinuity (pressure uniform).

Background: ideal gas (gamma = 5/3) at rest, uniform p0 = 0.6 (so c1 = 1 in the light medium,
rho1 = 1), density rho2 = ``contrast`` (4 or 10) beyond the contact, c = sqrt(gamma p0 / rho),
impedance Z = rho c. The pulse is a Ricker wavelet (zero net mass, so the particle displacements
that carry it are compact): amplitude ``amp`` p0 (1e-3).

1D (``dim=1``)
    Periodic box [-1, 1), light medium on [-1, 0), dense on [0, 1) (a second contact at the
    wrap, which no wave reaches before t = 1.3). A right-going pulse p' = amp p0 g(x - x0),
    g(s) = (1 - s^2/w^2) e^{-s^2/(2 w^2)}, x0 = -0.5, w = 0.04, v' = p'/Z1, rho' = p'/c1^2.
    Exact solution (:func:`meshless.reference.acoustic.plane_wave_1d`): reflected pressure
    amplitude R = (Z2 - Z1)/(Z2 + Z1), transmitted T = 2 Z2/(Z1 + Z2) (contrast 4: R = 1/3,
    T = 4/3; contrast 10: R = 0.5195, T = 1.5195). Default ``t_end`` = 1: the reflected pulse is
    back at x = -0.5, the transmitted one at c2 / 2.
2D (``dim=2``)
    Periodic box [-1/2, 1/2)^2, a disc of radius 0.1 and density ``contrast`` at the origin, a
    circular pulse p' = amp p0 g2(|x - x_s|), g2(r) = (1 - r^2/(2 w^2)) e^{-r^2/(2 w^2)},
    w = 0.04, v' = 0, centred at distance 0.2 from the disc centre on the diagonal
    (x_s = -0.25 (1, 1)/sqrt 2). No wave reaches the box edge before t = 0.22 (front at 3.5 w; ``t_end`` = 0.2),
    so the periodic particle box and the finite-element reference with rigid walls solve the
    same problem. Reference: :func:`meshless.reference.acoustic.solve_disc` (P2, Newmark, curved
    interface-fitted mesh), solved on demand per output time and cached.

**Particles**: equal masses on square lattices (1D: spacing 1/n and 1/(n contrast); 2D:
:func:`meshless.particles.two_density`, ``n`` per unit length in the light medium), displaced by
xi with div xi = -rho'/rho (1D: xi = -(amp/gamma)(x - x0) e^{-(x-x0)^2/(2w^2)}; 2D: xi = -(amp/
gamma)(r/2) e^{-r^2/(2w^2)} e_r), so the density carries the pulse to first order in amp; u from
the target p and rho; v the target velocity.

Metrics (:func:`pulse_metrics`): ``l2_dp`` = sqrt(sum V_i (p_i - p_ref)^2 / sum V_i) / (amp p0)
(the L2 error of the pressure perturbation, relative to the pulse amplitude; V_i = m_i / rho_i),
``l2_dp_away`` the same over the particles farther than ``exclude`` (3 spacings of the light
medium) from the contact (the contact's own pressure blip, a separate story, left out); in 1D
also ``R``, ``T``: least-squares amplitudes of the reflected and transmitted pulses,
a = sum V_i p'_i phi(x_i) / sum V_i phi(x_i)^2 over the light (reflected) or dense (transmitted)
side with phi the exact unit-amplitude pulse shape at t, divided by amp p0; ``R_err``,
``T_err`` = |R/R_exact - 1|, |T/T_exact - 1|. ``problem.metrics["pulse"](problem, state, t,
background=state0)`` measures p' against a pulse-free run (``amp=0``) instead of p0: the
contact's own start-up waves (far larger than the pulse for standard SPH) then cancel.
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.particles import two_density
from meshless.problems import Problem, state_arrays
from meshless.reference import acoustic as _ac

P0, GAMMA, AMP = 0.6, 5.0 / 3.0, 1e-3
N_DEFAULT = {1: 400, 2: 128}
GEOMETRY_2D = dict(radius=0.1, distance=0.2, width=0.04)


def _ricker2(r, w):
    q = 0.5 * (np.asarray(r, dtype=float) / w) ** 2
    return (1.0 - q) * np.exp(-q)


def pulse_metrics(problem, state, t, exact, shapes=None, exclude=0.0, interface_distance=None,
                  background=None):
    """Metrics of the pulse (module docstring). ``exact(x, t)`` gives the reference dict,
    ``shapes(x, t)`` (1D) the unit reflected / transmitted shapes and the exact R, T,
    ``interface_distance(x)`` the distance to the contact.

    ``background``: the state at t of the same run without the pulse (``amp=0``, same particles
    otherwise); p'_i = p_i - p_background,i instead of p_i - p0. A scheme's contact is not in
    equilibrium at t = 0 (the pressure blip of standard SPH is ~0.5 p0, far above a 1e-3 p0
    pulse) and launches its own waves; subtracting the pulse-free run leaves the linear response
    to the pulse (particle order must match: same ``n``, ``contrast``).
    """
    s = state_arrays(state)
    for k in ("x", "p", "m", "rho"):
        if k not in s:
            raise ValueError(f"the acoustic-contact metrics need state.{k}")
    x, p = s["x"], s["p"]
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(x))):
        raise ValueError("the acoustic-contact metrics got NaN or inf; the run blew up")
    par = problem.params
    A = (par["amp"] if par["amp"] > 0 else AMP) * par["p0"]
    V = s["m"] / s["rho"]
    ref = exact(x, t)
    if background is not None:
        b = state_arrays(background)
        if b.get("p") is None or b["p"].shape != p.shape:
            raise ValueError("background must be a state of the same problem with amp=0 "
                             "(arrays of the same shape, with p)")
        dp = p - b["p"]
    else:
        dp = p - par["p0"]
    err2 = (dp - (ref["p"] - par["p0"])) ** 2
    out = {"l2_dp": float(np.sqrt(np.sum(V * err2) / V.sum()) / A)}
    if interface_distance is not None:
        away = interface_distance(x) > exclude
        out["l2_dp_away"] = float(np.sqrt(np.sum((V * err2)[away]) / V[away].sum()) / A)
    if shapes is not None:
        sh = shapes(x, t)
        for key, phi, side in (("R", sh["reflected"], sh["left"]), ("T", sh["transmitted"], ~sh["left"])):
            w = V * phi * side
            den = np.sum(w * phi)
            out[key] = float(np.sum(w * dp) / den / A) if den > 0 else float("nan")
            out[f"{key}_err"] = float(abs(out[key] / sh[key] - 1.0))
    return out


def _build_1d(n, contrast, p0, gamma, amp, x0, width, t_end):
    dx1, dx2 = 1.0 / n, 1.0 / (n * contrast)
    n2 = int(round(1.0 / dx2))
    xl = -1.0 + (np.arange(n) + 0.5) * dx1
    xr = (np.arange(n2) + 0.5) * (1.0 / n2)
    x0s = np.concatenate([xl, xr])
    eps = amp / gamma
    s = x0s - x0
    xi = np.where(x0s < 0, -eps * s * np.exp(-0.5 * (s / width) ** 2), 0.0)
    x = (x0s + xi)[:, None]
    rho_bg = np.where(x[:, 0] < 0, 1.0, n2 / (n * 1.0))          # m = 1/n
    ex0 = _ac.plane_wave_1d(x[:, 0], 0.0, 1.0, n2 / n, p0, gamma, amp, x0, width)
    rho_t = rho_bg + np.where(x[:, 0] < 0, ex0["drho"], 0.0)
    p_t = p0 + np.where(x[:, 0] < 0, ex0["dp"], 0.0)
    u = p_t / ((gamma - 1.0) * rho_t)
    v = np.where(x[:, 0] < 0, ex0["dv"], 0.0)[:, None]
    rho2 = n2 / n
    box = Box([-1.0], [1.0], periodic=True)
    c1, c2 = np.sqrt(gamma * p0), np.sqrt(gamma * p0 / rho2)

    def exact(xx, t):
        xx = box.wrap(np.asarray(xx, dtype=float).reshape(-1, 1))[:, 0]
        e = _ac.plane_wave_1d(xx, t, 1.0, rho2, p0, gamma, amp, x0, width)
        bg = np.where(xx < 0, 1.0, rho2)
        return {"rho": bg + e["drho"], "v": e["dv"][:, None], "p": p0 + e["dp"]}

    def shapes(xx, t):
        xx = box.wrap(np.asarray(xx, dtype=float).reshape(-1, 1))[:, 0]
        R, T = _ac.impedance_coefficients(c1, rho2 * c2)
        return {"reflected": _ac.ricker(-xx - x0 - c1 * t, width),
                "transmitted": _ac.ricker((c1 / c2) * xx - x0 - c1 * t, width),
                "left": xx < 0, "R": R, "T": T}

    info = dict(rho2=float(rho2), n_dense=int(n2), c1=float(c1), c2=float(c2), x0=x0,
                R=float(shapes(np.zeros((1, 1)), 0)["R"]), T=float(shapes(np.zeros((1, 1)), 0)["T"]))
    def distance(xx):
        xw = np.abs(box.wrap(np.asarray(xx, dtype=float).reshape(-1, 1))[:, 0])
        return np.minimum(xw, 1.0 - xw)

    def metric(pr, st, t, background=None):
        return pulse_metrics(pr, st, t, exact, shapes, exclude=3.0 * dx1,
                             interface_distance=distance, background=background)

    m = np.full(len(x), 1.0 / n)
    return x, v, m, u, rho_t, box, exact, metric, info


class DiscReference:
    """The 2D finite-element reference, solved per output time on demand and cached."""

    def __init__(self, rho_in, rho_out, p0, gamma, amp, src, width, radius, fem_n=160, order=2):
        self.rho_in, self.rho_out = float(rho_in), float(rho_out)
        self.p0, self.gamma, self.amp = p0, gamma, amp
        self.src, self.width, self.radius = np.asarray(src, float), width, radius
        self.fem_n, self.order = int(fem_n), order
        self.cache = {}

    def p_init(self, P):
        return self.amp * self.p0 * _ricker2(np.linalg.norm(P - self.src[None, :], axis=1),
                                             self.width)

    def solution(self, t):
        key = round(float(t), 12)
        if key not in self.cache:
            self.cache[key] = _ac.solve_disc(self.rho_in / self.rho_out, self.fem_n, [float(t)],
                                             self.p_init, radius=self.radius, box=1.0, p0=self.p0,
                                             gamma=self.gamma, order=self.order,
                                             rho_out=self.rho_out)
        return self.cache[key]

    def __call__(self, x, t):
        x = np.asarray(x, dtype=float).reshape(-1, 2)
        inside = np.hypot(x[:, 0], x[:, 1]) < self.radius
        rho_bg = np.where(inside, self.rho_in, self.rho_out)
        c2 = self.gamma * self.p0 / rho_bg
        if float(t) == 0.0:
            dp = self.p_init(x)
            v = np.zeros_like(x)
        else:
            sol = self.solution(t)
            dp = sol.pressure(x)
            v = sol.velocity(x)
        return {"rho": rho_bg + dp / c2, "v": v, "p": self.p0 + dp}


def _build_2d(n, contrast, p0, gamma, amp, t_end, fem_n, radius, distance, width):
    box = Box([-0.5, -0.5], [0.5, 0.5], periodic=True)

    def inside(xx):
        return np.hypot(xx[:, 0], xx[:, 1]) < radius

    x, m, info = two_density(n, box, contrast, 1.0, inside, kind="square")
    rho_in, rho_out = float(info["rho_in"]), float(info["rho_out"])
    src = -distance * np.array([1.0, 1.0]) / np.sqrt(2.0)
    d = x - src[None, :]
    r = np.hypot(d[:, 0], d[:, 1])
    eps = amp / gamma
    xi = (-eps * 0.5 * np.exp(-0.5 * (r / width) ** 2))[:, None] * d
    x = box.wrap(x + xi)
    ins = inside(x)
    rho_bg = np.where(ins, rho_in, rho_out)
    ref = DiscReference(rho_in, rho_out, p0, gamma, amp, src, width, radius, fem_n=fem_n)
    g = _ricker2(np.hypot(*(x - src[None, :]).T), width)
    p_t = p0 + amp * p0 * g
    rho_t = rho_bg * (1.0 + eps * g)
    u = p_t / ((gamma - 1.0) * rho_t)
    v = np.zeros_like(x)

    def exact(xx, t):
        return ref(xx, t)

    dx1 = 1.0 / n
    def metric(pr, st, t, background=None):
        return pulse_metrics(pr, st, t, exact, None, exclude=3.0 * dx1, background=background,
                             interface_distance=lambda xx: np.abs(np.hypot(xx[:, 0], xx[:, 1])
                                                                  - radius))

    meta = dict(rho_in=rho_in, rho_out=rho_out, contrast_actual=rho_in / rho_out,
                source=src.tolist(), radius=radius, distance=distance, fem_n=fem_n,
                n_inside=int(ins.sum()))
    return x, v, m, u, rho_t, box, exact, metric, meta


def build(dim=1, n=None, contrast=4.0, p0=P0, gamma=GAMMA, amp=AMP, t_end=None, x0=-0.5,
          width=None, fem_n=192, radius=GEOMETRY_2D["radius"], distance=GEOMETRY_2D["distance"]):
    """Sound pulse through a contact (module docstring).

    Parameters
    ----------
    dim : {1, 2}
    n : int, optional
        Particles per unit length in the light medium (default 400 in 1D, 128 in 2D).
    contrast : float
        Density ratio (4 or 10; in 1D n x contrast must be an integer).
    p0, gamma, amp : float
        Background pressure (0.6: c1 = 1), gamma (5/3), relative pulse amplitude (1e-3).
    t_end : float, optional
        1.0 (1D), 0.2 (2D).
    x0, width : float
        1D pulse centre (-0.5) and width (0.04; 2D: 0.04 too, at distance 0.2 from the disc:
        the scikit-fem reference on meshes 96 and 192 then agrees to 0.94%; at 0.03 only 2.0%).
    fem_n : int
        2D reference mesh: cells per unit length (192; w / h = 5.8).
    radius, distance : float
        2D disc radius (0.1) and source distance from the disc centre (0.25).

    Returns
    -------
    meshless.problems.Problem
        ``reference`` = exact (1D) / finite-element (2D) linear solution; ``metrics`` holds
        ``pulse``.
    """
    if dim not in (1, 2):
        raise ValueError(f"dim={dim!r}: the acoustic contact is built in 1D and 2D")
    n = N_DEFAULT[dim] if n is None else int(n)
    contrast = float(contrast)
    if not contrast > 0:
        raise ValueError(f"contrast={contrast!r} must be positive")
    if not (p0 > 0 and gamma > 1 and 0 <= amp < 0.1):
        raise ValueError(f"need p0 > 0, gamma > 1, 0 <= amp < 0.1 (linear acoustics; amp = 0 "
                         "is the pulse-free background run); got "
                         f"{p0}, {gamma}, {amp}")
    if dim == 1:
        if n < 50:
            raise ValueError(f"n={n} must be >= 50 particles per unit length (e.g. 400)")
        if abs(n * contrast - round(n * contrast)) > 1e-9:
            raise ValueError(f"n x contrast = {n * contrast} must be an integer (equal masses)")
        width = 0.04 if width is None else float(width)
        x0 = float(x0)
        if not (np.isfinite(width) and width > 0):
            raise ValueError(f"width={width!r} must be a positive pulse width (e.g. 0.04)")
        if not (-1.0 < x0 < 0.0):
            raise ValueError(f"x0={x0!r} is outside the light medium [-1, 0) of the 1D box "
                             "[-1, 1): the pulse must start left of the contact, e.g. x0=-0.5")
        x, v, m, u, rho, box, exact, metric, info = _build_1d(n, contrast, p0, gamma, amp,
                                                              float(x0), width, t_end)
        t_end = 1.0 if t_end is None else float(t_end)
        desc = (f"1D sound pulse through a contact, contrast {contrast:g}: R = {info['R']:.4f}, "
                f"T = {info['T']:.4f}")
    else:
        if n < 16:
            raise ValueError(f"n={n} must be >= 16 particles per unit length (e.g. 128)")
        width = GEOMETRY_2D["width"] if width is None else float(width)
        x, v, m, u, rho, box, exact, metric, info = _build_2d(n, contrast, p0, gamma, amp, t_end,
                                                              fem_n, radius, distance, width)
        t_end = 0.2 if t_end is None else float(t_end)
        desc = (f"2D circular sound pulse hitting a disc of density contrast {contrast:g} "
                "(scikit-fem P2 reference)")
    params = dict(n=n, dim=dim, contrast=contrast, p0=float(p0), gamma=float(gamma),
                  amp=float(amp), width=width, n_particles=int(len(x)), **info)
    return Problem(name="acoustic_contact", dim=dim, box=box, x=x, v=v, m=m, u=u,
                   gamma=float(gamma), t_end=t_end, reference=exact, params=params, rho=rho,
                   metrics={"pulse": metric}, description=desc)
