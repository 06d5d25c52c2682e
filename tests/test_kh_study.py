"""Must show (issue 8): the McNally KH growth of every scheme against the pyro grid.

* disph's M(t = 1) within 20% of the grid's (192^2 pyro) and ssph's measurably lower (at most
  0.9 x disph's), both pinned within 10% of the measured values;
* every scheme's M(1) and its ratio to the grid pinned (slow), with efg's breakdown recorded;
* the study's quick mode end to end on a reduced case list: the kh_M table's columns and rows,
  the grid rows, headline.json's keys, the figures.

Resolutions: 48 x 48 particles (the study's quick size) in the default run and for every scheme
(slow); the issue's 128 x 128 for ssph and disph in the slow run (~80 CPU s each to t = 1) and
for every other scheme in the ``full`` tier (2-10 CPU minutes each; ydisph the longest).
Measured at 128^2 (docs/studies-2d.md): M(1) / grid from 1.03 (mfm) to 1.14 (disph, spsph),
ssph 1.09, efg 0.31 (it fails at t = 1.085); the gap between ssph and disph closes with
resolution (26% at 48^2, 4% at 128^2).
"""
import functools
import json

import numpy as np
import pytest
import tiers

from meshless import study
from meshless.problems import kh as kh_problem


@functools.lru_cache(maxsize=None)
def _study():
    return study.load_study("kh")


@functools.lru_cache(maxsize=None)
def kh_case(scheme, n=48, t_end=1.0):
    # "default": the library defaults, in 2D the former ``flow`` settings bitwise
    # (tests/test_defaults.py), so the numbers measured with ``flow`` stand
    return _study().run_case({"scheme": scheme, "n": n, "t_end": t_end, "settings": "default"})


def grid_M(t):
    ref = kh_problem.grid_reference(_study().GRID_N, compute=False)
    return float(np.interp(t, ref["t"], ref["M"]))


#: measured M(t = 1) at 48^2, flow settings (the quick study's kh_M table), and the status
MEASURED_M1 = {"ssph": 0.03935, "ssph-ac": 0.03745, "disph": 0.05332, "ydisph": 0.05231,
               "ve": 0.0511, "spsph": 0.05266, "mfm": 0.04532, "efg": 0.03026}
# efg 0.01079 -> 0.02251 (0.48 x grid) with issue 19's subzonal pressures and limited viscosity,
# -> 0.03026 (0.64 x grid) with its 2D default of stop 34 (the geometric-volume coupling, the
# quarter linear viscosity term outside compressions)


def test_grid_reference_value():
    # the ratio's denominator: pyro 192^2 (agrees with 128^2 within 1.4% at t = 1)
    assert grid_M(1.0) == pytest.approx(0.04718, rel=1e-3)


def test_kh_disph_near_grid_ssph_lower():
    g = grid_M(1.0)
    s, d = kh_case("ssph"), kh_case("disph")
    assert s["status"] == d["status"] == "ok"
    Ms, Md = s["M"][-1], d["M"][-1]
    print(f"KH 48^2 t=1: M ssph {Ms:.5f} ({Ms / g:.3f} x grid), disph {Md:.5f} ({Md / g:.3f})")
    assert abs(Md / g - 1.0) < 0.2                 # disph within 20% of the grid
    assert Ms < 0.9 * Md                           # ssph measurably lower
    assert Ms / g < 0.9
    assert Ms == pytest.approx(MEASURED_M1["ssph"], rel=0.1)
    assert Md == pytest.approx(MEASURED_M1["disph"], rel=0.1)
    # the curve is sampled every 0.05 from M(0) = 0.01 (the seed, exact on the lattice)
    assert s["t"][:3] == [0.0, 0.05, 0.1]
    assert s["M"][0] == pytest.approx(0.01, abs=2e-4)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", tiers.full(
    sorted(set(MEASURED_M1) - {"ssph", "disph"}), "efg", "ydisph"))
def test_kh_every_scheme_pinned(scheme):
    r = kh_case(scheme)
    g = grid_M(1.0)
    M1 = r["M"][-1] if r["t"] and r["t"][-1] == 1.0 else None
    print(f"KH 48^2 {scheme}: status {r['status']}, M(1) {M1}, ratio {M1 and M1 / g}")
    assert r["status"] == "ok"
    assert M1 == pytest.approx(MEASURED_M1[scheme], rel=0.1)
    if scheme in ("ydisph", "ve", "spsph", "mfm"):  # the DISPH family, mfm (issue 20; 0.96
        assert abs(M1 / g - 1.0) < 0.2              # measured): within 20% too
    if scheme in ("ssph-ac", "efg"):               # below the grid like ssph
        assert M1 / g < 0.9


