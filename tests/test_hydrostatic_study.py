"""Must show (issue 8): air on water at rest, ratio 10, and the free surface, every scheme.

* v_rms / c_s at t = 1 (n = 32, ``flow`` settings = the library defaults in 2D, the hydrostatic
  study's quick size) per
  scheme pinned within 10%; the talk's claim ("DISPH and SPSPH: large error at the interface")
  tested as measured: it does not hold here, standard SPH is the one with the large error
  (ssph > 30 x disph and > 30 x spsph in v_rms/c_s; ssph's interface rows move by ~0.85
  spacings and its interface pressure error is ~0.2, disph's and spsph's < 0.005 and < 0.002);
  mfm is quiet to t = 0.8, then goes unstable (round-off-seeded: a bound, not a pin); efg runs
  walls since issue 19 and is the quietest; it holds the free surface since its cut cells (the
  quick end-to-end run below; tests/test_efg_free_surface.py);
* with the ``classic`` settings (the engine defaults before issue 20: constant alpha = 1, cubic
  spline, 32 neighbours) DISPH's
  and SPSPH's light upper layer goes unstable after t ~ 0.6 (slow: v_rms/c_s at t = 1 of the same
  order as ssph's, its amplitude seeded by round-off: the test builds an ensemble of ten
  ulp-perturbed starts and pins only what is robust in it);
* the free surface (stiffened gas): ssph breaks down at the first steps (negative u in the top
  row), disph's top row is displaced by ~2.7-3.2 spacings (it sinks: the surface rows
  overturn; round-off-seeded, so an ensemble of six starts is pinned), spsph holds it to 1e-3
  spacing; mfm refuses the stiffened gas (slow);
* the study's quick mode end to end on a reduced case list.
"""
import functools
import json

import numpy as np
import pytest
import tiers

from meshless import study


@functools.lru_cache(maxsize=None)
def _study():
    return study.load_study("hydrostatic")


@functools.lru_cache(maxsize=None)
def air(scheme, ratio=10.0, settings="flow", n=32, ulp_seed=None):
    params = {"test": "air_water", "scheme": scheme, "n": n, "ratio": ratio, "t_end": 1.0,
              "settings": settings}
    if ulp_seed is not None:
        params["ulp_seed"] = ulp_seed
    return _study().run_case(params)


@functools.lru_cache(maxsize=None)
def surface(scheme, settings="flow", n=32, ulp_seed=None):
    params = {"test": "free_surface", "scheme": scheme, "n": n, "eos": "stiffened",
              "t_end": 1.0, "settings": settings}
    if ulp_seed is not None:
        params["ulp_seed"] = ulp_seed
    return _study().run_case(params)


#: measured v_rms/c_s at t = 1, ratio 10, n = 32, flow settings (air_water.md). After the merge
#: of issues 19 and 20: efg runs walls (issue 19; it was unsupported): 3.267e-5, 5.521e-5 with its
#: 2D default of stop 34 (the geometric-volume coupling at k = 0.1); mfm (issue 20's
#: rework, the same bitwise on its own branch) was 2.178e-5 and is now 7.820e-4 at the exact
#: start, but that is not a pin: see ROUNDOFF_SEEDED
MEASURED = {"ssph": 1.453e-2, "ssph-ac": 1.819e-2, "disph": 1.975e-4, "ydisph": 1.466e-4,
            "ve": 2.244e-4, "spsph": 2.277e-4, "mfm": 7.820e-4, "efg": 5.521e-5}
#: schemes whose v_rms/c_s at t = 1 is seeded by round-off, so never pinned to one run: mfm is
#: quiet to t = 0.8 (v_rms/c_s <= 7.25e-5, the same in every start to 1e-10), then its interface
#: goes unstable; at t = 1 the exact start gives 7.82e-4, starts moved by one ulp (perturb_ulp,
#: seeds 0, 1, 2) 6.19e-3, 7.50e-3, 6.73e-3 (measured 2026-12-20). Pinned instead: the quiet
#: phase (QUIET_T, QUIET_MAX) and the ordering at t = 1, above disph and spsph, below ssph
ROUNDOFF_SEEDED = ("mfm",)
QUIET_T, QUIET_MAX = 0.8, 1e-4


def vrms(scheme, **kw):
    r = air(scheme, **kw)
    return r["mach_rms"][-1] if r["status"] == "ok" else None


