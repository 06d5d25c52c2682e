"""Must show (issue 8): Gresho convergence and shear-flow noise of every scheme.

* Gresho at three resolutions (the noise study's quick sizes 16^2, 24^2, 32^2 at t = 1, ``flow``
  settings): L1(v_phi) per resolution within 10% and the fitted order within 0.1 of the measured
  values; ssph and mfm in the default run, the other schemes slow. The issue's 32^2 / 64^2 /
  128^2 are the study's full mode (docs/studies-2d.md): 128^2 costs minutes per scheme.
* E0 noise of the Gresho particles at t = 1, n = 32 (the e0_noise headline) pinned.
* Keplerian disc, n = 32: the break-up time (l1_v_ring > 0.01 or l1_sigma_ring > 0.25) per
  scheme pinned within 10%; mfm runs the 2 orbits, its velocity error below 0.01 for the first
  orbit (its break-up is the Sigma criterion of its own number density); efg breaks down at
  0.43 orbit (cut cells at the vacuum; it refused the disc before issue 19's free surfaces).
* The study's quick mode end to end on a reduced case list: tables, headline keys, figures.
"""
import functools
import json

import pytest
import tiers

from meshless import study


@functools.lru_cache(maxsize=None)
def _study():
    return study.load_study("noise")


@functools.lru_cache(maxsize=None)
def gresho(scheme, n):
    return _study().run_case({"test": "gresho", "scheme": scheme, "n": n, "t_end": 1.0,
                              "settings": "flow"})


@functools.lru_cache(maxsize=None)
def disc(scheme, n=32, orbits=1.0):
    return _study().run_case({"test": "shear", "scheme": scheme, "n": n, "orbits": orbits,
                              "settings": "flow"})


SIZES = (16, 24, 32)
#: measured L1(v_phi) (radial bins) at 16, 24, 32 and the fitted order (gresho.md, gresho_order.md)
MEASURED_L1 = {"ssph": (0.1743, 0.1217, 0.08728, 0.991),
               "ssph-ac": (0.2098, 0.1228, 0.08706, 1.273),
               "disph": (0.1773, 0.1088, 0.1092, 0.732),
               "ydisph": (0.1835, 0.1087, 0.08432, 1.133),
               "ve": (0.1698, 0.1116, 0.0886, 0.945),
               "spsph": (0.166, 0.1106, 0.09012, 0.889),
               "mfm": (0.1269, 0.0620, 0.03338, 1.916),
               "efg": (0.1029, 0.09966, 0.07417, 0.446)}
# efg re-measured after issue 19 (subzonal pressures k = 0.3 geometric, limited edge viscosity,
# shear rebuild trigger): (0.2476, 0.2405, 0.1995, order 0.296) -> (0.1883, 0.1244, 0.1105,
# order 0.785), E0 0.2708 -> 0.2327; with its 2D default of stop 34 (the geometric-volume
# coupling, the quarter linear term) the values above, E0 0.1254. Its 16^2 value is round-off
# seeded (audited stop 34: 0.1029 from the exact start, 0.1234 from seeds 0 and 1; the order
# 0.446 / 0.721 / 0.727), so efg's 16^2 and order are bounds (SEEDED_16), not pins; 24^2 moves
# by 3.7% (0.0960-0.0997), 32^2 and E0 by < 1e-7
#: schemes whose 16^2 L1 (and so the fitted order) is round-off seeded: (L1(16) band, order band)
SEEDED_16 = {"efg": ((0.09, 0.15), (0.35, 0.9))}
# Round-off audit (issue 17, docs/testing.md): every entry above moves by < 1e-10 over
# round-off-perturbed starts except efg at 24^2, which jumped to 0.2485 (+3.4 %, order 0.290) in
# one of six starts: a discrete event inside the 10 % band (the order's band is 0.1)
#: mean |E0| of the Gresho particles (r < 0.4) at t = 1, n = 32
MEASURED_E0 = {"ssph": 0.02771, "ssph-ac": 0.0283, "disph": 0.02832, "ydisph": 0.03029,
               "ve": 0.02733, "spsph": 0.02887, "mfm": 0.01354, "efg": 0.1254}
#: break-up time of the disc in orbits (shear.md). efg's is a breakdown (its cells cut at the
#: vacuum since issue 19; it refused the disc before): its ring velocity error crosses 0.01 at
#: 0.443 orbit, and the run breaks down at 0.54 (u < 0 at the inner edge; so does the run
#: without the study's sample times, tests/test_efg_free_surface.py). Before the free-surface
#: defaults of the subzonal reference it broke down first, at 0.430 (0.46 without the samples). mfm's is its Sigma
#: criterion (its 16-neighbour number density on the sheared lattice, docs/methods/mfm.md),
#: measured 0.267 after its issue-20 rework, earlier than every SPH variant's, while its ring
#: velocity error stays below 0.01 to 1 orbit (test_disc_break_up_ssph_mfm)
MEASURED_BREAK = {"ssph": 0.5634, "ssph-ac": 0.5615, "disph": 0.3614, "ydisph": 0.4452,
                  "ve": 0.6326, "spsph": 0.5857, "mfm": 0.2670, "efg": 0.4429}


