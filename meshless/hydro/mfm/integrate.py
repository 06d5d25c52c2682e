r"""MFM's own time step: kick-drift-kick on the conserved variables, with a cold-flow entropy floor.

The scheme's :meth:`~meshless.hydro.mfm.scheme.MFM.step` hook calls :func:`step` (the engine's
leapfrog on (v, u) stays available as ``integrator="leapfrog"``). Choices and measurements:
docs/methods/mfm.md, sect. 3.

**Conserved variables** (Hopkins 2015 sect. 2.5-2.6; SWIFT's ``hydro_kick_extra`` with
``GIZMO_TOTAL_ENERGY``): a particle carries momentum m_i v_i and total energy
E_i = m_i (u_i + v_i^2/2), and every kick adds the face fluxes of the last evaluation,

    m_i v_i  += (dt/2) (F_i + m_i a_ext,i),        F_i = -sum_j P*_ij A_ij,
    E_i      += (dt/2) (dE_i + m_i a_ext,i . vbar_i), dE_i = -sum_j F_E,ij,

vbar_i the mean of the velocities before and after the kick (the work of the external force
is the change of kinetic energy it makes, so it never touches u). F_E,ij = -F_E,ji bitwise
(canonical pair order in both rows), so sum_i E_i changes by round-off only: total energy is
conserved to round-off at any time step, not to O(dt^2) as with the (v, u) leapfrog (measured
on planar Noh at cfl 0.3: 4e-16 instead of 4.5e-3; docs/methods/mfm.md). The step is the KDK
of the engine (Springel 2005 sec. 4): half kick, drift x += v dt, evaluate at the drifted x
with the predicted v + a dt/2 and u (GIZMO evaluates the faces at its predicted ``VelPred``,
``InternalEnergyPred`` the same way; its half-step face extrapolation
``DO_HALFSTEP_FOR_MESHLESS_METHODS`` is switched off in the public code), half kick. The
internal energy is kept as u_E = E/m - v^2/2, updated as
u_E += (dt/2) (dE_i/m_i - a_hydro,i . vbar_i) (the same number, without the cancellation of
two large terms in a cold flow).

**Cold flows** (Ryu et al. 1993, ApJ 414, 1; Bryan et al. 1995, Comput. Phys. Commun. 89,
149, the "dual energy" of ENZO; GIZMO's ``ENERGY_ENTROPY_SWITCH`` criterion
0.005 (e_th + e_kin) > e_th and its gravity form): where the thermal energy is a tiny
difference of large energies, the energy equation can drive u_E below the adiabat or below
zero (the cylindrical Noh edge, the Keplerian disc, Mach ~ 1000). Each particle also keeps its
entropy function A_i = P_i / rho_i^gamma (Springel & Hernquist 2002), constant in adiabatic
flow. A particle is in *entropy mode* when

    u_E < eta e_i   and   u_E < u_A = A_i rho_i^(gamma-1) / (gamma - 1),      or  u_E <= 0,

with e_i = max(max_j |v_j - v_i|^2 / 2 over its faces, |a_ext,i| L_i) (GIZMO's
``MaxKineticEnergyNgb`` and its gravity scale m |a| h, per unit mass) and eta =
``cold_switch`` (1e-2; 0 switches the floor off except for u_E <= 0): its pressure is then
A_i rho_i^gamma (at the density of the evaluation) and its u = u_A, i.e. the entropy of a cold
particle never falls (the second law; the Riemann solver can only raise it, at a shock). Where
the energy equation is trusted (every other particle) u = u_E and A_i is reset to
(gamma - 1) u_E / rho_i^(gamma-1). The conserved E is never changed by the floor ("the
conserved energy kept", ENZO's rule): u_E goes on with the fluxes, so a floored particle that
is later shocked takes its energy from E; the energy the floor adds to the thermal one,
sum_i m_i (u_i - u_E,i), is logged as ``floor_energy`` (exactly 0 with no particle floored).
"""
from __future__ import annotations

import numpy as np

