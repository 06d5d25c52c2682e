"""Kelvin-Helmholtz instability: the smooth, well-posed test of McNally, Lyra & Passy (2012) and a
sharp two-layer variant for pictures.

Smooth test (``variant="mcnally"``, default; McNally, Lyra & Passy 2012, ApJS 201, 18)
    Periodic unit box, gamma = 5/3, uniform p = 2.5, rho_1 = 1, rho_2 = 2, U_1 = 0.5, U_2 = -0.5,
    L = 0.025, rho_m = (rho_1 - rho_2)/2, U_m = (U_1 - U_2)/2 and

    ==================  ==================================  =================================
    y < 1/4             rho = rho_1 - rho_m e^{(y-1/4)/L}   v_x = U_1 - U_m e^{(y-1/4)/L}
    1/4 <= y < 1/2      rho = rho_2 + rho_m e^{(1/4-y)/L}   v_x = U_2 + U_m e^{(1/4-y)/L}
    1/2 <= y < 3/4      rho = rho_2 + rho_m e^{(y-3/4)/L}   v_x = U_2 + U_m e^{(y-3/4)/L}
    y >= 3/4            rho = rho_1 - rho_m e^{(3/4-y)/L}   v_x = U_1 - U_m e^{(3/4-y)/L}
    ==================  ==================================  =================================

    with the seed v_y = 0.01 sin(4 pi x). The diagnostic is their mode amplitude

        M(t) = 2 sqrt[(sum_i s_i / sum_i d_i)^2 + (sum_i c_i / sum_i d_i)^2],
        s_i = v_y,i V_i sin(4 pi x_i) e^{-4 pi delta_i},  c_i = the same with cos,
        d_i = V_i e^{-4 pi delta_i},  delta_i = |y_i - 1/4| (y_i < 1/2), |(1 - y_i) - 1/4| (else),

    with V_i the particle (cell) volume; for the seed alone M(0) = 0.01 exactly on any set whose
    rows are uniform in x (:func:`mode_amplitude`).
    The paper's text could not be read from here; the formulas above (from
    ``../shared/REFERENCES.md``) agree term by term with two public implementations that cite the
    paper: pyro's ``compressible/problems/kh.py`` (initial conditions) and SPH-EXA's
    ``time_energy_growth.hpp`` (the diagnostic), see ``docs/problems-2d.md``.

    **Equal-mass particles**: a lattice stretched in y. ``n`` particles per row (uniform in x),
    ``n`` rows placed at equal steps of the cumulative mass ``mu(y) = int_0^y rho dy'``
    (``mu(y_j) = (j + 1/2) mu(1) / n``, solved by Newton's method to round-off), so every row
    carries the same mass and the row spacing is ``mu(1) / (n rho(y_j))``: 1.5/n at rho = 1 and
    0.75/n at rho = 2 (``mu(1) = 1.5`` exactly: the exponential tails cancel). ``n = 128`` is the
    "128 x 128" resolution (16384 particles). ``lattice="hex"`` shifts every other row by half a
    spacing.

Sharp test (``variant="sharp"``)
    rho = ``contrast`` (2 or 10) for |y - 1/2| < 1/4 and 1 outside, v_x = -0.5 inside and +0.5
    outside, p = 2.5, gamma = 5/3, v_y = 0.1 sin(4 pi x) [e^{-(y-1/4)^2/(2 s^2)} +
    e^{-(y-3/4)^2/(2 s^2)}], s = 0.05/sqrt 2 (the common SPH set-up, e.g. Springel 2010's
    Arepo KH; REFERENCES.md). Equal masses: square lattices, ``n`` per row outside, rows
    cell-centred in each layer so that each interface lies midway between the last row of one
    lattice and the first of the other; the inner counts are the integers whose product is
    nearest contrast x the outer density, and ``params["contrast"]`` is the exact resulting ratio.
"""
from __future__ import annotations

import numpy as np

from meshless.geometry import Box
from meshless.problems import Problem, state_arrays

