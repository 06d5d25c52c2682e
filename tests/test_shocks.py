"""Must show (issue 3): the 1D Sod shock tube through the public API ``meshless.hydro.run``.

* ~700 particles, t = 0.2, library defaults: mean |rho - rho_exact| over the particles away from
  the boundaries <= 4e-3 for ssph and disph (established SPH codes: 2.4e-3 to 3.5e-3);
* that error falls with N at order >= 0.8: 200 -> 800 in the default suite, 200 -> 1600 marked
  slow (the shocks study's quick mode also runs 200 -> 1600 and writes the orders). This needs a
  kernel / neighbour number without a lattice-sum density bias: the 1D cubic spline at 5
  neighbours (H = 2.5 dx) has dx sum_j W(j dx) - 1 = +2.6e-3, a floor that flattens the curve to
  order ~0.6 (docs/problems.md); the library's 1D default (quintic, 6 neighbours, H = 3 dx) and
  the classic cubic at 8 neighbours (H = 4 dx) have none;
  ``test_lattice_bias`` pins the two numbers;
* the shocks study (reduced sizes) writes ``l1.csv`` with the stated columns for every scheme;
* README: "Sod L1(rho), n = 800" and "Sod order" (200..1600) of every scheme within 10% of the
  printed values (ssph and disph at 800 in the default run, the rest marked slow).
"""
import csv

import numpy as np
import pytest
import tiers
import readme_tables as readme
from sod_star import TORO_1, assert_star_within, density_gap, star_state

from meshless import metrics, problems

from meshless import hydro  # noqa: E402  (a broken engine must fail these tests, not skip them)

_RUNS = {}
_STATES = {}   #: the end states of sod_error's runs, by the same key


def sod_error(scheme, n, **options):
    """L1 errors of rho, v, p of the 1D Sod tube with ``n`` particles per tube at t = 0.2."""
    key = (scheme, n, tuple(sorted(options.items())))
    if key not in _RUNS:
        prob = problems.get("sod", dim=1, n=n)
        res = hydro.run(prob, scheme=scheme, t_end=0.2, progress=False, **options)
        _RUNS[key] = prob.errors(res.state, 0.2), res.steps
        _STATES[key] = res.state
    return _RUNS[key]


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_sod_700(scheme):
    err, steps = sod_error(scheme, 700)
    print(f"sod 1D n=700 {scheme}: L1 rho={err['rho']:.3e} v={err['v']:.3e} p={err['p']:.3e}"
          f" ({steps} steps)")
    assert steps > 100
    assert err["rho"] <= 4e-3
    # measured L1(rho) at the library defaults (docs/defaults.md): 2.47e-3 ssph (quintic, 6
    # neighbours, switch), 3.76e-3 disph (cubic, 8, switch with alpha_min 0.3); 3.26e-3 and
    # 3.42e-3 at the classic cubic / 8 / alpha = 1
    assert err["rho"] == pytest.approx({"ssph": 2.47e-3, "disph": 3.76e-3}[scheme], rel=0.1)
    # velocity and pressure are of the same quality (no blow-up, no start-up wave)
    assert err["v"] <= 1e-2 and err["p"] <= 5e-3


def _order(scheme, sizes):
    e = np.array([sod_error(scheme, n)[0]["rho"] for n in sizes])
    q = metrics.convergence_order(1.0 / np.array(sizes, float), e)
    print(f"sod 1D {scheme}: L1 rho {dict(zip(sizes, e.round(7)))}, order {q:.3f}")
    return e, q


def lattice_bias(kernel, n_ngb):
    """dx sum_j W(j dx, H) - 1 on a 1D lattice (dx = 1) at the H giving ``n_ngb`` neighbours.

    H solves the engine's neighbour-number definition 2 H sum_j W(j, H) = n_ngb
    (``neighbors.adaptive_H``); equal masses make the bias the SPH density's relative error.
    """
    from scipy.optimize import brentq

    from meshless import kernels
    k = kernels.get(kernel, 1)
    j = np.arange(-40, 41, dtype=float)
    H = brentq(lambda h: 2 * h * k.w(np.abs(j), h).sum() - n_ngb, 0.6, 20.0, xtol=1e-14)
    return k.w(np.abs(j), H).sum() - 1.0