from meshless.errors import Breakdown
from meshless.hydro.external import ARRAY, NONE, compiled_form
from meshless.hydro.mfm.riemann import barotropic, pinf
from meshless.hydro.pairkernels import threads_for
from meshless.hydro.stages import finish
from meshless.hydro.state import check_inside, check_u

__all__ = ["step", "entropy_mode"]


def _kick(sim, v, uE, hdt, mv):
    """Half kick of momentum and total energy (module docstring) from the last evaluation's
    rates in ``state.extra`` (``mfm_ah`` = F/m, ``mfm_de`` = dE/m); returns (v, u_E)."""
    st = sim.state
    ex = st.extra
    ah = ex["mfm_ah"]
    v1 = v + hdt * st.a
    vbar = 0.5 * (v + v1)
    u1 = uE + hdt * (ex["mfm_de"] - np.sum(ah * vbar, axis=1))
    if not mv.all():
        v1[~mv] = v[~mv]
        u1[~mv] = uE[~mv]
    return v1, u1


def entropy_mode(sim, uE, uA, eta):
    """The particles whose pressure follows their entropy (module docstring, "cold flows"); the
    thermal energy of a stiffened gas is u - p_inf / rho (its shifted pressure's ideal-gas u)."""
    st = sim.state
    ex = st.extra
    if barotropic(sim.eos) is not None:
        return np.ones(st.n, dtype=bool)        # Tait: every particle on its isentrope
    pi = pinf(sim.eos)
    uth = uE - pi / st.rho
    bad = ~(uth > 0.0) & ~st.fixed
    if not eta > 0.0:
        return bad
    scale = ex["mfm_ekin"]
    if sim.accel is not None:
        a_ext = st.a - ex["mfm_ah"]
        L = st.V ** (1.0 / sim.dim)
        scale = np.maximum(scale, np.sqrt(np.sum(a_ext * a_ext, axis=1)) * L)
    return ((uth < eta * scale) & (uE < uA) & ~st.fixed) | bad