#: McNally, Lyra & Passy (2012) parameters
MCNALLY = dict(rho1=1.0, rho2=2.0, u1=0.5, u2=-0.5, L=0.025, p0=2.5, gamma=5.0 / 3.0, amp=0.01)
N_DEFAULT = 64
#: default z-layers of the 3D extrusion
LAYERS_3D = 8


def mcnally_profile(y, rho1=1.0, rho2=2.0, u1=0.5, u2=-0.5, L=0.025):
    """Density and shear velocity of the McNally et al. (2012) initial state (module docstring).

    Parameters
    ----------
    y : array
        Heights in the unit box (wrapped into [0, 1)).

    Returns
    -------
    rho, v_x : arrays of the shape of ``y``
    """
    y = np.mod(np.asarray(y, dtype=float), 1.0)
    rm, um = 0.5 * (rho1 - rho2), 0.5 * (u1 - u2)
    e1 = np.exp(np.minimum(y - 0.25, 0.0) / L)
    e2 = np.exp(np.minimum(0.25 - y, 0.0) / L)
    e3 = np.exp(np.minimum(y - 0.75, 0.0) / L)
    e4 = np.exp(np.minimum(0.75 - y, 0.0) / L)
    r = np.select([y < 0.25, y < 0.5, y < 0.75], [rho1 - rm * e1, rho2 + rm * e2, rho2 + rm * e3],
                  rho1 - rm * e4)
    v = np.select([y < 0.25, y < 0.5, y < 0.75], [u1 - um * e1, u2 + um * e2, u2 + um * e3],
                  u1 - um * e4)
    return r, v


def mcnally_mass(y, rho1=1.0, rho2=2.0, L=0.025):
    """Cumulative mass per unit length mu(y) = int_0^y rho(y') dy' of :func:`mcnally_profile`
    (closed form, y in [0, 1])."""
    y = np.asarray(y, dtype=float)
    rm = 0.5 * (rho1 - rho2)
    q = np.exp(-0.25 / L)
    m1 = rho1 * 0.25 - rm * L * (1.0 - q)
    m2 = m1 + rho2 * 0.25 + rm * L * (1.0 - q)
    m3 = m2 + rho2 * 0.25 + rm * L * (1.0 - q)
    f1 = rho1 * y - rm * L * (np.exp((np.minimum(y, 0.25) - 0.25) / L) - q)
    f2 = m1 + rho2 * (y - 0.25) + rm * L * (1.0 - np.exp((0.25 - np.maximum(y, 0.25)) / L))
    f3 = m2 + rho2 * (y - 0.5) + rm * L * (np.exp((np.minimum(y, 0.75) - 0.75) / L) - q)
    f4 = m3 + rho1 * (y - 0.75) - rm * L * (1.0 - np.exp((0.75 - np.maximum(y, 0.75)) / L))
    return np.select([y < 0.25, y < 0.5, y < 0.75], [f1, f2, f3], f4)


def stretched_rows(n_rows, rho1=1.0, rho2=2.0, L=0.025):
    """Heights y_j with mu(y_j) = (j + 1/2) mu(1) / n_rows (Newton's method, round-off)."""
    total = float(mcnally_mass(1.0, rho1, rho2, L))
    target = (np.arange(n_rows) + 0.5) * total / n_rows
    grid = np.linspace(0.0, 1.0, 20001)
    y = np.interp(target, mcnally_mass(grid, rho1, rho2, L), grid)
    for _ in range(50):
        r, _v = mcnally_profile(y, rho1, rho2, 0.0, 0.0, L)
        dy = (mcnally_mass(y, rho1, rho2, L) - target) / r
        y = y - dy
        if np.max(np.abs(dy)) < 1e-15:
            break
    return y, total


