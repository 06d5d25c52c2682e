"""The engine: adaptive H, the scheme's density hook, forces, and kick-drift-kick leapfrog.

One step (Springel 2005, MNRAS 364, 1105, sec. 4, for the KDK form with predicted v, u):

1. half kick  v += a dt/2, u += du dt/2 (and V, alpha_visc when evolved);
2. drift      x += v dt (wrapped into the periodic box), fixed particles excluded;
3. evaluate at the drifted positions with predicted v + a dt/2, u + du dt/2: H from the target
   neighbour number (re-solved, warm-started from the previous H), the scheme's (Z, y),
   p = (gamma - 1) m u y / Z, forces and heating (:mod:`meshless.hydro.sph.volume_element`);
4. half kick with the new derivatives.

This is second order in dt.  The next global time step is
dt = C_cfl min_i [(H_i / 2) / max_j v_sig,ij]  with v_sig,ij = c_i + c_j - beta min(w_ij, 0)
(Monaghan 1997): H/2 is Monaghan's h for the cubic spline, so C_cfl = 0.3 has its customary
meaning; with an external acceleration also dt <= C_cfl sqrt((H_i/2) / |a_i|).
"""
from __future__ import annotations

import warnings
import numba
import numpy as np

from meshless import kernels as _kernels
from meshless.errors import Breakdown
from meshless.hydro.defaults import resolve as _resolve_defaults
from meshless.hydro import scheme as _schemes
from meshless.hydro import steploop as _steploop
from meshless.hydro.eos import IdealGas
from meshless.hydro.pairkernels import PARALLEL_MIN, threads_for  # noqa: F401
from meshless.hydro.pairlist import VerletList
from meshless.hydro.state import State, check_inside
from meshless.hydro.viscosity import Viscosity
from meshless.hydro.sph.volume_element import density_sums, grad_h  # noqa: layering, see test_layers

#: default target neighbour numbers (kernel-weighted count inside H, see neighbors.adaptive_H)
DEFAULT_NEIGHBOURS = {1: 8.0, 2: 32.0, 3: 64.0}
#: default relative Verlet-list margins (pairs grow as (1 + skin)^dim)
DEFAULT_SKIN = {1: 0.5, 2: 0.2, 3: 0.15}


def self_count(kid, dim):
    """Kernel-weighted neighbour count of a lone particle, V_d H^d W(0, H) = V_d sigma w(0).

    The neighbour number of :func:`meshless.neighbors.adaptive_H` can never fall below it.
    """
    return float(_kernels.unit_ball_volume(dim) * _kernels.SIGMA[kid, dim - 1]
                 * _kernels.shape(kid, dim, 0.0)[0])


