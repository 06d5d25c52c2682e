"""Helpers shared by the hydro studies (kh, noise, hydrostatic, acoustic; shocks, contact and
cost use :func:`schemes`, :func:`run` and :func:`warm_up`); not a study itself
(``meshless study --list`` skips files starting with ``_``).

* :func:`schemes`: every registered scheme, in the one scheme order (``hydro.SCHEMES``, in
  registration order: a scheme a user registers joins every study by name);
* :func:`run_options`: the ``hydro.run`` keywords of a scheme under the named settings;
* :func:`run`: ``hydro.run`` whose failure is data: it raises :class:`CaseFailed` carrying the
  case's record, ``"failed"`` (it broke down while running) or ``"unsupported"`` (the scheme
  refuses the problem at set-up);
* :func:`run_series`: a run through a list of sample times that survives a breakdown (the
  samples before it are kept, the failure recorded, told apart the same way);
* :func:`status_text`: the one-line status of a case for the tables;
* :func:`warm_up`: compile a scheme once per worker before a case is timed.

A failed case is recorded in one encoding everywhere (:func:`meshless.study.failure_record`):
``status`` ("ok", "failed" or "unsupported"), ``t_fail``, ``error``, ``particle`` and
``quantity``, read from the attributes of the engine's :class:`meshless.errors.Breakdown`,
never from its message.

Settings (docs/studies-2d.md, "Settings"; the defaults table: docs/defaults.md):

``default``
    the library defaults for everyone (``hydro.defaults(scheme, dim)``, nothing passed): the SPH
    family (``uses_viscosity`` and ``adaptive_h``) with the Morris & Monaghan (1997) switch (x the
    Balsara (1995) factor in 2D/3D) and the quintic spline at 6 / 40 / 113 neighbours; mfm and
    efg their own. The main setting of every study since issue 20.
``classic``
    the engine's defaults before issue 20 for the SPH family (constant alpha = 1, beta = 2, the
    cubic spline at 8 / 32 / 64 neighbours: ``{"kernel": "cubic", "av": {}}``), the defaults for
    everyone else; the comparison row that shows what a constant alpha does to a shear flow.
``flow``
    the settings the 2D studies measured and used before issue 20 (``FLOW_SPH``: switch x
    Balsara, quintic, 40 neighbours, in every dimension), kept by name; in 2D identical to
    ``default``.
``inviscid``
    the viscosity off (``av=False``) for every scheme that uses one, defaults otherwise (the
    linear acoustics of the acoustic study).
``uncoupled``
    efg without its 2D disorder control: ``volume_coupling=0, shear_alpha=1`` (no pressure on
    the cells' geometric volumes, the edge viscosity's full linear term everywhere: its 2D
    defaults until stop 34, docs/methods/efg-hydro.md sec. 11.4-11.5), the defaults for
    everyone else; the comparison row of what the coupling does.

Load from a study file with ``_flows = meshless.study.load_helper(__file__, "_flows")`` (the
studies are imported by path, so this sibling is too).
"""
from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from meshless.study import FAILURES, failure_record, status_text  # noqa: F401 (re-exported)

#: the SPH family's ``flow`` settings (module docstring)
FLOW_SPH = {"kernel": "quintic", "neighbours": 40, "av": {"switch": "mm97", "balsara": True}}
#: the SPH family's ``classic`` settings (the engine defaults before issue 20)
CLASSIC_SPH = {"kernel": "cubic", "av": {}}
SETTINGS = ("default", "classic", "flow", "inviscid", "uncoupled")


class Registered(Sequence):
    """The names of ``meshless.hydro.SCHEMES`` in registration order, read at each use: a
    study's ``SCHEMES = _flows.schemes()`` is live, so a scheme registered after the study was
    imported joins its cases and tables by name (a test may still replace it by a tuple)."""

    @staticmethod
    def _names():
        from meshless.hydro import SCHEMES as registered
        return tuple(registered)

    def __getitem__(self, k):
        return self._names()[k]

    def __len__(self):
        return len(self._names())

    def __eq__(self, other):
        if isinstance(other, (tuple, list, Sequence)):
            return self._names() == tuple(other)
        return NotImplemented

    __hash__ = None

    def __repr__(self):
        return f"Registered{self._names()!r}"


def schemes():
    """Every registered scheme, in the one scheme order (``meshless.hydro.SCHEMES``), as a live
    sequence (:class:`Registered`)."""
    return Registered()


class CaseFailed(Exception):
    """A case's run failed or was refused; ``record`` is its :func:`failure_record`."""

    def __init__(self, record):
        super().__init__(record["error"])
        self.record = record