def mode_amplitude(x, y, vy, V, box_height=1.0):
    """McNally et al. (2012) mode amplitude M of the v_y field (module docstring).

    M = 2 sqrt[(S/D)^2 + (C/D)^2], S = sum_i v_y,i V_i sin(4 pi x_i) e^{-4 pi delta_i},
    C likewise with cos, D = sum_i V_i e^{-4 pi delta_i}, delta_i = |y_i - 1/4| for
    y_i < box_height/2 and |(box_height - y_i) - 1/4| otherwise (as in SPH-EXA's implementation).
    Works for particles (V_i = m_i/rho_i) and grid cells (V_i = cell area) alike.

    Parameters
    ----------
    x, y, vy, V : (N,) arrays
    box_height : float
        Height of the periodic box (1).

    Returns
    -------
    float
    """
    x, y, vy, V = (np.asarray(a, dtype=float).ravel() for a in (x, y, vy, V))
    for nm, a in (("x", x), ("y", y), ("v_y", vy), ("V", V)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"mode_amplitude: {nm} has NaN or inf; the run blew up")
    delta = np.where(y < 0.5 * box_height, np.abs(y - 0.25), np.abs(box_height - y - 0.25))
    w = V * np.exp(-4.0 * np.pi * delta)
    D = w.sum()
    if not D > 0:
        raise ValueError("mode_amplitude: the volume weights sum to zero; pass positive volumes")
    S = np.sum(vy * w * np.sin(4.0 * np.pi * x))
    C = np.sum(vy * w * np.cos(4.0 * np.pi * x))
    return float(2.0 * np.hypot(S / D, C / D))


def vortex_sheet_rate(k, dv, rho1, rho2, c1=None, c2=None, u1=None):
    """Linear growth rate of a vortex sheet between two uniform layers (docs/kh-sharp.md).

    Incompressible (Chandrasekhar 1961, *Hydrodynamic and Hydromagnetic Stability*, ch. XI,
    sec. 101, the Kelvin-Helmholtz dispersion relation without gravity or surface tension):

        sigma = k |dv| sqrt(rho1 rho2) / (rho1 + rho2).

    Compressible (``c1``, ``c2`` given): the root with Im(omega) > 0 of the vortex-sheet
    dispersion relation (Miles 1958, J. Fluid Mech. 4, 538; derived in docs/kh-sharp.md)

        rho1 Omega1^2 / q1 + rho2 Omega2^2 / q2 = 0,  Omega_j = omega - k U_j,
        q_j = sqrt(k^2 - Omega_j^2 / c_j^2) (Re q_j > 0: perturbations decay away from the sheet),

    with U_1 = ``u1`` (default dv/2) and U_2 = U_1 - dv, solved by Newton's method from the
    incompressible root.  Returns sigma = Im(omega).

    Parameters
    ----------
    k : wavenumber; dv : velocity jump U_1 - U_2; rho1, rho2 : densities;
    c1, c2 : sound speeds (None: incompressible)
    """
    k, dv, rho1, rho2 = float(k), float(dv), float(rho1), float(rho2)
    if not (k > 0 and rho1 > 0 and rho2 > 0 and np.isfinite(dv)):
        raise ValueError(f"vortex_sheet_rate: need k > 0, rho1, rho2 > 0 and a finite dv; got "
                         f"k={k}, dv={dv}, rho1={rho1}, rho2={rho2}")
    sig0 = k * abs(dv) * np.sqrt(rho1 * rho2) / (rho1 + rho2)
    if c1 is None and c2 is None:
        return float(sig0)
    if not (c1 is not None and c2 is not None and c1 > 0 and c2 > 0):
        raise ValueError(f"vortex_sheet_rate: give both sound speeds > 0 (c1={c1}, c2={c2}) or none")
    U1 = 0.5 * dv if u1 is None else float(u1)
    U2 = U1 - dv

    def q(om, c):
        r = np.sqrt(k * k - om * om / (c * c) + 0j)
        return r if r.real > 0 else -r

    def f(w):
        o1, o2 = w - k * U1, w - k * U2
        return rho1 * o1 * o1 / q(o1, c1) + rho2 * o2 * o2 / q(o2, c2)

    w = k * (rho1 * U1 + rho2 * U2) / (rho1 + rho2) + 1j * sig0
    for _ in range(100):
        h = 1e-7 * (1.0 + abs(w))
        dw = -f(w) * h / (f(w + h) - f(w))
        w = w + dw
        if abs(dw) < 1e-13 * abs(w):
            break
    else:
        raise ValueError("vortex_sheet_rate: Newton's method did not converge (supersonic sheet? "
                         "then no unstable root exists)")
    if not w.imag > 1e-9 * k * abs(dv):
        raise ValueError(f"vortex_sheet_rate: no growing root (omega = {w}); the sheet is stable "
                         "at this Mach number")
    return float(w.imag)


