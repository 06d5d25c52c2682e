"""mfm's 2D neighbour number, swept over the runs issue 20's decision needs (docs/methods/mfm.md
section 2, "Measured for that decision").

    NUMBA_NUM_THREADS=1 python tests/mfm_neighbour_sweep.py CASE NGB [CASE NGB ...]

CASE: kh48, kh128 (M(1) / grid, the kh study's run_case), kh64 (M(1.5) / grid), gresho64,
gresho128 (L1(v_phi) binned and per particle), sharp2, sharp10 (the kh_sharp study at n = 32 /
24), sharp2_48, sharp10_48 (n = 48). Only ``neighbours`` differs from the tests' and studies'
own runs. Prints one JSON line per case. Not collected by pytest (minutes per case at 128^2).
"""
import json
import sys
import time

import numpy as np

from meshless import hydro, problems, study
from meshless.problems import kh

SHARP = {"sharp2": (2.0, 32), "sharp10": (10.0, 24), "sharp2_48": (2.0, 48), "sharp10_48": (10.0, 48)}


def _with_neighbours(mod, ngb):
    orig = mod.run_options
    mod.run_options = lambda scheme, settings: {**orig(scheme, settings), "neighbours": ngb}


def measure(case, ngb):
    t0 = time.process_time()
    out = {"case": case, "neighbours": ngb}
    if case in ("kh48", "kh128"):
        mod = study.load_study("kh")
        _with_neighbours(mod, ngb)
        r = mod.run_case({"scheme": "mfm", "n": int(case[2:]), "t_end": 1.0, "settings": "default"})
        ref = kh.grid_reference(mod.GRID_N, compute=False)
        M1 = [m for t, m in zip(r["t"], r["M"]) if abs(t - 1.0) < 1e-9]
        out.update(status=r["status"], M1=M1[0] if M1 else None,
                   ratio=M1[0] / float(np.interp(1.0, ref["t"], ref["M"])) if M1 else None)
    elif case == "kh64":
        prob = problems.get("kh", n=64)
        res = hydro.run(prob, scheme="mfm", progress=False, t_end=1.5, neighbours=ngb)
        M = prob.metrics["mode"](prob, res.state, 1.5)["M"]
        ref = kh.grid_reference(192, compute=False)
        out.update(M15=M, ratio=M / float(np.interp(1.5, ref["t"], ref["M"])))
    elif case in SHARP:
        mod = study.load_study("kh_sharp")
        _with_neighbours(mod, ngb)
        contrast, n = SHARP[case]
        r = mod.run_case({"scheme": "mfm", "n": n, "contrast": contrast, "settings": "default"})
        ok = r["status"] == "ok"
        out.update(status=r["status"],
                   rate=mod.growth_rate(r, contrast) / mod.sigma(contrast) if ok else None,
                   gap=mod._at(r, "gap", mod.T_GAP) if ok else None)
    elif case in ("gresho64", "gresho128"):
        prob = problems.get("gresho", n=int(case[6:]))
        m = prob.measure(hydro.run(prob, scheme="mfm", progress=False, neighbours=ngb).state)
        out.update(binned=m["l1_vphi"], particles=m["l1_vphi_particles"])
    else:
        raise SystemExit(f"unknown case {case!r}; see the module docstring")
    out["cpu_s"] = time.process_time() - t0
    return out


if __name__ == "__main__":
    args = sys.argv[1:]
    if not args or len(args) % 2:
        raise SystemExit(__doc__)
    for case, ngb in zip(args[::2], args[1::2]):
        print(json.dumps(measure(case, float(ngb))), flush=True)