def validate_problem(problem) -> dict:
    """Check a problem-like object once, where a run starts; return its arrays.

    ``problem`` needs ``box`` (a :class:`~meshless.geometry.Box` or None), ``x`` (N, dim) with
    dim 1-3, ``v`` (N, dim), ``m`` and ``u`` ((N,) or a scalar, broadcast), ``gamma``, and
    optionally ``fixed`` (N,) bool.  Every error names the field, the offending particle or
    shape, and the fix (issue 11: "validate once where a run starts").

    Returns
    -------
    dict with float64 arrays x, v, m, u and bool fixed (or None)
    """
    from meshless.geometry import Box

    name = getattr(problem, "name", None) or type(problem).__name__
    for attr in ("x", "v", "m", "u", "gamma"):
        if not hasattr(problem, attr):
            raise ValueError(f"problem {name!r} has no attribute {attr!r}; a problem needs box, "
                             "x, v, m, u and gamma (see meshless.problems.Problem)")
    box = getattr(problem, "box", None)
    if box is not None and not isinstance(box, Box):
        raise ValueError(f"problem {name!r}: box is a {type(box).__name__}, not a "
                         "meshless.geometry.Box (or None for an open domain)")
    IdealGas(float(problem.gamma))
    try:
        x = np.array(problem.x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"problem {name!r}: x is not a numeric array ({exc})") from None
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError(f"problem {name!r}: x has shape {x.shape}; positions must be an (N, dim) "
                         "array with at least one particle")
    n, dim = x.shape
    if dim not in (1, 2, 3):
        raise ValueError(f"problem {name!r}: x has shape {x.shape}, i.e. {dim} coordinates per "
                         "particle; positions must be (N, dim) with dim 1, 2 or 3")
    if box is not None and box.dim != dim:
        raise ValueError(f"problem {name!r}: the box is {box.dim}D but x has {dim} column(s); "
                         f"give positions of shape (N, {box.dim}) or a {dim}D box")

    def field(attr, shape, what):
        try:
            a = np.array(getattr(problem, attr), dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"problem {name!r}: {attr} ({what}) is not numeric ({exc})") from None
        if a.ndim == 0 and attr in ("m", "u"):
            a = np.full(shape, float(a))
        if a.shape != shape:
            if a.size == int(np.prod(shape)) and attr == "v" and dim == 1:
                a = a.reshape(shape)
            else:
                raise ValueError(f"problem {name!r}: {attr} ({what}) has shape {a.shape}, expected "
                                 f"{shape} for {n} particles in {dim}D")
        bad = ~np.isfinite(a) if a.ndim == 1 else ~np.all(np.isfinite(a), axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"problem {name!r}: {attr} ({what}) of particle {i} is {a[i].tolist()!r}"
                             f" ({int(bad.sum())} non-finite); every {attr} must be finite")
        return np.ascontiguousarray(a)

    if not np.all(np.isfinite(x)):
        i = int(np.flatnonzero(~np.all(np.isfinite(x), axis=1))[0])
        raise ValueError(f"problem {name!r}: position x of particle {i} is {x[i].tolist()!r}; "
                         "every position must be finite")
    v = field("v", (n, dim), "velocity")
    m = field("m", (n,), "mass")
    u = field("u", (n,), "specific internal energy")
    for attr, a in (("m", m), ("u", u)):
        if np.any(a <= 0):
            i = int(np.flatnonzero(a <= 0)[0])
            raise ValueError(f"problem {name!r}: particle {i} has {attr}={float(a[i])!r}; masses and "
                             "internal energies must be positive")
    fixed = getattr(problem, "fixed", None)
    if fixed is not None:
        fixed = np.asarray(fixed, dtype=bool)
        if fixed.shape != (n,):
            raise ValueError(f"problem {name!r}: fixed has shape {fixed.shape}, expected ({n},)")
    if box is not None:
        x = box.check(x, f"problem {name!r}: x")
    return {"x": np.ascontiguousarray(x), "v": v, "m": m, "u": u, "fixed": fixed}


