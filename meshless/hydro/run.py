"""The run driver: stops, snapshots, progress line, checkpoints (the CLI runner of
``meshless run`` is :mod:`meshless.cli_run`).

``run(problem, scheme=...)`` advances a :class:`meshless.hydro.integrate.Simulation` with
:meth:`~meshless.hydro.integrate.Simulation.advance_to` to each snapshot time and to t_end
(the global CFL step shortened to land exactly on them) and returns a :class:`Result`.
Checkpoints (:mod:`meshless.hydro.checkpoint`) hold everything a run needs to continue, so a
run restarted from one continues bitwise identically to an uninterrupted one.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from meshless.hydro import checkpoint as _checkpoint
from meshless.hydro import memory as _memory
from meshless.hydro.checkpoint import problem_fingerprint  # noqa: F401 (public name)
from meshless.hydro.integrate import STEP_BUDGET, Simulation
from meshless.hydro.state import PUBLIC, State

__all__ = ["run", "Result"]

@dataclass
class Result:
    """What :func:`run` returns.

    Attributes
    ----------
    state : State
        Final particle state (attributes x, v, m, u, rho, p, H, Z, y, V, alpha_visc, ...).
    t : float
        Final time.
    steps : int
        Number of time steps taken (in total, across restarts).
    snapshots : list of (t, dict)
        Requested snapshots: time and a dict of arrays (x, v, m, u, rho, p, H, Z, y, V).
    log : dict of numpy arrays
        Per step: t, dt, energy (kinetic + thermal), kinetic, thermal, momentum (steps, dim),
        iterations and residual (ydisph relaxation, efg mass solves; 0 otherwise), constraint
        (ve: max |sum_j V_j W_ij - 1|; NaN otherwise), rebuilds (pair-list builds so far), and
        one column per other scalar diagnostic the scheme reports (NaN where it did not).
    info : dict
        Scheme, kernel, neighbours, viscosity, wall time, warnings.
    """

    state: State
    t: float
    steps: int
    snapshots: list = field(default_factory=list)
    log: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)


def _snapshot_dict(sim) -> dict:
    st = sim.output_state()
    keys = PUBLIC + ("H", "Z", "y", "V", "alpha_visc")
    return {k: np.array(getattr(st, k)) for k in keys}


class _Progress:
    """Progress of one run on stderr (``meshless.progress.Bar`` over simulated time).

    On a terminal: one bar (t / t_end, step, dt, steps/s, elapsed, ETA from the rate of
    simulated time) redrawn in place at most once every 0.2 s. Redirected (not a TTY): one
    plain line at each tenth of the way from the start time to t_end and a last line at the
    end, no carriage returns. ``enabled=False`` prints nothing.
    """

    def __init__(self, enabled, label):
        from meshless.progress import Bar
        self.enabled = enabled
        self.label = label
        self.steps0 = None
        self.t_start = None
        self.bar = None
        self._Bar = Bar
        self._next_tenth = 1
        self._final = None
        self.shown = False
        self.t0 = time.time()

    def _line(self, sim, t_end):
        rate = (sim.steps - self.steps0) / max(time.time() - self.t0, 1e-9)
        return (f"[{self.label}] step {sim.steps}  t = {sim.t:.5g} / {t_end:.5g}  "
                f"dt = {sim.dt_next:.3g}  {rate:.1f} steps/s")

    def next_pause(self):
        """Simulated time after which a run stepping many steps per call must come back here:
        the next tenth of a redirected log (its first update comes after the first step)."""
        if not self.enabled or (self.bar is not None and self.bar.tty):
            return np.inf
        if self.bar is None:
            return -np.inf
        if self._next_tenth >= 10:
            return np.inf
        return self.t_start + (self._next_tenth - 1e-9) / 10 * self.bar.total

    def update(self, sim, t_end, force=False):
        if not self.enabled:
            return
        if self.steps0 is None:
            self.steps0 = sim.steps
        if self.bar is None:
            self.t_start = float(sim.t)
            self.bar = self._Bar(max(t_end - self.t_start, 1e-300), f"[{self.label}]",
                                 fmt=lambda d, tot: f"t = {self.t_start + d:.4g} / {t_end:.4g}",
                                 every=0.2)
        done = float(sim.t) - self.t_start
        rate = (sim.steps - self.steps0) / max(time.time() - self.t0, 1e-9)
        extra = f"step {sim.steps}  dt {sim.dt_next:.2g}  {rate:.0f} steps/s"
        milestone = None
        if not self.bar.tty and not force:
            tenth = int(10 * done / self.bar.total + 1e-9)
            if tenth >= self._next_tenth and tenth < 10:
                self._next_tenth = tenth + 1
                milestone = self._line(sim, t_end)
        if force:    # run() forces a last update when it stops: that is the final line
            self._final = self._line(sim, t_end) + f"  ({time.time() - self.t0:.1f} s)"
        self.bar.update(done, extra=extra, milestone=milestone, force=force)
        self.shown = True

    def close(self):
        if self.enabled and self.bar is not None:
            self.bar.close(final=self._final)


def run(problem, scheme="ssph", kernel=None, neighbours=None, t_end=None, snapshots=(),
        progress=True, checkpoint=None, checkpoint_every=None, restart=None, cfl=0.3, av=None,
        dt=None, max_steps=None, skin=None, h_from="number", step_budget=STEP_BUDGET,
        engine="auto", **scheme_params) -> Result:
    """Run one hydrodynamics problem with one scheme (any name of ``meshless.hydro.SCHEMES``).

    A short driver over :meth:`Simulation.advance_to <meshless.hydro.integrate.Simulation.advance_to>`:
    it advances to each snapshot time and to ``t_end`` in turn, records the snapshots, shows
    progress and writes checkpoints (:mod:`meshless.hydro.checkpoint`).

    Parameters
    ----------
    problem : Problem (``meshless.problems.get``) or any object with ``box, x, v, m, u, gamma``
        (optionally ``t_end, fixed, accel, rho, name``).
    scheme : a name of ``SCHEMES`` or a Scheme object: the (Z, y) SPH family "ssph", "ssph-ac",
        "disph", "ydisph", "ve", "spsph" (docs/hydro.md, docs/methods/spsph.md); meshless finite
        mass "mfm" (docs/methods/mfm.md); element-free Galerkin "efg" (docs/methods/efg-hydro.md)
    kernel : kernel name (``meshless.kernels``; default ``hydro.defaults(scheme, dim)``, the one
        table of docs/defaults.md: the quintic for the SPH family, the scheme's own otherwise)
    neighbours : target neighbour number (default: the same table; with a kernel named and no
        neighbour number, the scheme's own or the cubic spline's 8 / 32 / 64 in 1D / 2D / 3D)
    t_end : end time (default ``problem.t_end``)
    snapshots : times at which to record the state (the step is shortened to land on them)
    progress : one-line progress display on stderr, updated about once a second
    checkpoint : path of the checkpoint file to write (at the end, and every
        ``checkpoint_every`` seconds of wall-clock time)
    restart : checkpoint file to continue from (same problem and settings)
    cfl : Courant factor, dt = cfl min_i [(H_i/2) / max_j v_sig,ij]
    av : viscosity settings (None: the same table, the Morris & Monaghan switch for the SPH
        family; dict or Viscosity; {} for constant alpha = 1, beta = 2; False: off)
    dt : fixed time step instead of the CFL one (tests of the integrator)
    max_steps : stop after this many steps in total (t may stay below t_end)
    skin : Verlet-list margin; h_from : "number" or "mass" (which sum fixes H)
    step_budget : stop with an error naming the limiting particle when the projected number of
        remaining steps (t_end - t) / dt exceeds this (default ``STEP_BUDGET`` = 1e7; a fixed
        ``dt`` included; None: no limit): a run that would take absurdly long says so at once
        instead of hanging
    engine : "auto" (default), "compiled" or "python": who advances the step
        (:class:`~meshless.hydro.integrate.Simulation`; the compiled step loop of
        :mod:`meshless.hydro.steploop` gives bitwise the same trajectory, faster)
    **scheme_params : passed to the scheme (e.g. ``alpha=0.5`` for ydisph)

    Returns
    -------
    Result

    Raises
    ------
    Breakdown (a ValueError)
        Time-step collapse, non-positive u, a particle leaving a non-periodic box, H that
        cannot be solved for (:class:`meshless.errors.Breakdown`: ``t``, ``particle``,
        ``quantity``).
    ValueError
        Invalid input (problem arrays, options), a projected step count above
        ``step_budget``, a checkpoint of a different run or problem, or one already past
        ``t_end``.
    """
    t0_wall = time.time()
    t_end = float(getattr(problem, "t_end", None) if t_end is None else t_end)
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end={t_end!r} must be a positive time (the problem gives none)")
    snap_times = sorted(float(s) for s in snapshots)
    if any(not (0 <= s <= t_end) for s in snap_times):
        raise ValueError(f"snapshot times {snap_times} must lie in [0, t_end={t_end}]")
    if checkpoint_every is not None and checkpoint is None:
        raise ValueError("checkpoint_every needs a checkpoint path (checkpoint='run.npz')")
    if checkpoint_every is not None and not (np.isfinite(checkpoint_every) and checkpoint_every >= 0):
        raise ValueError(f"checkpoint_every={checkpoint_every!r} must be >= 0 seconds of wall-clock "
                         "time between checkpoints (0: after every step)")
    if max_steps is not None and (isinstance(max_steps, bool) or int(max_steps) != max_steps
                                  or max_steps < 0):
        raise ValueError(f"max_steps={max_steps!r} must be a non-negative integer (or None)")
    if step_budget is not None and not step_budget > 0:
        raise ValueError(f"step_budget={step_budget!r} must be positive (or None for no limit)")
    if dt is not None and not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt={dt!r} must be a positive time step")
    _memory.check_run(problem, scheme, neighbours, skin)   # before the pair lists exist

    def make(state=None):
        return Simulation(problem, scheme, kernel, neighbours, cfl, av, skin, h_from, state=state,
                          engine=engine, **scheme_params)

    snaps = []
    if restart is not None:
        sim, ck = _checkpoint.restore(restart, problem, make, t_end=t_end)
        snaps = [(t, d) for t, d in ck.get("snapshots", [])]
    else:
        sim = make()
    eps = 1e-12 * t_end
    # the stops: the snapshot times not yet passed (for a bitwise continuation pass the same
    # snapshot times as the original run: the steps are shortened to land on them), and t_end
    if restart is None:
        snaps += [(sim.t, _snapshot_dict(sim)) for s in snap_times if s <= sim.t + eps]
    stops = [s for s in snap_times if s > sim.t + eps]
    if not stops or stops[-1] < t_end - eps:
        stops.append(t_end)
    label = f"{getattr(problem, 'name', 'run')}/{sim.scheme.name}"
    prog = _Progress(progress, label)
    prog.steps0 = sim.steps
    wall = {"last": time.time()}

    def save():
        _checkpoint.save(checkpoint, sim, problem,
                         {"snapshots": [[t, d] for t, d in snaps], "fixed_dt": dt})

    def between(s):
        if checkpoint is not None and checkpoint_every is not None and \
                time.time() - wall["last"] >= checkpoint_every:
            save()
            wall["last"] = time.time()
        prog.update(s, t_end)

    try:
        for stop in stops:
            sim.advance_to(stop, dt=dt, max_steps=max_steps, step_budget=step_budget,
                           horizon=t_end, callback=between, pause=prog.next_pause)
            if sim.t < stop - 1e-12 * stop:
                break                                       # max_steps
            if any(abs(s - stop) <= eps for s in snap_times):
                snaps.append((sim.t, _snapshot_dict(sim)))
    finally:
        prog.update(sim, t_end, force=True)
        prog.close()
    if checkpoint is not None:
        save()
    info = _checkpoint.config(sim, problem)
    info.update(wall_time=time.time() - t0_wall, warnings=list(sim.warnings),
                pair_builds=sim.pairs.builds)
    return Result(state=sim.output_state(), t=sim.t, steps=sim.steps, snapshots=snaps,
                  log=sim.log_arrays(), info=info)
