"""Checkpoints of a hydro run and the fingerprint of a problem's initial conditions.

A checkpoint (:func:`save`, written atomically by :func:`meshless.io.save_checkpoint`) holds
every array of the state, the pair list, the time, the step count, the next time step, the
run's log and whatever the run loop adds (its snapshots); :func:`restore` refuses a checkpoint
of another run (settings) or of another problem (its fingerprint), so a run restarted from it
continues bitwise identically to an uninterrupted one (nothing in a step depends on when the
pair list was built or on when checkpoints were written).
"""
from __future__ import annotations

import hashlib

import numpy as np

from meshless import io as _io
from meshless.hydro.state import State

__all__ = ["problem_fingerprint", "config", "save", "restore"]

#: what a hydro checkpoint must hold
_NEED = ("config", "state", "t", "steps", "dt_next", "dt_limiter", "pairs", "log", "last")


def problem_fingerprint(problem) -> dict:
    """What identifies a problem's initial conditions: name, parameters, particle count and a
    sha1 of the initial x, v, m, u (so a checkpoint of another problem, another n or other
    initial conditions at the same n is refused on restart)."""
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


def config(sim, problem) -> dict:
    """The settings a restart must match (scheme and its parameters, kernel, neighbours, cfl,
    viscosity, h_from, particle count, dimension, gamma, problem name)."""
    return {"scheme": sim.scheme.describe(), "kernel": sim.kernel_name, "neighbours": sim.n_ngb,
            "cfl": sim.cfl, "av": sim.av.as_dict(), "h_from": sim.h_from, "n": int(sim.state.n),
            "dim": int(sim.dim), "gamma": sim.gamma, "problem": getattr(problem, "name", None)}


def save(path, sim, problem, extra=None):
    """Write ``sim`` (and the run loop's ``extra`` entries) to ``path``; returns the path."""
    ckpt = {
        "config": _io.to_jsonable(config(sim, problem)),
        "problem": problem_fingerprint(problem),
        "state": sim.state.arrays(),
        "t": sim.t, "steps": sim.steps, "dt_next": sim.dt_next,
        "dt_limiter": int(getattr(sim, "dt_limiter", -1)),
        "pairs": sim.pairs.get_state(),
        "log": {k: list(v) for k, v in sim.log.items()},
        "last": {k: float(v) for k, v in sim.last.items()
                 if np.isscalar(v) and not isinstance(v, (str, bytes))},
        **(extra or {}),
    }
    return _io.save_checkpoint(path, ckpt)


def restore(path, problem, make_sim, t_end=None):
    """The Simulation a checkpoint holds, and the checkpoint dict (for the run loop's entries).

    ``make_sim(state)`` builds the Simulation with this run's settings around the restored
    state; the checkpoint's settings and problem fingerprint must match this run's.

    Raises
    ------
    ValueError
        The file is not a hydro checkpoint, belongs to another run or problem, or is already
        past ``t_end``.
    """
    ck = _io.load_checkpoint(path)
    missing = [k for k in _NEED if not isinstance(ck, dict) or k not in ck]
    if missing:
        raise ValueError(f"restart file {path} is a meshless checkpoint but not of a hydro "
                         f"run (no {', '.join(missing)}); restart from the checkpoint.npz "
                         "that meshless.hydro.run / meshless run wrote")
    sim = make_sim(State.from_arrays(ck["state"]))
    want = _io.to_jsonable(config(sim, problem))
    if ck["config"] != want:
        diff = {k: (ck["config"].get(k), want.get(k)) for k in want
                if ck["config"].get(k) != want.get(k)}
        raise ValueError(f"restart file {path} belongs to a different run: (checkpoint, now) = {diff}")
    fp, now = ck.get("problem"), problem_fingerprint(problem)
    if fp != now:
        if fp is None:
            raise ValueError(f"restart file {path} records no problem fingerprint (written "
                             "by an older meshless); rerun from the start")
        diff = {k: (fp.get(k), now.get(k)) for k in now if fp.get(k) != now.get(k)}
        if "params" in diff:
            pa, pb = diff["params"]
            if isinstance(pa, dict) and isinstance(pb, dict):
                diff["params"] = {k: (pa.get(k), pb.get(k)) for k in set(pa) | set(pb)
                                  if pa.get(k) != pb.get(k)}
        raise ValueError(f"restart file {path} is a checkpoint of another problem or other "
                         f"initial conditions: (checkpoint, now) = {diff}; restart with the "
                         "problem and parameters the checkpoint was written with")
    if t_end is not None and ck["t"] > t_end * (1 + 1e-12):
        raise ValueError(f"restart file {path} is at t={ck['t']!r}, already past "
                         f"t_end={t_end!r}; give a larger t_end to continue it")
    sim.pairs.set_state(ck["pairs"])
    sim.t, sim.steps, sim.dt_next = ck["t"], int(ck["steps"]), ck["dt_next"]
    sim.dt_limiter = int(ck["dt_limiter"])
    sim.last = dict(ck["last"])
    sim.log = {k: list(v) for k, v in ck["log"].items()}
    for k in sim.LOG_KEYS:
        sim.log.setdefault(k, [])
    return sim, ck