def _evaluate(scheme, sim, x, v, u, t):
    """The engine's evaluation stage for a scheme with its own step (the context offers no
    engine call): H from the neighbour number, the scheme's rates, the external acceleration,
    fixed particles frozen (:func:`meshless.hydro.stages.finish`); writes H, rho, p, c, V, Z, y,
    a, du, dH of the state and returns the Evaluation and the end state's (h, vsig) for the
    engine's CFL step (vsig raised to sqrt(h |a|) where the acceleration limits the step: the
    engine's dt <= cfl sqrt(h / |a|), which it applies to its own leapfrog only)."""
    st = sim.state
    n, dim = x.shape
    check_u(x, v, u, st.fixed, t, fix="lower cfl")
    try:
        st.H = sim.pairs.solve_H(x, st.H, sim.n_ngb, sim.kid, sim.Zt)
    except Breakdown as exc:
        if exc.t is None:
            exc.t = float(t)
        raise
    out = scheme.evaluate(sim, x, v, u, st.V, st.alpha_visc, t)
    bad = np.flatnonzero(~(out.c > 0.0) & ~st.fixed)
    if bad.size:
        # the shifted pressure P + p_inf of the face states is <= 0: a stiffened gas in
        # tension beyond -p_inf (a kernel density that falls at a free surface), or u <= 0
        i = int(bad[0])
        pi = pinf(sim.eos)
        raise Breakdown(f"mfm: particle {i} has P + p_inf = {float(out.P[i]) + pi:.6g} <= 0 "
                        f"(rho = {float(out.rho[i]):.6g}, u = {float(u[i]):.6g}, p_inf = {pi:g}) "
                        f"at t={float(t)!r} (x={x[i].tolist()}): its sound speed is not real. "
                        "At a free surface mfm's kernel density falls below the liquid's; use a "
                        "scheme with a free-surface treatment (efg, spsph), or lower cfl",
                        t=float(t), particle=i, quantity="P", value=float(out.P[i]))
    if sim.accel is None:
        akind, aprm, ext = NONE, np.zeros(1), np.zeros((0, dim))
    else:
        form = compiled_form(sim.accel)
        if form is not None:
            akind, aprm, ext = form[0], form[1], np.zeros((0, dim))
        else:
            akind, aprm = ARRAY, np.zeros(1)
            ext = np.ascontiguousarray(np.asarray(sim.accel(x, t), dtype=float).reshape(x.shape))
    h = np.ascontiguousarray(out.h, dtype=float)
    vsig = np.ascontiguousarray(out.vsig, dtype=float)
    a = np.empty((n, dim))
    du = np.empty(n)
    dti = np.empty(n)
    finish(np.ascontiguousarray(out.F, dtype=float), np.ascontiguousarray(out.dU),
           st.m, x, float(t), akind, aprm, ext, st.fixed, np.zeros(n), np.zeros((0, n)),
           sim.cfl, h, vsig, a, du, dti)
    ex = st.extra
    if st.fixed.any():
        ex["mfm_ah"][st.fixed] = 0.0
        ex["mfm_de"][st.fixed] = 0.0
    st.rho, st.p, st.c = out.rho, out.P, out.c
    st.V, st.Z, st.y = out.V, out.Z, out.y
    st.a, st.du, st.dH = a, du, np.zeros(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        vsig_dt = np.where(dti > 0, sim.cfl * h / dti, vsig)
    return out, h, np.maximum(vsig, vsig_dt)


def step(scheme, sim, dt):
    """One conserved-variable KDK step of size dt (module docstring); returns the diagnostics
    with the end state's ``h`` and ``vsig`` (the engine takes the next step from them)."""
    st = sim.state
    g = sim.gamma
    pi = pinf(sim.eos)
    eta = float(scheme.params["cold_switch"])
    ex = st.extra
    if "mfm_uE" not in ex:
        ex["mfm_uE"] = st.u.copy()
        bar = barotropic(sim.eos)
        ex["mfm_A"] = (g - 1.0) * (st.u - pi / st.rho) / st.rho ** (g - 1.0) if bar is None \
            else np.full(st.n, bar)
    t1 = sim.t + dt
    with threads_for(st.n):
        hdt = 0.5 * dt
        mv = ~st.fixed
        v, uE = _kick(sim, st.v, ex["mfm_uE"], hdt, mv)
        if mv.all():
            st.x = st.x + dt * v
        else:
            st.x[mv] += dt * v[mv]
        if sim.box is not None and sim.box.periodic.any():
            st.x = sim.box.wrap(st.x)
        if sim.box is not None:
            check_inside(sim.box, st.x, t1)
        # predicted state of the evaluation (the mode from the last rho: only P of the
        # entropy-mode particles is recomputed from A at the new density)
        vp, uEp = _kick(sim, v, uE, hdt, mv)
        A = ex["mfm_A"]
        uAp = A * st.rho ** (g - 1.0) / (g - 1.0) + pi / st.rho
        ent = entropy_mode(sim, uEp, uAp, eta)
        scheme._entropy_mode = (ent, A)
        up = np.where(ent, uAp, uEp)
        st.v = v
        # Newton start for H (the engine's rule)
        st.H = st.H * np.clip(1.0 + dt * st.dH / st.H, 0.8, 1.25)
        out, h, vsig = _evaluate(scheme, sim, st.x, vp, up, t1)
        v1, uE1 = _kick(sim, v, uE, hdt, mv)
        rho = st.rho
        uA = A * rho ** (g - 1.0) / (g - 1.0) + pi / rho
        ent = entropy_mode(sim, uE1, uA, eta)
        u1 = np.where(ent, uA, uE1)
        ex["mfm_A"] = np.where(ent, A, (g - 1.0) * (u1 - pi / rho) / rho ** (g - 1.0))
        ex["mfm_uE"] = uE1
        st.v, st.u = v1, u1
    info = dict(out.info or {})
    info["entropy_mode"] = float(np.count_nonzero(ent))
    info["floor_energy"] = float(np.sum(st.m * (u1 - uE1)))
    info["h"], info["vsig"] = h, vsig
    return info
