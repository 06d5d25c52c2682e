"""The run loop: time steps to t_end, snapshots, progress line, checkpoint / restart, CLI.

``run(problem, scheme=...)`` advances :class:`meshless.hydro.integrate.Simulation` with the
global CFL time step (shortened to land exactly on snapshot times and on t_end) and returns a
:class:`Result`.  A checkpoint (``meshless.io.save_checkpoint``) holds every array of the state,
the pair list, the time, the step count, the next time step, the log and the snapshots taken,
so a run restarted from it continues bitwise identically to an uninterrupted one (nothing in a
step depends on when the pair list was built or on when checkpoints were written).
"""
from __future__ import annotations

import os
import pathlib
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from meshless import io as _io
from meshless.errors import Breakdown
from meshless.hydro.integrate import Simulation, threads_for
from meshless.hydro.state import PUBLIC, State

__all__ = ["run", "run_cli", "Result"]

_LOG_KEYS = ("t", "dt", "energy", "kinetic", "thermal", "momentum", "iterations", "residual",
             "constraint", "rebuilds")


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


def _log_step(log, t, dt, ek, eth, momentum, info, builds):
    """Append one step to the run log (columns of :data:`_LOG_KEYS`, then any other scalar
    diagnostic the scheme reports, e.g. efg's solves, cond, phase times, NaN where absent)."""
    log["t"].append(float(t))
    log["dt"].append(float(dt))
    log["energy"].append(float(ek + eth))
    log["kinetic"].append(float(ek))
    log["thermal"].append(float(eth))
    log["momentum"].append(np.array(momentum))
    log["iterations"].append(int(info.get("iterations", 0)))
    log["residual"].append(float(info.get("residual", 0.0)))
    log["constraint"].append(float(info.get("constraint", np.nan)))
    log["rebuilds"].append(builds)
    for k, val in info.items():
        if k in _LOG_KEYS or not np.isscalar(val) or isinstance(val, (str, bytes)):
            continue
        col = log.setdefault(k, [np.nan] * (len(log["t"]) - 1))
        col.append(float(val))
    for k, col in log.items():
        if len(col) < len(log["t"]):
            col.append(np.nan)


class _Chunk:
    """Steps per call of the compiled loop: about ``seconds`` of wall time each (progress and
    wall-clock checkpoints happen between calls), at most ``cap``."""

    def __init__(self, seconds=0.2, cap=4096):
        self.seconds, self.cap = seconds, cap
        self.per_step = None

    def size(self, left=None, checkpoint_every=None):
        budget = self.seconds if checkpoint_every is None else min(self.seconds, checkpoint_every)
        k = 8 if self.per_step is None else int(budget / max(self.per_step, 1e-9))
        k = max(1, min(k, self.cap))
        return k if left is None else max(1, min(k, left))

    def record(self, steps, seconds):
        if steps:
            self.per_step = seconds / steps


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


#: default ceiling of the projected number of steps (t_end - t) / dt; see :func:`run`
STEP_BUDGET = 10_000_000