def exact_lattice_bias(kernel, n_ngb, iterations=110):
    """The same bias from exact rational arithmetic (an independent reference).

    With dx = 1 and equal masses, 2 H sum_j W(j, H) = n_ngb gives sum_j W(j, H) = n_ngb / (2 H),
    so the bias is n_ngb / (2 H) - 1 with H the root of 2 sigma_1 sum_j w(|j| / H) = n_ngb: the
    B-spline shapes of the Dehnen & Aly (2012) table written out here, the (increasing) left
    side bisected in ``fractions.Fraction`` to a bracket below 1e-30.
    """
    from fractions import Fraction as Fr

    def w(q):
        if kernel == "cubic":
            return (1 - q) ** 3 - (4 * (Fr(1, 2) - q) ** 3 if q < Fr(1, 2) else 0)
        out = (1 - q) ** 5                                   # quintic (M6)
        if q < Fr(2, 3):
            out -= 6 * (Fr(2, 3) - q) ** 5
        if q < Fr(1, 3):
            out += 15 * (Fr(1, 3) - q) ** 5
        return out

    sigma = {"cubic": Fr(8, 3), "quintic": Fr(243, 40)}[kernel]
    target = Fr(n_ngb)

    def count(H):
        return 2 * sigma * sum(w(Fr(abs(j)) / H) for j in range(-int(H), int(H) + 1) if abs(j) < H)

    lo, hi = Fr(1), Fr(20)
    for _ in range(iterations):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if count(mid) < target else (lo, mid)
    assert hi - lo < Fr(1, 10 ** 30)
    H = (lo + hi) / 2
    return float(target / (2 * H) - 1), H


def test_lattice_bias():
    """The density floor of the classic 1D cubic at 5 neighbours; the engine default has none.

    Reference: ``exact_lattice_bias`` (rational arithmetic), not the kernel module.
    """
    exact5, H5 = exact_lattice_bias("cubic", 5.0)
    assert exact5 == pytest.approx(2.61097e-3, rel=1e-5)      # = the Sod floor
    assert float(H5) == pytest.approx(2.5 / (1 + exact5), rel=1e-12)
    assert lattice_bias("cubic", 5.0) == pytest.approx(exact5, rel=1e-10)
    exact8, H8 = exact_lattice_bias("cubic", 8.0)
    assert abs(exact8) < 1e-25 and abs(float(H8) - 4.0) < 1e-25   # H = 4 spacings exactly
    assert abs(lattice_bias("cubic", 8.0)) < 1e-14
    exact_q, _ = exact_lattice_bias("quintic", 7.0)
    assert lattice_bias("quintic", 7.0) == pytest.approx(exact_q, rel=1e-8)
    assert abs(exact_q) < 1e-4
    # the default configuration the order test runs is bias-free (H = 3 dx exactly)
    d = hydro.defaults("ssph", 1)
    assert abs(lattice_bias(d["kernel"], d["neighbours"])) < 1e-12


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_sod_order(scheme):
    e, q = _order(scheme, (200, 400, 800))
    assert q >= 0.8
    assert np.all(np.diff(e) < 0)
    readme.check(e[-1], "Sod order", scheme, "Sod L1(rho), n = 800")


#: the README Sod rows reproduced here (efg's: tests/test_efg_hydro.py)
SCHEMES = tuple(s for s in readme.table("Sod order") if s != "efg")


