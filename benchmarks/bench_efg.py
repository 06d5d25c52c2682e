"""EFG step cost against SSPH in 2D, with the breakdown, and the share of the mass solves.

    python benchmarks/bench_efg.py [--n 100000] [--repeats 3] [--window 10] [--mass ilu]

The talk's objection to EFG (Makino 2014, last slides): "even when we use explicit time stepping,
just to obtain the time derivative, we need to solve implicit equation". This measures what that
implicit equation costs. One run, side by side: a periodic perturbed square lattice of --n
particles (offsets 0.1 spacing, a smooth Mach ~0.1 flow plus noise, as benchmarks/bench_hydro.py),
``ssph`` at its defaults (``hydro.defaults("ssph", 2)``: the quintic spline at 40 neighbours) and
``efg`` with its default mass solve
(``mass="ilu"`` in 2D; ``--mass`` another, e.g. ``cg-ilu``; tol 1e-10) at its default support (kappa = 2, ~12.6 neighbours) in each frame:

* ``updated``: cells, shape functions and the mass operator rebuilt at every evaluation (two per
  step), the ILU(Phi) preconditioner rebuilt every 10 steps;
* ``rebuild_every=K`` (the 2D default, K = 10): rebuilt at the start of every K-th step;
* ``total``: built once at t = 0 (setup, excluded), only the per-step work.

Warm-up first (numba compilation excluded: a small run of every configuration, then one step
at size --n before timing). A repeat of the windowed frame times a block of K steps (exactly
one rebuild), of the updated frame 10 steps (one ILU rebuild, ``ilu_every``), and reports
seconds per step; ssph and the total frame cost the same every step and a repeat is 3 steps.
The repeats are interleaved across the configurations (ssph, efg, ssph, efg, ...), so a change
in the machine's load hits all of them alike. Printed: median and spread
(min..max) of --repeats repeats, each EFG/SSPH ratio from the medians and repeat by repeat, the breakdown of the EFG
step (neighbour search, shape functions, cells, operator assembly, factorisation /
preconditioner, mass solves, forces, integrator) and the share of the step taken by the mass
solves. The neighbour search runs inside ``mls.shape_functions``; its share is measured by
timing ``neighbors.cross_pairs`` on the same points and subtracted from "shape functions".
"""
from __future__ import annotations

import argparse
import statistics
import time
from types import SimpleNamespace

import numpy as np

from meshless import neighbors
from meshless.geometry import Box
from meshless.hydro import Simulation, defaults
from meshless.hydro.efg import cells as efg_cells
from meshless.hydro.integrate import threads_for
from meshless.hydro.efg.scheme import EFG

PHASES = ("neighbours", "shape", "cells", "operator", "subcells", "precond", "solve", "force",
          "hourglass", "limiter", "volume", "integrate")
#: the terms of issue 19 (their share of the step is printed)
NEW_TERMS = ("subcells", "hourglass", "limiter", "volume")
LABELS = {"neighbours": "neighbour search", "shape": "shape functions (MLS)",
          "cells": "cells (Voronoi)", "operator": "SCNI operator B = S Psi",
          "precond": "factorisation / ILU", "solve": "mass solves",
          "force": "forces + viscosity", "integrate": "integrator + time step",
          "subcells": "subcell operator (new)", "hourglass": "subzonal pressures (new)",
          "limiter": "viscosity limiter (new)",
          "volume": "geometric-volume pressure"}


def problem(n, seed=0):
    side = int(round(np.sqrt(n)))
    n = side * side
    rng = np.random.default_rng(seed)
    g = (np.arange(side) + 0.5) / side
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = (x + 0.1 / side * rng.standard_normal(x.shape)) % 1.0
    v = np.zeros_like(x)
    v[:, 0] = 0.1 * np.sin(2 * np.pi * x[:, 1])
    v[:, 1] = 0.1 * np.sin(2 * np.pi * x[:, 0])
    v += 0.01 * rng.standard_normal(v.shape)
    return SimpleNamespace(box=Box([0, 0], [1, 1], periodic=True), x=x, v=v, m=np.full(n, 1.0 / n),
                           u=np.full(n, 1.5), gamma=5 / 3, fixed=None, accel=None,
                           rho=np.ones(n), name="bench")