def check(scheme):
    r = air(scheme)
    v = vrms(scheme)
    print(f"air on water ratio 10 {scheme}: {r['status']} v_rms/c_s(1) = {v}")
    if MEASURED[scheme] is None:
        assert r["status"] == "unsupported" and "periodic on every axis" in r["error"]
        return r
    assert r["status"] == "ok" and r["t"][-1] == 1.0
    if scheme in ROUNDOFF_SEEDED:
        quiet = [m for t, m in zip(r["t"], r["mach_rms"]) if t <= QUIET_T + 1e-9]
        assert max(quiet) < QUIET_MAX, quiet
        assert MEASURED["disph"] < v < MEASURED["ssph"]
    else:
        assert v == pytest.approx(MEASURED[scheme], rel=0.1)
    return r


def test_air_water_claim_as_measured():
    s, d, p, m = (check(x) for x in ("ssph", "disph", "spsph", "mfm"))
    vs, vd, vp, vm = (x["mach_rms"][-1] for x in (s, d, p, m))
    # the ordering measured: ssph >> spsph ~ disph; mfm, the quietest before issue 20 (2.2e-5,
    # < 0.3 x disph's), is quiet to t = 0.8 and then goes unstable (ROUNDOFF_SEEDED): at t = 1
    # it lies between disph/spsph and ssph in every start measured (efg is now the quietest,
    # 5.5e-5: test_air_water_every_scheme)
    assert vs > 30 * vd and vs > 30 * vp
    assert max(vd, vp) < vm < vs
    # the error sits at the interface for ssph: its rows move, its pressure is wrong there
    assert s["interface_displacement_dx"][-1] > 0.5
    assert s["p_err_interface"][-1] > 0.1
    assert d["p_err_interface"][-1] < 0.005 and p["p_err_interface"][-1] < 0.002
    assert d["interface_displacement_dx"][-1] < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("scheme", tiers.full(
    sorted(set(MEASURED) - {"ssph", "disph", "spsph", "mfm"}), "efg"))
def test_air_water_every_scheme(scheme):
    check(scheme)


def mfm_vrms_series(neighbours, t_end, ulp_seed=None):
    """mfm's v_rms/c_s every 0.1 on the air-on-water column (ratio 10, n = 32) at ``neighbours``
    (None: the default, 16), from the exact start or a perturb_ulp start."""
    from meshless import problems
    mod = _study()
    prob = problems.get("hydrostatic", dim=2, n=32, ratio=10.0, t_end=t_end)
    if ulp_seed is not None:
        prob = mod.perturb_ulp(prob, ulp_seed)
    kw = {} if neighbours is None else {"neighbours": float(neighbours)}
    r = mod._flows.run_series(prob, "mfm", mod._flows.sample_times(t_end, 0.1),
                              lambda st, t: prob.metrics["column"](prob, st, t), **kw)
    assert r["status"] == "ok", r["error"]
    return [m["mach_rms"] for m in r["metrics"]]


@pytest.mark.slow
def test_mfm_air_water_instability_is_the_neighbour_number():
    """mfm's air-on-water interface goes unstable after t ~ 0.9 since issue 20 (ROUNDOFF_SEEDED);
    the cause is the 2D neighbour number that issue 20 lowered from 20 to 16 (for the McNally
    KH, docs/methods/mfm.md), not its conserved-variable step. Measured 2026-12-20
    (v_rms/c_s, the exact start; docs/methods/mfm.md "Neighbour numbers"):

    * 16 (default): <= 3.7e-5 to t = 0.9, 7.7e-4 at t = 1, 9.5e-3 at 1.1 (with the engine's
      leapfrog instead: 1.7e-3 at t = 1, so not the integrator);
    * 20: <= 6.8e-5 at every sample to t = 2 (1.6e-5 at t = 2), bitwise the same printed values
      from two ulp-moved starts; 24: <= 8.5e-5 to t = 2; 32: quiet to t = 1.7, then 3.4e-4 at
      1.9 and 1.9e-3 at 2.

    Pinned: at 20 neighbours quiet (< 1e-4) to t = 2 from the exact start and two ulp starts;
    at 16 quiet to t = 0.8 (5.6e-5 in every start) and unstable after it, pinned where the
    growth has saturated, not at its round-off-seeded onset (at t = 1 the starts give 7.7e-4 ..
    7.5e-3): max over t >= 1.1 (to 1.5) > 2e-3, measured 9.5e-3, 7.3e-3, 8.0e-3, 8.4e-3 from the
    exact start and ulp seeds 0, 1, 2."""
    for seed in (None, 0, 1):
        series = mfm_vrms_series(20, 2.0, seed)
        print(f"mfm 20 neighbours, ulp seed {seed}: max v_rms/c_s to t = 2 {max(series):.3g}")
        assert max(series) < 1e-4
    at16 = mfm_vrms_series(None, 1.5)
    print(f"mfm 16 neighbours: max v_rms/c_s to 0.8 {max(at16[:9]):.3g}, over 1.1-1.5 "
          f"{max(at16[11:]):.3g}")
    assert max(at16[:9]) < 1e-4 and max(at16[11:]) > 2e-3