def classify(exc, problem, scheme, t=None, **options):
    """The record of a run that raised ``exc``: ``"unsupported"`` when the scheme refuses the
    problem at set-up (a run without steps, ``max_steps=0``, raises too), else ``"failed"``
    (with the time, particle and quantity of a :class:`meshless.errors.Breakdown`, else ``t``)."""
    from meshless import hydro
    from meshless.errors import Breakdown
    if not isinstance(exc, Breakdown) or exc.t in (None, 0.0):
        opts = {k: v for k, v in options.items() if k not in ("max_steps", "progress")}
        try:
            hydro.run(problem, scheme=scheme, max_steps=0, progress=False, **opts)
        except FAILURES as refusal:
            return failure_record(refusal, "unsupported")
    return failure_record(exc, "failed", t=t)


def run(problem, scheme, **options):
    """``hydro.run(problem, scheme=scheme, progress=False, **options)``; a failure raises
    :class:`CaseFailed` with the case's record (:func:`classify`)."""
    from meshless import hydro
    try:
        return hydro.run(problem, scheme=scheme, progress=False, **options)
    except FAILURES as exc:
        t = options.get("t_end", getattr(problem, "t_end", None))
        raise CaseFailed(classify(exc, problem, scheme, t=t, **options)) from exc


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
    if settings == "uncoupled":
        d = getattr(cls, "defaults", {})
        return {"volume_coupling": 0.0, "shear_alpha": 1.0} if "volume_coupling" in d else {}
    if cls.adaptive_h and cls.uses_viscosity:
        table = FLOW_SPH if settings == "flow" else CLASSIC_SPH
        return {k: (dict(v) if isinstance(v, dict) else v) for k, v in table.items()}
    return {}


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
        ``t``, ``metrics`` (lists over the samples reached), ``states`` ({t: State}),
        ``steps``, ``cpu_s`` (process time, all threads), and the outcome
        (:func:`meshless.study.failure_record`): ``status`` ("ok"; "failed": the run or a
        metric raised after the last sample; "unsupported": the scheme refused the problem
        before any step), ``error`` ("Type: message" or None), ``t_fail`` (the time of the
        engine's Breakdown, else the failing sample time), ``particle`` and ``quantity`` (of
        the Breakdown, else None).
    """
    from meshless import hydro
    times = sorted(float(t) for t in times)
    out = {"t": [], "metrics": [], "states": {}, "status": "ok", "error": None, "t_fail": None,
           "particle": None, "quantity": None, "steps": 0}
    keep = {round(float(t), 9) for t in keep}
    c0 = time.process_time()
    try:        # set-up only (no step): does the scheme accept this problem at all?
        sim = hydro.Simulation(problem, scheme, **options)
    except FAILURES as exc:
        out.update(failure_record(exc, "unsupported"), cpu_s=time.process_time() - c0)
        return out
    for t in times:
        try:
            if t > 0.0:
                sim.advance_to(t, horizon=times[-1])
                out["steps"] = int(sim.steps)
            state = sim.output_state()
            m = measure(state, t)     # a metric refuses NaN states: also a failure
        except FAILURES as exc:
            out.update(failure_record(exc, "failed", t=t))
            break
        out["t"].append(t)
        out["metrics"].append(m)
        if round(t, 9) in keep:
            out["states"][t] = state
    out["cpu_s"] = time.process_time() - c0
    return out


def sample_times(t_end, dt):
    """0, dt, 2 dt, ... up to t_end (rounded to 1e-10)."""
    return [float(t) for t in np.round(np.arange(0.0, t_end + 0.5 * dt, dt), 10)]


def map_panel(ax, r, t, draw):
    """One panel of a particle-map figure: ``draw(ax, m)`` with the map of run ``r`` (a study
    result with ``maps``) at time ``t``, its arrays as floats, or the reason there is none
    written in the panel ("not run", "not run this far", "failed at t = ...").  Returns what
    ``draw`` returns (the artist for the colour bar), None without a map."""
    m = None if r is None else {round(mm["t"], 9): mm for mm in r.get("maps", ())}.get(round(t, 9))
    if m is None:
        if r is None:
            txt = "not run"
        elif r.get("t_fail") is not None:
            txt = f"failed at t = {r['t_fail']:.3g}"
        else:
            txt = "not run this far" if r["status"] == "ok" else r["status"]
        ax.text(0.5, 0.5, txt, ha="center", va="center", transform=ax.transAxes, fontsize=8)
        return None
    return draw(ax, {k: np.asarray(v, dtype=float) for k, v in m.items()})


def finish_maps(fig, axes, im, title, label, path, top=0.96):
    """Equal aspect and no ticks on every panel, the title, a colour bar of ``im`` at the right
    (labelled ``label``) and the figure saved to ``path`` (90 dpi) and closed."""
    import matplotlib.pyplot as plt
    for ax in np.ravel(axes):
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.95, top))
    if im is not None:
        cax = fig.add_axes((0.955, 0.25, 0.01, 0.5))
        fig.colorbar(im, cax=cax, label=label)
    fig.savefig(path, dpi=90)
    plt.close(fig)