def configs(window):
    return {"updated": {"rebuild_every": 0},
            f"rebuild_every={window}": {"rebuild_every": window},
            "total": {"frame": "total"}}


def make(name, prob):
    if name == "ssph":
        return Simulation(prob, "ssph"), None
    kw = {"mass": ARGS.mass, "tol": 1e-10, **configs(ARGS.window)[name]}
    if ARGS.volume_coupling is not None and name != "total":
        kw["volume_coupling"] = ARGS.volume_coupling
    if ARGS.shear_alpha is not None:
        kw["shear_alpha"] = ARGS.shear_alpha
    if ARGS.rebuild_shear is not None and name != "total":
        kw["rebuild_shear"] = ARGS.rebuild_shear
    sch = EFG(**kw)
    return Simulation(prob, sch), sch


def block(sim, k):
    """Seconds per step over a block of k steps."""
    t0 = time.perf_counter()
    for _ in range(k):
        sim.step(sim.dt_next)
    return (time.perf_counter() - t0) / k


def block_size(name, k):
    """Steps per timed block: one full window (k steps, one rebuild) for the windowed frame,
    k = ilu_every = 10 (one ILU rebuild) for the updated frame; ssph and the total frame cost
    the same every step (3 steps: a block long enough that one scheduler hiccup is not all of
    it)."""
    return 3 if name in ("ssph", "total") else k


def prepare(name, prob):
    t0 = time.perf_counter()
    sim, sch = make(name, prob)
    setup = time.perf_counter() - t0
    block(sim, 1)                                      # warm-up at full size
    if sch is not None:
        sch.history.clear()
    return sim, sch, setup


def _finite_mean(values):
    """The mean of the finite values (nan when none: the ilu sweeps give no Lanczos estimate)."""
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def summarise(name, prob, sim, sch, per, setup):
    out = {"median": statistics.median(per), "min": min(per), "max": max(per), "setup": setup,
           "n": sim.state.n, "runs": per}
    if sch is not None:
        h = sch.history
        tot = {p: float(np.sum([s.get(f"t_{p}", 0.0) for s in h])) / len(h) for p in PHASES}
        # the neighbour search inside shape_functions, measured on the same kind of points
        # (particles + face quadrature points of the current cells)
        x = sim.state.x
        H = sch._support(sim.state.V)
        pts = np.concatenate([x, efg_cells.cells(x, prob.box).qp])
        with threads_for(x.shape[0]):                 # as inside the step
            t1 = time.perf_counter()
            neighbors.cross_pairs(pts, x, H, box=prob.box)
            tn = time.perf_counter() - t1
        builds = float(np.mean([s["builds"] for s in h]))
        tot["neighbours"] = min(tn * builds, tot["shape"])
        tot["shape"] -= tot["neighbours"]
        tot["step"] = float(np.mean([s["t_step"] for s in h]))
        its = sum(s["iterations"] for s in h) / max(1, sum(s["solves"] for s in h))
        out.update(breakdown=tot, its=its, builds=builds,
                   cond=_finite_mean([s["cond"] for s in h]))
    return out


ARGS = None
SSPH = defaults("ssph", 2)