def test_kh_study_quick_end_to_end(tmp_path, monkeypatch):
    mod = study.load_study("kh")
    monkeypatch.setattr(mod, "SIZES_QUICK", (16,))
    monkeypatch.setattr(mod, "T_QUICK", 0.3)
    monkeypatch.setattr(mod, "MAP_TIMES", (0.2, 0.3))
    monkeypatch.setattr(mod, "TABLE_TIMES", (0.2, 0.3))
    monkeypatch.setattr(mod, "HEADLINE_T", 0.3)
    monkeypatch.setattr(mod, "SCHEMES", ("ssph", "mfm"))
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    assert run.ok and run.computed == 2
    out = tmp_path / "kh"
    lines = (out / "kh_M.md").read_text().splitlines()
    assert lines[0] == ("| settings | n | scheme | M(0.2) | M/grid(0.2) | M(0.3) | M/grid(0.3) "
                        "| status |")
    rows = [ln.split(" | ")[2] for ln in lines[2:]]
    assert rows == ["pyro 192^2", "pyro 128^2", "ssph", "mfm"]
    head = json.loads((out / "headline.json").read_text())
    assert set(head) == {"kh_growth"}
    assert set(head["kh_growth"]) == {"label", "table", "better", "values"}
    assert head["kh_growth"]["better"] == "closer to 1"
    assert head["kh_growth"]["table"] == "kh_M.md"
    assert set(head["kh_growth"]["values"]) == {"ssph", "mfm"}
    assert all(0.1 < v < 10 for v in head["kh_growth"]["values"].values())
    for f in ("kh_M.png", "kh_maps_n16.png", "cost.md", "kh_M.csv"):
        assert (out / f).is_file()


#: measured M(t = 1) at 128^2, flow settings = the 2D defaults (run_case at n = 128 to t = 1.5;
#: docs/studies-2d.md)
MEASURED_M1_128 = {"ssph": 0.05147, "ssph-ac": 0.0501, "disph": 0.05382, "ydisph": 0.05361,
                   "ve": 0.05353, "spsph": 0.05382, "mfm": 0.04859, "efg": 0.04073}
# efg 0.01466 (0.311 x grid, broke down at t = 1.085) -> 0.03925 (0.832, runs), re-measured
# 2026-12-21 in the full tier after issue 19's subzonal pressures and limited viscosity: the
# pin had not been re-run since; the "efg < 0.5 x grid" bound it carried became false and is
# replaced by the 20% every other scheme meets; -> 0.04073 (0.863) with efg's 2D default of stop 34
# (the geometric-volume coupling; run_case at n = 128 to t = 1, one core, 7.3 min)


def _m_at(r, t):
    (m,) = [m for tt, m in zip(r["t"], r["M"]) if abs(tt - t) < 1e-9]
    return m


@pytest.mark.full
def test_kh_128_disph_near_grid_ssph_lower():
    """The issue's resolution, nothing passed (the library defaults; issue 20's "KH 128^2 disph
    M(1)/grid within 20%"): disph within 20% of the grid at t = 1, ssph measurably lower
    (4.4% below disph, measured; 26% at 48^2)."""
    g = grid_M(1.0)
    s, d = kh_case("ssph", n=128), kh_case("disph", n=128)
    assert s["status"] == d["status"] == "ok"
    Ms, Md = _m_at(s, 1.0), _m_at(d, 1.0)
    print(f"KH 128^2 t=1: M ssph {Ms:.5f} ({Ms / g:.3f} x grid), disph {Md:.5f} ({Md / g:.3f})")
    assert abs(Md / g - 1.0) < 0.2
    assert Ms < 0.98 * Md
    assert Ms == pytest.approx(MEASURED_M1_128["ssph"], rel=0.1)
    assert Md == pytest.approx(MEASURED_M1_128["disph"], rel=0.1)


@pytest.mark.full
@pytest.mark.parametrize("scheme", sorted(set(MEASURED_M1_128) - {"ssph", "disph"}))
def test_kh_128_every_scheme_pinned(scheme):
    r = kh_case(scheme, n=128)
    g = grid_M(1.0)
    M1 = _m_at(r, 1.0)
    print(f"KH 128^2 {scheme}: status {r['status']}, M(1) {M1:.5f}, ratio {M1 / g:.3f}")
    assert r["status"] == "ok"
    assert M1 == pytest.approx(MEASURED_M1_128[scheme], rel=0.1)
    assert abs(M1 / g - 1.0) < 0.2                 # every scheme within 20% at 128^2
