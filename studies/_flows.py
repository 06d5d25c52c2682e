"""Helpers shared by the hydro studies (kh, noise, hydrostatic, acoustic; shocks and contact use
:data:`ORDER`, :func:`schemes` and :func:`warm_up`); not a study itself
(``meshless study --list`` skips files starting with ``_``).

* :data:`ORDER`, :func:`schemes`: every registered scheme, in table order (new ones join by name);
* :func:`run_options`: the ``hydro.run`` keywords of a scheme under the named settings;
* :func:`run_series`: a run through a list of sample times that survives a breakdown (the
  samples before it are kept, the failure recorded) and tells "unsupported" (the scheme refuses
  the problem at set-up) from "failed" (it broke down while running);
* :func:`status_text`: the one-line status of a case for the tables;
* :func:`warm_up`: compile a scheme once per worker before a case is timed.

Settings (docs/studies-2d.md, "Settings"):

``flow``
    the schemes with an artificial viscosity and an adaptive H (``uses_viscosity`` and
    ``adaptive_h``: the SPH family) run with the Morris & Monaghan (1997) viscosity switch times
    the Balsara (1995) factor, the quintic spline and 40 neighbours (``FLOW_SPH``): constant
    alpha = 1 damps a shear layer and the Gresho vortex far below the grid's, and the cubic
    spline at 32 neighbours pairs in a shear flow (measured, docs/studies-2d.md). Every other
    scheme (mfm: a Riemann solver and no viscosity; efg: its own support, an edge viscosity
    without switch) runs its defaults.
``default``
    the engine's defaults for everyone (alpha = 1, beta = 2, cubic spline, 32 neighbours in 2D).
``inviscid``
    the viscosity off (``av=False``) for every scheme that uses one, defaults otherwise (the
    linear acoustics of the acoustic study).

Load from a study file with ``_flows = meshless.study.load_helper(__file__, "_flows")`` (the
studies are imported by path, so this sibling is too).
"""
from __future__ import annotations

import re
import time

import numpy as np

#: every scheme of the engine, in table order (new schemes join by name)
ORDER = ("ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph", "mfm", "efg")
#: the SPH family's ``flow`` settings (module docstring)
FLOW_SPH = {"kernel": "quintic", "neighbours": 40, "av": {"switch": "mm97", "balsara": True}}
SETTINGS = ("flow", "default", "inviscid")
#: errors a run can end with (the engine raises ValueError naming the particle and the fix)
FAILURES = (ValueError, ArithmeticError, np.linalg.LinAlgError)


def schemes():
    """Every registered scheme: ORDER first, then the others alphabetically."""
    from meshless.hydro import SCHEMES as registered
    return tuple([s for s in ORDER if s in registered] + sorted(set(registered) - set(ORDER)))


_WARM = set()


def warm_up(scheme, dim):
    """Run ``scheme`` for two steps on a tiny ``dim``-D problem once per process, so the CPU
    times of the cases (cost tables) exclude numba compilation and cache loading."""
    if (scheme, dim) in _WARM:
        return
    import warnings

    from meshless import hydro, problems
    prob = problems.get("contact", dim=dim, n={1: 32, 2: 12, 3: 6}[dim])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            hydro.run(prob, scheme=scheme, t_end=1.0, max_steps=2, progress=False)
        except ValueError:
            pass
    _WARM.add((scheme, dim))


def run_options(scheme, settings):
    """``hydro.run`` keywords of ``scheme`` under ``settings`` (module docstring)."""
    from meshless.hydro import SCHEMES as registered
    if settings not in SETTINGS:
        raise ValueError(f"settings={settings!r}: use one of {', '.join(SETTINGS)}")
    cls = registered[scheme]
    if settings == "default":
        return {}
    if settings == "inviscid":
        return {"av": False} if cls.uses_viscosity else {}
    if cls.adaptive_h and cls.uses_viscosity:
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in FLOW_SPH.items()}
    return {}


def _t_from(msg, default):
    """The time an engine error names ("... at t=1.21 ..."), else ``default``."""
    m = re.search(r"at t=(?:np\.float64\()?([-+0-9.eE]+)", msg)
    try:
        return float(m.group(1)) if m else float(default)
    except ValueError:
        return float(default)


def run_series(problem, scheme, times, measure, keep=(), **options):
    """Run ``problem`` with ``scheme`` through the increasing ``times``, measuring at each.

    One :class:`meshless.hydro.Simulation` advanced to each time in turn
    (:meth:`~meshless.hydro.integrate.Simulation.advance_to`: the steps are shortened to land
    on it, so the run is bitwise the run with snapshots at those times), so a breakdown keeps
    every sample before it.  Building the simulation (no step) first tells whether the scheme
    accepts the problem at all.

    Parameters
    ----------
    measure : callable (state, t) -> dict
    keep : times whose final state is returned in ``states``
    **options : keywords of ``hydro.Simulation`` (kernel, neighbours, av, cfl, scheme
        parameters, ...)

    Returns
    -------
    dict
        ``t`` and ``metrics`` (one per time reached), ``states`` (time -> State for ``keep``),
        ``status`` ("ok"; "failed": the run or a metric raised after the last sample;
        "unsupported": the scheme refused the problem before any step), ``error`` (one
        "Type: message" or None), ``t_fail`` (the time the engine names, else the failing
        sample time), ``steps``, ``cpu_s`` (process time, all threads).
    """
    from meshless import hydro
    times = sorted(float(t) for t in times)
    out = {"t": [], "metrics": [], "states": {}, "status": "ok", "error": None, "t_fail": None,
           "steps": 0}
    keep = {round(float(t), 9) for t in keep}
    c0 = time.process_time()
    try:        # set-up only (no step): does the scheme accept this problem at all?
        sim = hydro.Simulation(problem, scheme, **options)
    except FAILURES as exc:
        out.update(status="unsupported", error=f"{type(exc).__name__}: {exc}",
                   cpu_s=time.process_time() - c0)
        return out
    for t in times:
        try:
            if t > 0.0:
                sim.advance_to(t, horizon=times[-1])
                out["steps"] = int(sim.steps)
            state = sim.output_state()
            m = measure(state, t)     # a metric refuses NaN states: also a failure
        except FAILURES as exc:
            msg = f"{type(exc).__name__}: {exc}"
            t_fail = getattr(exc, "t", None)
            out.update(status="failed", error=msg,
                       t_fail=float(t_fail) if t_fail is not None else _t_from(msg, t))
            break
        out["t"].append(t)
        out["metrics"].append(m)
        if round(t, 9) in keep:
            out["states"][t] = state
    out["cpu_s"] = time.process_time() - c0
    return out


def status_text(r, width=110):
    """``ok``, ``failed at t = ...: message`` or ``unsupported: message`` (one short line)."""
    if r.get("status", "ok") == "ok":
        return "ok"
    msg = (r.get("error") or "").splitlines()[0] if r.get("error") else ""
    msg = msg if len(msg) <= width else msg[:width - 3] + "..."
    if r["status"] == "failed":
        return f"failed at t = {r['t_fail']:.3g}: {msg}"
    return f"unsupported: {msg}"


def sample_times(t_end, dt):
    """0, dt, 2 dt, ... up to t_end (rounded to 1e-10)."""
    return [float(t) for t in np.round(np.arange(0.0, t_end + 0.5 * dt, dt), 10)]