def main(argv=None):
    global ARGS
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, default=1e5)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--window", type=int, default=10, help="rebuild_every K (the 2D default)")
    ap.add_argument("--mass", default=None, help="efg's mass solve (default: the scheme's, ilu)")
    ap.add_argument("--floor", type=float, default=5.0,
                    help="issue 19: the default windowed efg step <= 5x ssph's")
    ap.add_argument("--volume-coupling", type=float, default=None,
                    help="efg's volume_coupling k (default: the scheme's, 0.1 in 2D since "
                         "stop 34; 0 off; docs/methods/efg-hydro.md sec. 11.5)")
    ap.add_argument("--shear-alpha", type=float, default=None,
                    help="efg's shear_alpha (default: the scheme's, 0.25 in 2D since stop 34; "
                         "with --volume-coupling 0 and 1 the earlier 2D default)")
    ap.add_argument("--rebuild-shear", type=float, default=None,
                    help="efg's rebuild_shear (the face-shear rebuild trigger; default the "
                         "scheme's, 0.05)")
    ap.add_argument("--frames", default="all",
                    help="comma-separated subset of updated, window, total (default all)")
    ARGS = a = ap.parse_args(argv)
    names = ["ssph", *configs(a.window)]
    if a.frames != "all":
        want = {f.strip() for f in a.frames.split(",")}
        names = ["ssph"] + [n for n in configs(a.window)
                            if (n.split("=")[0] if "=" in n else n).replace("rebuild_every", "window") in want]
    # warm-up: compile every numba kernel on a small set (excluded from the timings)
    small = problem(900)
    for name in names:
        sim, _ = make(name, small)
        block(sim, 2)
    prob = problem(int(a.n))
    res = {}
    print(f"2D, N = {prob.x.shape[0]}, {a.repeats} repeats (updated, windowed: blocks of {a.window} steps), "
          f"seconds per step (median [min..max]); efg: mass={a.mass or 'default'}, tol 1e-10, kappa 2; ssph: "
          f"its defaults ({SSPH['kernel']}, {SSPH['neighbours']:g} neighbours)")
    # every configuration set up first, then the repeats interleaved (ssph, efg, ssph, efg,
    # ...): a change of the machine's load hits every configuration alike, and each ratio is
    # also taken repeat by repeat
    ready = {name: prepare(name, prob) for name in names}
    print("efg mass solve:", ", ".join(sorted({r[1].mass for r in ready.values() if r[1] is not None})))
    per = {name: [] for name in names}
    for _ in range(a.repeats):
        for name in names:
            per[name].append(block(ready[name][0], block_size(name, a.window)))
    for name in names:
        sim, sch, setup = ready[name]
        res[name] = r = summarise(name, prob, sim, sch, per[name], setup)
        extra = ""
        if "its" in r:
            extra = (f"  {r['its']:.2f} iterations (CG or sweeps) per solve, {r['builds']:.2f} operator "
                     f"builds per step"
                     + (f", Lanczos cond ~ {r['cond']:.3g}" if np.isfinite(r["cond"]) else ""))
        print(f"{name:18s} {r['median']:8.3f} s/step [{r['min']:.3f}..{r['max']:.3f}]  setup "
              f"{r['setup']:.2f} s{extra}", flush=True)
    ref = res["ssph"]["median"]
    print("\nratio to ssph (medians of this run; then the ratio repeat by repeat, median "
          "[min..max], each efg block over the ssph block timed just before it):")
    for name in names[1:]:
        q = res[name]["median"] / ref
        pair = [e / s_ for e, s_ in zip(res[name]["runs"], res["ssph"]["runs"])]
        floor = ""
        if name.startswith("rebuild_every"):
            floor = f"   floor <= {a.floor:g}x: {'PASS' if q <= a.floor else 'FAIL'}"
        print(f"  efg {name:18s} {q:7.2f}x   paired {statistics.median(pair):.2f}x "
              f"[{min(pair):.2f}..{max(pair):.2f}]{floor}")
    print("\nbreakdown of the efg step (seconds per step, share of the step):")
    print(f"{'phase':26s}" + "".join(f"{n:>22s}" for n in names[1:]))
    for p in PHASES:
        row = f"{LABELS[p]:26s}"
        for name in names[1:]:
            b = res[name]["breakdown"]
            row += f"{b[p]:12.3f} ({100 * b[p] / b['step']:5.1f}%)"
        print(row)
    row = f"{'step (scheme)':26s}"
    for name in names[1:]:
        row += f"{res[name]['breakdown']['step']:12.3f}         "
    print(row)
    print("\nshare of the efg step taken by the terms of issue 19 (subcell operator, subzonal "
          f"pressures, viscosity limiter, geometric-volume pressure at k = "
          f"{'the default' if a.volume_coupling is None else f'{a.volume_coupling:g}'}):")
    for name in names[1:]:
        b = res[name]["breakdown"]
        parts = ", ".join(f"{t} {100 * b[t] / b['step']:.1f}%" for t in NEW_TERMS)
        print(f"  {name:18s} {100 * sum(b[t] for t in NEW_TERMS) / b['step']:5.1f}%  ({parts})")
    print("\nthe talk's objection, measured: share of the efg step spent in the mass solves "
          "(+ the factorisation / preconditioner):")
    for name in names[1:]:
        b = res[name]["breakdown"]
        print(f"  {name:18s} mass solves {100 * b['solve'] / b['step']:5.1f}%  (+ ILU "
              f"{100 * b['precond'] / b['step']:4.1f}%)")


if __name__ == "__main__":
    main()
