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

import time
import warnings
import numpy as np

from meshless import kernels as _kernels
from meshless.errors import Breakdown, warn_convergence
from meshless.hydro import external as _external
from meshless.hydro import stages as _stages
from meshless.hydro.defaults import resolve as _resolve_defaults
from meshless.hydro.scheme import Evaluation
from meshless.hydro import scheme as _schemes
from meshless.hydro import steploop as _steploop
from meshless.hydro.eos import IdealGas
from meshless.hydro.pairkernels import PARALLEL_MIN, threads_for  # noqa: F401
from meshless.hydro.pairlist import VerletList
from meshless.hydro.state import State, check_inside, check_u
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
    optionally ``fixed`` (N,) bool (not all True), ``rho`` (the nominal density: (N,) or a
    scalar, positive and finite), ``accel`` (a callable whose value at t = 0 is finite and of
    N x dim entries) and ``eos`` (an equation-of-state object; with ``rho``, every moving
    particle's sound speed must be positive: a stiffened gas below its floor is named here, not
    as a time step of inf).  Every error names the field, the offending particle or shape, and
    the fix (issues 11 and 17: "validate once where a run starts").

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
        if fixed.all():
            raise ValueError(f"problem {name!r}: every particle of the problem is fixed (all "
                             f"{n}), so nothing can move and no time step exists; mark only the "
                             "wall particles fixed (fixed=None for none)")
    rho = getattr(problem, "rho", None)
    if rho is not None:      # the nominal density of the first H guess (and efg's volumes)
        try:
            rho = np.array(rho, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"problem {name!r}: rho (nominal density) is not numeric ({exc})") \
                from None
        if rho.ndim == 0:
            rho = np.full(n, float(rho))
        if rho.shape != (n,):
            raise ValueError(f"problem {name!r}: rho (nominal density) has shape {rho.shape}, "
                             f"expected ({n},) or a scalar")
        bad = ~(np.isfinite(rho) & (rho > 0))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"problem {name!r}: rho (nominal density) of particle {i} is "
                             f"{float(rho[i])!r}; it must be positive and finite (or rho=None: "
                             "the first H is then guessed from the box volume)")
    accel = getattr(problem, "accel", None)
    if accel is not None:
        if not callable(accel):
            raise ValueError(f"problem {name!r}: accel is a {type(accel).__name__}, not a "
                             "callable accel(x, t) -> (N, dim) (or None for no external force)")
        try:
            a0 = np.asarray(accel(np.array(x), 0.0), dtype=np.float64)
        except Exception as exc:   # noqa: BLE001 -- the user's function: say which one failed
            raise ValueError(f"problem {name!r}: accel(x, t=0) raised {type(exc).__name__}: "
                             f"{exc}; it must take positions (N, dim) and a time") from None
        if a0.size != n * dim:
            raise ValueError(f"problem {name!r}: accel(x, t=0) returned shape {a0.shape}, "
                             f"expected ({n}, {dim})")
        a0 = a0.reshape(n, dim)
        bad = ~np.all(np.isfinite(a0), axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"problem {name!r}: accel(x, t=0) of particle {i} is "
                             f"{a0[i].tolist()!r} at x={x[i].tolist()}; the external "
                             "acceleration must be finite")
    eos = getattr(problem, "eos", None)
    if eos is not None:
        missing = [k for k in ("gamma", "pressure", "sound_speed") if not hasattr(eos, k)]
        if isinstance(eos, str) or missing:
            raise ValueError(f"problem {name!r}: eos={eos!r} is not an equation of state (it "
                             f"has no {', '.join(missing) or 'pressure'}); give an object such as "
                             "meshless.hydro.eos.StiffenedGas(7, 100) or Tait(), or None for "
                             "the ideal gas of gamma")
        if rho is not None:
            with np.errstate(invalid="ignore", divide="ignore"):
                c0 = np.asarray(eos.sound_speed(rho, u), dtype=np.float64).reshape(-1)
            mv = np.ones(n, bool) if fixed is None else ~fixed
            bad = mv & ~(np.isfinite(c0) & (c0 > 0)) if c0.size == n else None
            if bad is not None and bad.any():
                i = int(np.flatnonzero(bad)[0])
                floor = ""
                shift = float(getattr(eos, "pressure_shift", 0.0) or 0.0)
                if shift > 0:
                    floor = (f"; with this {type(eos).__name__} u must exceed "
                             f"p_inf / rho = {float(getattr(eos, 'p_inf', shift)) / rho[i]:.6g} "
                             "(the pressure floor p > -p_inf)")
                raise ValueError(f"problem {name!r}: particle {i} has sound speed "
                                 f"{float(c0[i])!r} at rho={float(rho[i])!r}, u={float(u[i])!r} "
                                 f"under {eos!r}{floor}: the state is below the equation of "
                                 "state's floor, so no time step exists")
    if box is not None:
        x = box.check(x, f"problem {name!r}: x")
    return {"x": np.ascontiguousarray(x), "v": v, "m": m, "u": u, "fixed": fixed}


