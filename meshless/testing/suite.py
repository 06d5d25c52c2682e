"""The scheme conformance suite: one call runs the properties every hydro scheme should declare.

``conformance(scheme)`` (a name of ``hydro.SCHEMES``, a Scheme class or instance) measures each
property of :data:`PROPERTIES` and returns a :class:`Table`: one row per property with whether
the scheme claims it (its ``claims`` class attribute, a frozenset of property names), whether
the measurement passed the bound, the measured number and the bound. ``Table.assert_claims()``
fails naming every claimed property that failed; unclaimed properties are reported as
measured, never failed.

=====================  ==========================================================================
property               measured (size "ci" / "default")
=====================  ==========================================================================
momentum               max_k |P_k - P_0| / sum_i m_i |v_i| over 20 fixed steps of a random flow
                       on a 2D lattice jittered by 0.2 spacings (10^2 / 16^2 particles,
                       artificial viscosity on); bound 1e-12
mass                   max_i |m_i(end) - m_i(0)| / max m on that run; bound 0 (bitwise)
energy                 order of the total-energy error of that run when dt halves
                       (log2 of the ratio); bound [1.6, 2.4] (KDK leapfrog, second order), or
                       both errors below 1e-12 (an integrator that conserves energy exactly:
                       efg, and mfm's KDK on conserved variables; the row then shows the
                       larger error, not an order)
energy_identity        |sum_i m_i (v_i . a_i + du_i/dt)| / sum_i m_i (|v_i . a_i| + |du_i/dt|)
                       at the initial state (the semi-discrete energy identity); bound 1e-12
uniform                max |v - v0| / c0, |u - u0| / u0 of a uniform moving state on a 1D and a
                       2D lattice after 20 steps; bound 1e-10
galilean               largest relative difference between the random flow and the flow boosted
                       by (0.5, 0.25) after 10 steps; bound 1e-9
linear_consistency     order of the mean error of rho a against -grad p for the pressure field
                       p = p0 (1 + 0.1 sin 2 pi x) at the scheme's own density (u set from it),
                       at rest on a 2D lattice jittered by 0.1 spacings, n = 16, 24, 32 per
                       side: does the pressure force converge on an irregular set? bound >= 0.9
soundwave_1d           order of L1(v)/A of the travelling sound wave (problems "soundwave"),
                       n = 32, 64, 128 / 64, 128, 256 to t = 0.25 / 1; bound >= 1.8
soundwave_2d           the same in 2D, n = 16, 24, 32 to t = 1; bound >= 1.8
contact                pressure blip max |p - p0| / p0 of the 1D contact (contrast 4), n = 60 /
                       200 to t = 0.25 / 0.5; bound 0.2
restart                a restarted 1D sound-wave run is bitwise the whole run; bound 0
engines                the compiled step loop and the Python step agree bitwise on Sod (only
                       where the compiled loop applies; else not applicable)
error:<input>          each bad input of docs/reliability.md a hydro run sees (NaN position,
                       non-positive mass or u, wrong shape, neighbours, cfl, t_end, unknown
                       parameter, a corrupt checkpoint, a checkpoint of another run) is a
                       ValueError naming the value (or the file); property "errors" claims
                       them all
=====================  ==========================================================================

The "ci" size runs a scheme in a few seconds (the table pinned in CI); "default" in under a
minute on one core (``benchmarks/bench_conformance.py`` prints the time per scheme).
"""
from __future__ import annotations

import copy
import time
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from meshless.testing._report import fmt

__all__ = ["conformance", "Table", "Row", "PROPERTIES", "SIZES", "BAD_INPUTS", "property_names"]

#: sizes of the suite: "ci" (a few seconds per scheme) and "default" (< 60 s per scheme)
SIZES = {
    "ci": dict(flow_n=10, flow_steps=20, consistency_n=(16, 24, 32),
               wave1d=(32, 64, 128), wave1d_t=0.25, wave2d=(16, 24, 32), wave2d_t=1.0,
               contact_n=60, contact_t=0.25),
    "default": dict(flow_n=16, flow_steps=20, consistency_n=(16, 24, 32),
                    wave1d=(64, 128, 256), wave1d_t=1.0, wave2d=(16, 24, 32), wave2d_t=1.0,
                    contact_n=200, contact_t=0.5),
}

