"""Peak memory of a run against the estimate of ``meshless.hydro.memory`` (issue 17, Deliver 4).

Each case runs in its own process (a fresh interpreter: imports, numba's compiled code and the
run), a few steps, and reports the peak resident set size (``ru_maxrss``); beside it the
estimate ``hydro.memory.estimate`` makes before anything is allocated, and their ratio.  The
estimate is meant to be an upper bound, within 25 % on these runs (docs/reliability.md, "Memory
is estimated before allocating"): the ratios estimate / measured are printed.

    python benchmarks/bench_memory.py [--quick]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys
from meshless import hydro, problems
from meshless.hydro import memory
name, scheme, dim, n = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
est = memory.estimate(name, scheme, dim=dim, n=n)
prob = problems.get(name, dim=dim, n=n)
hydro.run(prob, scheme=scheme, max_steps=2, progress=False)
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"n_particles": prob.n_particles, "peak": peak, "estimate": est["bytes"],
                  "pairs": est["pairs"]}))
"""

CASES_QUICK = [("gresho", "ssph", 2, 64), ("gresho", "ssph", 2, 128), ("gresho", "disph", 2, 128),
               ("gresho", "mfm", 2, 128), ("gresho", "efg", 2, 128), ("sod", "ssph", 1, 20000),
               ("noh", "ssph", 3, 16)]
CASES_FULL = CASES_QUICK + [("gresho", "ssph", 2, 256), ("gresho", "mfm", 2, 256),
                            ("gresho", "efg", 2, 256), ("noh", "disph", 3, 24),
                            ("noh", "mfm", 3, 20), ("gresho", "ydisph", 2, 192)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    print(f"{'problem':8} {'scheme':7} dim {'N':>8} {'pairs':>10} {'peak MiB':>9} "
          f"{'estimate MiB':>12} {'est/peak':>8}")
    for name, scheme, dim, n in (CASES_QUICK if a.quick else CASES_FULL):
        out = subprocess.run([sys.executable, "-c", CHILD, name, scheme, str(dim), str(n)],
                             capture_output=True, text=True,
                             env={**__import__("os").environ, "NUMBA_NUM_THREADS": "1"})
        if out.returncode:
            print(f"{name:8} {scheme:7} {dim:3} failed: {out.stderr.strip().splitlines()[-1]}")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"{name:8} {scheme:7} {dim:3} {r['n_particles']:8d} {r['pairs']:10d} "
              f"{r['peak'] / 2**20:9.1f} {r['estimate'] / 2**20:12.1f} "
              f"{r['estimate'] / r['peak']:8.2f}", flush=True)


if __name__ == "__main__":
    main()
