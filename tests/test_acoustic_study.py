"""Must show (issue 8): a sound pulse through a contact.

* 1D, contrast 4, n = 400 (slow): the best scheme's (efg) reflected and transmitted amplitudes
  within 2% of the impedance formula R = 1/3, T = 4/3 (measured 0.5% and 0.13%), viscosity
  off; efg's contact is quiet, so its pulse run alone gives the study's (background-subtracted)
  numbers (amplitudes_1d.md: R = R_raw = 0.335, T = T_raw = 1.332);
* 1D at n = 200 (default run): the background subtraction is what makes the SPH numbers
  meaningful (ssph's R against p0 is negative, the contact's start-up waves; with the pulse-free
  run subtracted R is within 25% of 1/3); mfm's R and T pinned;
* 2D: the evaluation of the scikit-fem reference at arbitrary points equals scikit-fem's own
  probes to round-off; the ranking table is sorted by l2_dp with ranks 1, 2, ... and its
  values pinned (n = 64, reference mesh 64 per unit length; the reference's own mesh
  convergence is tests/test_acoustic_reference.py's);
* the study's quick mode end to end on a reduced case list.
"""
import functools
import json

import numpy as np
import pytest

from meshless import hydro, problems, study
from meshless.io import to_jsonable

GEO = {"width": 0.04, "distance": 0.2, "t_end": 0.2}


@functools.lru_cache(maxsize=None)
def _study():
    return study.load_study("acoustic")


def _json(r):
    return json.loads(json.dumps(to_jsonable(r, "result")))


@functools.lru_cache(maxsize=None)
def one_d(scheme, n, contrast=4.0):
    return _study().run_1d({"scheme": scheme, "n": n, "contrast": contrast, "t_end": 0.75,
                            "settings": "inviscid"})


@functools.lru_cache(maxsize=None)
def fem(fem_n, contrast=4.0):
    return _json(_study().run_fem({"contrast": contrast, "fem_n": fem_n, **GEO}))


@functools.lru_cache(maxsize=None)
def two_d(scheme, n=64, contrast=4.0):
    p = {"test": "2d", "scheme": scheme, "n": n, "contrast": contrast, **GEO,
         "settings": "inviscid"}
    return p, _json(_study().run_2d(p))


def test_fem_pressure_equals_skfem_probes():
    from meshless.problems.acoustic_contact import DiscReference
    f = fem(32)
    pr = problems.get("acoustic_contact", dim=2, n=32, contrast=4.0, fem_n=32,
                      width=GEO["width"], distance=GEO["distance"]).params
    ref = DiscReference(pr["rho_in"], pr["rho_out"], pr["p0"], pr["gamma"], pr["amp"],
                        pr["source"], pr["width"], pr["radius"], fem_n=32)
    rng = np.random.default_rng(3)
    x = rng.uniform(-0.5, 0.5, (300, 2))
    ang = np.linspace(0.0, 2 * np.pi, 40, endpoint=False)       # points at the curved cells
    x[:40] = 0.1 * (1 + 0.01 * rng.standard_normal(40))[:, None] * np.column_stack(
        [np.cos(ang), np.sin(ang)])
    want = ref.solution(GEO["t_end"]).pressure(x)
    got = _study().fem_pressure(f, x)
    assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want))
    assert np.max(np.abs(want)) > 1e-5                           # the pulse is there


def test_1d_background_subtraction_n200():
    s, m = one_d("ssph", 200), one_d("mfm", 200)
    R0, T0 = s["R_exact"], s["T_exact"]
    print(f"1D n=200: ssph R {s['R']:.4f} (raw {s['R_raw']:.3f}) T {s['T']:.4f}; mfm R "
          f"{m['R']:.4f} T {m['T']:.4f}")
    assert R0 == pytest.approx(1 / 3, abs=1e-12) and T0 == pytest.approx(4 / 3, abs=1e-12)
    assert s["R_raw"] < 0                       # against p0: the contact's own waves
    assert abs(s["R"] / R0 - 1) < 0.3           # background subtracted
    # re-pinned after the merge of issue 20: ssph R 0.2501 -> 0.2979, T 1.2033 -> 1.2985 (the
    # SPH defaults: the quintic at 6 neighbours in 1D, was the cubic; "inviscid" keeps the
    # defaults without viscosity); mfm R 0.2920 -> 0.3155, T 1.2889 -> 1.2778 (issue 20's mfm:
    # one exact Riemann star, the GIZMO limiter, its own KDK on conserved variables)
    assert s["R"] == pytest.approx(0.2979, rel=0.1)
    assert s["T"] == pytest.approx(1.2985, rel=0.1)
    assert m["R"] == pytest.approx(0.3155, rel=0.1)
    assert m["T"] == pytest.approx(1.2778, rel=0.1)
    assert m["l2_dp"] < s["l2_dp"]


