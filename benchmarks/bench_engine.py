"""The one engine's cost on small runs (issue 18): every (Z, y) scheme through the compiled driver.

1. 1D Sod, 720 particles (n = 360 per tube copy), to t = 0.15, one numba thread: wall and CPU
   time per step of every scheme of the (Z, y) family with the compiled driver
   (``engine="auto"``) and with the Python step (``engine="python"``), the engines run
   alternately so both see the same load.  Floors: every scheme <= 0.35 ms per step on one
   core, ydisph <= 0.6 ms (its relaxation iterations are printed).
2. The driver's own Python overhead at this size: the same run with one step per call
   (every step returns to Python) against the default chunking (many steps per call); the
   difference per call times the calls the default run makes, over its steps, is the Python
   overhead per step.  Floor: <= 10% of the step.
3. ``--kh``: KH (McNally) 128^2 to t = 1.5, every (Z, y) scheme's wall time over ssph's (floor
   1.5x; minutes per scheme).

Numba compilation is excluded (a short warm-up run of each configuration first); each timing is
repeated and the median and spread (min - max) printed, since the machine is shared.  The CPU
time of the process is printed beside the wall time (on a loaded machine the wall time also
holds the time the process waited for a core).

    python benchmarks/bench_engine.py [--repeat 5] [--kh]
"""
from __future__ import annotations

import argparse
import time

import numba
import numpy as np

ZY = ("ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph")
FLOOR_MS = {"ydisph": 0.6}
FLOOR_DEFAULT_MS = 0.35


def _timed(prob, scheme, engine, **kw):
    from meshless import hydro
    t0, c0 = time.perf_counter(), time.process_time()
    res = hydro.run(prob, scheme=scheme, progress=False, engine=engine, **kw)
    return time.perf_counter() - t0, time.process_time() - c0, res


def _stats(a, fmt):
    a = np.asarray(a)
    return f"median {fmt(np.median(a))} (spread {fmt(a.min())} - {fmt(a.max())})"


def sod(repeat):
    from meshless import problems
    prob = problems.get("sod", n=360)
    rows = {}
    for s in ZY:
        for e in ("auto", "python"):
            _timed(prob, s, e, t_end=0.01)                          # warm-up (compile, cache)
        wall = {"auto": [], "python": []}
        cpu = {"auto": [], "python": []}
        res = None
        for _ in range(repeat):
            for e in ("auto", "python"):
                w, c, res = _timed(prob, s, e, t_end=0.15)
                wall[e].append(w / res.steps)
                cpu[e].append(c / res.steps)
        rows[s] = (wall, cpu, res.steps, float(np.mean(res.log["iterations"])))
    return prob.n_particles, rows


def overhead(repeat, scheme="ssph"):
    """Per-step Python overhead of the driver (module docstring, item 2)."""
    from meshless import problems
    from meshless.hydro.integrate import Simulation, threads_for
    prob = problems.get("sod", n=360)

    def run(chunk_seconds):
        sim = Simulation(prob, scheme)
        calls = [0]

        def count(_):
            calls[0] += 1
        t0 = time.perf_counter()
        with threads_for(sim.state.n):
            sim.advance_to(0.15, callback=count, seconds=chunk_seconds)
        return time.perf_counter() - t0, calls[0], sim.steps

    run(0.2)
    run(0.0)
    per_call, share = [], []
    for _ in range(repeat):
        t_many, calls_many, steps = run(0.2)
        t_one, calls_one, _ = run(0.0)                  # one step per call
        c = (t_one - t_many) / max(calls_one - calls_many, 1)
        per_call.append(c)
        share.append(c * calls_many / t_many)
    return np.array(per_call), np.array(share), steps, calls_many


def kh(schemes=ZY, n=128, t_end=1.5):
    from meshless import problems
    prob = problems.get("kh", n=n)
    small = problems.get("kh", n=16)
    out = {}
    for s in schemes:
        _timed(small, s, "auto", t_end=0.01)
        w, c, res = _timed(prob, s, "auto", t_end=t_end)
        out[s] = (w, c, res.steps)
        print(f"  {s:8s} {w:8.1f} s wall, {c:8.1f} s CPU, {res.steps} steps", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--kh", action="store_true", help="also KH 128^2 to t = 1.5 (minutes)")
    args = ap.parse_args(argv)
    numba.set_num_threads(1)
    n, rows = sod(args.repeat)
    ms = lambda v: f"{1e3 * v:.3f} ms"                           # noqa: E731
    print(f"1D Sod, {n} particles, t = 0.15, one numba thread, {args.repeat} runs each "
          "(engines alternate):")
    print(f"  {'scheme':8s} {'compiled driver (wall)':44s} {'CPU':38s} Python step  floor")
    ok = True
    for s, (wall, cpu, steps, it) in rows.items():
        floor = FLOOR_MS.get(s, FLOOR_DEFAULT_MS)
        med = 1e3 * np.median(cpu["auto"])
        ok &= med <= floor
        extra = f", {it:.1f} relaxation iterations a step" if s == "ydisph" else ""
        print(f"  {s:8s} {_stats(wall['auto'], ms):44s} {_stats(cpu['auto'], ms):38s} "
              f"{1e3 * np.median(wall['python']):.3f} ms  <= {floor} ms ({steps} steps{extra})")
    print(f"  every scheme within its floor (median CPU time per step): {'yes' if ok else 'NO'}")
    per_call, share, steps, calls = overhead(args.repeat)
    print(f"driver overhead (ssph, {steps} steps in {calls} calls at the default chunking): "
          f"{_stats(1e6 * per_call, lambda v: f'{v:.0f} us')} per call, "
          f"{_stats(100 * share, lambda v: f'{v:.2f}%')} of the run; floor 10%")
    if args.kh:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        from meshless.hydro.pairkernels import PARALLEL_MIN
        print(f"KH McNally 128^2 to t = 1.5 (compiled driver; 16384 particles, below "
              f"PARALLEL_MIN = {PARALLEL_MIN}, so one thread each):")
        res = kh()
        base = res["ssph"][0]
        for s, (w, c, st) in res.items():
            print(f"  {s:8s} wall / ssph's = {w / base:.2f}x (floor 1.5x)")


if __name__ == "__main__":
    main()