def problem_fingerprint(problem) -> dict:
    """What identifies a problem's initial conditions: name, parameters, particle count and a
    sha1 of the initial x, v, m, u (so a checkpoint of another problem, another n or other
    initial conditions at the same n is refused on restart)."""
    import hashlib
    h = hashlib.sha1()
    for attr in ("x", "v", "m", "u"):
        a = np.ascontiguousarray(np.asarray(getattr(problem, attr), dtype=np.float64))
        h.update(attr.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    params = getattr(problem, "params", None)
    try:
        params = _io.to_jsonable(params or {})
    except TypeError:
        params = repr(params)
    return {"name": getattr(problem, "name", None), "params": params,
            "n_particles": int(np.asarray(problem.x).reshape(len(problem.m), -1).shape[0]),
            "initial_sha1": h.hexdigest()}


def _config(sim, problem):
    return {"scheme": sim.scheme.describe(), "kernel": sim.kernel_name, "neighbours": sim.n_ngb,
            "cfl": sim.cfl, "av": sim.av.as_dict(), "h_from": sim.h_from, "n": int(sim.state.n),
            "dim": int(sim.dim), "gamma": sim.gamma, "problem": getattr(problem, "name", None)}


def _save(path, sim, problem, log, snaps, snap_done, fixed_dt):
    st = sim.state
    ckpt = {
        "config": _io.to_jsonable(_config(sim, problem)),
        "problem": problem_fingerprint(problem),
        "state": st.arrays(),
        "t": sim.t, "steps": sim.steps, "dt_next": sim.dt_next,
        "dt_limiter": int(getattr(sim, "dt_limiter", -1)),
        "pairs": sim.pairs.get_state(),
        "log": {k: list(v) for k, v in log.items()},
        "snapshots": [[t, d] for t, d in snaps],
        "snap_done": snap_done,
        "fixed_dt": fixed_dt,
        "last": {k: float(v) for k, v in sim.last.items()},
    }
    return _io.save_checkpoint(path, ckpt)


def run(problem, scheme="ssph", kernel=None, neighbours=None, t_end=None, snapshots=(),
        progress=True, checkpoint=None, checkpoint_every=None, restart=None, cfl=0.3, av=None,
        dt=None, max_steps=None, skin=None, h_from="number", step_budget=STEP_BUDGET,
        engine="auto", **scheme_params) -> Result:
    """Run one hydrodynamics problem with one scheme (any name of ``meshless.hydro.SCHEMES``).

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
        remaining steps (t_end - t) / dt exceeds this (default ``STEP_BUDGET`` = 1e7; None: no
        limit): a run that would take absurdly long says so at once instead of hanging
    engine : "auto" (default), "compiled" or "python": who advances the step
        (:class:`~meshless.hydro.integrate.Simulation`; the compiled step loop of
        :mod:`meshless.hydro.steploop` gives bitwise the same trajectory, faster)
    **scheme_params : passed to the scheme (e.g. ``alpha=0.5`` for ydisph)

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        Invalid input (problem arrays, options), time-step collapse (dt < 1e-12 t_end or not
        finite), a projected step count above ``step_budget``, non-positive u, a particle
        leaving a non-periodic box, a checkpoint of a different run or problem, or one already
        past ``t_end``.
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
    log = {k: [] for k in _LOG_KEYS}
    snaps = []
    snap_done = 0
    if restart is not None:
        ck = _io.load_checkpoint(restart)
        need = ("config", "state", "t", "steps", "dt_next", "dt_limiter", "pairs", "log",
                "snapshots", "last")
        missing = [k for k in need if not isinstance(ck, dict) or k not in ck]
        if missing:
            raise ValueError(f"restart file {restart} is a meshless checkpoint but not of a hydro "
                             f"run (no {', '.join(missing)}); restart from the checkpoint.npz "
                             "that meshless.hydro.run / meshless run wrote")
        state = State.from_arrays(ck["state"])
        sim = Simulation(problem, scheme, kernel, neighbours, cfl, av, skin, h_from, state=state,
                         engine=engine, **scheme_params)
        want = _io.to_jsonable(_config(sim, problem))
        if ck["config"] != want:
            diff = {k: (ck["config"].get(k), want.get(k)) for k in want if ck["config"].get(k) != want.get(k)}
            raise ValueError(f"restart file {restart} belongs to a different run: (checkpoint, now) = {diff}")
        fp, now = ck.get("problem"), problem_fingerprint(problem)
        if fp != now:
            if fp is None:
                raise ValueError(f"restart file {restart} records no problem fingerprint (written "
                                 "by an older meshless); rerun from the start")
            diff = {k: (fp.get(k), now.get(k)) for k in now if fp.get(k) != now.get(k)}
            if "params" in diff:
                pa, pb = diff["params"]
                if isinstance(pa, dict) and isinstance(pb, dict):
                    diff["params"] = {k: (pa.get(k), pb.get(k)) for k in set(pa) | set(pb)
                                      if pa.get(k) != pb.get(k)}
            raise ValueError(f"restart file {restart} is a checkpoint of another problem or other "
                             f"initial conditions: (checkpoint, now) = {diff}; restart with the "
                             "problem and parameters the checkpoint was written with")
        if ck["t"] > t_end * (1 + 1e-12):
            raise ValueError(f"restart file {restart} is at t={ck['t']!r}, already past "
                             f"t_end={t_end!r}; give a larger t_end to continue it")
        sim.pairs.set_state(ck["pairs"])
        sim.t, sim.steps, sim.dt_next = ck["t"], int(ck["steps"]), ck["dt_next"]
        sim.dt_limiter = int(ck["dt_limiter"])
        sim.last = dict(ck["last"])
        log = {k: list(v) for k, v in ck["log"].items()}
        for k in _LOG_KEYS:
            log.setdefault(k, [])
        snaps = [(t, d) for t, d in ck["snapshots"]]
        # times of this call's list already passed (for a bitwise continuation pass the same
        # snapshot times as the original run: the steps are shortened to land on them)
        snap_done = sum(1 for s in snap_times if s <= sim.t + 1e-12 * t_end)
    else:
        sim = Simulation(problem, scheme, kernel, neighbours, cfl, av, skin, h_from,
                         engine=engine, **scheme_params)
    label = f"{getattr(problem, 'name', 'run')}/{sim.scheme.name}"
    prog = _Progress(progress, label)
    prog.steps0 = sim.steps
    chunk = _Chunk()
    last_ckpt = time.time()
    eps = 1e-12 * t_end
    # snapshots at t = 0 (or already passed times on a fresh run)
    while snap_done < len(snap_times) and snap_times[snap_done] <= sim.t + eps:
        snaps.append((sim.t, _snapshot_dict(sim)))
        snap_done += 1
    try:
        while sim.t < t_end - eps:
            if max_steps is not None and sim.steps >= max_steps:
                break
            step_dt = float(dt) if dt is not None else sim.dt_next
            if not np.isfinite(step_dt) or step_dt < eps:
                k = int(getattr(sim, "dt_limiter", -1))
                st = sim.state
                where = ""
                if k >= 0:
                    where = (f" limited by particle {k}: x={st.x[k].tolist()}, v={st.v[k].tolist()}, "
                             f"u={st.u[k]!r}, rho={st.rho[k]!r}, H={st.H[k]!r}, "
                             f"v_sig={sim.vsig[k]!r}")
                raise Breakdown(f"time step collapsed to dt={step_dt!r} at t={sim.t!r} (step "
                                f"{sim.steps}){where}; the flow has a singularity or the "
                                "scheme went unstable: check the initial conditions, raise the "
                                "viscosity or lower cfl", t=sim.t, particle=k if k >= 0 else None,
                                quantity="dt", value=step_dt)
            if step_budget is not None and dt is None and (t_end - sim.t) / step_dt > step_budget:
                k = int(getattr(sim, "dt_limiter", -1))
                st = sim.state
                who = (f"particle {k} (x={st.x[k].tolist()}, v={st.v[k].tolist()}, u={st.u[k]!r}, "
                       f"v_sig={sim.vsig[k]!r})") if k >= 0 else "the time-step limiter"
                raise ValueError(f"dt={step_dt:.3g} at t={sim.t:.6g} projects "
                                 f"{(t_end - sim.t) / step_dt:.3g} more steps to t_end={t_end:g}, "
                                 f"above step_budget={step_budget:g}; dt is set by {who}: check "
                                 "that particle's initial velocity and energy, or pass a larger "
                                 "step_budget (None: no limit)")
            target = snap_times[snap_done] if snap_done < len(snap_times) else t_end
            if sim.fast is not None:
                # the compiled loop: many steps per call, back here to land on target, to
                # rebuild, for a failed check (raised above next time) and for progress
                k = chunk.size(None if max_steps is None else max_steps - sim.steps,
                               checkpoint_every if checkpoint is not None else None)
                t_call = time.perf_counter()
                with threads_for(sim.state.n):
                    rec = sim.fast.advance(k, target=target, dt=dt, eps=eps, t_end=t_end,
                                           budget=step_budget if dt is None else None,
                                           pause=prog.next_pause())
                chunk.record(rec["t"].size, time.perf_counter() - t_call)
                for j in range(rec["t"].size):
                    _log_step(log, rec["t"][j], rec["dt"][j], rec["kinetic"][j],
                              rec["thermal"][j], rec["momentum"][j], {}, int(rec["rebuilds"][j]))
            else:
                land = sim.t + step_dt >= target - eps
                if land:
                    step_dt = target - sim.t
                info = sim.step(step_dt)
                if land:
                    sim.t = target
                st = sim.state
                _log_step(log, sim.t, step_dt, st.kinetic_energy(), st.thermal_energy(),
                          st.momentum(), info, sim.pairs.builds)
            while snap_done < len(snap_times) and snap_times[snap_done] <= sim.t + eps:
                snaps.append((sim.t, _snapshot_dict(sim)))
                snap_done += 1
            if checkpoint is not None and checkpoint_every is not None and \
                    time.time() - last_ckpt >= checkpoint_every:
                _save(checkpoint, sim, problem, log, snaps, snap_done, dt)
                last_ckpt = time.time()
            prog.update(sim, t_end)
    finally:
        prog.update(sim, t_end, force=True)
        prog.close()
    if checkpoint is not None:
        _save(checkpoint, sim, problem, log, snaps, snap_done, dt)
    out_log = {}
    for k, vals in log.items():
        if k == "momentum":
            out_log[k] = np.array(vals, dtype=float).reshape(-1, sim.dim)
        else:
            out_log[k] = np.array(vals, dtype=int if k in ("iterations", "rebuilds") else float)
    info = _config(sim, problem)
    info.update(wall_time=time.time() - t0_wall, warnings=list(sim.warnings),
                pair_builds=sim.pairs.builds)
    return Result(state=sim.output_state(), t=sim.t, steps=sim.steps, snapshots=snaps, log=out_log,
                  info=info)


def writable_dir(path) -> str | None:
    """Create ``path`` (and parents) and check that a file can be written in it, before any work.

    Returns None when it can, else a one-line reason (a run that cannot save its result must
    say so before computing it).
    """
    path = pathlib.Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".meshless-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        return f"cannot write there ({exc.strerror or exc}); choose a writable folder"
    return None


def run_cli(args) -> int:
    """``meshless run PROBLEM --scheme NAME --n N ...`` (arguments parsed by meshless.cli).

    Writes ``final.npz`` and ``snapshot_XXX.npz`` (arrays x, v, m, u, rho, p, H, Z, y, V and a
    ``meta`` entry: problem name and parameters, scheme, kernel, t, steps ...) with
    :func:`meshless.io.save_snapshot` into ``--out`` (default ``runs/PROBLEM-SCHEME-nN``);
    ``--format h5`` writes ``.h5`` files instead (h5py, optional extra ``h5``);
    ``--checkpoint-every S`` writes ``checkpoint.npz`` there every S seconds of wall-clock time,
    ``--restart FILE`` continues from one. Progress goes to stderr (a bar on a terminal, a line
    per tenth of the run otherwise); ``--quiet`` silences it.
    """
    from meshless import problems

    kw = {} if args.dim is None else {"dim": args.dim}
    try:
        prob = problems.get(args.problem, n=args.n, **kw)
    except ValueError as exc:
        print(f"meshless run: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out) if args.out else pathlib.Path("runs") / f"{prob.name}-{args.scheme}-n{args.n}"
    fmt = getattr(args, "format", None) or "npz"
    if fmt == "h5":
        try:
            _io._h5py()
        except ImportError as exc:
            print(f"meshless run: error: --format h5: {exc}", file=sys.stderr)
            return 2
    err = writable_dir(out)
    if err:
        print(f"meshless run: error: --out {out}: {err}", file=sys.stderr)
        return 2
    ext = ".h5" if fmt == "h5" else ".npz"
    stale = sorted(p.name for p in out.glob(f"snapshot_*{ext}"))
    if stale:
        print(f"meshless run: warning: {out} holds {len(stale)} snapshot file(s) of an earlier run "
              f"({stale[0]} ...); this run overwrites those it writes, the others are not part "
              "of it: use a fresh --out to keep runs apart", file=sys.stderr)
    ckpt = out / "checkpoint.npz" if (args.checkpoint_every is not None or args.restart) else None
    try:
        res = run(prob, scheme=args.scheme, kernel=args.kernel,
                  neighbours=args.neighbours, t_end=args.t_end, snapshots=args.snapshots or (),
                  checkpoint=ckpt, checkpoint_every=args.checkpoint_every, restart=args.restart,
                  progress=not getattr(args, "quiet", False),
                  engine=getattr(args, "engine", None) or "auto")
    except (ValueError, OSError) as exc:
        print(f"meshless run: error: {exc}", file=sys.stderr)
        return 1
    meta = {"problem": prob.name, "problem_params": prob.params,
            "problem_args": {"n": args.n, **kw}, **res.info, "t": res.t,
            "steps": res.steps}
    meta.pop("warnings", None)
    final = {k: np.array(getattr(res.state, k)) for k in PUBLIC + ("H", "Z", "y", "V", "alpha_visc")}
    paths = [_io.save_snapshot(out / f"final{ext}", final, meta, format=fmt)]
    for k, (t, arrays) in enumerate(res.snapshots):
        paths.append(_io.save_snapshot(out / f"snapshot_{k:03d}{ext}", arrays, {**meta, "t": t},
                                       format=fmt))
    print(f"{prob.name} / {args.scheme}: {res.steps} steps to t = {res.t:.6g} in "
          f"{res.info['wall_time']:.1f} s; wrote {len(paths)} file(s) to {out}")
    return 0