class Context:
    """What a scheme's hooks see of the engine: a narrow, read-only view.

    ``state`` (the particle arrays; a scheme with its own step updates them), ``pairs`` (the
    Verlet list), ``box``, ``dim``, the kernel (``kid``, ``kernel_name``), ``eos`` and
    ``gamma``, the viscosity ``av``, ``n_ngb``, ``Zt`` (the weights of the H sum), ``cfl``,
    ``accel``, ``problem``, ``t``, ``steps``, ``restarted``; and the helpers ``sums`` (one
    density pass), ``grad_h``, ``field`` (an evolved field, predicted inside a step) and
    ``warn``.  Never the engine itself: a scheme cannot set the time step, the log or the
    engine's state (setting an attribute raises).
    """

    __slots__ = ("_sim",)
    _NAMES = ("state", "pairs", "box", "dim", "kid", "kernel_name", "eos", "gamma", "av", "n_ngb",
              "Zt", "cfl", "accel", "problem", "t", "steps", "restarted")

    def __init__(self, sim):
        object.__setattr__(self, "_sim", sim)

    def __getattr__(self, name):
        if name in Context._NAMES:
            return getattr(object.__getattribute__(self, "_sim"), name)
        raise AttributeError(f"a scheme's context has no {name!r}; it offers "
                             f"{', '.join(Context._NAMES)}, sums, grad_h, field, warn")

    def __setattr__(self, name, value):
        raise AttributeError(f"a scheme's context is read-only (tried to set {name!r}): the "
                             "engine owns the time step, the log and its own state")

    def sums(self, x, v, Z, want_div=True):
        return self._sim.sums(x, v, Z, want_div)

    def grad_h(self, s):
        return self._sim.grad_h(s)

    def field(self, name):
        return self._sim.field(name)

    def warn(self, msg, category=RuntimeWarning):
        self._sim.warn(msg, category)

    def warn_convergence(self, key, template, value, where):
        """One ConvergenceWarning per solve and run (:func:`meshless.errors.warn_convergence`)."""
        self._sim.warn_convergence(key, template, value, where, stacklevel=5)


#: default ceiling of the projected number of steps (t_end - t) / dt; see :meth:`Simulation.advance_to`
STEP_BUDGET = 10_000_000