def interface_gap(y, H, interfaces=(0.25, 0.75), n_below=None, n_above=None, box_width=1.0):
    """The "gap of particles" at a flat interface as a number: the particle deficit within H.

    With w(s) = (1 - (s / H)^2)^2 for |s| < H (a smooth window of half-width H, H the median
    support radius of the particles), the deficit at an interface y_I is

        gap = 1 - sum_i w(y_i - y_I) / [box_width (n_below + n_above) int_0^H w ds],

    n_below / n_above the particle number densities (particles per unit area) of the two layers
    far from it; 0 for the initial lattices (rows cell-centred on either side, the midpoint
    rule), > 0 when particles have moved away from the interface (the talk's "strange-looking
    gap of particles at the two-fluid boundary"), < 0 when they crowd onto it.  The mean over
    ``interfaces`` is returned.  The window is even in y - y_I, so a small sinusoidal
    displacement eta of the interface changes it at second order in eta / H only.

    Parameters
    ----------
    y : (N,) heights; H : (N,) support radii (or a scalar)
    n_below, n_above : number densities below / above the first interface (above / below the
        second, the layers of the sharp KH alternate)
    """
    y = np.asarray(y, dtype=float).ravel()
    Hs = float(np.median(np.asarray(H, dtype=float)))
    if not (np.all(np.isfinite(y)) and np.isfinite(Hs) and Hs > 0):
        raise ValueError("interface_gap: y and H must be finite with H > 0 (the run blew up?)")
    if not (n_below and n_above and n_below > 0 and n_above > 0):
        raise ValueError("interface_gap: give the layers' number densities n_below, n_above > 0")
    w_int = Hs * 8.0 / 15.0                      # int_0^H (1 - (s/H)^2)^2 ds
    expected = box_width * (n_below + n_above) * w_int
    out = []
    for yi in interfaces:
        s = (y - yi + 0.5) % 1.0 - 0.5           # periodic distance in the unit box
        a = np.abs(s) < Hs
        w = (1.0 - (s[a] / Hs) ** 2) ** 2
        out.append(1.0 - w.sum() / expected)
    return float(np.mean(out))


def mode_metric(problem, state, t):
    """``{"M": mode amplitude}`` of a state (V_i = m_i / rho_i; :func:`mode_amplitude`)."""
    s = state_arrays(state)
    for k in ("x", "v", "m", "rho"):
        if k not in s:
            raise ValueError(f"the KH mode amplitude needs state.{k}")
    lo = problem.box.lo
    return {"M": mode_amplitude(s["x"][:, 0] - lo[0], s["x"][:, 1] - lo[1], s["v"][:, 1],
                                s["m"] / s["rho"], box_height=float(problem.box.length[1]))}


def _extrude(x2, layers, dz):
    """2D positions -> 3D slab of ``layers`` copies at z = (k + 1/2) dz."""
    z = (np.arange(layers) + 0.5) * dz
    return np.concatenate([np.column_stack([x2, np.full(len(x2), zk)]) for zk in z])


def _mcnally(n, lattice, rho1, rho2, u1, u2, L, amp):
    y_rows, total = stretched_rows(n, rho1, rho2, L)
    i = np.arange(n)
    xs = []
    for j, yj in enumerate(y_rows):
        shift = 0.5 * (j % 2) if lattice == "hex" else 0.0
        xs.append(np.column_stack([np.mod((i + 0.5 + shift) / n, 1.0), np.full(n, yj)]))
    x = np.concatenate(xs)
    rho, vx = mcnally_profile(x[:, 1], rho1, rho2, u1, u2, L)
    v = np.column_stack([vx, amp * np.sin(4.0 * np.pi * x[:, 0])])
    m = total / (n * n)
    info = dict(mu_total=total, row_spacing_min=float(np.min(np.diff(y_rows))),
                row_spacing_max=float(np.max(np.diff(y_rows))))
    return x, v, rho, m, info


