"""Round-off audit of the slow and full tiers (issue 17, Deliver 1): does an ulp move a pin?

For each audited test quantity this reruns the test's own computation from the exact start and
from starts whose every moving coordinate is moved by one ulp of the box scale up or down
(:func:`perturb_roundoff`, seeds 0, 1, ...), by wrapping
``meshless.problems.get`` so that every problem a study or test builds is perturbed, and
prints / appends one JSON line per run::

    NUMBA_NUM_THREADS=1 python tests/roundoff_audit.py [--out audit.jsonl] [--seeds 0,1] [NAME ...]
    python tests/roundoff_audit.py --summary audit.jsonl     # or --markdown: the docs' table

``--summary`` prints, per quantity, the exact start's value, the perturbed values and the largest
relative move.  The verdicts are written down in docs/testing.md ("Round-off audit").  Not a
test module (pytest does not collect it): it costs CPU minutes.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def perturb_roundoff(prob, seed):
    """Move every coordinate of the moving particles up or down (at random, ``seed``) by one
    ulp of the box's largest coordinate on that axis, spacing(max(|lo|, |hi|)).

    Not ``perturb_ulp`` of studies/hydrostatic.py (one ulp of the coordinate itself): the
    engine wraps positions into a periodic box, lo + mod(x - lo, L), and for a box with lo != 0
    that rounding erases a perturbation smaller than an ulp of x - lo (measured: a shear disc
    in [-4, 4]^2 and a Sod tube then ran bitwise as the exact start).  One ulp of the box scale
    survives the wrap and is still round-off.
    """
    rng = np.random.default_rng(seed)
    mv = np.ones(len(prob.m), bool) if prob.fixed is None else ~prob.fixed
    x = np.array(prob.x, dtype=float)
    scale = np.spacing(np.maximum(np.abs(prob.box.lo), np.abs(prob.box.hi)))
    sign = np.where(rng.random(x[mv].shape) < 0.5, 1.0, -1.0)
    x[mv] = x[mv] + sign * scale
    prob.x = prob.box.wrap(x) if prob.box.periodic.any() else x
    return prob


@contextlib.contextmanager
def perturbed(seed):
    """Every problem built by ``meshless.problems.get`` inside is perturbed at round-off by
    ``seed`` (:func:`perturb_roundoff`; None: the exact start)."""
    from meshless import problems
    if seed is None:
        yield
        return
    perturb = perturb_roundoff
    orig = problems.get

    def get(*a, **kw):
        return perturb(orig(*a, **kw), seed)

    problems.get = get
    try:
        yield
    finally:
        problems.get = orig


def _study(name):
    from meshless import study
    return study.load_study(name)


def _at(ts, vals, t):
    for tt, v in zip(ts, vals):
        if abs(tt - t) < 1e-9:
            return v
    return None


# ---------------------------------------------------------------- the audited quantities
def kh(scheme, n):
    r = _study("kh").run_case({"scheme": scheme, "n": n, "t_end": 1.0, "settings": "flow"})
    return {"M(1)": _at(r["t"], r["M"], 1.0), "status": r["status"]}


def disc(scheme):
    r = _study("noise").run_case({"test": "shear", "scheme": scheme, "n": 32, "orbits": 1.0,
                                  "settings": "flow"})
    return {"t_break_orbits": r["t_break_orbits"], "status": r["status"]}


def gresho(scheme):
    mod = _study("noise")
    out = {}
    l1 = []
    for n in (16, 24, 32):
        r = mod.run_case({"test": "gresho", "scheme": scheme, "n": n, "t_end": 1.0,
                          "settings": "flow"})
        l1.append(r["l1_vphi"][-1])
        out[f"l1_vphi({n})"] = l1[-1]
    out["order"] = mod.fit_order((16, 24, 32), l1)
    out["e0_mean(32)"] = r["e0_mean"]
    return out


def air(scheme, settings="flow"):
    r = _study("hydrostatic").run_case({"test": "air_water", "scheme": scheme, "n": 32,
                                        "ratio": 10.0, "t_end": 1.0, "settings": settings})
    return {"mach_rms(1)": r["mach_rms"][-1] if r["status"] == "ok" else None,
            "status": r["status"]}


def surface(scheme):
    r = _study("hydrostatic").run_case({"test": "free_surface", "scheme": scheme, "n": 32,
                                        "eos": "stiffened", "t_end": 1.0, "settings": "flow"})
    if r["status"] != "ok":
        return {"status": r["status"], "t_fail": r.get("t_fail")}
    return {"surface_displacement_dx": r["surface_displacement_dx"][-1],
            "surface_mean/dx": r["surface_mean"][-1] / r["dx"], "mach_max": r["mach_max"][-1],
            "status": r["status"]}


def square_study(scheme):
    mod = _study("contact")
    case = next(c for c in mod.cases(True) if c["test"] == "square" and not c["moving"]
                and c["scheme"] == scheme)
    r = mod.run_case(case)
    return {"shape_error(2)": r["shape_error"][-1], "blip(2)": r["blip"][-1]}


def square_mfm(scheme, n, **kw):
    from meshless import hydro, problems
    prob = problems.get("square", n=n)
    res = hydro.run(prob, scheme=scheme, t_end=2.0, progress=False, **kw)
    return {"shape_error(2)": prob.measure(res.state, t=2.0)["shape_error"]}


def noh2d(scheme):
    from meshless import hydro, problems
    prob = problems.get("noh", dim=2, n=30)
    res = hydro.run(prob, scheme=scheme, progress=False)
    return {"post_shock_rho": prob.measure(res.state)["post_shock_rho"]}


def efg_gresho64(frame):
    from meshless import hydro, problems
    from test_efg_hydro import FRAMES, UNCOUPLED      # the test's settings (before stop 34)
    prob = problems.get("gresho", n=64)
    try:
        res = hydro.run(prob, scheme="efg", t_end=1.0, progress=False, **FRAMES[frame], **UNCOUPLED)
    except ValueError as exc:
        return {"failed": True, "t_fail": getattr(exc, "t", None)}
    return {"l1_vphi": prob.measure(res.state, 1.0)["l1_vphi"]}


def efg_kh128(cfl, **kw):
    from meshless import hydro, problems
    from meshless.problems import kh as kh_problem
    prob = problems.get("kh", n=128)
    try:
        res = hydro.run(prob, scheme="efg", cfl=cfl, t_end=2.0, snapshots=(0.5, 1.0, 1.5, 2.0),
                        progress=False, **kw)
    except ValueError as exc:
        return {"failed": True, "t_fail": getattr(exc, "t", None)}
    ref = kh_problem.grid_reference(192, compute=False)
    return {f"M/grid({t})": prob.metrics["mode"](prob, st, t)["M"]
            / float(np.interp(t, ref["t"], ref["M"])) for t, st in res.snapshots}


def sod(scheme, n=800):
    from meshless import hydro, problems
    prob = problems.get("sod", n=n)
    res = hydro.run(prob, scheme=scheme, progress=False)
    return {"l1_rho": prob.errors(res.state)["rho"]}


def blip(scheme, contrast):
    from meshless import hydro, problems
    prob = problems.get("contact", dim=1, n=200, contrast=contrast)
    res = hydro.run(prob, scheme=scheme, t_end=0.5, progress=False)
    return {"blip": prob.measure(res.state, 0.5)["blip"]}


def strong(ngb):
    from meshless import hydro, problems
    prob = problems.get("strong_shock", n=400)
    res = hydro.run(prob, scheme="mfm", neighbours=ngb, progress=False)
    return {"l1_rho": prob.measure(res.state)["l1_rho"], "rho_max": float(res.state.rho.max())}


#: name -> (tier, test, function, args); the chaotic candidates first
CASES = {}
for _s in ("ssph-ac", "ydisph", "ve", "spsph", "mfm", "efg"):
    CASES[f"kh48-{_s}"] = ("slow", f"test_kh_study.py::test_kh_every_scheme_pinned[{_s}]", kh, (_s, 48))
for _s in ("ssph-ac", "disph", "ydisph", "ve", "spsph", "efg"):
    CASES[f"disc-{_s}"] = ("slow", f"test_noise_study.py::test_disc_every_scheme[{_s}]", disc, (_s,))
for _s in ("ssph-ac", "ydisph", "ve"):
    CASES[f"air-{_s}"] = ("slow", f"test_hydrostatic_study.py::test_air_water_every_scheme[{_s}]", air, (_s,))
for _s in ("disph", "spsph"):
    CASES[f"surface-{_s}"] = ("slow", "test_hydrostatic_study.py::test_free_surface", surface, (_s,))
for _s in ("ssph-ac", "ydisph", "ve", "spsph", "mfm", "efg"):
    CASES[f"square-{_s}"] = ("slow", f"test_contact.py::test_square_readme_numbers[{_s}]", square_study, (_s,))
CASES["square24-mfm-entropic"] = ("slow", "test_mfm.py::test_square_entropic_switch_below_ssph_n24",
                                  lambda: square_mfm("mfm", 24, entropic_below=0.5), ())
CASES["square24-ssph"] = ("slow", "test_mfm.py::test_square_against_ssph[24]", square_mfm, ("ssph", 24))
CASES["square24-mfm"] = ("slow", "test_mfm.py::test_square_against_ssph[24]", square_mfm, ("mfm", 24))
CASES["noh2d-ssph"] = ("slow", "test_noh.py::test_noh_2d_cylindrical[ssph]", noh2d, ("ssph",))
for _s in ("ssph-ac", "disph", "ydisph", "ve", "spsph", "efg"):
    CASES[f"gresho-{_s}"] = ("slow", f"test_noise_study.py::test_gresho_every_scheme[{_s}]", gresho, (_s,))
CASES["efg-gresho64-total"] = ("full", "test_efg_hydro.py::test_gresho_64_per_frame[total]", efg_gresho64, ("total",))
CASES["efg-gresho64-rebuild10"] = ("full", "test_efg_hydro.py::test_gresho_64_per_frame[rebuild_every=10]",
                                   efg_gresho64, ("rebuild_every=10",))
CASES["sod800-ssph"] = ("slow", "test_shocks.py::test_sod_readme_numbers[ssph]", sod, ("ssph",))
CASES["blip10-disph"] = ("slow", "test_contact.py::test_blip_readme_numbers[disph-10]", blip, ("disph", 10))
CASES["strong400-mfm-8"] = ("slow", "test_mfm.py::test_strong_shock_n400[8-0.089]", strong, (8,))
CASES["kh128-ssph"] = ("slow", "test_kh_study.py::test_kh_128_disph_near_grid_ssph_lower", kh, ("ssph", 128))
CASES["kh128-disph"] = ("slow", "test_kh_study.py::test_kh_128_disph_near_grid_ssph_lower", kh, ("disph", 128))
CASES["square48-mfm"] = ("full", "test_mfm.py::test_square_against_ssph[48]", square_mfm, ("mfm", 48))
CASES["square48-ssph"] = ("full", "test_mfm.py::test_square_against_ssph[48]", square_mfm, ("ssph", 48))
CASES["noh2d-efg"] = ("full", "test_noh.py::test_noh_2d_cylindrical[efg]", noh2d, ("efg",))
for _s in ("mfm", "spsph", "ssph-ac", "ve", "ydisph", "efg"):
    CASES[f"kh128-{_s}"] = ("full", f"test_kh_study.py::test_kh_128_every_scheme_pinned[{_s}]", kh, (_s, 128))
CASES["efg-kh128-cfl0.15"] = ("full", "test_efg_hydro.py::test_kh_128_runs_to_t2_at_half_the_courant_factor",
                               lambda: efg_kh128(0.15, volume_coupling=0.0, shear_alpha=1.0), ())
CASES["efg-kh128-vc0.1"] = ("full", "test_efg_volume_coupling.py::test_kh_128_runs_to_t2_with_the_coupling",
                            lambda: efg_kh128(0.3, volume_coupling=0.1, shear_alpha=1.0), ())
CASES["efg-kh128-vc0.1-shear0.25"] = ("full", "test_efg_volume_coupling.py::test_kh_128_runs_to_t2_with_the_coupling",
                                      lambda: efg_kh128(0.3), ())    # the 2D default since stop 34
#: the cases issue 21's CI budget moved from slow to full (tests/tiers.py); the records of
#: docs/audit/roundoff-2026-12-20.jsonl keep the tier they were measured in
MOVED_TO_FULL = {"kh48-efg", "kh48-ydisph", "surface-disph", "surface-spsph",
                 "square-ydisph", "gresho-efg", "gresho-ydisph", "strong400-mfm-8", "kh128-ssph",
                 "kh128-disph"}
for _name in MOVED_TO_FULL & set(CASES):
    CASES[_name] = ("full",) + CASES[_name][1:]


def run(names, seeds, out):
    for name in names:
        tier, test, fn, args = CASES[name]
        for seed in seeds:
            t0 = time.process_time()
            with perturbed(seed):
                try:
                    q = fn(*args)
                except Exception as exc:   # a failure is a measured result too
                    q = {"error": f"{type(exc).__name__}: {str(exc)[:160]}"}
            rec = {"name": name, "tier": tier, "test": test, "seed": seed, "q": q,
                   "cpu_s": round(time.process_time() - t0, 1)}
            line = json.dumps(rec, default=float)
            print(line, flush=True)
            if out:
                with open(out, "a") as f:
                    f.write(line + "\n")


def summary(path):
    recs = [json.loads(ln) for ln in open(path) if ln.strip()]
    by = {}
    for r in recs:
        by.setdefault(r["name"], []).append(r)
    for name, rs in by.items():
        base = next((r for r in rs if r["seed"] is None), None)
        keys = [k for k, v in (base or rs[0])["q"].items() if isinstance(v, (int, float))
                and not isinstance(v, bool)]
        parts = []
        for k in keys:
            vals = [r["q"].get(k) for r in rs]
            b = base["q"].get(k) if base else None
            fin = [v for v in vals if isinstance(v, (int, float))]
            move = (max(abs(v - b) for v in fin) / abs(b)) if (b and fin) else float("nan")
            parts.append(f"{k}: base {b!r}, all {['%.5g' % v for v in fin]}, max relative move {move:.2g}")
        extra = {r["seed"]: r["q"].get("status") or r["q"].get("error") for r in rs}
        print(f"{name} [{rs[0]['tier']}] {rs[0]['test']}\n    " + "\n    ".join(parts)
              + f"\n    status {extra}, cpu {[r['cpu_s'] for r in rs]}")


def markdown(path):
    """The audit as a Markdown table (docs/testing.md): one row per quantity."""
    recs = [json.loads(ln) for ln in open(path) if ln.strip()]
    by = {}
    for r in recs:
        by.setdefault(r["name"], []).append(r)
    print("| test | tier | quantity | exact start | starts | max relative move | verdict |")
    print("|---|---|---|---|---|---|---|")
    for name, rs in by.items():
        base = next((r for r in rs if r["seed"] is None), rs[0])
        for k, b in base["q"].items():
            if not isinstance(b, (int, float)) or isinstance(b, bool):
                continue
            vals = [r["q"].get(k) for r in rs if isinstance(r["q"].get(k), (int, float))]
            diff = max(abs(v - b) for v in vals)
            move = diff / abs(b) if b else diff          # absolute for a pinned zero
            verdict = ("bitwise" if diff == 0 else "round-off only" if move < 1e-9 else
                       "moved, within its band" if move < 0.05 else "MOVED: re-pin")
            failed = [r for r in rs if r["q"].get("failed") or r["q"].get("error")
                      or r["q"].get("status") not in (None, "ok")]
            if failed:
                verdict = (f"FAILED from {len(failed)} of {len(rs)} starts (t = "
                           + ", ".join(f"{r['q'].get('t_fail', float('nan')):.3g}"
                                       for r in failed) + "): re-pin")
            print(f"| `{rs[0]['test']}` ({name}) | {rs[0]['tier']} | {k} | {b:.6g} | "
                  f"{len(vals)} | {move:.2g} | {verdict} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"cases (default all): {', '.join(CASES)}")
    ap.add_argument("--seeds", default="none,0,1", help="ulp seeds; 'none' = the exact start")
    ap.add_argument("--out", default=None)
    ap.add_argument("--summary", default=None, metavar="JSONL")
    ap.add_argument("--markdown", default=None, metavar="JSONL")
    a = ap.parse_args()
    if a.summary:
        summary(a.summary)
        return
    if a.markdown:
        markdown(a.markdown)
        return
    seeds = [None if s == "none" else int(s) for s in a.seeds.split(",")]
    run(a.names or list(CASES), seeds, a.out)


if __name__ == "__main__":
    main()