#: the artificial viscosity of the flow runs (alpha = 1, beta = 2, Balsara factor)
AV = {"alpha": 1.0, "beta": 2.0, "balsara": True}


# ------------------------------------------------------------------ the table
@dataclass
class Row:
    """One property of one scheme: ``passed`` is None where the property does not apply."""

    property: str
    claimed: bool
    passed: bool | None
    measured: float | str | None
    bound: str
    detail: str = ""

    @property
    def ok(self) -> bool:
        """False only for a claimed property that failed."""
        return not (self.claimed and self.passed is False)


@dataclass
class Table:
    """The conformance table of one scheme (``rows`` in :data:`PROPERTIES` order)."""

    scheme: str
    size: str
    rows: list = field(default_factory=list)
    seconds: float = 0.0

    def row(self, name) -> Row:
        for r in self.rows:
            if r.property == name:
                return r
        raise KeyError(f"no property {name!r} in the table; properties: "
                       f"{', '.join(r.property for r in self.rows)}")

    def __getitem__(self, name) -> Row:
        return self.row(name)

    @property
    def passed(self) -> set:
        return {r.property for r in self.rows if r.passed}

    @property
    def failed(self) -> set:
        return {r.property for r in self.rows if r.passed is False}

    @property
    def claimed(self) -> set:
        return {r.property for r in self.rows if r.claimed}

    def as_dicts(self) -> list:
        return [{"scheme": self.scheme, "property": r.property, "claimed": r.claimed,
                 "passed": r.passed, "measured": r.measured, "bound": r.bound,
                 "detail": r.detail} for r in self.rows]

    def markdown(self) -> str:
        lines = [f"conformance of {self.scheme!r} (size {self.size!r}, {self.seconds:.1f} s)", "",
                 "| property | claimed | passed | measured | bound |", "|---|---|---|---|---|"]
        for r in self.rows:
            p = "n/a" if r.passed is None else ("yes" if r.passed else "**no**")
            m = "-" if r.measured is None else fmt(r.measured)
            lines.append(f"| {r.property} | {'yes' if r.claimed else 'no'} | {p} | {m} | "
                         f"{r.bound} |")
        return "\n".join(lines)

    __str__ = markdown

    def assert_claims(self):
        """Raise ``AssertionError`` naming every claimed property that failed."""
        bad = [r for r in self.rows if not r.ok]
        if bad:
            lines = [f"scheme {self.scheme!r} fails {len(bad)} claimed propert"
                     f"{'y' if len(bad) == 1 else 'ies'}:"]
            for r in bad:
                lines.append(f" {r.property}: measured {fmt(r.measured)}, bound {r.bound}"
                             + (f" ({r.detail})" if r.detail else ""))
            raise AssertionError("\n".join(lines))
        return self


# ------------------------------------------------------------------ problems
def flow_problem(n, seed=3, dim=2):
    """A random flow on a jittered lattice of the periodic unit box (quasi-uniform, so every
    scheme runs on it, efg included): velocities 0.3 N(0, 1), u in [1, 1.5), masses in
    [1, 1.2) / N."""
    from meshless.geometry import Box
    from meshless.particles import lattice, perturbed

    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    x = perturbed(lattice(n if dim == 1 else (n,) * dim, box), 0.2, box, seed=seed)
    N = x.shape[0]
    return SimpleNamespace(box=box, x=x, v=0.3 * rng.standard_normal((N, dim)),
                           m=(1.0 + 0.2 * rng.random(N)) / N, u=1.0 + 0.5 * rng.random(N),
                           gamma=5.0 / 3.0, fixed=None, accel=None, rho=None, name="random-flow",
                           t_end=1.0)


def pressure_problem(n, jitter=0.1, amplitude=0.1, seed=1):
    """At rest on a jittered 2D lattice, rho0 = 1 nominal, u = u0 (1 + A sin 2 pi x): exact
    acceleration a_x = -(gamma - 1) u0 A 2 pi cos(2 pi x) (rho = 1)."""
    from meshless.geometry import Box
    from meshless.particles import lattice, perturbed

    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    x = perturbed(lattice((n, n), box), jitter, box, seed=seed)
    N = x.shape[0]
    u0, gamma = 1.0, 5.0 / 3.0
    u = u0 * (1.0 + amplitude * np.sin(2 * np.pi * x[:, 0]))
    exact = np.zeros((N, 2))
    exact[:, 0] = -(gamma - 1.0) * u0 * amplitude * 2 * np.pi * np.cos(2 * np.pi * x[:, 0])
    return SimpleNamespace(box=box, x=x, v=np.zeros((N, 2)), m=np.full(N, 1.0 / N), u=u,
                           gamma=gamma, fixed=None, accel=None, rho=np.ones(N),
                           name="pressure-wave", t_end=1.0), exact


