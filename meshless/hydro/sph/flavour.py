r"""The (Z, y) family as compiled hooks: how Z and y are obtained, the end of the density loop,
and one evaluation both engines call.

A member of the family is a weight Z_i and a way to get y_i (Saitoh & Makino 2013, ApJ 768,
44, sec. 2; talk eqs. 4-12).  ``zmode`` says which way:

========== ============================================================ ===================
zmode      Z_i, y_i                                                     schemes
========== ============================================================ ===================
Z_HOOK     Z_i = weight(zkind, zprm, m_i, u_i), y = sum                  ssph, ssph-ac, disph
Z_GIVEN    Z given (a Python ``weights``), y = sum                      user schemes
Z_RELAX    E_i = weight(...); Z by under-relaxation, y = sum            ydisph (talk eq. 8)
Z_VOLUME   Z = V (an evolved field), y = 1, no grad-h                   ve (talk eqs. 9-11)
Z_PSEUDO   Z given (constant), y an evolved field, no grad-h            spsph
========== ============================================================ ===================

:func:`density_stage` forms Z and y (and for ``Z_RELAX`` runs the relaxation), then the
density loop of :func:`meshless.hydro.sph.volume_element._density` gives the grad-h sums and
div v / curl v; :func:`evaluate` adds the end of the density loop (grad-h factor g_i, rho_i =
m_i y_i / Z_i, p_i and c_i from the compiled EOS :func:`meshless.hydro.eos.pressure_sound`,
the Balsara factor), the force loop (:func:`~meshless.hydro.sph.volume_element._force`) and
the end of the force loop (dV_i/dt, the viscosity switch rate, dH/dt, the rate of an evolved
y).  The Python step (``ZYScheme.evaluate``) and the compiled step loop call the same two
functions, so there is one copy of every equation of the family.

The hooks are selected by kind (``zkind``, ``zmode``), not passed as functions: numba cannot
cache a function that takes another compiled function as an argument (it would recompile the
whole evaluation in every process), so the hooks a compiled step can call are those compiled
here.  A scheme with another Z writes a Python ``weights`` and runs through the same compiled
evaluation with Z given (``Z_GIVEN``), on the Python step.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from meshless.hydro.eos import pressure_sound
from meshless.hydro.stages import BAD_Z, BAD_ZY, OK, h_rate
from meshless.hydro.sph.volume_element import _density, _force
from meshless.hydro.viscosity import balsara, switch_rate

Z_HOOK, Z_GIVEN, Z_RELAX, Z_VOLUME, Z_PSEUDO = range(5)


# ------------------------------------------------------------------ the weights (per particle)
#: ``zkind`` of :func:`weight`: Z = m (standard SPH, Springel & Hernquist 2002); Z = prm[0] m u
#: (prm[0] = gamma - 1: DISPH, Saitoh & Makino 2013 eq. 4-5); Z = prm[0] m^prm[1] u^prm[2]
Z_MASS, Z_THERMAL, Z_POWER = range(3)


@njit(cache=True, inline="always")
def weight(zkind, prm, m, u):
    """Z_i of one particle (the weight hook; ``zkind`` selects the formula)."""
    if zkind == Z_MASS:
        return m
    if zkind == Z_THERMAL:
        return prm[0] * m * u
    return prm[0] * m ** prm[1] * u ** prm[2]


@njit(cache=True, parallel=True)
def weights(zkind, zprm, m, u, Z):
    """Z_i = weight(zkind, zprm, m_i, u_i) for every particle (in place)."""
    for i in prange(m.shape[0]):
        Z[i] = weight(zkind, zprm, m[i], u[i])


# ------------------------------------------------------------------ density stage
@njit(cache=True, inline="always")
def warm_scale(E, H, pE, pH):
    """E^pE H^pH, how ydisph's warm start scales with a particle's E and H (``density_stage``).

    pE = 1, pH = 0 (``warm="last"``): Z^0 = E (Z/E)_last, exactly (no pow is taken). pE =
    alpha, pH = d (1 - alpha) (``warm="predict"``): the local fixed point. For a Z smooth on
    the kernel scale, y = Z n with n the number density, and Z = E y^(1 - 1/alpha) gives
    Z = E^alpha n^(alpha - 1); the H solve makes H^d n constant, so Z / (E^alpha H^(d (1 -
    alpha))) is what a particle carries from one evaluation to the next (docs/hydro.md,
    "What the warm start leaves")."""
    if pE == 1.0 and pH == 0.0:
        return E
    return E ** pE * H ** pH


@njit(cache=True, parallel=True)
def relax_update(a, w, om, Ea, Z, y, ym, dy):
    """One pass of ydisph's relaxation after its y (``density_stage``): the next iterate of
    every particle into ``dy`` (scratch until the last density pass), from the Richardson step
    Z (1 - w) + w E^alpha (Z / y)^(1 - alpha) and, with om != 1, the Chebyshev combination with
    the iterate before (``ym``). Returns (max_i |Z^{k+1} - Z^k| / Z^k over the finite changes,
    the number of particles whose change is not finite). Each particle is independent and the
    residual is a maximum, so the rows run in parallel with the serial result bitwise."""
    res = 0.0
    nbad = 0
    for i in prange(Z.shape[0]):
        if a == 1.0:
            g = Ea[i]
        else:
            g = Ea[i] * (Z[i] / y[i]) ** (1.0 - a)
        zr = (1.0 - w) * Z[i] + w * g      # the Richardson step
        if not zr > 0.0:            # over-relaxation (w > 1) overshot zero: plain step
            zr = g
        r = abs(zr - Z[i]) / Z[i]
        zn = zr if om == 1.0 else om * zr + (1.0 - om) * ym[i]
        if not zn > 0.0:            # the Chebyshev step overshot zero: Richardson's
            zn = zr
        if np.isfinite(r):
            res = max(res, r)
        else:
            nbad += 1
        dy[i] = zn
    return res, nbad


@njit(cache=True)
def density_stage(zkind, zprm, zmode, x, v, u, H, m, Zt, Zin, yin, ratio, relax, indptr,
                  indices, L, per, kid, dmode, Z, y, dy, yt, dyts, divv, curl, ym, dwp, E,
                  stats):
    """Z and y of every particle, and the density loop's sums (module docstring).

    ``dmode`` is the density loop's mode (1: grad-h sums and the mass density, 2: also div v
    and |curl v|).  ``relax`` = (alpha, w, tol, max_iter, sigma, pE, qH) of ``Z_RELAX``: with
    E_i = weight(m_i, u_i) and the warm start Z^0_i = c_i E_i^pE H_i^(qH d) from the stored
    c_i = Z_i / (E_i^pE H_i^(qH d)) of the last evaluation (``ratio``; c_i <= 0: no last
    evaluation, Z^0 = E), Z^{k+1} = (1 - w) Z^k + w E^alpha (Z^k / y^k)^(1 - alpha), y^k =
    sum_j Z^k_j W_ij (a
    particle whose over-relaxed iterate would not be positive takes w = 1 that once), until
    max_i |Z^{k+1} - Z^k| / Z^k < tol; the last (Z^k, y^k) are used, so y is the kernel sum
    of the Z it goes with (talk eq. 8; ``YDISPH`` docstring).  ``stats`` receives (iterations,
    residual, constraint = max_i |sum_j V_j W_ij - 1| for ``Z_VOLUME``, 1.0 when the
    relaxation stopped at max_iter).  Returns (status, particle).
    """
    n = m.shape[0]
    stats[0] = 0.0
    stats[1] = 0.0
    stats[2] = np.nan
    stats[3] = 0.0
    if zmode == Z_HOOK or zmode == Z_RELAX:
        weights(zkind, zprm, m, u, Z)
    else:
        Z[:] = Zin
    if zmode == Z_RELAX:
        a, w, tol, kmax, sig = relax[0], relax[1], relax[2], int(relax[3]), relax[4]
        pE, pH = relax[5], relax[6] * x.shape[1]
        E[:] = Z
        for i in range(n):
            if ratio[i] > 0.0:
                Z[i] = ratio[i] * warm_scale(E[i], H[i], pE, pH)
        Ea = yt                             # E^alpha, fixed over the passes (yt is scratch
        for i in range(n):                  # until the last pass below)
            Ea[i] = E[i] if a == 1.0 else E[i] ** a
        res = np.inf
        k = 0
        converged = False
        om = 1.0                            # the Chebyshev weight omega_k (1: plain Richardson)
        for k in range(1, kmax + 1):
            # the first pass stores the kernel values w_ij in dwp (free until the last pass
            # below), the others only sum Z_j w_ij (a caller without the buffer: all evaluate)
            _density(x, v, H, Z, Zt, m, indptr, indices, L, per, kid,
                     0 if k == 1 or dwp.shape[0] == 0 else -1, y, dy, yt, dyts, divv, curl, ym,
                     dwp)
            res, nbad = relax_update(a, w, om, Ea, Z, y, ym, dy)
            if nbad > 0:
                stats[0] = k
                return BAD_Z, -1
            if res < tol:
                converged = True
                break
            if sig > 0.0:                   # Chebyshev semi-iteration: keep Z^k as Z^(k-1)
                ym[:] = Z
                om = 2.0 / (2.0 - sig * sig) if k == 1 else 4.0 / (4.0 - sig * sig * om)
            Z[:] = dy
        stats[0] = k
        stats[1] = res
        stats[3] = 0.0 if converged else 1.0
    # the last pass: after a relaxation whose first pass stored w and w' (dwp of two entries
    # per pair), read them rather than evaluate the kernel again (the same sums bitwise)
    last = dmode + 2 if zmode == Z_RELAX and dwp.shape[0] >= 2 * indices.shape[0] > 0 else dmode
    _density(x, v, H, Z, Zt, m, indptr, indices, L, per, kid, last, y, dy, yt, dyts, divv,
             curl, ym, dwp)
    if zmode == Z_RELAX:
        for i in range(n):
            ratio[i] = Z[i] / warm_scale(E[i], H[i], pE, pH)
    if zmode == Z_VOLUME:
        c = 0.0
        for i in range(n):
            d = abs(y[i] - 1.0)
            if d > c:
                c = d
            y[i] = 1.0
        stats[2] = c
    elif zmode == Z_PSEUDO:
        y[:] = yin
    for i in range(n):
        if not (Z[i] > 0.0 and y[i] > 0.0):
            return BAD_ZY, i
    return OK, -1


# ------------------------------------------------------------------ one evaluation
@njit(cache=True, parallel=True)
def end_density(zmode, dim, H, m, u, Z, y, dy, yt, dyts, divv, curl, ap, ekind, eprm,
                use_balsara, g, rho, p, c, aeff, A):
    """The end of the density loop: g_i (docs/hydro.md eq. G; 0 for an evolved y or V), rho_i
    = m_i y_i / Z_i, p_i and c_i from the EOS at the predicted u_i, alpha_i times the Balsara
    factor (:func:`meshless.hydro.viscosity.balsara`), A_i = p_i / y_i^2."""
    for i in prange(m.shape[0]):
        if zmode == Z_VOLUME or zmode == Z_PSEUDO:
            g[i] = 0.0
        else:
            k = H[i] / (dim * yt[i])
            g[i] = k * dy[i] / (1.0 + k * dyts[i])
        rho[i] = m[i] * y[i] / Z[i]
        p[i], c[i] = pressure_sound(ekind, eprm, rho[i], u[i])
        aeff[i] = balsara(ap[i], divv[i], curl[i], c[i], H[i]) if use_balsara else ap[i]
        A[i] = p[i] / (y[i] * y[i])


@njit(cache=True, parallel=True)
def end_force(zmode, Z, y, sv, dY, alpha_y, ap, divv, c, H, switch, amin, amax, ell, dV, dalpha,
              rate):
    """The end of the force loop: dV_i/dt = (Z_i / y_i^2) sv_i (the kinematic volume rate of
    :func:`meshless.hydro.sph.volume_element.forces`), the Morris & Monaghan switch rate at
    the predicted alpha, and for ``Z_PSEUDO`` the pseudo-density rate
    dy_i/dt = -dV_i y_i^2 / Z_i + D_i (continuity plus the diffusion D of
    docs/methods/spsph.md)."""
    for i in prange(Z.shape[0]):
        dV[i] = sv[i] * Z[i] / (y[i] * y[i])
        dalpha[i] = switch_rate(ap[i], divv[i], c[i], H[i], amin, amax, ell) if switch else 0.0
        if zmode == Z_PSEUDO:
            r = -dV[i] * y[i] * y[i] / Z[i]
            if alpha_y > 0.0:
                r = r + dY[i]
            rate[i] = r


#: the flavour's settings as the compiled passes take them (``ZYScheme.config``)
ZYConfig = namedtuple("ZYConfig", "zkind zprm zmode kid dmode ekind eprm beta alpha_u alpha_y "
                      "use_balsara av_mass switch amin amax ell relax")
#: the per-particle arrays one evaluation writes (each (N,), F (N, dim), stats (4,))
ZYWork = namedtuple("ZYWork", "Z y dy yt dyts divv curl ym E g rho p c aeff A F dU sv vsig dytf "
                    "dY dV dalpha dH rate stats")


def work_arrays(n, dim):
    """Fresh :data:`ZYWork` buffers for n particles."""
    e = np.empty
    return ZYWork(*(e((n, dim)) if k == "F" else e(4) if k == "stats" else e(n)
                    for k in ZYWork._fields))


@njit(cache=True)
def evaluate(cfg, x, v, u, H, m, Zt, aux, ap, pairs, w):
    """Every rate of the (Z, y) family at one state (x, v, u, alpha = ap, H solved): Z, y
    (:func:`density_stage`), the end of the density loop, the force loop (pressure,
    viscosity, conductivity ``alpha_u``, y diffusion ``alpha_y``), the end of the force loop
    and dH/dt (:func:`meshless.hydro.stages.h_rate`), all written into the :data:`ZYWork`
    ``w``: F = m dv/dt, dU = m du/dt, vsig the signal speed of the time step.  ``cfg`` is a
    :data:`ZYConfig`, ``aux`` = (Z given, y given, warm-start ratio) of the modes that read
    them (``ZYScheme.inputs``), ``pairs`` a :data:`meshless.hydro.pairkernels.Pairs`.  Returns
    (status, particle): ``OK``, ``BAD_ZY`` (Z or y not positive), ``BAD_Z`` (the relaxation
    went non-finite)."""
    dim = x.shape[1]
    Zin, yin, ratio = aux
    # arrays leave their tuples here: the passes write them inside prange loops
    Z, y, dy, yt, dyts, divv, curl, ym = w.Z, w.y, w.dy, w.yt, w.dyts, w.divv, w.curl, w.ym
    g, rho, p, c, aeff, A, F, dU, sv = w.g, w.rho, w.p, w.c, w.aeff, w.A, w.F, w.dU, w.sv
    vsig, dytf, dY, dV, dalpha, dH, rate = w.vsig, w.dytf, w.dY, w.dV, w.dalpha, w.dH, w.rate
    indptr, indices, tr, dwp, mir, L, per = (pairs.indptr, pairs.indices, pairs.tr, pairs.dwp,
                                             pairs.mir, pairs.L, pairs.per)
    code, i = density_stage(cfg.zkind, cfg.zprm, cfg.zmode, x, v, u, H, m, Zt, Zin, yin, ratio,
                            cfg.relax, indptr, indices, L, per, cfg.kid, cfg.dmode, Z, y, dy, yt,
                            dyts, divv, curl, ym, dwp, w.E, w.stats)
    if code != OK:
        return code, i
    end_density(cfg.zmode, dim, H, m, u, Z, y, dy, yt, dyts, divv, curl, ap, cfg.ekind, cfg.eprm,
                cfg.use_balsara, g, rho, p, c, aeff, A)
    rho_av = ym if cfg.av_mass else rho
    _force(x, v, m, u, H, Z, Zt, g, A, rho_av, c, aeff, indptr, indices, L, per, cfg.kid,
           cfg.beta, cfg.alpha_u, p, F, dU, sv, vsig, dytf, y, cfg.alpha_y, dY, dwp, tr, mir)
    end_force(cfg.zmode, Z, y, sv, dY, cfg.alpha_y, ap, divv, c, H, cfg.switch, cfg.amin,
              cfg.amax, cfg.ell, dV, dalpha, rate)
    h_rate(H, dim, yt, dytf, dyts, dH)
    return OK, -1