#: the ulp-perturbed starts of the round-off ensemble (studies/hydrostatic.py: perturb_ulp)
ULP_SEEDS = tuple(range(10))


@pytest.mark.full
def test_air_water_classic_settings_upper_layer_unstable():
    """The classic settings (the engine defaults before issue 20; the library defaults, = the
    ``flow`` settings in 2D, are quiet): quiet until t ~ 0.55, then an instability seeded by
    round-off.

    Its amplitude at t = 1 is set by the round-off that seeds it: another machine (another
    instruction set, so other generated code) or a start moved by one ulp moves it by tens of
    percent, so no single run is pinned.  The test builds an ensemble of ten starts, each
    coordinate of every moving particle moved by one ulp up or down (``perturb_ulp``, seeds
    0-9), and pins what is robust (measured on the 2026-12-20 machine, ensemble ranges):

    * DISPH and SPSPH are quiet until t = 0.55 in every start (max v_rms/c_s 5.2e-4 and 7.3e-4,
      the same in every start: deterministic, not round-off);
    * the instability then grows in every start (v_rms/c_s at t = 1: disph 0.0114-0.0150,
      spsph 0.0131-0.0163; bound > 3e-3, the ensemble median within 0.004-0.04);
    * the light upper layer is the more unstable one in every start (upper / lower 1.9-3.3;
      median >= 1.5);
    * standard SPH is the noisier (0.0205-0.0246, median within 0.01-0.05, its error seeded at
      the interface from t = 0): the ensemble medians order ssph > disph and ssph > spsph.

    The runs (about 600 particles) are below PARALLEL_MIN, so they take one numba thread
    whatever NUMBA_NUM_THREADS says; the exact lattice start (seed None) is a special
    symmetric case (spsph 0.0069 there) and is not part of the ensemble.
    """
    runs = {s: [air(s, settings="classic", ulp_seed=k) for k in ULP_SEEDS]
            for s in ("ssph", "disph", "spsph")}
    for s, rs in runs.items():
        assert all(r["status"] == "ok" and r["t"][-1] == 1.0 for r in rs), s
    med = {s: float(np.median([r["mach_rms"][-1] for r in rs])) for s, rs in runs.items()}
    print("air on water, classic settings, ensemble medians of v_rms/c_s(1):", med)
    for s in ("disph", "spsph"):
        for k, r in zip(ULP_SEEDS, runs[s]):
            assert max(r["mach_rms"][1:12]) < 1e-3, (s, k)              # quiet until t = 0.55
            assert r["mach_rms"][-1] > 3e-3, (s, k)                      # then it grows
            assert r["mach_rms_upper"][-1] > r["mach_rms_lower"][-1], (s, k)
        ratio = np.median([r["mach_rms_upper"][-1] / r["mach_rms_lower"][-1] for r in runs[s]])
        assert ratio >= 1.5, (s, ratio)
        assert 0.004 < med[s] < 0.04, (s, med[s])
        assert med[s] < med["ssph"], (s, med)
    assert 0.01 < med["ssph"] < 0.05, med


#: the free surface's round-off ensemble: the exact start and five ulp-perturbed ones
SURFACE_SEEDS = (None, 0, 1, 2, 3, 4)


