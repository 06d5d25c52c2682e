"""Time of the conformance suite per scheme (issue 21: < 60 s per scheme on one core at the
default sizes; the ci size a few seconds, the table pinned in CI).

    NUMBA_NUM_THREADS=1 python benchmarks/bench_conformance.py [--size default] [--repeats 1]

Every scheme is warmed up first (one ci-size run of the suite: numba compilation and cache
loading excluded), then in each of ``--repeats`` rounds the suite runs once per scheme in turn,
so the times of a round are taken side by side on the same (shared) machine. Printed per scheme:
the wall and CPU seconds (median over rounds), the ratio of its CPU time to ssph's in the same
round (median, and spread min..max), and the 60 s floor.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from meshless.hydro import SCHEMES
from meshless.testing import conformance

FLOOR = 60.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="default", choices=("ci", "default"))
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--schemes", nargs="*", default=list(SCHEMES))
    a = ap.parse_args(argv)
    schemes = a.schemes if "ssph" in a.schemes else ["ssph"] + a.schemes
    for s in schemes:                        # warm-up: compile, load caches
        conformance(s, size="ci")
    wall = {s: [] for s in schemes}
    cpu = {s: [] for s in schemes}
    for _ in range(a.repeats):
        for s in schemes:
            w0, c0 = time.perf_counter(), time.process_time()
            t = conformance(s, size=a.size)
            wall[s].append(time.perf_counter() - w0)
            cpu[s].append(time.process_time() - c0)
            if not all(r.ok for r in t.rows):
                print(f"  ({s}: claimed properties failed: "
                      f"{sorted(r.property for r in t.rows if not r.ok)})")
    print(f"conformance suite, size {a.size!r}, {a.repeats} round(s), one core "
          f"(NUMBA_NUM_THREADS as set):")
    print(f"{'scheme':10s} {'wall s':>8s} {'cpu s':>8s} {'cpu / ssph':>18s} {'floor':>8s}")
    for s in schemes:
        ratios = np.array(cpu[s]) / np.array(cpu["ssph"])
        ok = "ok" if np.median(cpu[s]) < FLOOR else "OVER"
        print(f"{s:10s} {np.median(wall[s]):8.2f} {np.median(cpu[s]):8.2f} "
              f"{np.median(ratios):7.2f} ({ratios.min():.2f}-{ratios.max():.2f}) "
              f"{'< 60 s':>8s} {ok}")
    total = sum(np.median(cpu[s]) for s in schemes)
    print(f"all {len(schemes)} schemes: {total:.1f} s of CPU")


if __name__ == "__main__":
    main()