def check_gresho(scheme):
    mod = _study()
    runs = [gresho(scheme, n) for n in SIZES]
    l1 = [r["l1_vphi"][-1] for r in runs]
    order = mod.fit_order(SIZES, l1)
    print(f"Gresho {scheme}: L1 {['%.4g' % x for x in l1]}, order {order:.3f}, "
          f"E0(32) {runs[-1]['e0_mean']:.4g}")
    assert all(r["status"] == "ok" and r["t"][-1] == 1.0 for r in runs)
    seeded = SEEDED_16.get(scheme)
    for i, (got, want) in enumerate(zip(l1, MEASURED_L1[scheme][:3])):
        if i == 0 and seeded:
            assert seeded[0][0] < got < seeded[0][1]
        else:
            assert got == pytest.approx(want, rel=0.1)
    if seeded:
        assert seeded[1][0] < order < seeded[1][1]
    else:
        assert order == pytest.approx(MEASURED_L1[scheme][3], abs=0.1)
    assert runs[-1]["e0_mean"] == pytest.approx(MEASURED_E0[scheme], rel=0.1)
    return l1, order


def check_disc(scheme):
    r = disc(scheme)
    want = MEASURED_BREAK[scheme]
    print(f"disc {scheme}: status {r['status']}, break-up {r['t_break_orbits']} orbits")
    if want is None:
        assert r["status"] == "unsupported" and r["t_break_orbits"] is None
        return r
    assert r["t_break_orbits"] == pytest.approx(want, rel=0.1)
    return r


def test_gresho_ssph_mfm():
    _, o_ssph = check_gresho("ssph")
    _, o_mfm = check_gresho("mfm")
    assert o_mfm > o_ssph + 0.5              # the consistent scheme converges faster
    assert MEASURED_E0["mfm"] < 0.6 * MEASURED_E0["ssph"]


def test_fit_order_is_the_slope():
    mod = _study()
    assert mod.fit_order((16, 32, 64), (1.0, 0.25, 0.0625)) == pytest.approx(2.0, abs=1e-12)
    assert mod.fit_order((16, 32), (1.0, None)) is None


def test_disc_break_up_ssph_mfm():
    r = check_disc("ssph")
    assert r["status"] == "ok"
    # the noise grows from the lattice: dispersion at 0.5 orbit, E0 from 0.05 to ~0.3
    assert r["dispersion"][0] == 0.0
    assert r["e0_mean"][0] == pytest.approx(0.0504, rel=0.05)
    k = min(range(len(r["orbits"])), key=lambda i: abs(r["orbits"][i] - 0.5))
    assert r["orbits"][k] == pytest.approx(0.5, abs=1e-9)
    assert r["dispersion"][k] == pytest.approx(0.01271, rel=0.1)
    assert r["e0_mean"][k] == pytest.approx(0.2944, rel=0.1)
    # issue 20: mfm runs the 2 orbits (conserved variables and the cold-flow entropy floor,
    # docs/methods/mfm.md); it breaks up by the Sigma criterion, while its ring velocity error
    # stays below the 0.01 threshold past every SPH variant's break-up (a bound, not one
    # run's crossing time: the break-up is round-off sensitive). The run is asked for 2 orbits
    # (disc() runs 1 by default: the merged test asked 1 and asserted 2; measured: l1_v_ring
    # at most 0.0018 to 1 orbit, 0.036 at 2; break-up 0.267 orbits, the same in both runs)
    m = disc("mfm", orbits=2.0)
    print(f"disc mfm (2 orbits): status {m['status']}, break-up {m['t_break_orbits']} orbits")
    # an ordering, not the crossing time: its Sigma criterion fires before every SPH variant's
    assert m["t_break_orbits"] < min(v for s, v in MEASURED_BREAK.items() if s not in ("mfm", "efg"))
    assert m["status"] == "ok" and m["orbits"][-1] == pytest.approx(2.0)
    k = min(range(len(m["orbits"])), key=lambda i: abs(m["orbits"][i] - 1.0))
    assert max(m["l1_v_ring"][:k + 1]) < 0.01 < max(m["l1_v_ring"])
    assert max(MEASURED_BREAK[s] for s in MEASURED_BREAK if s not in ("mfm", "efg")) < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("scheme", tiers.full(
    sorted(set(MEASURED_L1) - {"ssph", "mfm"}), "efg", "ydisph"))
def test_gresho_every_scheme(scheme):
    check_gresho(scheme)