@pytest.mark.full
def test_free_surface():
    """The stiffened-gas free surface at t = 1.

    DISPH's surface rows overturn (they sink by more than two spacings in the first tenth of
    the run) and what they do afterwards is seeded by round-off: from starts moved by one ulp
    (``perturb_ulp``) its displacement at t = 1 ranged 2.70-3.21 spacings, its mean -2.60 to
    -2.84, max v/c 0.027-0.039 (tests/roundoff_audit.py; 2026-12-20), so the old pin of one
    run (2.696 within 10 %) failed on two of five perturbed starts.  Pinned instead, on an
    ensemble built here (``SURFACE_SEEDS``): in every start the surface sinks by more than two
    spacings and moves at v/c > 1e-3, and the ensemble medians lie in a band (displacement
    2.3-3.6, mean -3.2 to -2.2).  SPSPH holds the surface to 1e-3 spacing in every start (the
    same to 1e-10: not round-off-seeded); ssph breaks down in its first steps; so does mfm (it
    refused the stiffened gas before issue 18's EOS item): its kernel density at the top row is
    0.77 of the liquid's, so P + p_inf < 0 there.
    """
    s, m = surface("ssph"), surface("mfm")
    assert s["status"] == "failed" and "internal energy" in s["error"] and s["t_fail"] < 0.01
    assert m["status"] == "failed" and "P + p_inf" in m["error"] and m["t_fail"] < 0.01
    assert m["particle"] is not None and m["quantity"] == "P"
    ds = [surface("disph", ulp_seed=k) for k in SURFACE_SEEDS]
    ps = [surface("spsph", ulp_seed=k) for k in SURFACE_SEEDS[:3]]
    assert all(r["status"] == "ok" for r in ds + ps)
    disp = [d["surface_displacement_dx"][-1] for d in ds]
    mean = [d["surface_mean"][-1] / d["dx"] for d in ds]
    print(f"free surface disph: displacement {np.round(disp, 3)}, mean {np.round(mean, 3)}")
    for d, k in zip(ds, SURFACE_SEEDS):
        assert d["surface_displacement_dx"][-1] > 2.0, k
        assert d["surface_mean"][-1] / d["dx"] < -2.0, k
        assert d["mach_max"][-1] > 1e-3, k
    assert 2.3 < float(np.median(disp)) < 3.6 and -3.2 < float(np.median(mean)) < -2.2
    for p in ps:
        assert p["surface_displacement_dx"][-1] < 1e-2 and p["mach_max"][-1] < 1e-3


def test_hydrostatic_study_quick_end_to_end(tmp_path, monkeypatch):
    mod = study.load_study("hydrostatic")
    monkeypatch.setattr(mod, "RATIOS_QUICK", (10.0,))
    monkeypatch.setattr(mod, "EXTRA_QUICK", ())
    monkeypatch.setattr(mod, "T_END", 0.1)
    monkeypatch.setattr(mod, "SCHEMES", ("disph", "mfm", "efg"))
    monkeypatch.setattr(mod, "WAVE_PERIODS", 0.125)
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    assert run.ok and run.computed == 10
    out = tmp_path / "hydrostatic"
    a = (out / "air_water.md").read_text().splitlines()
    assert a[0] == "| scheme | settings | v_rms/c_s ratio 10 | status |"
    assert [ln.split(" | ")[0][2:] for ln in a[2:]] == ["disph", "mfm", "efg"]   # one per row
    # efg runs air on water since issue 19 (walls of fixed ghost rows), and the free surface
    # since its cut cells (vacuum generators): both rows ok, the surface at rest
    assert a[4].startswith("| efg | default | ") and a[4].endswith(" | ok |")
    f = (out / "free_surface.md").read_text().splitlines()
    assert "| mfm | default | stiffened | 32 |" in f[3] and "failed at t = " in f[3]
    assert "P + p_inf" in f[3]
    assert f[4].startswith("| efg | default | stiffened | 32 |") and f[4].endswith(" | ok |")
    cols = [c.strip() for c in f[0].strip("|").split("|")]
    row = [c.strip() for c in f[4].strip("|").split("|")]
    assert float(row[cols.index("surface_disp_dx")]) < 1e-3
    # the standing wave: every scheme with the defaults, efg also inviscid (quick mode), one
    # sample at T/8 here; efg's amplitude there 0.715 of the theory's 0.707 (inviscid)
    w = (out / "standing_wave.md").read_text().splitlines()
    assert w[0] == ("| scheme | settings | n | amplitude T/4 | amplitude T/2 | amplitude 3T/4 | "
                    "amplitude T | rms deviation | max rest of top row dx | status |")
    assert [ln.split(" | ")[0][2:] + "/" + ln.split(" | ")[1] for ln in w[2:]] == \
        ["disph/default", "mfm/default", "efg/default", "efg/inviscid"]
    assert "failed at t = " in w[3] and "P + p_inf" in w[3]
    cols = [c.strip() for c in w[0].strip("|").split("|")]
    row = [c.strip() for c in w[5].strip("|").split("|")]
    assert row[-1] == "ok" and float(row[cols.index("rms deviation")]) < 0.05
    assert (out / "standing_wave.png").stat().st_size > 10000
    head = json.loads((out / "headline.json").read_text())
    assert set(head) == {"air_water_vrms"}
    e = head["air_water_vrms"]
    assert e["better"] == "lower" and e["table"] == "air_water.md"
    assert set(e["values"]) == {"disph", "mfm", "efg"}
    assert e["values"]["efg"] > 0 and e["values"]["disph"] > 0
    for name in ("air_water_vrms.png", "air_water_maps.png", "free_surface.png",
                 "air_water_all.md", "cost.md"):
        assert (out / name).is_file()
