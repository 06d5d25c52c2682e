"""What each method costs: time per step vs N, the EFG breakdown, and work-precision.

The talk's last objection to EFG ("even when we use explicit time stepping, just to obtain the
time derivative, we need to solve implicit equation") measured beside every other scheme of
``meshless.hydro.SCHEMES``:

* **time per step vs N** in 2D on the Gresho vortex (a smooth, subsonic flow on an n x n
  lattice, N = n^2 from 1e3 to 1e6 in the full mode, 1e3 and 1e4 in the quick mode), each
  scheme at its own default support; efg with its default mass solve (``mass="ilu"`` in 2D:
  refinement on Phi with ILU(Phi); version 1 of this study ran ``"cg-ilu"``) in its three frames
  (``updated``: rebuilt every evaluation; ``rebuild_every=10``, the 2D default; ``total``;
  the full mode skips ``updated`` at 1e6, ~1 min per step). The fastest of three repeats after
  a warm-up (numba compilation, and the cache load of compiled kernels, happen in a warm-up run
  on a small problem in the same worker and are excluded). A repeat is one step, or ten steps
  for ``rebuild_every=10`` (one rebuild) and ``updated`` (one ILU rebuild).
* **the efg breakdown** per step: neighbour search + shape functions (MLS), cells (Voronoi),
  operator assembly, factorisation / ILU, mass solves, forces, integrator; iterations per
  solve (ILU sweeps, plus the CG iterations of a column handed on) and solves per step (``EFG.history``).
* **work-precision**: L1(rho) of the 1D Sod tube at t = 0.2 and the shape error of the 2D square
  at t = 2 against the CPU seconds of the run (``time.process_time``, compilation excluded), every
  scheme on one figure per problem.

Tables: ``step_time.csv`` (scheme, frame, N, s_per_step, us_per_particle_step,
its_per_solve, solves_per_step), ``efg_breakdown.csv`` (frame, N, phase, seconds, share),
``work_precision.csv`` (problem, scheme, n, error, cpu_s, steps). Figures: ``step_time.png``,
``efg_breakdown.png``, ``work_precision.png``.
"""
from __future__ import annotations

import time

import numpy as np

from meshless.study import load_helper

DESCRIPTION = ("cost of every scheme: time per step vs N (2D), the efg breakdown and mass-solve "
               "iterations, work-precision for Sod and the square")
#: 3: efg's 2D default takes the geometric-volume coupling (stop 34)
VERSION = 3

EFG_FRAMES = {"updated": {"rebuild_every": 0}, "rebuild_every=10": {"rebuild_every": 10},
              "total": {"frame": "total"}}
PHASES = ("shape", "cells", "operator", "precond", "solve", "force", "integrate")
#: the shape-function phase includes the neighbour search (cross_pairs inside mls)
PHASE_LABELS = {"shape": "neighbours + shape functions", "cells": "cells", "operator": "operator B",
                "precond": "factorisation / ILU", "solve": "mass solves", "force": "forces",
                "integrate": "integrator"}
SIZES_QUICK, SIZES_FULL = (1000, 10000), (1000, 10000, 100000, 1000000)
SOD_QUICK, SOD_FULL = (100, 200), (100, 200, 400, 800, 1600)
SQUARE_QUICK, SQUARE_FULL = (16, 24), (16, 24, 32, 48)


_flows = load_helper(__file__, "_flows")
#: every registered scheme in table order (studies/_flows.py)
schemes = _flows.schemes


def _configs():
    """(scheme, frame) pairs: every scheme once, efg once per frame."""
    out = []
    for s in schemes():
        if s == "efg":
            out += [("efg", f) for f in EFG_FRAMES]
        else:
            out.append((s, None))
    return out


def cases(quick: bool) -> list[dict]:
    out = []
    for n in (SIZES_QUICK if quick else SIZES_FULL):
        for scheme, frame in _configs():
            if frame == "updated" and n > 200000:
                continue
            out.append({"test": "step", "scheme": scheme, "frame": frame, "N": int(n)})
    for n in (SOD_QUICK if quick else SOD_FULL):
        for scheme in schemes():
            out.append({"test": "sod", "scheme": scheme, "n": int(n)})
    for n in (SQUARE_QUICK if quick else SQUARE_FULL):
        for scheme in schemes():
            out.append({"test": "square", "scheme": scheme, "n": int(n), "t_end": 2.0})
    return out