@pytest.mark.full
def test_gresho_efg_uncoupled_rows_are_the_earlier_default():
    """The study's ``uncoupled`` rows: efg without its 2D disorder control (volume_coupling=0,
    shear_alpha=1, its 2D default until stop 34; studies/_flows.py). They reproduce the
    earlier default's measurement (0.1883 / 0.1244 / 0.1105, order 0.785, E0 0.2327; audited
    at round-off, docs/testing.md), and the default rows beat them at every size (MEASURED_L1:
    0.1029 / 0.09966 / 0.07417) with half their E0 (0.1254)."""
    mod = _study()
    runs = [mod.run_case({"test": "gresho", "scheme": "efg", "n": n, "t_end": 1.0,
                          "settings": "uncoupled"}) for n in SIZES]
    l1 = [r["l1_vphi"][-1] for r in runs]
    order = mod.fit_order(SIZES, l1)
    print(f"Gresho efg uncoupled: L1 {['%.4g' % x for x in l1]}, order {order:.3f}, "
          f"E0(32) {runs[-1]['e0_mean']:.4g}")
    assert all(r["status"] == "ok" and r["options"] == {"volume_coupling": 0.0, "shear_alpha": 1.0}
               for r in runs)
    for got, want in zip(l1, (0.1883, 0.1244, 0.1105)):
        assert got == pytest.approx(want, rel=0.1)
    assert order == pytest.approx(0.785, abs=0.1)
    assert runs[-1]["e0_mean"] == pytest.approx(0.2327, rel=0.1)
    assert all(got > want for got, want in zip(l1, MEASURED_L1["efg"][:3]))


@pytest.mark.slow
@pytest.mark.parametrize("scheme", sorted(set(MEASURED_BREAK) - {"ssph", "mfm"}))
def test_disc_every_scheme(scheme):
    check_disc(scheme)


def test_noise_study_quick_end_to_end(tmp_path, monkeypatch):
    mod = study.load_study("noise")
    monkeypatch.setattr(mod, "GRESHO_QUICK", (16, 20))
    monkeypatch.setattr(mod, "GRESHO_T", 0.25)
    monkeypatch.setattr(mod, "SHEAR_QUICK", ((16, 0.3),))
    monkeypatch.setattr(mod, "SHEAR_TABLE_ORBITS", (0.1, 0.3))
    monkeypatch.setattr(mod, "SHEAR_MAP_ORBITS", (0.3,))
    monkeypatch.setattr(mod, "E0_N", 16)
    monkeypatch.setattr(mod, "SCHEMES", ("ssph", "efg"))
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    # 2 sizes x 2 schemes of Gresho, efg's 2 sizes at the ``uncoupled`` settings, 2 discs
    assert run.ok and run.computed == 8
    out = tmp_path / "noise"
    g = (out / "gresho.md").read_text().splitlines()
    assert g[0] == "| scheme | settings | n | l1_vphi | l1_vphi_particles | e0_mean | status |"
    rows = [tuple(c.strip() for c in ln.split("|")[1:4]) for ln in g[2:]]
    assert sorted(rows) == sorted([(s, st, n) for s, st in (("ssph", "default"), ("efg", "default"),
                                                             ("efg", "uncoupled")) for n in ("16", "20")])
    o = (out / "gresho_order.md").read_text().splitlines()
    assert o[0].startswith("| scheme | settings | sizes | order |") and len(o) == 5
    assert [tuple(c.strip() for c in ln.split("|")[1:3]) for ln in o[2:]] == [
        ("ssph", "default"), ("efg", "default"), ("efg", "uncoupled")]
    s = (out / "shear.md").read_text().splitlines()
    assert s[0].startswith("| scheme | settings | n | n_particles | orbits_run | t_break_orbits |")
    assert "dispersion(0.1)" in s[0] and "e0_mean(0.3)" in s[0]
    # efg on the disc: its cells cut at the vacuum since issue 19 (it was "unsupported"). At
    # n = 16 it broke down at t = pi/2 until efg retook a failing step in halves (stop 32,
    # docs/methods/efg-hydro.md sec. 7); it now runs the quick 0.3 orbit. Whether the retake
    # carries it is not audited at round-off, so either outcome is a valid row: "ok" having
    # run the 0.3 orbit, or the breakdown with its time (and the samples before it)
    row = [c.strip() for c in s[3].split("|")[1:-1]]
    assert row[0] == "efg"
    assert (row[-1] == "ok" and float(row[4]) == 0.3) or "failed at t = " in s[3], s[3]
    head = json.loads((out / "headline.json").read_text())
    assert set(head) == {"gresho_order", "e0_noise"}
    assert head["gresho_order"]["better"] == "higher"
    assert head["e0_noise"]["better"] == "lower"
    assert head["e0_noise"]["table"] == "e0.md"
    assert set(head["e0_noise"]["values"]) == {"ssph", "efg"}
    assert all(v is not None for v in head["e0_noise"]["values"].values())
    for f in ("gresho_l1.png", "gresho_profiles.png", "shear_noise.png", "shear_maps.png",
              "e0.md", "cost.md"):
        assert (out / f).is_file()