@pytest.mark.slow
@pytest.mark.parametrize("scheme", tiers.full(SCHEMES, "mfm", "ydisph"))
def test_sod_readme_numbers(scheme):
    """README: L1(rho) at n = 800 and the order over 200..1600 (measured: L1 2.86e-3 ssph,
    3.14e-3 ssph-ac, 3.04e-3 disph, 2.68e-3 ydisph, 2.58e-3 ve; orders 0.99, 0.94, 0.99, 0.99,
    0.93 at the classic settings), exactly the shocks study's quick cases (library defaults,
    t = 0.2)."""
    e, q = _order(scheme, (200, 400, 800, 1600))
    assert np.all(np.diff(e) < 0)
    readme.check(e[2], "Sod order", scheme, "Sod L1(rho), n = 800")
    readme.check(q, "Sod order", scheme, "Sod order")
    # docs/fidelity.md: the star state at n = 800 within 0.15% of Toro's for ssph, ssph-ac,
    # disph, ydisph, mfm (and efg, tests/test_efg_hydro.py); ve and spsph are off by up to
    # 0.66% (rho*R) and 1.05% (rho*L), measured 2026-12-20 (p*, u*, rho*L, rho*R): ssph 0.30307,
    # 0.92746, 0.42623, 0.26552; mfm 0.30314, 0.92740, 0.42634, 0.26557; ve 0.30227, 0.92712,
    # 0.42595, 0.26381; spsph 0.30049, 0.93043, 0.42185, 0.26752
    rel = {"ve": 1e-2, "spsph": 1.5e-2}.get(scheme, 1.5e-3)
    star = assert_star_within(_STATES[(scheme, 800, ())], rel, scheme)
    print(f"sod 1D {scheme} n=800 star state {star}")
    # why ve and spsph are off (docs/fidelity.md): their evolved V / y leaves the particles'
    # spacing at the shock. Right plateau, m/V over m/dx - 1, measured 2026-12-21: ve -0.41%,
    # spsph +0.69%; ssph +0.0003%, ssph-ac +0.0003%, disph +0.044%, ydisph +0.053%, mfm 0.0000%
    gap = density_gap(_STATES[(scheme, 800, ())])
    print(f"sod 1D {scheme} n=800 m/V over m/dx - 1: {gap}")
    if scheme in ("ve", "spsph"):
        assert abs(gap["R"]) > 2.5e-3, gap
    else:
        assert abs(gap["R"]) < 1e-3 and abs(gap["L"]) < 1e-3, gap
    if scheme == "ve":
        # and the offset is not resolution: rho*R -0.66% at n = 800, -0.64% at 1600 (measured)
        r = [star_state(_STATES[("ve", n, ())])["rhoR"] / TORO_1["rhoR"] - 1 for n in (800, 1600)]
        assert r[0] < -5e-3 and r[1] < -5e-3 and abs(r[1]) > 0.8 * abs(r[0]), r


def _load_study(name):
    from meshless import study

    return study.load_study(name)