def _sharp_layer_counts(n, contrast):
    """Counts (per row, rows) of the dense layer: rows cell-centred in the layer of height 1/2."""
    target = contrast * n * (n // 2)
    best = None
    base = int(round(n * np.sqrt(contrast)))
    for nx in range(max(1, base - 3), base + 4):
        ny = max(1, int(round(target / nx)))
        key = (abs(nx * ny / target - 1.0), abs(2 * ny / nx - 1.0))
        if best is None or key < best[0]:
            best = (key, nx, ny)
    return best[1], best[2]


#: interface displacement of the sharp variant's eigenmode seed (k eta = 0.025)
ETA_DEFAULT = 0.002
#: the two interfaces of the sharp variant (dense layer between them)
SHARP_INTERFACES = (0.25, 0.75)


def sheet_eigenmode(x, y, eta, contrast, k=4.0 * np.pi, u_out=0.5, u_in=-0.5,
                    interfaces=SHARP_INTERFACES):
    """Displacement and velocity of the growing vortex-sheet eigenmode at both interfaces.

    Incompressible linear theory (docs/kh-sharp.md): an interface at y_I displaced by
    eta cos(k x) moves the fluid on each side with the potential displacement
    xi = Re[eta e^{ikx} e^{-k|d|} (-i sgn d, 1)], d = y - y_I (periodic), and velocity
    v = Re[-i Omega_s xi] and pressure p' = Re[rho_s Omega_s^2 chi] (linearised Bernoulli, chi the
    displacement potential, xi = grad chi), Omega_s = omega - k U_s on side s, where
    omega = k (rho_o U_o + rho_i U_i)/(rho_o + rho_i) + i sigma is the growing root of
    rho_o Omega_o^2 + rho_i Omega_i^2 = 0 (sigma of :func:`vortex_sheet_rate`).  The modes of
    the two interfaces are added (their coupling through the layer is O(e^{-k/2}) = 0.2%).

    Returns
    -------
    xi (N, 2), v (N, 2), p (N,) : displacement to add to the positions, velocity to add to the
    shear, pressure to add to p0 (continuous across each interface by the dispersion relation)
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    rho_o, rho_i = 1.0, float(contrast)
    sig = vortex_sheet_rate(k, u_out - u_in, rho_o, rho_i)
    omega = k * (rho_o * u_out + rho_i * u_in) / (rho_o + rho_i) + 1j * sig
    inside = (y > interfaces[0]) & (y < interfaces[1])
    Om = np.where(inside, omega - k * u_in, omega - k * u_out)
    rho = np.where(inside, rho_i, rho_o)
    xi = np.zeros((x.size, 2))
    v = np.zeros((x.size, 2))
    p = np.zeros(x.size)
    for yi in interfaces:
        d = (y - yi + 0.5) % 1.0 - 0.5
        a = eta * np.exp(-k * np.abs(d)) * np.exp(1j * k * x)
        ax = -1j * np.sign(d) * a
        xi[:, 0] += ax.real
        xi[:, 1] += a.real
        v[:, 0] += (-1j * Om * ax).real
        v[:, 1] += (-1j * Om * a).real
        p += (rho * Om * Om * (-np.sign(d) / k) * a).real
    return xi, v, p


def _sharp(n, contrast, amp, sigma, seed="gaussian", eta=None):
    if n % 4:
        raise ValueError(f"n={n}: the sharp KH needs n a multiple of 4 (rows per layer n/2 even "
                         "halves), e.g. 64")
    rows_out = n // 2                          # n/4 rows in each outer quarter
    nxi, nyi = _sharp_layer_counts(n, contrast)
    dy_out, dy_in = 0.5 / rows_out, 0.5 / nyi
    yo = np.concatenate([(np.arange(n // 4) + 0.5) * dy_out,
                         0.75 + (np.arange(n // 4) + 0.5) * dy_out])
    yi = 0.25 + (np.arange(nyi) + 0.5) * dy_in
    Xo, Yo = np.meshgrid((np.arange(n) + 0.5) / n, yo, indexing="ij")
    Xi, Yi = np.meshgrid((np.arange(nxi) + 0.5) / nxi, yi, indexing="ij")
    x = np.concatenate([np.column_stack([Xo.ravel(), Yo.ravel()]),
                        np.column_stack([Xi.ravel(), Yi.ravel()])])
    inside = np.concatenate([np.zeros(Xo.size, bool), np.ones(Xi.size, bool)])
    m = 0.5 / (n * rows_out)                   # rho_out = 1 exactly
    rho_in = m * nxi * nyi / 0.5
    rho = np.where(inside, rho_in, 1.0)
    vx = np.where(inside, -0.5, 0.5)
    yy = x[:, 1]
    info = dict(contrast=float(rho_in), counts_inside=[int(nxi), int(nyi)],
                counts_outside=[int(n), int(rows_out)], n_inside=int(inside.sum()),
                number_density=[float(n * rows_out / 0.5), float(nxi * nyi / 0.5)], seed=seed)
    if seed == "eigenmode":
        xi, dv, dp = sheet_eigenmode(x[:, 0], yy, eta, rho_in)
        x = np.mod(x + xi, 1.0)
        return x, np.column_stack([vx, np.zeros_like(vx)]) + dv, rho, m, {**info, "eta": eta,
                                                                          "dp": dp}
    vy = amp * np.sin(4.0 * np.pi * x[:, 0]) * (np.exp(-(yy - 0.25) ** 2 / (2 * sigma ** 2))
                                                + np.exp(-(yy - 0.75) ** 2 / (2 * sigma ** 2)))
    return x, np.column_stack([vx, vy]), rho, m, info


def build(dim=2, n=None, variant="mcnally", contrast=2.0, lattice="square", p0=None, gamma=None,
          amp=None, t_end=None, layers=LAYERS_3D, rho1=1.0, rho2=2.0, u1=0.5, u2=-0.5, L=0.025,
          seed="gaussian", eta=None):
    """Kelvin-Helmholtz instability (module docstring).

    Parameters
    ----------
    dim : int
        2, or 3 (the 2D set extruded into a periodic slab of ``layers`` layers of spacing 1/n).
    n : int, optional
        Particles per row and number of rows ("n x n equivalent"; default 64). The sharp variant
        needs a multiple of 4.
    variant : {"mcnally", "sharp"}
    contrast : float
        Sharp variant: density of the middle layer over the outer one (2 or 10).
    lattice : {"square", "hex"}
        McNally variant: rows aligned, or every other row shifted by half a spacing.
    p0, gamma, amp : float, optional
        Pressure (2.5), ratio of specific heats (5/3), seed amplitude (0.01 McNally, 0.1 sharp).
    t_end : float, optional
        Default end time (2.0 McNally, 2.0 sharp).
    layers : int
        z-layers in 3D.
    rho1, rho2, u1, u2, L : float
        McNally profile parameters (1, 2, 0.5, -0.5, 0.025).
    seed : {"gaussian", "eigenmode"}
        Sharp variant: the v_y bump of the pictures (default), or the growing eigenmode of the
        vortex sheet (:func:`sheet_eigenmode`: positions displaced, velocities perturbed) for
        growth-rate measurements (docs/kh-sharp.md).
    eta : float, optional
        Interface displacement of the eigenmode seed (default ``ETA_DEFAULT`` = 0.002, k eta = 0.025).

    Returns
    -------
    meshless.problems.Problem
        ``metrics`` holds ``mode`` (-> ``M``); no exact reference (``reference`` is None); the
        grid reference is :func:`grid_reference` (pyro, :mod:`meshless.reference.grid`).
    """
    if dim not in (2, 3):
        raise ValueError(f"dim={dim!r}: the KH test is 2D (or a 3D slab, dim=3)")
    if variant not in ("mcnally", "sharp"):
        raise ValueError(f"variant={variant!r}: choose 'mcnally' (smooth, McNally et al. 2012) "
                         "or 'sharp'")
    if lattice not in ("square", "hex"):
        raise ValueError(f"lattice={lattice!r}: choose 'square' or 'hex'")
    n = N_DEFAULT if n is None else int(n)
    if n < 8 or (lattice == "hex" and n % 2):
        raise ValueError(f"n={n} must be >= 8 (and even for lattice='hex'), e.g. 64 or 128")
    p0 = MCNALLY["p0"] if p0 is None else float(p0)
    gamma = MCNALLY["gamma"] if gamma is None else float(gamma)
    if not (p0 > 0 and gamma > 1):
        raise ValueError(f"need p0 > 0 and gamma > 1; got p0={p0}, gamma={gamma}")
    if variant == "mcnally":
        amp = MCNALLY["amp"] if amp is None else float(amp)
        if not (rho1 > 0 and rho2 > 0 and L > 0):
            raise ValueError(f"rho1={rho1}, rho2={rho2}, L={L} must be positive")
        x, v, rho, m, info = _mcnally(n, lattice, rho1, rho2, u1, u2, L, amp)
        desc = (f"smooth Kelvin-Helmholtz (McNally, Lyra & Passy 2012), {n} x {n} equal masses "
                "on a y-stretched lattice")
        extra = dict(rho1=rho1, rho2=rho2, u1=u1, u2=u2, L=L, lattice=lattice)
    else:
        amp = 0.1 if amp is None else float(amp)
        contrast = float(contrast)
        if not contrast > 1:
            raise ValueError(f"contrast={contrast!r} must be > 1 (e.g. 2 or 10)")
        if seed not in ("gaussian", "eigenmode"):
            raise ValueError(f"seed={seed!r}: choose 'gaussian' (the pictures' v_y bump) or "
                             "'eigenmode' (the growing vortex-sheet mode, for growth rates)")
        eta = ETA_DEFAULT if eta is None else float(eta)
        if seed == "eigenmode" and not (np.isfinite(eta) and 0 < eta < 0.05):
            raise ValueError(f"eta={eta!r}: the eigenmode's interface displacement must be in "
                             "(0, 0.05) (linear: k eta << 1), e.g. 0.1 / n")
        x, v, rho, m, info = _sharp(n, contrast, amp, 0.05 / np.sqrt(2.0), seed, eta)
        desc = f"sharp Kelvin-Helmholtz, density contrast {info['contrast']:.4g}, n = {n}"
        extra = dict(contrast_requested=contrast)
    box = Box([0.0] * dim, [1.0, 1.0] + ([layers / n] if dim == 3 else []), periodic=True)
    if dim == 3:
        k = len(x)
        x = _extrude(x, int(layers), 1.0 / n)
        v = np.column_stack([np.tile(v, (layers, 1)), np.zeros(k * layers)])
        rho = np.tile(rho, layers)
        m = m / n                               # mass of a cell of thickness 1/n
    dp = info.pop("dp", 0.0)
    if dim == 3 and np.ndim(dp):
        dp = np.tile(dp, layers)
    u = (p0 + dp) / ((gamma - 1.0) * rho)
    params = dict(n=n, dim=dim, variant=variant, p0=p0, gamma=gamma, amp=amp,
                  n_particles=int(len(x)), mass=float(m), layers=int(layers) if dim == 3 else None,
                  grid_reference="meshless.problems.kh.grid_reference", **extra, **info)
    return Problem(name="kh", dim=dim, box=box, x=x, v=v, m=np.full(len(x), m), u=u, gamma=gamma,
                   t_end=2.0 if t_end is None else float(t_end), reference=None, params=params,
                   rho=rho, metrics={"mode": mode_metric}, description=desc)


# ------------------------------------------------------------------ the grid reference (pyro)

#: resolutions of the pyro reference that ship with the package (meshless/reference/data)
GRID_SHIPPED = (128, 192)
#: the pair whose M(t) agree within 2% up to t = 1.5 (measured: 1.83% at t = 1.27)
GRID_CONVERGED_PAIR = (128, 192)
#: times of the stored density maps, and the end of the stored curve
GRID_MAP_TIMES = (1.0, 1.5, 2.0)
GRID_T_END = 2.0
#: the file stem of the cached references (``kh_mcnally_compressible_n128.npz``)
GRID_NAME = "kh_mcnally"


def mcnally_state(x, y, **params):
    """The McNally et al. (2012) initial state at points: ``(rho, v_x, v_y, p)`` (module
    docstring; v_y = amp sin(4 pi x), p = p0 uniform), the point profile the pyro adapter
    averages over its cells (:func:`meshless.reference.grid.cell_averages`).

    ``params``: any of :data:`MCNALLY` (rho1, rho2, u1, u2, L, p0, amp)."""
    q = {**MCNALLY, **params}
    rho, vx = mcnally_profile(y, q["rho1"], q["rho2"], q["u1"], q["u2"], q["L"])
    return rho, vx, q["amp"] * np.sin(4.0 * np.pi * x), np.full(np.shape(y), q["p0"], float)


def run_grid(resolution, solver=None, t_end=GRID_T_END, map_times=GRID_MAP_TIMES, threads=1,
             cfl=None, options=None, progress=False):
    """One pyro run of the McNally KH test (:func:`meshless.reference.grid.run_pyro` with
    :func:`mcnally_state`, gamma = 5/3 and the mode amplitude :func:`mode_amplitude` of the
    cells, V_i = the cell area)."""
    from meshless.reference import grid
    return grid.run_pyro(resolution, mcnally_state, mode_amplitude, MCNALLY["gamma"], t_end,
                         map_times=map_times, solver=solver or grid.DEFAULT_SOLVER,
                         threads=threads, cfl=cfl, options=options, progress=progress,
                         label="mcnally_kh")


def grid_reference(resolution=256, t_out=None, solver=None, compute=True):
    """The pyro reference of the McNally KH test at ``resolution`` cells per side: M(t) on a
    0.01 grid and density maps at :data:`GRID_MAP_TIMES` (shipped at :data:`GRID_SHIPPED`,
    else cached, else computed with pyro when ``compute``; see
    :func:`meshless.reference.grid.reference` for the returned dict and the errors)."""
    from meshless.reference import grid
    return grid.reference(GRID_NAME, resolution,
                          run=lambda n, s: run_grid(n, solver=s), t_out=t_out,
                          solver=solver or grid.DEFAULT_SOLVER, compute=compute,
                          shipped=GRID_SHIPPED)


def grid_convergence(resolutions=GRID_CONVERGED_PAIR, t_max=1.5, solver=None, compute=False):
    """max_{t <= t_max} |M_a - M_b| / M_b between the grid references at two resolutions
    (:func:`meshless.reference.grid.convergence`; b the finer)."""
    from meshless.reference import grid
    a, b = sorted(int(r) for r in resolutions)
    return grid.convergence(grid_reference(a, solver=solver, compute=compute),
                            grid_reference(b, solver=solver, compute=compute), t_max)


def main(argv=None):
    """``python -m meshless.problems.kh --resolution 128 192 [--ship]``: run pyro on the
    McNally test and store the references (``--ship``: into the package data folder, else the
    user cache). Single-threaded, 128: 622 steps, 192: 1250 steps, 251 CPU s."""
    import argparse

    from meshless.reference import grid
    ap = argparse.ArgumentParser(prog="python -m meshless.problems.kh",
                                 description="Regenerate the pyro references of the McNally KH "
                                             "test (meshless.reference.grid).")
    ap.add_argument("--resolution", type=int, nargs="+", default=list(GRID_SHIPPED))
    ap.add_argument("--solver", default=grid.DEFAULT_SOLVER)
    ap.add_argument("--ship", action="store_true",
                    help="write into the package data folder (else the user cache)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    folder = grid.data_dir() if args.ship else grid.cache_dir()
    for n in args.resolution:
        res = run_grid(n, solver=args.solver, threads=args.threads, progress=True)
        path = grid.save(folder / grid.file_name(GRID_NAME, n, args.solver), res)
        print(f"n={n}: {res['steps']} steps, {res['cpu_s']:.0f} CPU s, M(1) = "
              f"{np.interp(1.0, res['t'], res['M']):.5f}, M(1.5) = "
              f"{np.interp(1.5, res['t'], res['M']):.5f} -> {path}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