# ------------------------------------------------------------------ properties
@dataclass
class Property:
    name: str
    description: str
    bound: str
    check: callable          # (ctx) -> (passed, measured, detail)
    claim: str = ""          # the claim name (default: the property name)


def _fresh(scheme):
    from meshless.testing.runs import scheme_object
    return scheme_object(scheme)


def _flow_run(ctx, dt_factor=1.0, steps=None, boost=None):
    from meshless import hydro

    n = ctx.size["flow_n"]
    steps = ctx.size["flow_steps"] if steps is None else steps
    prob = flow_problem(n)
    if boost is not None:
        prob.v = prob.v + np.asarray(boost)[None, :]
    dt = 2e-3 * dt_factor
    res = hydro.run(prob, scheme=_fresh(ctx.scheme), dt=dt, t_end=dt * steps, av=AV,
                    progress=False, **ctx.run_kw)
    return prob, res


def _cached_flow(ctx):
    if "flow" not in ctx.cache:
        ctx.cache["flow"] = _flow_run(ctx)
    return ctx.cache["flow"]


def _momentum(ctx):
    from meshless.testing.asserts import assert_conserves
    prob, res = _cached_flow(ctx)
    d = assert_conserves(res, momentum=np.inf, initial=prob)["momentum"]
    return d <= 1e-12, d, ""


def _mass(ctx):
    from meshless.testing.asserts import assert_conserves
    prob, res = _cached_flow(ctx)
    d = assert_conserves(res, mass=np.inf, initial=prob)["mass"]
    return d == 0.0, d, ""


def _energy(ctx):
    from meshless.testing.asserts import assert_conserves
    prob, res = _cached_flow(ctx)
    e1 = assert_conserves(res, energy=np.inf, initial=prob)["energy"]
    prob2, res2 = _flow_run(ctx, dt_factor=0.5, steps=2 * ctx.size["flow_steps"])
    e2 = assert_conserves(res2, energy=np.inf, initial=prob2)["energy"]
    if max(e1, e2) <= 1e-12:          # an integrator that conserves energy exactly
        return True, max(e1, e2), (f"energy error {fmt(e1)} at dt, {fmt(e2)} at dt/2: exact to "
                                   "round-off (the measured value is the error, not an order)")
    q = float(np.log2(e1 / e2))
    return 1.6 <= q <= 2.4, q, f"energy error {fmt(e1)} at dt, {fmt(e2)} at dt/2"


def _energy_identity(ctx):
    from meshless.hydro import Simulation
    sim = Simulation(flow_problem(ctx.size["flow_n"]), _fresh(ctx.scheme), av=AV, **ctx.run_kw)
    rate, scale = sim.rates_at()
    d = abs(rate) / scale
    return d <= 1e-12, d, ""


def _uniform(ctx):
    from meshless.testing.runs import assert_uniform_state_stays_uniform
    worst = []
    for dim in (1, 2):
        worst.append(assert_uniform_state_stays_uniform(ctx.scheme, dim, tol=np.inf, velocity=0.3,
                                                        **ctx.run_kw))
    d = max(worst)
    return d <= 1e-10, d, f"1D {fmt(worst[0])}, 2D {fmt(worst[1])}"