def test_shocks_study_tables(tmp_path, monkeypatch):
    from meshless import study
    mod = _load_study("shocks")
    # reduced quick mode: every scheme on both problems at two small sizes
    monkeypatch.setattr(mod, "SIZES_QUICK", {("sod", 1): (100, 200), ("strong_shock", 1): (60, 120)})
    monkeypatch.setattr(mod, "PROFILE_N", {("sod", 1): 200, ("strong_shock", 1): 120})
    monkeypatch.setattr(mod, "CONFIGS_QUICK", {("sod", 1): (mod.DEFAULT, ("cubic", 5.0)),
                                               ("strong_shock", 1): (mod.DEFAULT,)})
    monkeypatch.setattr(mod, "STRONG_N", 60)
    monkeypatch.setattr(mod, "STRONG_NEIGHBOURS_QUICK", (5, 8))
    monkeypatch.setattr(mod, "ALPHAS", (1.0, 0.5))
    monkeypatch.setattr(mod, "SOUND_QUICK", {1: (16, 32)})
    monkeypatch.setattr(mod, "NOH_QUICK", {1: (40,)})
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    assert run.ok, run.failed
    with open(tmp_path / "shocks" / "failed.csv") as f:
        failed = list(csv.DictReader(f))
    # a breakdown is a measured result: efg fails Toro test 3 (docs/methods/efg-hydro.md)
    assert {r["scheme"] for r in failed} <= {"efg"}, failed
    # the failure row: efg at SPH's 1D support (8 neighbours, kappa = 4) is refused
    assert any(r["test"] == "sph_support" and "kappa" in r["error"] for r in failed), failed
    for r in failed:            # one encoding of a failed case (meshless.study.failure_record)
        assert r["status"] in ("failed", "unsupported"), r
        assert (r["t_fail"] == "") == (r["status"] == "unsupported"), r
    nfail = {t: sum(r["test"] == t and r["problem"] == "strong_shock" for r in failed)
             for t in ("tube", "strong")}
    with open(tmp_path / "shocks" / "l1.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["scheme", "problem", "n", "quantity", "l1"]
    assert {r["scheme"] for r in rows} == set(mod.SCHEMES)
    assert {r["problem"] for r in rows} == {"sod", "strong_shock"}
    ns = len(mod.SCHEMES)
    # schemes x problems x sizes x quantities (default configuration), less the failed runs
    assert len(rows) == (ns * 2 * 2 - nfail["tube"]) * 3
    assert all(np.isfinite(float(r["l1"])) and float(r["l1"]) > 0 for r in rows)
    with open(tmp_path / "shocks" / "orders.csv") as f:
        orows = list(csv.DictReader(f))
    assert list(orows[0])[:4] == ["scheme", "problem", "quantity", "order"]
    # schemes x (sod default, sod cubic/5 (schemes that solve H only), toro 3 default) x quantities
    n_h = sum(hydro.SCHEMES[s].adaptive_h for s in mod.SCHEMES)
    assert len(orows) == (2 * ns + n_h - (nfail["tube"] == 2)) * 3
    with open(tmp_path / "shocks" / "strong.csv") as f:
        srows = list(csv.DictReader(f))
    assert list(srows[0]) == ["scheme", "neighbours", "l1_rho", "rho_max", "rho_mass_max", "spike"]
    assert {r["scheme"] for r in srows} | {r["scheme"] for r in failed} == set(mod.SCHEMES)
    with open(tmp_path / "shocks" / "alpha.csv") as f:
        arows = list(csv.DictReader(f))
    assert [float(r["alpha"]) for r in arows] == [1.0, 0.5]
    assert list(arows[0]) == ["alpha", "L1 @5", "L1 @8", "max rho @5", "max rho @8"]
    with open(tmp_path / "shocks" / "noh.csv") as f:
        nrows = list(csv.DictReader(f))
    assert {r["scheme"] for r in nrows} == set(mod.SCHEMES)
    assert all(abs(float(r["post_shock_rho"]) - 4.0) < 0.6 for r in nrows), nrows
    with open(tmp_path / "shocks" / "soundwave_orders.csv") as f:
        wrows = list(csv.DictReader(f))
    assert [r["scheme"] for r in wrows] == list(mod.SCHEMES)
    assert all(np.isfinite(float(r["order 1D"])) for r in wrows)
    for png in ("l1_sod.png", "profile_sod.png", "profile_sod_cubic5.png",
                "profile_strong_shock.png"):
        assert (tmp_path / "shocks" / png).stat().st_size > 1000


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_sod_2d_tube_with_periodic_cross_section(scheme):
    """Sod in a 2D tube (periodic cross-section): L1(rho) at n = 100 layers below 1.25e-2
    (measured 9.0e-3 ssph, 1.03e-2 disph) and falling from 50 to 100 layers by more than 1.5x
    (measured 1.75x for ssph, order 0.8)."""
    err = {}
    for n in (50, 100):
        pb = problems.get("sod", dim=2, n=n)
        res = hydro.run(pb, scheme=scheme, progress=False)
        err[n] = pb.errors(res.state)["rho"]
    assert err[100] < 1.25e-2
    assert err[50] / err[100] > 1.5


#: Toro test 3 (n = 400) L1(rho) at the engine's defaults, measured (shocks/strong.csv)
STRONG_SCHEMES = ("ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph")
#: ydisph's runs take 10-17 s each: its default and 4 neighbours stay in CI, the rest are `full`
STRONG_FULL = {("ydisph", 5), ("ydisph", 8), ("ydisph", 10)}


def strong(scheme, n, neighbours, kernel=None):
    """Toro test 3: L1(rho), max m/V, max SPH mass density; ``neighbours`` None with
    ``kernel`` None is the library default (docs/defaults.md)."""
    import warnings
    prob = problems.get("strong_shock", n=n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = hydro.run(prob, scheme=scheme, neighbours=neighbours, kernel=kernel, progress=False)
    st = res.state
    from meshless import kernels, neighbors
    pl = neighbors.pairs(st.x, st.H, box=prob.box, mode="gather")
    rows = pl.rows()
    rho_mass = np.bincount(rows, weights=st.m[pl.indices] * kernels.get(res.info["kernel"], 1).w(
        pl.r, st.H[rows]), minlength=st.n)
    return prob.errors(st)["rho"], st.rho.max(), rho_mass.max()


def _spike_check(scheme, n, neighbours, kernel=None):
    l1, rho_max, rho_mass_max = strong(scheme, n, neighbours, kernel)
    print(f"toro3 n={n} {scheme} @{neighbours}: L1 {l1:.4g}, max m/V {rho_max:.4g}, "
          f"max mass density {rho_mass_max:.4g}")
    # the exact maximum is 6 (the shocked shell); no particle is compressed beyond 1.5x of it
    assert rho_mass_max < 1.5 * 6.0
    if scheme == "ydisph":
        # ydisph's own m/V (y = p^alpha, between SPH's and DISPH's volume element) spikes less
        # than DISPH's but does too: at the issue-20 switch (floor 0.3) and the cubic at 10
        # neighbours it reaches 9.10 (1.52x) while its mass density stays 6.28 (1.05x; measured,
        # n = 400); at 4, 5, 8 and the default m/V <= 6.35. Bounded at 1.6x for its volume element
        assert rho_max < 1.6 * 6.0
    elif scheme != "disph":
        # DISPH's own m/V = p/((gamma-1) u) spikes on uncompressed pre-shock particles (its
        # volume element, not a dynamical error: docs/hydro.md sec. 6); every other scheme's
        # density stays below 1.5x the exact maximum
        assert rho_max < 1.5 * 6.0
    return l1


@pytest.mark.parametrize("scheme", STRONG_SCHEMES)
def test_strong_shock_no_density_spike(scheme):
    """Toro test 3 at the library's 1D default (docs/defaults.md), n = 200, and at the classic
    cubic spline with 8 neighbours: before the viscosity used the mass density, disph and ydisph
    reached ~500 there with L1(rho) 5.7."""
    assert _spike_check(scheme, 200, None) < 0.8
    assert _spike_check(scheme, 200, 8, "cubic") < 0.8


@pytest.mark.slow
@pytest.mark.parametrize("scheme,neighbours", [
    pytest.param(s, k, marks=pytest.mark.full) if (s, k) in STRONG_FULL else (s, k)
    for s in STRONG_SCHEMES for k in (None, 4, 5, 8, 10)])
def test_strong_shock_no_density_spike_n400(scheme, neighbours):
    """None: the library default (quintic, 6 neighbours; ve: cubic, 8); the others the cubic."""
    l1 = _spike_check(scheme, 400, neighbours, None if neighbours is None else "cubic")
    if neighbours is None:
        # the README headline's strong-shock column is this run (the library's 1D default)
        readme.check(l1, readme.headline_key(), scheme, readme.headline_column("strong-shock L1"))
