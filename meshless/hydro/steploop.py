r"""The compiled driver: many KDK steps of a compiled flavour inside numba, per call.

The Python step (:meth:`meshless.hydro.integrate.Simulation.step`) is Python glue around the
compiled stages of :mod:`meshless.hydro.stages` and the flavour's compiled evaluation: about
0.1-0.2 ms of dispatch per step whatever the particle number, most of the cost of a small
run.  :func:`_advance` runs the same sequence inside numba --

    kick_drift_predict -> [H solve] -> flavour evaluation -> finish -> closing_kick -> next_dt

-- calling the very same functions (the stages, :func:`~meshless.hydro.pairkernels._solve_h`,
and the flavour's compiled evaluation with its hooks selected by kind), so the trajectory is
bitwise that of the Python step and there is one copy of every equation.  (The flavour is
called by name, not passed in: numba cannot cache a function that takes another compiled
function as an argument.)
It returns to Python only to rebuild the pair list (the step resumes at the H solve), to land
on a snapshot time or ``t_end``, when a check fails (the Python side raises the engine's
:class:`~meshless.errors.Breakdown`), after the step that reaches ``pause`` or after
``max_steps`` steps (progress lines and checkpoints happen between calls).

Which schemes: every scheme whose :meth:`~meshless.hydro.scheme.Scheme.compiled_hooks`
returns hooks (the whole (Z, y) family: ssph, ssph-ac, disph, ydisph, ve, spsph, and a user's
member with one of the compiled weight hooks), with any equation of state of :mod:`meshless.hydro.eos`
and the compiled external accelerations of :mod:`meshless.hydro.external`.  ``unsupported``
says why another run takes the Python step.

The per-step log (t, dt, kinetic and thermal energy, momentum) is summed sequentially here,
pairwise by numpy on the Python path: the two agree to round-off, not bitwise (the state does).
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

from meshless.errors import Breakdown, ConvergenceWarning
from meshless.hydro import stages
from meshless.hydro.external import compiled_form
from meshless.hydro.pairkernels import _solve_h
from meshless.hydro.stages import (BAD_U, BAD_Z, BAD_ZY, CHECK, LANDED, NO_H, OK, OUTSIDE,
                                   REBUILD)
from meshless.hydro.sph.flavour import evaluate as zy_evaluate
from meshless.hydro.state import check_inside

DONE = OK

#: the particle state the driver advances (arrays, written in place)
Particles = namedtuple("Particles", "x v u H alpha Q a du dalpha dQ dV dH m fixed")
#: the H solve's inputs and scratch: weights Zt, targets, the list's build positions and radii
HSolve = namedtuple("HSolve", "Zt target x0 Hs Hok Hout status hmax")
#: the engine's settings: CFL, the viscosity switch's clip, the acceleration hook, the H solve
Engine = namedtuple("Engine", "cfl switch amin amax akind aprm kid vol tol maxit check_box lo hi "
                    "qsrc")
#: the predicted state and per-particle time steps
Predicted = namedtuple("Predicted", "vp up ap Qp dti ext")
#: the per-step log
Log = namedtuple("Log", "t dt kinetic thermal momentum stats")


@njit(cache=True, parallel=True)
def _trusted(x, x0, L, per, Hs, Hok):
    """Hok_i = Hs_i - d_i - d_max (:meth:`meshless.hydro.pairlist.VerletList.trusted`)."""
    n, dim = x.shape
    d2max = 0.0
    for i in range(n):
        s = 0.0
        for k in range(dim):
            dk = x[i, k] - x0[i, k]
            if per[k]:
                dk -= L[k] * np.rint(dk / L[k])
            s += dk * dk
        Hok[i] = s
        if s > d2max:
            d2max = s
    dmax = np.sqrt(d2max)
    for i in prange(n):
        Hok[i] = Hs[i] - np.sqrt(Hok[i]) - dmax


@njit(cache=True)
def _advance(cfg, aux, s, hs, eng, pairs, pr, w, log, run):
    """Up to ``run.max_steps`` KDK steps in place; returns (code, steps done, t, dt, land,
    particle).

    ``run`` = (t, target, eps (the landing tolerance), dt_min (a CFL step below it collapsed),
    dt_fixed (<= 0: the CFL step), t_end, budget (inf: none),
    dt_pending, land_pending (the pending step's, on resume), t_pause (return after the step
    that reaches it), max_steps, resume (1: the last call stopped at the H solve of a step,
    after its drift), limiter (the current dt limiter)).
    """
    t, target, eps, dt_min, dt_fixed, t_end, budget, dt_next, land_f, t_pause, max_steps, \
        resume, limiter = run
    x, v, u, H, alpha, Q, a, du, dalpha, dQ, dV, dH, m, fixed = s
    vp, up, ap, Qp, dti, ext = pr
    L, per = pairs.L, pairs.per
    n, dim = x.shape
    nq = Q.shape[0]
    hcfl = np.empty(n)
    dt = dt_next
    land = land_f > 0.0
    done = 0
    while done < max_steps:
        if resume == 0:
            dt = dt_fixed if dt_fixed > 0.0 else dt_next
            if not np.isfinite(dt) or dt < dt_min:
                return CHECK, done, t, dt, 0.0, limiter
            if (t_end - t) / dt > budget:
                return CHECK, done, t, dt, 0.0, limiter
            land = t + dt >= target - eps
            if land:
                dt = target - t
            i = stages.kick_drift_predict(x, v, u, alpha, Q, a, du, dalpha, dQ, fixed, dt, L,
                                          eng.lo, eng.hi, per, eng.switch, eng.amin, eng.amax, vp,
                                          up, ap, Qp, H, dH, eng.check_box)
            if i >= 0:
                return OUTSIDE, done, t, dt, 1.0 if land else 0.0, i
        retry = resume == 1                 # after a rebuild: only the particles not converged
        resume = 0
        # ---- the engine's checks and H (integrate.Simulation._evaluate)
        for i in range(n):
            if (not fixed[i] and not up[i] > 0.0) or not np.isfinite(up[i]):
                return BAD_U, done, t, dt, 1.0 if land else 0.0, i
        _trusted(x, hs.x0, L, per, hs.Hs, hs.Hok)
        _solve_h(x, H, hs.Hok, hs.Zt, hs.target, pairs.indptr, pairs.indices, L, per, eng.kid,
                 eng.vol, eng.tol, eng.maxit, hs.Hout, hs.status, hs.hmax, retry)
        rebuild = False
        for i in range(n):
            if hs.status[i] == 2:
                return NO_H, done, t, dt, 1.0 if land else 0.0, i
            if hs.status[i] == 1:
                rebuild = True
        if rebuild:
            return REBUILD, done, t, dt, 1.0 if land else 0.0, -1
        H[:] = hs.Hout
        # ---- the flavour
        code, i = zy_evaluate(cfg, x, vp, up, H, m, hs.Zt, aux, ap, pairs, w)
        if code != OK:
            return code, done, t, dt, 1.0 if land else 0.0, i
        # ---- the engine's end of the evaluation and the closing kick
        dalpha[:] = w.dalpha
        dV[:] = w.dV
        dH[:] = w.dH
        for r in range(nq):
            dQ[r, :] = w.dV if eng.qsrc[r] == 0 else w.rate
        stages.cfl_length(H, hcfl)
        stages.finish(w.F, w.dU, m, x, t + dt, eng.akind, eng.aprm, ext, fixed, dalpha, dQ,
                      eng.cfl, hcfl, w.vsig, a, du, dti)
        for i in range(n):
            if fixed[i]:
                dV[i] = 0.0
        stages.closing_kick(v, u, alpha, Q, a, du, dalpha, dQ, dt, eng.switch, eng.amin,
                            eng.amax)
        dt_next, limiter = stages.next_dt(dti, fixed)
        ek = 0.0
        eth = 0.0
        for k in range(dim):
            log.momentum[done, k] = 0.0
        for i in range(n):
            sq = 0.0
            for k in range(dim):
                sq += v[i, k] * v[i, k]
                log.momentum[done, k] += m[i] * v[i, k]
            ek += m[i] * sq
            eth += m[i] * u[i]
        t = target if land else t + dt
        log.t[done] = t
        log.dt[done] = dt
        log.kinetic[done] = 0.5 * ek
        log.thermal[done] = eth
        log.stats[done, :] = w.stats
        done += 1
        if land:
            return LANDED, done, t, dt_next, 0.0, limiter
        if t >= t_pause:
            return DONE, done, t, dt_next, 0.0, limiter
    return DONE, done, t, dt_next, 0.0, limiter


# ------------------------------------------------------------------------------ Python side
def unsupported(sim) -> str | None:
    """Why the compiled driver cannot advance ``sim`` (None: it can)."""
    hooks = sim.scheme.compiled_hooks(sim.context)
    if isinstance(hooks, str):
        return hooks
    if not sim.scheme.adaptive_h:
        return "the scheme does not solve H from the neighbour number"
    if sim.accel is not None and compiled_form(sim.accel) is None:
        return (f"the external acceleration is a Python callable ({type(sim.accel).__name__}); "
                "use meshless.hydro.external.UniformGravity or PointMass, or engine='python'")
    if sim.av.switch not in (None, "mm97"):
        return f"the viscosity switch {sim.av.switch!r} has no compiled form"
    return None


#: the state fields the driver writes in place (each gets its own contiguous buffer)
_OUT = ("x", "v", "u", "H", "alpha_visc", "a", "du", "dalpha", "dV", "dH")


class CompiledStep:
    """Advances a :class:`~meshless.hydro.integrate.Simulation` with :func:`_advance`.

    Holds the work arrays of one particle number; the state arrays are updated in place (each
    call first gives every output field of the state its own contiguous buffer).
    """

    def __init__(self, sim):
        why = unsupported(sim)
        if why:
            raise ValueError(f"engine='compiled' cannot run this simulation: {why}; use "
                             "engine='auto' (the Python step then runs it)")
        self.sim = sim
        st = sim.state
        n, dim = st.n, sim.dim
        _, self.cfg = sim.scheme.compiled_hooks(sim.context)
        from meshless.hydro.sph.flavour import Z_RELAX
        self._stored = self.cfg.zmode == Z_RELAX      # ydisph's relaxation reuses its kernel values
        from meshless import kernels as _k
        from meshless.hydro.sph.flavour import work_arrays
        self.work = work_arrays(n, dim)
        e = np.empty
        target = (np.full(n, sim.n_ngb) if sim.h_from == "number" else sim.n_ngb * st.m)
        Zt = np.ones(n) if sim.h_from == "number" else np.array(st.m)
        self.hscratch = dict(Zt=Zt, target=target, Hok=e(n), Hout=e(n),
                             status=np.zeros(n, dtype=np.int64), hmax=e(n))
        self.fixed = np.ascontiguousarray(st.fixed, dtype=np.bool_)
        lo, hi = np.zeros(3), np.ones(3)
        if sim.box is not None:
            lo[:dim] = sim.box.lo
            hi[:dim] = sim.box.hi
        akind, aprm = compiled_form(sim.accel)
        nq = (1 if sim.scheme.evolves_volume else 0) + len(sim.scheme.evolved)
        qsrc = np.array([0] * (1 if sim.scheme.evolves_volume else 0)
                        + [1] * len(sim.scheme.evolved), dtype=np.int64)
        av = sim.av
        self.engine = Engine(float(sim.cfl), av.switch is not None, float(av.alpha_min),
                             float(av.alpha_max), int(akind), np.ascontiguousarray(aprm, float),
                             int(sim.kid), float(_k.unit_ball_volume(dim)), 1e-10, 60,
                             sim.box is not None, lo, hi, qsrc)
        self.pred = Predicted(e((n, dim)), e(n), e(n), e((nq, n)), e(n), np.zeros((0, dim)))
        self.Q = e((nq, n))
        self.dQ = e((nq, n))

    def _own(self):
        sim = self.sim
        st = sim.state
        sim._own_state()
        for name in _OUT:
            setattr(st, name, np.ascontiguousarray(getattr(st, name), dtype=np.float64))

    def _pack(self):
        Q, dQ = self.sim._evolved()
        self.Q[...] = Q.reshape(self.Q.shape)
        self.dQ[...] = dQ.reshape(self.dQ.shape)

    def _aux(self):
        """The flavour's inputs, views of the driver's predicted fields where they are evolved
        (ve: Z = the predicted V; spsph: y = the predicted pseudo-density)."""
        sim, st = self.sim, self.sim.state
        Qp = self.pred.Qp
        none = np.empty(0)
        sch = sim.scheme
        from meshless.hydro.sph.flavour import Z_PSEUDO, Z_RELAX, Z_VOLUME
        if sch.zmode == Z_VOLUME:
            return (Qp[0], none, none)
        if sch.zmode == Z_PSEUDO:
            return (st.extra["spsph_Z"], Qp[0], none)
        if sch.zmode == Z_RELAX:
            return (none, none, st.extra["ydisph_warm"])
        return (none, none, none)

    def advance(self, max_steps, target=np.inf, dt=None, eps=0.0, t_end=np.inf, budget=np.inf,
                pause=np.inf, dt_min=0.0):
        """Up to ``max_steps`` steps (fewer when one lands on ``target``, after the step that
        reaches ``pause``, or when a check of the run loop fails); returns the per-step log:
        dict of t, dt, kinetic, thermal, momentum and rebuilds (pair-list builds so far)."""
        sim, st = self.sim, self.sim.state
        pairs = sim.pairs
        max_steps = int(max_steps)
        log = Log(np.empty(max_steps), np.empty(max_steps), np.empty(max_steps),
                  np.empty(max_steps), np.zeros((max_steps, sim.dim)), np.zeros((max_steps, 4)))
        builds = np.empty(max_steps, dtype=np.int64)
        self._own()
        self._pack()
        state = Particles(st.x, st.v, st.u, st.H, st.alpha_visc, self.Q, st.a, st.du, st.dalpha,
                          self.dQ, st.dV, st.dH, st.m, self.fixed)
        aux = self._aux()
        budget = np.inf if budget is None else float(budget)
        dt_fixed = 0.0 if dt is None else float(dt)
        run = [float(sim.t), float(target), float(eps), float(dt_min) if dt is None else 0.0,
               dt_fixed, float(t_end), budget, float(sim.dt_next), 0.0, float(pause), max_steps,
               0, int(sim.dt_limiter)]
        done = 0
        rebuilds = 0
        try:
            while True:
                hs = HSolve(self.hscratch["Zt"], self.hscratch["target"], pairs.x0, pairs.Hs,
                            self.hscratch["Hok"], self.hscratch["Hout"], self.hscratch["status"],
                            self.hscratch["hmax"])
                sub = Log(*(a[done:] for a in log))
                code, k, t, dtk, land, i = _advance(self.cfg, aux, state,
                                                    hs, self.engine,
                                                    pairs.compiled(stored=self._stored), self.pred,
                                                    self.work, sub, tuple(run))
                builds[done:done + k] = pairs.builds
                done += k
                sim.steps += k
                sim.t = t
                run[0] = t
                if code == REBUILD:
                    rebuilds = 1 if k else rebuilds + 1      # rebuilds for this step's H solve
                    self._rebuild(rebuilds)
                    run[7], run[8] = dtk, land
                    run[10], run[11] = max_steps - done, 1
                    continue
                if k or code in (DONE, LANDED):
                    sim.dt_next, sim.dt_limiter = float(dtk), int(i)
                    sim.vsig = self.work.vsig.copy()
                if k:
                    sim.last = sim.scheme.diagnostics(log.stats[done - 1], sim.context)
                if code in (DONE, LANDED, CHECK):
                    break
                self._raise(code, i, t + dtk)
        finally:
            self._unpack()
        bad = [j for j in range(done) if log.stats[j, 3] > 0]
        if bad:
            msg = sim.scheme.convergence_message(log.stats[bad[0]], sim.context)
            if msg:
                sim.warn(f"{msg} ({len(bad)} of the last {done} steps)", category=ConvergenceWarning)
        info = [sim.scheme.diagnostics(log.stats[j], sim.context) for j in range(done)]
        out = {"t": log.t[:done], "dt": log.dt[:done], "kinetic": log.kinetic[:done],
               "thermal": log.thermal[:done], "momentum": log.momentum[:done],
               "rebuilds": builds[:done], "info": info}
        return out

    def _unpack(self):
        """The state's derived fields and evolved rows from the driver's buffers."""
        sim, st, w = self.sim, self.sim.state, self.work
        sim._set_evolved(self.Q)
        r = 1 if sim.scheme.evolves_volume else 0
        for k, name in enumerate(sim.scheme.evolved):
            st.extra[name + "_rate"] = self.dQ[r + k].copy()
        st.rho, st.p, st.c = w.rho.copy(), w.p.copy(), w.c.copy()
        st.Z, st.y = w.Z.copy(), w.y.copy()
        if sim.av.needs_div:
            st.divv = w.divv.copy()
        if not sim.scheme.evolves_volume:
            st.V = w.Z / w.y

    def _rebuild(self, count, max_rebuilds=30):
        """What :meth:`VerletList.solve_H` does when an iterate left the trusted radius."""
        sim, hsc = self.sim, self.hscratch
        pairs, x = sim.pairs, sim.state.x
        bad = hsc["status"] == 1
        i = int(np.flatnonzero(bad)[0])
        if count > max_rebuilds:
            raise Breakdown(f"could not bracket H for particle {i} after {max_rebuilds} pair-"
                            f"list rebuilds (x={x[i].tolist()}, H={hsc['Hout'][i]!r}); is it "
                            "isolated?", t=sim.t, particle=i, quantity="H")
        if np.all(pairs.Hs[bad] >= pairs.Hcap * 0.999):
            raise Breakdown(f"particle {i} needs H larger than half the periodic box "
                            f"({pairs.Hcap:.4g}) for {sim.n_ngb} neighbours: use fewer "
                            "neighbours or more particles", t=sim.t, particle=i, quantity="H")
        pairs.build(x, pairs.rebuild_radii(hsc["status"], hsc["hmax"], hsc["Hout"]))

    def _raise(self, code, i, t):
        sim, st, w, pr = self.sim, self.sim.state, self.work, self.pred
        if code == OUTSIDE:
            check_inside(sim.box, st.x, t)
            raise Breakdown(f"particle {i} left the box: x={st.x[i].tolist()} (at t={t!r})",
                            t=t, particle=i, quantity="x")
        if code == BAD_U:
            raise Breakdown(f"internal energy of particle {i} is {pr.up[i]!r} at t={t!r} "
                            f"(x={st.x[i].tolist()}, v={pr.vp[i].tolist()}); the time step is "
                            "too large for this flow: lower cfl, or raise the viscosity",
                            t=t, particle=i, quantity="u", value=float(pr.up[i]))
        if code == NO_H:
            raise Breakdown(f"smoothing-length iteration did not converge for particle {i} "
                            f"(x={st.x[i].tolist()}, H0={st.H[i]!r}, last H="
                            f"{self.hscratch['Hout'][i]!r}); check for isolated or coincident "
                            "particles", t=t, particle=i, quantity="H")
        if code in (BAD_ZY, BAD_Z):
            sim.scheme.check(code, i, w, t, sim.context)
        raise RuntimeError(f"steploop: unknown return code {code}")