def _scheme(scheme, frame):
    """A scheme object: efg at its default mass solve in the given frame (its history is
    kept), or at all its defaults when frame is None (LU and every-evaluation rebuilds in 1D)."""
    if scheme != "efg":
        return scheme
    from meshless.hydro.efg.scheme import EFG
    if frame is None:
        return EFG()
    return EFG(**EFG_FRAMES[frame])


def _warm_up(scheme, frame, dim):
    """Run the scheme briefly on a small problem: compiles (or loads) every numba kernel."""
    from meshless import hydro, problems
    prob = problems.get("gresho", n=16) if dim == 2 else problems.get("sod", n=40)
    hydro.run(prob, scheme=_scheme(scheme, frame), progress=False, max_steps=3)


def run_step(params):
    """Seconds per step on the Gresho vortex with N = n^2 particles, best of three repeats."""
    from meshless import problems
    from meshless.hydro import Simulation
    scheme, frame = params["scheme"], params.get("frame")
    _warm_up(scheme, frame, 2)
    side = int(round(np.sqrt(params["N"])))
    prob = problems.get("gresho", n=side)
    sch = _scheme(scheme, frame)
    t0 = time.perf_counter()
    sim = Simulation(prob, sch)
    setup = time.perf_counter() - t0
    # a repeat: one 10-step window (one rebuild) for rebuild_every=10, ten steps (one ILU
    # rebuild, ilu_every = 10) for updated, one step otherwise
    k = 10 if frame in ("rebuild_every=10", "updated") else 1

    def block():
        t1 = time.perf_counter()
        for _ in range(k):
            sim.step(sim.dt_next)
        return (time.perf_counter() - t1) / k

    block()
    hist0 = len(getattr(sch, "history", []))
    reps = [block() for _ in range(3)]
    best = float(min(reps))
    out = {"N": int(sim.state.n), "s_per_step": best, "reps": reps, "setup_s": setup,
           "us_per_particle_step": 1e6 * best / sim.state.n}
    if scheme == "efg":
        h = sch.history[hist0:]
        out["its_per_solve"] = sum(s["iterations"] for s in h) / max(1, sum(s["solves"] for s in h))
        out["solves_per_step"] = float(np.mean([s["solves"] for s in h]))
        out["breakdown"] = {p: float(np.mean([s[f"t_{p}"] for s in h])) for p in PHASES}
        out["breakdown"]["step"] = float(np.mean([s["t_step"] for s in h]))
    return out


def run_accuracy(params):
    """Sod (L1 rho at t = 0.2) or the square (shape error at t_end) and the CPU seconds."""
    from meshless import hydro, problems
    scheme = params["scheme"]
    if params["test"] == "sod":
        _warm_up(scheme, None, 1)
        prob = problems.get("sod", n=params["n"])
    else:
        _warm_up(scheme, None, 2)
        prob = problems.get("square", n=params["n"])
    t_end = params.get("t_end", prob.t_end)
    c0 = time.process_time()
    w0 = time.perf_counter()
    res = hydro.run(prob, scheme=_scheme(scheme, None), t_end=t_end, progress=False)
    cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    m = prob.measure(res.state, t_end)
    err = m["l1_rho"] if params["test"] == "sod" else m["shape_error"]
    return {"error": float(err), "cpu_s": cpu, "wall_s": wall, "steps": int(res.steps),
            "n_particles": prob.n_particles}


def run_case(params: dict) -> dict:
    if params["test"] == "step":
        return run_step(params)
    return run_accuracy(params)


def _label(p):
    return p["scheme"] if not p.get("frame") else f"efg {p['frame']}"