class Simulation:
    """A problem + scheme + kernel, advanced by KDK leapfrog.

    Parameters
    ----------
    problem : object
        With attributes ``box``, ``x``, ``v``, ``m``, ``u``, ``gamma`` and optionally ``fixed``,
        ``accel``, ``rho`` (nominal density for the first H guess), ``dim``.
    scheme : str or Scheme
    kernel : str, optional (default :func:`meshless.hydro.defaults.defaults`)
    neighbours : float, optional (default: the same table)
    cfl : float
    av : None (the same table), dict or Viscosity
    skin : float, relative Verlet-list margin (default ``DEFAULT_SKIN[dim]``)
    h_from : "number" (Zt = 1) or "mass" (Zt = m): the sum that defines H_i
    state : State, optional (restart: skip the initial evaluation setup)
    engine : "auto" (default), "compiled" or "python": who advances the step.  "auto" takes the
        compiled step loop (:mod:`meshless.hydro.steploop`, bitwise the same trajectory,
        several times cheaper on small runs) wherever it applies (plain-weight schemes ssph,
        ssph-ac, disph with an ideal gas and no external acceleration) and the Python step
        otherwise; "compiled" raises where it does not apply; "python" always steps in Python.
    """

    def __init__(self, problem, scheme="ssph", kernel=None, neighbours=None, cfl=0.3, av=None,
                 skin=None, h_from="number", state=None, engine="auto", **scheme_params):
        self.problem = problem
        self.scheme = _schemes.make(scheme, **scheme_params)
        if state is None:
            fields = validate_problem(problem)
        else:
            fields = None
        self.box = problem.box
        self.dim = (fields["x"] if fields else state.x).shape[1]
        self.eos = getattr(problem, "eos", None) or IdealGas(float(problem.gamma))
        self.gamma = float(self.eos.gamma)
        if not isinstance(self.eos, IdealGas) and not self.scheme.general_eos:
            raise ValueError(f"scheme {self.scheme.name!r} supports the ideal gas only, and this "
                             f"problem uses {type(self.eos).__name__}; use a scheme of the (Z, y) "
                             "family (ssph, disph, ydisph, ve, spsph, ...)")
        # what the caller leaves at None comes from the defaults table (hydro.defaults, issue 20)
        kernel, neighbours, av = _resolve_defaults(self.scheme, self.dim, kernel, neighbours, av)
        self.kernel_name = kernel
        self.kid = _kernels.kernel_id(kernel)
        self.n_ngb = float(neighbours)
        n_self = self_count(self.kid, self.dim)
        if not (np.isfinite(self.n_ngb) and self.n_ngb > 1.05 * n_self):
            raise ValueError(f"neighbours={neighbours!r} is not above the {kernel} kernel's "
                             f"self-count {n_self:.3g} in {self.dim}D (a particle alone already "
                             f"counts that much): use more, e.g. {DEFAULT_NEIGHBOURS[self.dim]:g}")
        if not (np.isfinite(cfl) and 0 < cfl <= 1):
            raise ValueError(f"cfl={cfl!r} must be in (0, 1]; 0.3 is customary")
        self.cfl = float(cfl)
        self.av = Viscosity.make(av)
        if h_from not in ("number", "mass"):
            raise ValueError(f"h_from={h_from!r}: choose 'number' (Zt = 1) or 'mass' (Zt = m)")
        self.h_from = h_from
        self.accel = getattr(problem, "accel", None)
        self.pairs = VerletList(self.box, self.dim, skin=DEFAULT_SKIN[self.dim] if skin is None else skin)
        self.warnings = []
        self.t = 0.0
        self.steps = 0
        self.dt_next = np.inf
        self.dt_limiter = -1
        self.last = {}
        self.predicted = {}
        self.restarted = state is not None
        if state is None:
            x = fields["x"]
            n = x.shape[0]
            st = State(x=x.copy(), v=fields["v"].copy(), m=fields["m"], u=fields["u"],
                       H=np.zeros(n), fixed=fields["fixed"])
            if self.box is not None:
                st.x = self.box.wrap(st.x)
            st.alpha_visc = self.av.initial_alpha(n)
            self.state = st
            self.Zt = np.ones(n) if h_from == "number" else st.m
            with threads_for(n):
                if self.scheme.adaptive_h:
                    st.H = self._first_H()
                    st.H = self.pairs.solve_H(st.x, st.H, self.n_ngb, self.kid, self._Zt_arg())
                self.scheme.setup(self)
            self.evaluate(st.x, st.v, st.u, st.V, st.alpha_visc, 0.0)
        else:
            self.state = state
            self.Zt = np.ones(state.n) if h_from == "number" else state.m
            self.scheme.setup(self)
        if engine not in ("auto", "compiled", "python"):
            raise ValueError(f"engine={engine!r}: choose 'auto', 'compiled' or 'python'")
        self.engine = engine
        self.fast = None
        if engine == "compiled" or (engine == "auto" and _steploop.unsupported(self) is None):
            self.fast = _steploop.CompiledStep(self)

    # ---------------------------------------------------------------- helpers for schemes
    def _Zt_arg(self):
        return None if self.h_from == "number" else self.state.m

    def _first_H(self):
        st = self.state
        vol = _kernels.unit_ball_volume(self.dim)
        rho = getattr(self.problem, "rho", None)
        if rho is not None:
            spacing_vol = st.m / np.asarray(rho, float)
        else:
            if self.box is not None:
                V = self.box.volume
            else:
                ext = np.ptp(st.x, axis=0)
                V = float(np.prod(np.where(ext > 0, ext, 1.0)))
            spacing_vol = np.full(st.n, V / st.n)
        H = (self.n_ngb * spacing_vol / vol) ** (1.0 / self.dim)
        return np.minimum(H, self.pairs.Hcap / (1.0 + self.pairs.skin))

    def field(self, name):
        """An evolved per-scheme field (``Scheme.evolved``) at the state being evaluated: the
        leapfrog's predicted value inside a step, else the stored one."""
        return self.predicted.get(name, self.state.extra[name])

    def sums(self, x, v, Z, want_div=True):
        """One density pass with the current H and pair list (y, dy/dH, yt, dyt/dH, div, curl)."""
        s = density_sums(x, v, self.state.H, Z, self.Zt, self.pairs, self.box, self.kid, want_div,
                         m=self.state.m)
        if not isinstance(want_div, str):
            self._sums = s
        return s

    def grad_h(self, s):
        """g_i of the grad-h factor f_ij = 1 - (Zt_j/Z_j) g_i (docs/hydro.md)."""
        return grad_h(self.state.H, self.dim, s["dy"], s["yt"], s["dyt"])

    def warn(self, msg):
        self.warnings.append(msg)
        warnings.warn(msg, RuntimeWarning, stacklevel=3)

    # ---------------------------------------------------------------------- evaluation
    def evaluate(self, x, v, u, V, alpha, t):
        with threads_for(x.shape[0]):
            return self._evaluate(x, v, u, V, alpha, t)

    def _evaluate(self, x, v, u, V, alpha, t):
        """All time derivatives at (x, v, u, V, alpha): writes H, Z, y, rho, p, c, a, du, dV, dalpha.

        The scheme's :meth:`~meshless.hydro.scheme.Scheme.evaluate` supplies the internal
        forces and heating; the engine adds the external acceleration, freezes fixed
        particles and sets the next time step.  Returns the scheme's diagnostics dict.
        """
        st = self.state
        mv = ~st.fixed
        if np.any(u[mv] <= 0) or not np.all(np.isfinite(u)):
            bad = np.flatnonzero(~(u > 0) & mv)
            i = int(bad[0]) if bad.size else int(np.flatnonzero(~np.isfinite(u))[0])
            raise Breakdown(f"internal energy of particle {i} is {u[i]!r} at t={t!r} "
                            f"(x={x[i].tolist()}, v={v[i].tolist()}); the time step is too large "
                            "for this flow: lower cfl, or raise the viscosity",
                            t=t, particle=i, quantity="u", value=float(u[i]))
        if self.scheme.adaptive_h:
            try:
                st.H = self.pairs.solve_H(x, st.H, self.n_ngb, self.kid, self._Zt_arg())
            except Breakdown as exc:
                if exc.t is None:
                    exc.t = float(t)
                raise
        out = self.scheme.evaluate(self, x, v, u, V, alpha, t)
        m = st.m
        a = out["F"] / m[:, None]
        if self.accel is not None:
            ext = np.asarray(self.accel(x, t), dtype=float).reshape(a.shape)
            a = a + ext
        du = out["dU"] / m
        c = out["c"]
        div = out.get("div")
        dalpha = self.av.rate(alpha, div, c, st.H) if div is not None else np.zeros(st.n)
        dV = out.get("dV")
        dV = np.zeros(st.n) if dV is None else dV
        if st.fixed.any():
            a[st.fixed] = 0.0
            du[st.fixed] = 0.0
            dV[st.fixed] = 0.0
            dalpha[st.fixed] = 0.0
        for name, rate in (out.get("rates") or {}).items():
            rate = np.array(rate, dtype=float)
            if st.fixed.any():
                rate[st.fixed] = 0.0
            st.extra[name + "_rate"] = rate
        dyt = out.get("dyt")
        if out.get("dH") is not None:
            st.dH = np.asarray(out["dH"], dtype=float)
        elif dyt is not None and self.scheme.adaptive_h:
            # dH/dt from the H constraint V_d H^d yt = const (the next step's Newton start):
            # d ln H/dt = -(1/d) (d yt/dt|_H / yt) / (1 + H/(d yt) d yt/dH)
            s = self._sums
            k = st.H / (self.dim * s["yt"])
            st.dH = -k * dyt / (1.0 + k * s["dyt"])
        else:
            st.dH = np.zeros(st.n)
        for name in ("Z", "y"):
            if out.get(name) is not None:
                setattr(st, name, out[name])
        st.rho, st.p, st.c = out["rho"], out["P"], c
        st.a, st.du, st.dalpha, st.dV = a, du, dalpha, dV
        if div is not None:
            st.divv = div
        if out.get("V") is not None and not self.scheme.evolves_volume:
            st.V = out["V"]
        # next time step (moving particles)
        vsig = out["vsig"]
        h = out.get("h")
        h = 0.5 * st.H if h is None else h
        dti = self.cfl * h / vsig
        if self.accel is not None:
            an = np.sqrt(np.sum(a * a, axis=1))
            with np.errstate(divide="ignore"):
                dti = np.minimum(dti, self.cfl * np.sqrt(h / np.where(an > 0, an, np.nan)))
                dti = np.where(np.isnan(dti), self.cfl * h / vsig, dti)
        if mv.any():
            dti_m = np.where(mv, dti, np.inf)
            k = int(np.argmin(np.where(np.isnan(dti_m), -np.inf, dti_m)))
            self.dt_next = float(dti_m[k])
            self.dt_limiter = k
        else:
            self.dt_next = np.inf
            self.dt_limiter = -1
        self.vsig = vsig
        info = out.get("info") or {}
        self.last = info
        return info

    def output_state(self) -> State:
        """A copy of the state whose rho, p, c, Z, y (and V) belong to the current x, v, u.

        After a step the stored rho and p are those of the force evaluation, which used the
        predicted u = u + du dt/2; this re-runs the scheme's density hook
        (:meth:`~meshless.hydro.scheme.Scheme.output`) at the final u without touching the
        dynamical state, so snapshots satisfy p = (gamma - 1) rho u exactly.
        """
        st = self.state
        out = st.copy()
        saved = {k: np.array(v) for k, v in st.extra.items()}
        try:
            with threads_for(st.n):
                fields = self.scheme.output(self)
        finally:
            st.extra.clear()
            st.extra.update(saved)
        for k, val in fields.items():
            setattr(out, k, np.array(val))
        out.p = self.eos.pressure(out.rho, st.u)
        out.c = self.eos.sound_speed(out.rho, st.u)
        return out

    # --------------------------------------------------------------------------- step
    def step(self, dt):
        """One step of size dt: the scheme's own integrator, else KDK leapfrog (module docstring),
        compiled (:mod:`meshless.hydro.steploop`) where it applies."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt!r} is not a positive, finite time step")
        if self.fast is not None:
            with threads_for(self.state.n):
                self.fast.advance(1, dt=dt)
            return {}
        own = self.scheme.step(self, dt)
        if own is not None:
            self.t += dt
            self.steps += 1
            self.last = own
            return own
        st = self.state
        hdt = 0.5 * dt
        mv = ~st.fixed
        st.v += hdt * st.a
        st.u += hdt * st.du
        evolve_V = self.scheme.evolves_volume
        if evolve_V:
            st.V = st.V + hdt * st.dV
        sw = self.av.switch is not None
        if sw:
            st.alpha_visc = self.av.clip(st.alpha_visc + hdt * st.dalpha)
        evolved = self.scheme.evolved
        for name in evolved:
            st.extra[name] = st.extra[name] + hdt * st.extra[name + "_rate"]
        if mv.all():
            st.x += dt * st.v
        else:
            st.x[mv] += dt * st.v[mv]
        if self.box is not None and self.box.periodic.any():
            st.x = self.box.wrap(st.x)
        vp = st.v + hdt * st.a
        up = st.u + hdt * st.du
        Vp = st.V + hdt * st.dV if evolve_V else st.V
        ap = self.av.clip(st.alpha_visc + hdt * st.dalpha) if sw else st.alpha_visc
        self.predicted = {name: st.extra[name] + hdt * st.extra[name + "_rate"] for name in evolved}
        if self.box is not None:
            check_inside(self.box, st.x, self.t + dt)
        # Newton start for H: H + dH/dt dt (limited), so one pass usually converges
        st.H = st.H * np.clip(1.0 + dt * st.dH / st.H, 0.8, 1.25)
        info = self.evaluate(st.x, vp, up, Vp, ap, self.t + dt)
        st.v += hdt * st.a
        st.u += hdt * st.du
        if evolve_V:
            st.V = st.V + hdt * st.dV
        if sw:
            st.alpha_visc = self.av.clip(st.alpha_visc + hdt * st.dalpha)
        for name in evolved:
            st.extra[name] = st.extra[name] + hdt * st.extra[name + "_rate"]
        self.predicted = {}
        self.t += dt
        self.steps += 1
        return info

    # --------------------------------------------------------------------- diagnostics
    def rates_at(self, x=None, v=None, u=None):
        """Evaluate derivatives at the given (default current) state; return the energy rate pair.

        sum_i m_i (v_i . a_i + du_i/dt) is zero to round-off for every scheme (docs/hydro.md).
        """
        st = self.state
        x = st.x if x is None else x
        v = st.v if v is None else v
        u = st.u if u is None else u
        self.evaluate(x, v, u, st.V, st.alpha_visc, self.t)
        va = np.sum(v * st.a, axis=1)
        scale = np.sum(st.m * (np.abs(va) + np.abs(st.du)))
        return float(np.sum(st.m * va) + np.sum(st.m * st.du)), float(scale)