class _Chunk:
    """Steps per call of the compiled loop: about ``seconds`` of wall time each (progress and
    wall-clock checkpoints happen between calls), at most ``cap``."""

    def __init__(self, seconds=0.2, cap=4096):
        self.seconds, self.cap = seconds, cap
        self.per_step = None

    def size(self, left=None):
        k = 8 if self.per_step is None else int(self.seconds / max(self.per_step, 1e-9))
        k = max(1, min(k, self.cap))
        return k if left is None else max(1, min(k, left))

    def record(self, steps, seconds):
        if steps:
            self.per_step = seconds / steps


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

    #: the per-step log's columns (then one per other scalar diagnostic a scheme reports)
    LOG_KEYS = ("t", "dt", "energy", "kinetic", "thermal", "momentum", "iterations", "residual",
                "constraint", "rebuilds")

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
        kinds = self.scheme.general_eos
        if not (isinstance(self.eos, IdealGas) or kinds is True
                or (isinstance(kinds, tuple) and type(self.eos).__name__ in kinds)):
            what = "the ideal gas only" if not kinds else \
                ", ".join(k for k in kinds) + " only"
            raise ValueError(f"scheme {self.scheme.name!r} supports {what}, and this "
                             f"problem uses {type(self.eos).__name__}; use a scheme of the (Z, y) "
                             "family (ssph, disph, ydisph, ve, spsph, ...)")
        # what the caller leaves at None comes from the defaults table (hydro.defaults, issue 20)
        kernel, neighbours, av = _resolve_defaults(self.scheme, self.dim, kernel, neighbours, av,
                                                   eos=self.eos)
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
        self.context = Context(self)
        self.log = {k: [] for k in self.LOG_KEYS}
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
                self.scheme.setup(self.context)
            self.evaluate(st.x, st.v, st.u, st.V, st.alpha_visc, 0.0)
        else:
            self.state = state
            self.Zt = np.ones(state.n) if h_from == "number" else state.m
            self.scheme.setup(self.context)
        self._dt0 = float(self.dt_next) if np.isfinite(self.dt_next) else 0.0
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

    def warn_convergence(self, key, template, value, where, stacklevel=4):
        """One ConvergenceWarning per solve ``key`` and run, its line in ``self.warnings`` kept
        up to date (:func:`meshless.errors.warn_convergence`)."""
        warn_convergence(self, key, template, value, where, stacklevel=stacklevel)

    def warn(self, msg, category=RuntimeWarning):
        """Record ``msg`` in the run's warnings (``Result.info["warnings"]``) and warn."""
        self.warnings.append(msg)
        warnings.warn(msg, category, stacklevel=3)

    # ---------------------------------------------------------------------- evaluation
    def evaluate(self, x, v, u, V, alpha, t):
        with threads_for(x.shape[0]):
            return self._evaluate(x, v, u, V, alpha, t)

    def _evaluate(self, x, v, u, V, alpha, t):
        """All time derivatives at (x, v, u, V, alpha): writes H, Z, y, rho, p, c, a, du, dV, dalpha.

        The scheme's :meth:`~meshless.hydro.scheme.Scheme.evaluate` supplies the internal
        forces and heating (an :class:`~meshless.hydro.scheme.Evaluation`); the engine adds
        the external acceleration, freezes fixed particles and sets the next time step
        (:func:`meshless.hydro.stages.finish`, :func:`~meshless.hydro.stages.next_dt`, the
        stages the compiled step loop calls too).  Returns the scheme's diagnostics dict.
        """
        st = self.state
        check_u(x, v, u, st.fixed, t)
        if self.scheme.adaptive_h:
            try:
                st.H = self.pairs.solve_H(x, st.H, self.n_ngb, self.kid, self._Zt_arg())
            except Breakdown as exc:
                if exc.t is None:
                    exc.t = float(t)
                raise
        out = self.scheme.evaluate(self.context, x, v, u, V, alpha, t)
        if isinstance(out, dict):
            out = Evaluation(**out)
        n, dim = x.shape
        c = out.c
        if out.dalpha is not None:
            dalpha = np.array(out.dalpha, dtype=float)
        elif out.div is not None:
            dalpha = self.av.rate(alpha, out.div, c, st.H)
        else:
            dalpha = np.zeros(n)
        dV = np.zeros(n) if out.dV is None else np.array(out.dV, dtype=float)
        rates = dict(out.rates or {})
        dQ = self._rows([dV] if self.scheme.evolves_volume else [],
                        [np.array(rates[k], dtype=float) for k in self.scheme.evolved])
        if out.h is None:
            h = np.empty(n)
            _stages.cfl_length(st.H, h)
        else:
            h = np.ascontiguousarray(out.h, dtype=float)
        akind, aprm, ext = self._accel_args(x, t)
        a = np.empty((n, dim))
        du = np.empty(n)
        dti = np.empty(n)
        _stages.finish(np.ascontiguousarray(out.F, dtype=float), np.ascontiguousarray(out.dU),
                       st.m, x, float(t), akind, aprm, ext, st.fixed, dalpha, dQ, self.cfl, h,
                       np.ascontiguousarray(out.vsig, dtype=float), a, du, dti)
        if st.fixed.any():
            dV[st.fixed] = 0.0
        r = 1 if self.scheme.evolves_volume else 0
        if r:
            dV = dQ[0]
        for k, name in enumerate(self.scheme.evolved):
            st.extra[name + "_rate"] = dQ[r + k]
        if out.dH is not None:
            st.dH = np.array(out.dH, dtype=float)
        elif out.dyt is not None and self.scheme.adaptive_h:
            s = self._sums
            st.dH = np.empty(n)
            _stages.h_rate(st.H, dim, s["yt"], np.ascontiguousarray(out.dyt), s["dyt"], st.dH)
        else:
            st.dH = np.zeros(n)
        if out.Z is not None:
            st.Z = out.Z
        if out.y is not None:
            st.y = out.y
        st.rho, st.p, st.c = out.rho, out.P, c
        st.a, st.du, st.dalpha, st.dV = a, du, dalpha, dV
        if out.div is not None:
            st.divv = out.div
        if out.V is not None and not self.scheme.evolves_volume:
            st.V = out.V
        self.dt_next, self.dt_limiter = _stages.next_dt(dti, st.fixed)
        self.vsig = out.vsig
        self.last = out.info or {}
        return self.last

    # ------------------------------------------------------------------ engine helpers
    def _accel_args(self, x, t):
        """(kind, params, array) of the external acceleration for :func:`stages.finish`: a
        compiled hook (:mod:`meshless.hydro.external`) or a Python callable evaluated here."""
        none = np.zeros((0, self.dim))
        if self.accel is None:
            return _external.NONE, np.zeros(1), none
        form = _external.compiled_form(self.accel)
        if form is not None:
            return form[0], form[1], none
        ext = np.asarray(self.accel(x, t), dtype=float).reshape(x.shape)
        return _external.ARRAY, np.zeros(1), np.ascontiguousarray(ext)

    @staticmethod
    def _rows(first, rest):
        rows = list(first) + list(rest)
        n = rows[0].shape[0] if rows else 0
        return np.ascontiguousarray(np.array(rows, dtype=float).reshape(len(rows), n)) \
            if rows else np.zeros((0, 0))

    def _evolved(self):
        """The evolved per-particle fields as rows Q and their rates dQ: V (``evolves_volume``)
        and ``scheme.evolved`` (``state.extra``)."""
        st = self.state
        V = [st.V] if self.scheme.evolves_volume else []
        dV = [st.dV] if self.scheme.evolves_volume else []
        names = self.scheme.evolved
        return (self._rows(V, [st.extra[k] for k in names]),
                self._rows(dV, [st.extra[k + "_rate"] for k in names]))

    def _set_evolved(self, Q):
        st = self.state
        r = 1 if self.scheme.evolves_volume else 0
        if r:
            st.V = Q[0].copy()
        for k, name in enumerate(self.scheme.evolved):
            st.extra[name] = Q[r + k].copy()

    def output_state(self) -> State:
        """A copy of the state whose rho, p, c, Z, y (and V) belong to the current x, v, u, and
        whose ``t`` is the current time.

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
                fields = self.scheme.output(self.context)
        finally:
            st.extra.clear()
            st.extra.update(saved)
        for k, val in fields.items():
            setattr(out, k, np.array(val))
        out.p = self.eos.pressure(out.rho, st.u)
        out.c = self.eos.sound_speed(out.rho, st.u)
        out.t = float(self.t)
        return out

    # --------------------------------------------------------------------------- step
    def step(self, dt):
        """One step of size dt: the scheme's own integrator, else the KDK leapfrog of
        :mod:`meshless.hydro.stages` (module docstring), compiled
        (:mod:`meshless.hydro.steploop`) where it applies."""
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt!r} is not a positive, finite time step")
        if self.fast is not None:
            with threads_for(self.state.n):
                self.fast.advance(1, dt=dt)
            return {}
        own = self.scheme.step(self.context, dt)
        if own is not None:
            self._own_timestep(own)
            self.t += dt
            self.steps += 1
            self.last = own
            return own
        st = self.state
        self._own_state()
        n, dim = st.x.shape
        av = self.av
        sw = av.switch is not None
        L, lo, hi = self._box_bounds()
        Q, dQ = self._evolved()
        vp, up, ap, Qp = np.empty((n, dim)), np.empty(n), np.empty(n), np.empty_like(Q)
        with threads_for(n):
            i = _stages.kick_drift_predict(st.x, st.v, st.u, st.alpha_visc, Q, st.a, st.du,
                                           st.dalpha, dQ, st.fixed, dt, L, lo, hi,
                                           self.pairs.per, sw, av.alpha_min, av.alpha_max, vp,
                                           up, ap, Qp, st.H, st.dH, self.box is not None)
        self._set_evolved(Q)
        r = 1 if self.scheme.evolves_volume else 0
        self.predicted = {name: Qp[r + k] for k, name in enumerate(self.scheme.evolved)}
        if i >= 0:
            check_inside(self.box, st.x, self.t + dt)
        info = self.evaluate(st.x, vp, up, Qp[0] if r else st.V, ap, self.t + dt)
        Q, dQ = self._evolved()
        with threads_for(n):
            _stages.closing_kick(st.v, st.u, st.alpha_visc, Q, st.a, st.du, st.dalpha, dQ, dt, sw,
                                 av.alpha_min, av.alpha_max)
        self._set_evolved(Q)
        self.predicted = {}
        self.t += dt
        self.steps += 1
        return info

    def _own_timestep(self, info):
        """The next step after a scheme's own integrator: its end state's lengths ``h`` and
        signal speeds ``vsig`` (popped from ``info``) through the engine's CFL condition."""
        h, vsig = info.pop("h", None), info.pop("vsig", None)
        if h is None or vsig is None:
            raise ValueError(f"scheme {self.scheme.name!r}: its step() must return the end "
                             "state's 'h' and 'vsig' arrays (the engine takes the time step)")
        st = self.state
        n, dim = st.x.shape
        akind, aprm, ext = self._accel_args(st.x, self.t)
        dti = np.empty(n)
        with threads_for(n):            # one thread below PARALLEL_MIN, as the stages elsewhere
            _stages.finish(np.zeros((n, dim)), np.zeros(n), st.m, st.x, self.t, _external.NONE,
                           aprm, ext, st.fixed, np.zeros(n), np.zeros((0, n)), self.cfl,
                           np.ascontiguousarray(h, dtype=float),
                           np.ascontiguousarray(vsig, dtype=float),
                           np.empty((n, dim)), np.empty(n), dti)
        self.dt_next, self.dt_limiter = _stages.next_dt(dti, st.fixed)
        self.vsig = vsig

    def _box_bounds(self):
        L = self.pairs.L
        lo, hi = np.zeros(3), np.ones(3)
        if self.box is not None:
            lo[:self.dim] = self.box.lo
            hi[:self.dim] = self.box.hi
        return L, lo, hi

    def _own_state(self):
        """Give every field the compiled stages write its own C-contiguous float64 buffer
        (the state may hold views or aliases, e.g. ``Z`` aliasing ``m``)."""
        st = self.state
        seen = {id(st.m), id(self.Zt)}
        for name in ("x", "v", "u", "H", "alpha_visc", "a", "du", "dalpha", "dV", "dH", "V"):
            arr = getattr(st, name)
            if (id(arr) in seen or arr.base is not None or arr.dtype != np.float64
                    or not arr.flags.c_contiguous or not arr.flags.writeable):
                arr = np.array(arr, dtype=np.float64, order="C")
                setattr(st, name, arr)
            seen.add(id(arr))

    # ------------------------------------------------------------------ advance to a time
    def advance_to(self, t, dt=None, max_steps=None, step_budget=STEP_BUDGET, horizon=None,
                   callback=None, pause=None, seconds=0.2):
        """Advance to time ``t`` exactly (the last step shortened to land on it); returns self.

        The compiled step loop takes many steps per call (about ``seconds`` of wall time),
        the Python step one; both append every step to :attr:`log`.

        Parameters
        ----------
        t : float
            The time to reach (>= the current time).
        dt : float, optional
            A fixed time step instead of the CFL one.
        max_steps : int, optional
            Stop after this many steps in total (the time may stay below ``t``).
        step_budget : float or None
            Refuse to go on when the projected number of steps to ``horizon``,
            (horizon - t) / dt, exceeds this (a fixed ``dt`` included; None: no limit).
        horizon : float, optional
            The end time of the whole run, for the step budget (default ``t``).
        callback : callable, optional
            ``callback(sim)`` after every call of the compiled loop or Python step (progress,
            wall-clock checkpoints).
        pause : callable, optional
            ``pause() -> float``: a simulated time after which the compiled loop returns to
            Python even mid-call (the next progress line).

        Raises
        ------
        Breakdown
            The time step collapsed (not finite, or below 1e-12 of the time scale), a particle
            broke down (the engine's checks).
        ValueError
            A bad ``t`` or ``dt``; the step budget exceeded (naming the particle that limits
            dt); every particle fixed.
        """
        target = float(t)
        if not np.isfinite(target) or target < self.t - 1e-12 * max(abs(self.t), 1.0):
            raise ValueError(f"advance_to(t={t!r}): t must be finite and not before the "
                             f"current time {self.t!r}")
        if dt is not None and not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt={dt!r} must be a positive, finite time step")
        horizon = target if horizon is None else float(horizon)
        eps = 1e-12 * max(abs(target), 1e-300)
        chunk = getattr(self, "_chunk", None) or _Chunk(seconds)
        self._chunk = chunk
        while self.t < target - eps:
            if max_steps is not None and self.steps >= max_steps:
                break
            step_dt = float(dt) if dt is not None else self.dt_next
            self._check_step(step_dt, horizon, step_budget, fixed=dt is not None)
            if self.fast is not None:
                left = None if max_steps is None else max_steps - self.steps
                call = time.perf_counter()
                with threads_for(self.state.n):
                    rec = self.fast.advance(chunk.size(left), target=target, dt=dt, eps=eps,
                                            t_end=horizon, budget=step_budget,
                                            pause=np.inf if pause is None else pause(),
                                            dt_min=self._dt_min())
                chunk.record(rec["t"].size, time.perf_counter() - call)
                for j in range(rec["t"].size):
                    self._record(rec["t"][j], rec["dt"][j], rec["kinetic"][j], rec["thermal"][j],
                                 rec["momentum"][j], rec["info"][j], int(rec["rebuilds"][j]))
            else:
                land = self.t + step_dt >= target - eps
                if land:
                    step_dt = target - self.t
                info = self.step(step_dt)
                if land:
                    self.t = target
                st = self.state
                self._record(self.t, step_dt, st.kinetic_energy(), st.thermal_energy(),
                             st.momentum(), info, self.pairs.builds)
            if callback is not None:
                callback(self)
        return self

    def _dt_min(self):
        """The collapse threshold: 1e-12 of the time scale (the current time, or the first
        step of the run)."""
        return 1e-12 * max(abs(self.t), self._dt0)

    def _check_step(self, step_dt, horizon, step_budget, fixed):
        """The step the run is about to take: not collapsed, within the step budget."""
        st = self.state
        k = int(getattr(self, "dt_limiter", -1))
        if not fixed and step_dt == np.inf and (k < 0 or st.fixed.all()):
            raise ValueError("every particle of the problem is fixed: nothing moves, there is no "
                             "time step to take (give the problem moving particles)")
        if not fixed and (not np.isfinite(step_dt) or step_dt < self._dt_min()):
            where = ""
            if k >= 0:
                where = (f" limited by particle {k}: x={st.x[k].tolist()}, v={st.v[k].tolist()}, "
                         f"u={st.u[k]!r}, rho={st.rho[k]!r}, H={st.H[k]!r}, "
                         f"v_sig={self.vsig[k]!r}")
            if step_dt == np.inf:
                why = (f"; its signal speed is 0 (sound speed c={st.c[k]!r}: a pressure at or "
                       "below the equation of state's floor, e.g. a stiffened gas under "
                       "tension, p + p_inf <= 0): check the initial u and rho")
            else:
                why = ("; the flow has a singularity or the scheme went unstable: check the "
                       "initial conditions, raise the viscosity or lower cfl")
            raise Breakdown(f"time step collapsed to dt={step_dt!r} at t={self.t!r} (step "
                            f"{self.steps}){where}{why}", t=self.t,
                            particle=k if k >= 0 else None, quantity="dt", value=step_dt)
        if step_budget is not None and (horizon - self.t) / step_dt > step_budget:
            who = (f"particle {k} (x={st.x[k].tolist()}, v={st.v[k].tolist()}, u={st.u[k]!r}, "
                   f"v_sig={self.vsig[k]!r})") if (k >= 0 and not fixed) else \
                ("the fixed dt" if fixed else "the time-step limiter")
            raise ValueError(f"dt={step_dt:.3g} at t={self.t:.6g} projects "
                             f"{(horizon - self.t) / step_dt:.3g} more steps to t_end="
                             f"{horizon:g}, above step_budget={step_budget:g}; dt is set by "
                             f"{who}: check that particle's initial velocity and energy, the "
                             "end time, or pass a larger step_budget (None: no limit)")

    def _record(self, t, dt, ek, eth, momentum, info, builds):
        """Append one step to :attr:`log` (its columns :attr:`LOG_KEYS`, then any other scalar
        diagnostic the scheme reports, e.g. efg's solves, cond, phase times; NaN where absent)."""
        log = self.log
        log["t"].append(float(t))
        log["dt"].append(float(dt))
        log["energy"].append(float(ek + eth))
        log["kinetic"].append(float(ek))
        log["thermal"].append(float(eth))
        log["momentum"].append(np.array(momentum))
        info = info or {}
        log["iterations"].append(int(info.get("iterations", 0)))
        log["residual"].append(float(info.get("residual", 0.0)))
        log["constraint"].append(float(info.get("constraint", np.nan)))
        log["rebuilds"].append(builds)
        for k, val in info.items():
            if k in self.LOG_KEYS or not np.isscalar(val) or isinstance(val, (str, bytes)):
                continue
            col = log.setdefault(k, [np.nan] * (len(log["t"]) - 1))
            col.append(float(val))
        for k, col in log.items():
            if len(col) < len(log["t"]):
                col.append(np.nan)

    def log_arrays(self) -> dict:
        """:attr:`log` as numpy arrays (momentum (steps, dim); iterations and rebuilds int)."""
        out = {}
        for k, vals in self.log.items():
            if k == "momentum":
                out[k] = np.array(vals, dtype=float).reshape(-1, self.dim)
            else:
                out[k] = np.array(vals, dtype=int if k in ("iterations", "rebuilds") else float)
        return out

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