def report(results, out, quick):
    import matplotlib.pyplot as plt

    from meshless.study import write_table
    out.mkdir(parents=True, exist_ok=True)
    step = [(p, r) for p, r in results if p["test"] == "step"]
    write_table([{"scheme": p["scheme"], "frame": p.get("frame") or "", "N": r["N"],
                  "s_per_step": r["s_per_step"], "us_per_particle_step": r["us_per_particle_step"],
                  "its_per_solve": r.get("its_per_solve", ""),
                  "solves_per_step": r.get("solves_per_step", ""), "setup_s": r["setup_s"]}
                 for p, r in step], out / "step_time",
                ["scheme", "frame", "N", "s_per_step", "us_per_particle_step", "its_per_solve",
                 "solves_per_step", "setup_s"])
    rows = []
    for p, r in step:
        if "breakdown" not in r:
            continue
        b = r["breakdown"]
        for ph in PHASES:
            rows.append({"frame": p["frame"], "N": r["N"], "phase": PHASE_LABELS[ph],
                         "seconds": b[ph], "share": b[ph] / b["step"] if b["step"] else np.nan})
    write_table(rows, out / "efg_breakdown", ["frame", "N", "phase", "seconds", "share"])
    acc = [(p, r) for p, r in results if p["test"] in ("sod", "square")]
    write_table([{"problem": p["test"], "scheme": p["scheme"], "n": p["n"], "error": r["error"],
                  "cpu_s": r["cpu_s"], "steps": r["steps"]} for p, r in acc],
                out / "work_precision", ["problem", "scheme", "n", "error", "cpu_s", "steps"])

    fig, ax = plt.subplots(figsize=(8.5, 5))
    for lab in dict.fromkeys(_label(p) for p, _ in step):
        pts = sorted((r["N"], r["s_per_step"]) for p, r in step if _label(p) == lab)
        ax.loglog(*zip(*pts), "o-", label=lab)
    ns = np.array(sorted({r["N"] for _, r in step}), float)
    if ns.size:
        ref = min(r["s_per_step"] for _, r in step if r["N"] == ns[0])
        ax.loglog(ns, ref * ns / ns[0], "k:", label="O(N)")
    ax.set_xlabel("N (2D Gresho lattice)")
    ax.set_ylabel("seconds per step (best of 3)")
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))   # off the lines
    fig.tight_layout()
    fig.savefig(out / "step_time.png", dpi=110)
    plt.close(fig)

    brk = [(p, r) for p, r in step if "breakdown" in r]
    if brk:
        # shares of the step on a linear axis (stacked bars on a log axis would inflate the
        # bottom phase); the step time itself is written above each bar
        fig, ax = plt.subplots(figsize=(9, 5))
        labels = [f"{p['frame']}\nN={r['N']}" for p, r in brk]
        totals = np.array([sum(r["breakdown"][ph] for ph in PHASES) for _, r in brk])
        bottom = np.zeros(len(brk))
        for ph in PHASES:
            vals = np.array([r["breakdown"][ph] for _, r in brk]) / totals
            ax.bar(range(len(brk)), vals, bottom=bottom, label=PHASE_LABELS[ph])
            bottom += vals
        for k, (_, r) in enumerate(brk):
            ax.text(k, 1.01, f"{1e3 * r['breakdown']['step']:.3g} ms", ha="center", va="bottom",
                    fontsize=7)
        ax.set_xticks(range(len(brk)))
        ax.set_xticklabels(labels, fontsize=7)
        ax.set_ylim(0, 1.08)
        ax.set_ylabel("share of the timed phases (compilation excluded)")
        ax.set_title("efg step (mass=\"ilu\"): where the time goes (step time above each bar)")
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
        fig.tight_layout()
        fig.savefig(out / "efg_breakdown.png", dpi=110)
        plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for ax, prob, what in zip(axes, ("sod", "square"), ("L1(rho), Sod 1D t = 0.2",
                                                        "shape error, square t = 2")):
        sub = [(p, r) for p, r in acc if p["test"] == prob]
        floor = 1e-16
        for s in dict.fromkeys(p["scheme"] for p, _ in sub):
            pts = sorted((r["cpu_s"], max(r["error"], floor)) for p, r in sub if p["scheme"] == s)
            ax.loglog(*zip(*pts), "o-", label=s)
        ax.set_xlabel("CPU seconds (compilation excluded)")
        ax.set_ylabel(what + (" (exact: drawn at 1e-16)" if prob == "square" else ""))
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "work_precision.png", dpi=110)
    plt.close(fig)


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "Wall-clock cost of a step of every scheme against N in 2D (numba compilation "
        "excluded), efg's phases and its accuracy for the cost.",
        ("table", "step_time", "Seconds per step and per particle-step."),
        ("figure", "step_time.png", None),
        ("table", "efg_breakdown", "Where efg's step goes, per frame."),
        ("figure", "efg_breakdown.png", None),
        ("table", "work_precision", "Error against cost."),
        ("figure", "work_precision.png", None)])
