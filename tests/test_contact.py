"""Must show (issue 3): contact discontinuities through ``meshless.hydro.run``.

* the pressure-equilibrium contact at contrast 4, engine defaults: disph's pressure blip at least
  5x smaller than ssph's, in 1D (200 low-density particles per unit length) and on the 2D slab
  (32 per unit length). The 1D ratio depends on the neighbour number: the DISPH pressure
  sum_j (gamma-1) m_j u_j W_ij is a quadrature of p0 sum_j V_j W_ij across a 4x spacing jump,
  which with 5 neighbours (H = 2.5 dense spacings) misses p0 by 24% at the interface (ratio ~2);
  the engine's 1D default of 8 gives ~6x (docs/problems.md);
* the square test (24 x 24 outer particles): disph's shape error at t = 2 smaller than ssph's;
* the contact study (reduced) writes ``blip.csv`` and ``square.csv`` with the stated columns;
* README: the 1D blips (contrast 4 and 10) and the square's shape error at t = 2 of every
  scheme within 10% of the printed values, computed as the contact study's quick cases
  (ssph and disph at contrast 4 and on the square in the default run, the rest slow).
"""

import csv
import functools

import pytest
import tiers
import readme_tables as readme

from meshless import problems

from meshless import hydro  # noqa: E402  (a broken engine must fail these tests, not skip them)

#: the schemes of the README's contact table (its rows, in the one scheme order)
SCHEMES = tuple(readme.table("Sod order"))


@functools.lru_cache(maxsize=None)
def blip(scheme, dim, n, t_end, contrast=4):
    prob = problems.get("contact", dim=dim, n=n, contrast=contrast)
    res = hydro.run(prob, scheme=scheme, t_end=t_end, progress=False)
    return prob.measure(res.state, t_end)


def test_contact_blip_disph_vs_ssph_2d():
    s, d = blip("ssph", 2, 32, 0.5), blip("disph", 2, 32, 0.5)
    print(f"contact 2D contrast 4 t=0.5: blip ssph {s['blip']:.3e} (width {s['width']:.3e}), "
          f"disph {d['blip']:.3e} (width {d['width']:.3e})")
    assert s["blip"] > 0.2           # the standard-SPH blip is real
    assert d["blip"] * 5 <= s["blip"]
    assert d["l1_p"] < s["l1_p"]


def test_contact_blip_disph_vs_ssph_1d():
    s, d = blip("ssph", 1, 200, 0.5), blip("disph", 1, 200, 0.5)
    print(f"contact 1D contrast 4 t=0.5: blip ssph {s['blip']:.3e} (width {s['width']:.3e}), "
          f"disph {d['blip']:.3e} (width {d['width']:.3e})")
    # measured 0.510 and 0.0875: a ratio of 5.8
    assert d["blip"] * 5 <= s["blip"]
    assert d["l1_p"] < s["l1_p"]
    # the contact study's quick blip cases are these runs (n = 200, t = 0.5)
    readme.check(s["blip"], "Sod order", "ssph", "blip, contrast 4")
    readme.check(d["blip"], "Sod order", "disph", "blip, contrast 4")


@pytest.mark.slow
@pytest.mark.parametrize("scheme,contrast", [
    pytest.param(s, c, marks=pytest.mark.full) if s == "efg" or (s, c) == ("ydisph", 10) else (s, c)
    for s in SCHEMES for c in (4, 10)])
def test_blip_readme_numbers(scheme, contrast):
    """README 1D blips (measured ssph 0.510 / 0.691, ssph-ac 0.069 / 0.112, disph 0.088 /
    0.490, ydisph 0.101 / 0.532, ve 0.739 / 1.664 at contrast 4 / 10)."""
    b = blip(scheme, 1, 200, 0.5, contrast)["blip"]
    readme.check(b, "Sod order", scheme, f"blip, contrast {contrast}")


@functools.lru_cache(maxsize=None)
def square(scheme):
    """Shape error at t = 2 of the contact study's quick square case (n = 24, snapshots every
    0.25, which shortens the steps that land on them: the study's exact trajectory)."""
    mod = _load_study("contact")
    case = next(c for c in mod.cases(True) if c["test"] == "square" and not c["moving"]
                and c["scheme"] == scheme)
    r = mod.run_case(case)
    assert r["t"][-1] == 2.0
    return r["shape_error"][-1], r["blip"][-1]


def test_square_disph_vs_ssph():
    (se_s, b_s), (se_d, b_d) = square("ssph"), square("disph")
    print(f"square n=24 t=2: shape error ssph {se_s:.4f}, disph {se_d:.4f}; blip ssph {b_s:.3e}, "
          f"disph {b_d:.3e}")
    # measured at the library defaults (2D: quintic, 40, switch x Balsara) 0.215 and 0.0631:
    # disph keeps the square 3.4x better (the classic cubic / 32 / alpha = 1: 0.227 and 0.0454,
    # 5.0x; the switch costs disph's square, docs/defaults.md "Trades")
    assert se_s / se_d == pytest.approx(3.41, rel=0.1)
    assert b_d < b_s
    readme.check(se_s, "Sod order", "ssph", "square shape error, t = 2")
    readme.check(se_d, "Sod order", "disph", "square shape error, t = 2")


@pytest.mark.slow
@pytest.mark.parametrize("scheme", tiers.full(
    ["ssph-ac", "ydisph", "ve", "spsph", "mfm", "efg"], "ydisph"))
def test_square_readme_numbers(scheme):
    """README square shape errors at t = 2 (measured at the defaults: ssph-ac 0.378, ydisph
    0.0328, ve 0.277, spsph 0.191, mfm 0.271, efg 0)."""
    readme.check(square(scheme)[0], "Sod order", scheme, "square shape error, t = 2")


def _load_study(name):
    from meshless import study

    return study.load_study(name)


def test_contact_study_tables(tmp_path, monkeypatch):
    from meshless import study
    mod = _load_study("contact")
    small = [c for c in mod.cases(True)]
    for c in small:  # reduced quick mode: fewer particles, shorter runs
        if c["test"] == "blip":
            c.update(n=60 if c["dim"] == 1 else 12, t_end=0.1)
        else:
            c.update(n=16, t_end=0.5, dt_out=0.25)
    monkeypatch.setattr(mod, "cases", lambda quick: small)
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    assert run.ok, run.failed
    d = tmp_path / "contact"
    with open(d / "blip.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["scheme", "contrast", "blip", "width"]
    assert {(r["scheme"], r["contrast"]) for r in rows} == \
        {(s, str(c)) for s in mod.SCHEMES for c in mod.CONTRASTS}
    for stem in ("square", "square_moving"):
        with open(d / f"{stem}.csv") as f:
            rows = list(csv.DictReader(f))
        assert list(rows[0]) == ["scheme", "t", "shape_error"]
        assert {r["scheme"] for r in rows} == set(mod.SCHEMES)
        assert {float(r["t"]) for r in rows} >= {0.25, 0.5}
        assert (d / f"{stem}_maps.png").stat().st_size > 1000
    with open(d / "blip_2d.csv") as f:
        assert len(list(csv.DictReader(f))) == len(mod.SCHEMES) * len(mod.CONTRASTS)
    assert (d / "blip_profiles.png").stat().st_size > 1000
