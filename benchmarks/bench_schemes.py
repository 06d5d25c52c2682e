"""Cost per particle-step of every scheme over ssph's, side by side (issue 18).

    python benchmarks/bench_schemes.py [--n 100000] [--steps 3] [--repeats 3]

2D, a periodic perturbed square lattice (spacing noise 0.1) with a smooth Mach ~0.1 velocity
field plus noise, u = 1.5, CFL time steps, every scheme at its own defaults
(``hydro.defaults(scheme, 2)``: kernel, neighbours, viscosity). Each configuration is built
and warmed up once (numba compilation and the first pair-list build excluded); then, in each
of ``--repeats`` rounds, every configuration runs ``--steps`` full steps (efg: one whole
window of ``rebuild_every`` steps, so the rebuild is amortised as in a run) in turn through
``Simulation.advance_to`` (the engine's own path: the compiled driver for the (Z, y) family,
the Python step for mfm and efg; H solve, pair-list rebuilds when due, evaluation,
kick-drift-kick), so a ratio compares timings taken minutes apart at most on the same (shared)
machine. Printed: the cost per particle-step of every configuration (median over rounds), and
its ratio to ssph's in the same round, median and spread (min..max). Floors (issue 18, each
scheme at its own default): ydisph <= 1.5x ssph, ve <= 1.3x, spsph <= 1.2x, mfm <= 2.0x,
efg <= 5x.

Every registered scheme of :data:`CANDIDATES` joins the table.
"""
from __future__ import annotations

import argparse
import time
from types import SimpleNamespace

import numba
import numpy as np

from meshless.geometry import Box
from meshless.hydro import SCHEMES, Simulation, defaults

#: cost ratio floors over ssph at each scheme's own default (issue 18)
FLOORS = {"ydisph": 1.5, "ve": 1.3, "spsph": 1.2, "mfm": 2.0, "efg": 5.0}
CANDIDATES = ("ssph-ac", "disph", "ydisph", "ve", "spsph", "mfm", "efg")


def problem(n, seed=0):
    """Periodic perturbed square lattice in [0, 1)^2 with a smooth Mach ~0.1 flow."""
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
    return SimpleNamespace(box=Box([0, 0], [1, 1], periodic=True), x=x, v=v,
                           m=np.full(n, 1.0 / n), u=np.full(n, 1.5), gamma=5 / 3, fixed=None,
                           accel=None, rho=np.ones(n), name="bench_schemes")


def configurations():
    """(label, scheme, neighbours): every scheme at its own default (``hydro.defaults``)."""
    out = []
    for s in ("ssph",) + CANDIDATES:
        if s in SCHEMES:
            d = defaults(s, 2)
            out.append((f"{s} ({d['kernel']}, {d['neighbours']:g})", s, None))
    return out


def window_steps(sim, steps):
    """Steps a round times: ``steps``, or for a scheme that rebuilds its operators every k
    steps (efg's windows, ``rebuild_every`` = 10 in 2D) a multiple of k, so that every round
    holds one rebuild per k steps and the cost per step is the amortised one. (With rounds of
    3 steps, one round in three held efg's rebuild: 4.2x and 7.9x ssph in one run.)"""
    k = int(getattr(sim.scheme, "rebuild_every", 0) or 0)
    return steps if k <= 0 else k * max(1, -(-steps // k))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, default=1e5, help="particles (a square number is used)")
    ap.add_argument("--steps", type=int, default=3, help="steps timed per round")
    ap.add_argument("--repeats", type=int, default=3, help="rounds (>= 3 for a spread)")
    a = ap.parse_args(argv)
    if a.repeats < 1 or a.steps < 1:
        raise SystemExit("--repeats and --steps must be >= 1")
    prob = problem(int(a.n))
    n = prob.x.shape[0]
    confs = configurations()
    print(f"2D, N = {n}, {numba.get_num_threads()} threads, {a.steps} steps x {a.repeats} rounds "
          "(a scheme with operator windows: whole windows); every scheme at its own defaults "
          "(hydro.defaults)")
    sims = {}
    for label, scheme, ngb in list(confs):
        try:
            sim = Simulation(prob, scheme, neighbours=ngb)
            # warm-up: compilation of the step and of the driver, first rebuilds
            sim.advance_to(1e9, max_steps=2, step_budget=None)
        except Exception as exc:    # a scheme under construction must not stop the table
            if scheme == "ssph":
                raise
            print(f"{label}: not timed ({type(exc).__name__}: {exc})")
            confs.remove((label, scheme, ngb))
            continue
        sims[label] = sim
    per = {label: [] for label, _, _ in confs}
    steps = {label: window_steps(sims[label], a.steps) for label, _, _ in confs}
    for r in range(a.repeats):
        for label, _, _ in confs:
            sim = sims[label]
            t0 = time.perf_counter()
            # the engine's own path: the compiled driver for the (Z, y) family, many steps a call
            sim.advance_to(1e9, max_steps=sim.steps + steps[label], step_budget=None)
            per[label].append((time.perf_counter() - t0) / (steps[label] * n))
    print(f"{'configuration':28s} {'us/particle-step':>16s} "
          f"{'ratio to ssph (median, min..max)':>34s}")
    ref = np.array(per[confs[0][0]])
    verdicts = []
    for label, scheme, ngb in confs:
        t = np.array(per[label])
        ratio = t / ref
        med = float(np.median(ratio))
        line = (f"{label:28s} {1e6 * np.median(t):16.2f} {med:12.2f} "
                f"({ratio.min():.2f}..{ratio.max():.2f})")
        floor = FLOORS.get(scheme)
        if floor is not None and scheme != "ssph":
            ok = med <= floor
            line += f"   floor <= {floor:g}x: {'PASS' if ok else 'FAIL'}"
            verdicts.append(ok)
        print(line, flush=True)
    return 0 if all(verdicts) else 1


if __name__ == "__main__":
    raise SystemExit(main())