@pytest.mark.full
def test_1d_best_scheme_within_2_percent_n400():
    prob = problems.get("acoustic_contact", dim=1, n=400, contrast=4.0, t_end=0.75)
    res = hydro.run(prob, scheme="efg", progress=False, av=False)
    m = prob.metrics["pulse"](prob, res.state, 0.75)
    print(f"efg n=400: R {m['R']:.5f} ({m['R_err']:.4f}), T {m['T']:.5f} ({m['T_err']:.4f})")
    assert m["R_err"] < 0.02 and m["T_err"] < 0.02
    assert m["R"] == pytest.approx(0.3350, rel=0.01)
    assert m["T"] == pytest.approx(1.3316, rel=0.01)


#: measured l2_dp at n = 64 against the reference on 64 cells per unit length; re-pinned after
#: the merge of issue 20 (was ssph 0.01172, disph 0.01163, mfm 0.02583): the SPH family's
#: defaults in 2D (quintic, 40 neighbours, was the cubic) and the reworked mfm (exact Riemann
#: star, GIZMO limiter, conserved-variable KDK, 16 neighbours in 2D); the order is unchanged
MEASURED_2D = {"ssph": 0.009432, "disph": 0.01434, "mfm": 0.01956}


def test_2d_ranking_table():
    mod = _study()
    results = [two_d(s) for s in MEASURED_2D]
    rows = mod.ranking_2d(results, {4.0: ({"fem_n": 64}, fem(64))})
    print([(r["scheme"], r["rank"], round(r["l2_dp"], 5), round(r["l2_rel"], 4)) for r in rows])
    l2 = [r["l2_dp"] for r in rows]
    assert l2 == sorted(l2)
    assert [r["rank"] for r in rows] == [1, 2, 3]
    for r in rows:
        assert r["l2_dp"] == pytest.approx(MEASURED_2D[r["scheme"]], rel=0.1)
        assert r["l2_dp_raw"] > 100 * r["l2_dp"]          # the start-up waves, subtracted
    # a failed run goes last without a rank
    bad = ({"contrast": 4.0, "scheme": "x", "settings": "inviscid", "n": 64},
           {"status": "failed", "error": "ValueError: boom", "t_fail": 0.1})
    rows = mod.ranking_2d(results + [bad], {4.0: ({"fem_n": 64}, fem(64))})
    assert rows[-1]["scheme"] == "x" and "rank" not in rows[-1]
    assert rows[-1]["status"].startswith("failed at t = 0.1")


def test_acoustic_study_quick_end_to_end(tmp_path, monkeypatch):
    mod = study.load_study("acoustic")
    monkeypatch.setattr(mod, "N_1D", 100)
    monkeypatch.setattr(mod, "T_1D", 0.3)
    monkeypatch.setattr(mod, "N2_QUICK", 32)
    monkeypatch.setattr(mod, "FEM_QUICK", 32)
    monkeypatch.setattr(mod, "SCHEMES", ("ssph", "mfm"))
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    assert run.ok and run.computed == 5
    out = tmp_path / "acoustic"
    a = (out / "amplitudes_1d.md").read_text().splitlines()
    assert a[0] == ("| scheme | settings | contrast | n | R | R_exact | R_err | T | T_exact | "
                    "T_err | l2_dp | l2_dp_away | R_raw | T_raw | l2_dp_raw | status |")
    assert [ln.split(" | ")[0][2:] for ln in a[2:]] == ["ssph", "mfm"]
    r = (out / "ranking_2d.md").read_text().splitlines()
    assert r[0] == ("| contrast | rank | scheme | settings | n | fem_n | l2_dp | l2_dp_away | "
                    "l2_rel | l2_dp_raw | status |")
    assert [ln.split(" | ")[1] for ln in r[2:]] == ["1", "2"]
    assert json.loads((out / "headline.json").read_text()) == {}
    for name in ("pulse_1d.png", "pulse_2d_contrast4.png", "ranking_2d.png", "fem.md",
                 "cost.md"):
        assert (out / name).is_file()
