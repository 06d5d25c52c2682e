r"""MFM's own time integration: kick-drift-kick on the conserved variables (draft)."""
from __future__ import annotations

import numpy as np

from meshless.hydro.pairkernels import threads_for
from meshless.hydro.state import check_inside

KAPPA = 1.0


def kick(sim, v, uE, hdt, mv):
    """Half kick of momentum and total energy with the last fluxes."""
    st = sim.state
    ex = st.extra
    ah = ex["mfm_ah"]
    v1 = v + hdt * st.a
    vavg = 0.5 * (v + v1)
    u1 = uE + hdt * (ex["mfm_de"] - np.sum(ah * vavg, axis=1))
    if not mv.all():
        v1[~mv] = v[~mv]
        u1[~mv] = uE[~mv]
    return v1, u1


def modes(sim, uE, eta, uA):
    """Entropy mode where the thermal energy is unresolved (cold flow) and below the adiabat."""
    st = sim.state
    ex = st.extra
    if not eta > 0:
        return ~(uE > 0)
    scale = ex["mfm_ekin"]
    if sim.accel is not None:
        a_ext = st.a - ex["mfm_ah"]
        L = st.V ** (1.0 / sim.dim)
        scale = np.maximum(scale, np.sqrt(np.sum(a_ext * a_ext, axis=1)) * L)
    return ((uE < eta * scale) & (uE < KAPPA * uA)) | ~(uE > 0)


def step(scheme, sim, dt):
    st = sim.state
    g = sim.gamma
    eta = scheme.params["cold_switch"]
    ex = st.extra
    if "mfm_uE" not in ex:
        ex["mfm_uE"] = st.u.copy()
        ex["mfm_A"] = (g - 1.0) * st.u / st.rho ** (g - 1.0)
    with threads_for(st.n):
        hdt = 0.5 * dt
        mv = ~st.fixed
        v, uE = kick(sim, st.v, ex["mfm_uE"], hdt, mv)
        if mv.all():
            st.x = st.x + dt * v
        else:
            st.x[mv] += dt * v[mv]
        if sim.box is not None and sim.box.periodic.any():
            st.x = sim.box.wrap(st.x)
        if sim.box is not None:
            check_inside(sim.box, st.x, sim.t + dt)
        vp, uEp = kick(sim, v, uE, hdt, mv)
        A = ex["mfm_A"]
        uAp = A * st.rho ** (g - 1.0) / (g - 1.0)
        ent = modes(sim, uEp, eta, uAp)
        scheme._entropy_mode = (ent, A)
        up = np.where(ent, uAp, uEp)
        st.v = v
        st.H = st.H * np.clip(1.0 + dt * st.dH / st.H, 0.8, 1.25)
        info = sim.evaluate(st.x, vp, up, st.V, st.alpha_visc, sim.t + dt)
        v1, uE1 = kick(sim, v, uE, hdt, mv)
        rho = st.rho
        uA = A * rho ** (g - 1.0) / (g - 1.0)
        ent = modes(sim, uE1, eta, uA)
        u1 = np.where(ent, uA, uE1)
        ex["mfm_A"] = np.where(ent, A, (g - 1.0) * u1 / rho ** (g - 1.0))
        ex["mfm_uE"] = uE1
        st.v, st.u = v1, u1
    info = dict(info)
    info["entropy_mode"] = float(np.sum(ent))
    return info