def _galilean(ctx):
    steps = max(2, ctx.size["flow_steps"] // 2)
    p0, r0 = _flow_run(ctx, steps=steps)
    b = np.array([0.5, 0.25])
    p1, r1 = _flow_run(ctx, steps=steps, boost=b)
    s0, s1 = r0.state, r1.state
    dx = p0.box.minimum_image(s1.x - b[None, :] * r1.t - s0.x)
    d = {"x": float(np.max(np.abs(dx))) / (0.5 * float(np.mean(s0.H))),
         "v": float(np.max(np.abs(s1.v - b[None, :] - s0.v))) / max(float(np.max(np.abs(s0.v))),
                                                                    float(np.max(s0.c))),
         "u": float(np.max(np.abs(s1.u - s0.u) / s0.u))}
    worst = max(d.values())
    return worst <= 1e-9, worst, ", ".join(f"{k} {fmt(v)}" for k, v in d.items())


def _linear_consistency(ctx):
    from meshless.hydro import Simulation
    from meshless.testing.asserts import convergence_order
    ns = ctx.size["consistency_n"]
    errs = []
    for n in ns:
        prob, exact = pressure_problem(n)
        sim = Simulation(prob, _fresh(ctx.scheme), av=AV, **ctx.run_kw)
        # set u so that p = p_target at the scheme's own density (a few passes where rho
        # depends on u, e.g. disph): the force then sees the pressure field itself
        target = (prob.gamma - 1.0) * prob.u
        for _ in range(3):
            sim.rates_at(u=target / ((prob.gamma - 1.0) * sim.state.rho))
        a = sim.state.a * sim.state.rho[:, None]
        errs.append(float(np.mean(np.linalg.norm(a - exact, axis=1)) / np.max(np.abs(exact))))
    o = convergence_order(ns, errs)
    return o.order >= 0.9, o.order, ("errors " + ", ".join(fmt(e) for e in errs)
                                     + f" at n = {', '.join(map(str, ns))}")


def _wave(ctx, dim):
    from meshless import hydro, problems
    from meshless.testing.asserts import convergence_order
    ns = ctx.size["wave1d" if dim == 1 else "wave2d"]
    t = ctx.size["wave1d_t" if dim == 1 else "wave2d_t"]
    errs = []
    for n in ns:
        prob = problems.get("soundwave", dim=dim, n=n)
        res = hydro.run(prob, scheme=_fresh(ctx.scheme), t_end=t, progress=False, **ctx.run_kw)
        errs.append(float(prob.measure(res.state, res.t)["l1_v_rel"]))
    o = convergence_order(ns, errs)
    return o.order >= 1.8, o.order, ("L1(v)/A " + ", ".join(fmt(e) for e in errs)
                                     + f" at n = {', '.join(map(str, ns))}")


def _contact(ctx):
    from meshless import hydro, problems
    prob = problems.get("contact", dim=1, n=ctx.size["contact_n"], contrast=4)
    t = ctx.size["contact_t"]
    res = hydro.run(prob, scheme=_fresh(ctx.scheme), t_end=t, progress=False, **ctx.run_kw)
    b = float(prob.measure(res.state, t)["blip"])
    return b <= 0.2, b, ""


def _restart(ctx):
    from meshless import problems
    from meshless.testing.runs import restart_difference
    prob = problems.get("soundwave", dim=1, n=32)
    diff, steps, k = restart_difference(prob, ctx.scheme, t_end=0.1, **ctx.run_kw)
    if diff is None:
        return True, 0.0, f"{steps} steps bitwise (restarted at step {k})"
    name, size, i, count = diff
    return False, size, f"{name} differs (particle {i}, {count} differ; restarted at step {k})"


def _engines(ctx):
    from meshless import problems
    from meshless.hydro import Simulation, steploop
    from meshless.testing.runs import engines_difference
    prob = problems.get("sod", n=100)
    why = steploop.unsupported(Simulation(prob, _fresh(ctx.scheme), **ctx.run_kw))
    if why is not None:
        return None, None, f"no compiled step loop: {why}"
    diff, steps = engines_difference(prob, ctx.scheme, t_end=0.02, **ctx.run_kw)
    if diff is None:
        return True, 0.0, f"{steps} steps bitwise"
    name, size, i, count = diff
    return False, size, f"{name} differs (particle {i}, {count} differ)"


def _with(prob, **changes):
    p = copy.copy(prob)
    for k, v in changes.items():
        setattr(p, k, v)
    return p


def _bad_inputs():
    """{name: (make (problem, scheme, folder) -> (problem, scheme, run keywords), expected
    words)}; ``folder`` is a temporary folder for the checkpoint cases."""
    def nan_x(p, s, d):
        x = np.array(p.x, dtype=float)
        x[3, 0] = np.nan
        return _with(p, x=x), s, {}

    def neg_m(p, s, d):
        m = np.array(p.m, dtype=float)
        m[2] = -1.0
        return _with(p, m=m), s, {}

    def zero_u(p, s, d):
        u = np.array(p.u, dtype=float)
        u[1] = 0.0
        return _with(p, u=u), s, {}

    def v_shape(p, s, d):
        return _with(p, v=np.zeros((len(p.m) + 1, p.x.shape[1]))), s, {}

    def unknown(p, s, d):
        return p, (type(s), {"no_such_parameter": 1}), {}

    def corrupt(p, s, d):
        path = d / "corrupt.npz"
        path.write_bytes(b"PK\x03\x04" + bytes(range(256)) * 4)     # a zip signature, then junk
        return p, s, {"restart": path}

    def other_run(p, s, d):
        from meshless import hydro
        path = d / "other.npz"
        hydro.run(p, scheme=copy.deepcopy(s), t_end=0.01, max_steps=1, progress=False,
                  checkpoint=path)
        return p, s, {"restart": path, "cfl": 0.25}

    return {
        "nan_position": (nan_x, ("particle 3", "nan")),
        "negative_mass": (neg_m, ("particle 2", "m=-1.0")),
        "zero_internal_energy": (zero_u, ("particle 1", "u=0.0")),
        "velocity_shape": (v_shape, ("v (velocity) has shape",)),
        "neighbours": (lambda p, s, d: (p, s, {"neighbours": 0.5}), ("neighbours=0.5",)),
        "cfl": (lambda p, s, d: (p, s, {"cfl": 2.0}), ("cfl=2.0",)),
        "t_end": (lambda p, s, d: (p, s, {"t_end": -1.0}), ("t_end=-1.0",)),
        "unknown_parameter": (unknown, ("no_such_parameter",)),
        "corrupt_checkpoint": (corrupt, ("corrupt.npz", "truncated or corrupt")),
        "checkpoint_of_another_run": (other_run, ("other.npz", "different run", "cfl")),
    }


#: the bad inputs of docs/reliability.md a hydro run sees, and the words its error must contain
BAD_INPUTS = _bad_inputs()


def _error_check(name):
    make, words = BAD_INPUTS[name]

    def check(ctx):
        import pathlib
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            return _check(ctx, pathlib.Path(d))

    def _check(ctx, d):
        from meshless import hydro, problems
        prob = problems.get("soundwave", dim=2, n=8)
        scheme = _fresh(ctx.scheme)
        p, s, kw = make(prob, scheme, d)
        if isinstance(s, tuple):
            cls, params = s
            try:
                cls(**params)
            except ValueError as exc:
                msg = str(exc)
                ok = all(w.lower() in msg.lower() for w in words)
                return ok, msg[:120], "" if ok else f"message lacks {words}"
            except Exception as exc:       # noqa: BLE001  (a crash is the failure we report)
                return False, f"{type(exc).__name__}: {str(exc)[:100]}", "not a ValueError"
            return False, "no error", f"{cls.__name__}(no_such_parameter=1) was accepted"
        kw = {"t_end": 0.01, "progress": False, "max_steps": 1, **ctx.run_kw, **kw}
        try:
            hydro.run(p, scheme=s, **kw)
        except ValueError as exc:
            msg = str(exc)
            ok = all(w.lower() in msg.lower() for w in words)
            return ok, msg[:120], "" if ok else f"message lacks {words}"
        except Exception as exc:           # noqa: BLE001
            return False, f"{type(exc).__name__}: {str(exc)[:100]}", "not a ValueError"
        return False, "no error", "the bad input was accepted"
    return check


def _properties():
    props = [
        Property("momentum", "total momentum to round-off (random 2D flow, AV on)", "<= 1e-12",
                 _momentum),
        Property("mass", "particle masses unchanged", "0 (bitwise)", _mass),
        Property("energy", "energy error second order in dt (log2 of the ratio at dt, dt/2), "
                 "or exact to round-off (the row then shows the error)",
                 "[1.6, 2.4], or <= 1e-12 at dt and dt/2", _energy),
        Property("energy_identity", "semi-discrete energy identity sum m (v.a + du) = 0",
                 "<= 1e-12", _energy_identity),
        Property("uniform", "a uniform moving state on a 1D and a 2D lattice stays uniform",
                 "<= 1e-10", _uniform),
        Property("galilean", "a boosted run is the run, boosted", "<= 1e-9", _galilean),
        Property("linear_consistency", "order of the pressure-force error on a jittered "
                 "lattice", ">= 0.9", _linear_consistency),
        Property("soundwave_1d", "order of L1(v) of the 1D sound wave", ">= 1.8",
                 lambda ctx: _wave(ctx, 1)),
        Property("soundwave_2d", "order of L1(v) of the 2D sound wave", ">= 1.8",
                 lambda ctx: _wave(ctx, 2)),
        Property("contact", "pressure blip of the 1D contact, contrast 4", "<= 0.2", _contact),
        Property("restart", "a restarted run is bitwise the whole run", "0 (bitwise)", _restart),
        Property("engines", "compiled step loop bitwise the Python step", "0 (bitwise)",
                 _engines),
    ]
    for name, (_, words) in BAD_INPUTS.items():
        props.append(Property(f"error:{name}", f"bad input {name}: ValueError naming it",
                              "ValueError with " + ", ".join(repr(w) for w in words),
                              _error_check(name), claim="errors"))
    return {p.name: p for p in props}


#: property name -> Property (name, description, bound, check, claim), in table order
PROPERTIES = _properties()


def property_names() -> list:
    return list(PROPERTIES)


def _claims(obj) -> frozenset:
    c = getattr(obj, "claims", frozenset())
    known = {p.claim or p.name for p in PROPERTIES.values()}
    unknown = set(c) - known
    if unknown:
        raise ValueError(f"scheme {getattr(obj, 'name', obj)!r} claims unknown properties "
                         f"{sorted(unknown)}; the properties are: {', '.join(sorted(known))}")
    return frozenset(c)


def check_property(scheme, name, size="ci", run_kw=None, cache=None) -> Row:
    """One row of the table: run property ``name`` on ``scheme`` (see :func:`conformance`)."""
    if name not in PROPERTIES:
        raise ValueError(f"unknown property {name!r}; choose from {', '.join(PROPERTIES)}")
    if size not in SIZES:
        raise ValueError(f"size={size!r}: choose one of {', '.join(SIZES)}")
    obj = _fresh(scheme)
    prop = PROPERTIES[name]
    claimed = (prop.claim or prop.name) in _claims(obj)
    ctx = SimpleNamespace(scheme=scheme, size=SIZES[size], run_kw=dict(run_kw or {}),
                          cache={} if cache is None else cache)
    try:
        passed, measured, detail = prop.check(ctx)
    except Exception as exc:               # noqa: BLE001  (a crash is a failed property)
        passed, measured, detail = False, f"{type(exc).__name__}: {str(exc)[:160]}", "raised"
    if isinstance(measured, (np.floating, np.integer)):
        measured = float(measured)
    return Row(name, claimed, passed, measured, prop.bound, detail)


def conformance(scheme, size="ci", properties=None, **run_kw) -> Table:
    """Run the conformance suite on one scheme and return its table.

    Parameters
    ----------
    scheme : a name of ``hydro.SCHEMES``, a Scheme subclass or a Scheme instance (a user's
        scheme need not be registered)
    size : "ci" (a few seconds per scheme) or "default" (larger sizes, < 60 s per scheme)
    properties : names of :data:`PROPERTIES` to run (default all)
    **run_kw : keywords for every run (e.g. ``kernel="wendland_c2"``); scheme parameters go on
        the Scheme instance

    Returns
    -------
    Table : rows (property, claimed, passed, measured, bound, detail); ``assert_claims()``.

    Examples
    --------
    >>> t = conformance("ssph", properties=["momentum", "mass", "error:cfl"])
    >>> [(r.property, r.claimed, r.passed) for r in t.rows]
    [('momentum', True, True), ('mass', True, True), ('error:cfl', True, True)]
    >>> t.row("momentum").measured < 1e-12
    True
    """
    names = list(PROPERTIES) if properties is None else list(properties)
    obj = _fresh(scheme)
    t0 = time.perf_counter()
    cache = {}
    rows = [check_property(scheme, n, size, run_kw, cache) for n in names]
    return Table(scheme=getattr(obj, "name", str(scheme)), size=size, rows=rows,
                 seconds=time.perf_counter() - t0)
