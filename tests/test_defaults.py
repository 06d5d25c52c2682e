"""Must show (issue 20, Deliver 2): defaults a practitioner would pick, ``hydro.defaults``.

* the table (docs/defaults.md) per scheme and dimension, what ``Simulation`` takes when nothing
  is passed, the rules for a kernel named without a neighbour number, bad input;
* in 2D the defaults of the SPH family are the studies' former ``flow`` settings, bitwise (so
  the KH 128^2 result of tests/test_kh_study.py, disph 1.141 x the grid, is the default's);
* with the defaults and nothing passed: planar Noh (n = 100, t = 0.6) ssph L1(rho) in Spheral's
  norm and window <= 1.2 x Spheral's SPH 0.0538; Toro test 3 (n = 400) L1(rho) no worse than
  1.1 x the classic default's 0.0636 (Sod: tests/test_shocks.py); Gresho 64^2 ssph L1(v_phi)
  <= 0.05 (binned; full tier, 90 s).
"""
import numpy as np
import pytest

from meshless import hydro, problems
from meshless.hydro import Simulation, defaults
from meshless.hydro.defaults import ENGINE_NEIGHBOURS, SPH_FAMILY

SPH = ("ssph", "ssph-ac", "disph", "ydisph", "spsph")
#: 1D: the quintic at H = 3 dx for these; the family's entry (disph, ydisph, spsph) is the cubic
#: at 8 with the switch's floor at 0.3 (the quintic doubles or triples their contact blip), ve the
#: classic configuration
QUINTIC_1D = ("ssph", "ssph-ac")
#: Spheral's regression L1 of the mass density for its SPH on the planar Noh problem at
#: n = 100 (tests/functional/Hydro/Noh/Noh-planar-1d.py, LnormRef["SPH"], commit e4f45089a)
SPHERAL_SPH_NOH = 0.05376370586899846


def test_table():
    for s in QUINTIC_1D:
        assert defaults(s, 1) == {"kernel": "quintic", "neighbours": 6.0,
                                  "av": {"switch": "mm97"}, "source": "scheme"}
    for s in ("disph", "ydisph", "spsph"):
        assert defaults(s, 1) == {"kernel": "cubic", "neighbours": 8.0,
                                  "av": {"switch": "mm97", "alpha_min": 0.3},
                                  "source": "sph-family"}
    for s in SPH:
        for d in (2, 3):
            got = defaults(s, d)
            assert got["kernel"] == "quintic" and got["av"] == {"switch": "mm97", "balsara": True}
        assert defaults(s, 2)["neighbours"] == 40.0 and defaults(s, 3)["neighbours"] == 113.0
    assert defaults("ve", 1) == {"kernel": "cubic", "neighbours": 8.0, "av": {},
                                 "source": "scheme"}
    assert defaults("ve", 2) == defaults("ssph", 2)
    assert defaults("mfm", 2) == {"kernel": "cubic", "neighbours": 16.0, "av": {}, "source": "own"}
    assert defaults("efg", 1)["neighbours"] == 4.0 and defaults("efg", 1)["source"] == "own"
    # a copy: editing the returned dict does not change the table
    d = defaults("ssph", 2)
    d["av"]["alpha_max"] = 9.0
    assert SPH_FAMILY[2]["av"] == {"switch": "mm97", "balsara": True}


def test_bad_input_names_the_value():
    with pytest.raises(ValueError, match="unknown scheme 'nope'"):
        defaults("nope", 2)
    with pytest.raises(ValueError, match="dim=4"):
        defaults("ssph", 4)
    with pytest.raises(ValueError, match="scheme=3"):
        defaults(3, 1)


def test_a_registered_scheme_joins_by_its_flags():
    from meshless.hydro.sph.schemes import SSPH
    from meshless.hydro.scheme import SCHEMES

    class Mine(SSPH):
        name = "mine-test-defaults"

    try:
        hydro.register(Mine)
        assert defaults("mine-test-defaults", 2)["source"] == "sph-family"
        assert defaults(Mine, 1)["kernel"] == "cubic"       # the family's entry, not ssph's
    finally:
        SCHEMES.pop("mine-test-defaults", None)


def test_simulation_takes_the_table_when_nothing_is_passed():
    for dim, prob in ((1, problems.get("sod", n=100)), (2, problems.get("kh", n=16))):
        sim = Simulation(prob, "ssph")
        d = defaults("ssph", dim)
        assert sim.kernel_name == d["kernel"] and sim.n_ngb == d["neighbours"]
        assert sim.av == hydro.Viscosity(**d["av"])
        # a kernel named without neighbours: that kernel's classic number (8 / 32 / 64)
        sim = Simulation(prob, "ssph", kernel="cubic")
        assert sim.kernel_name == "cubic" and sim.n_ngb == ENGINE_NEIGHBOURS[dim]
        # explicit settings win, av={} is the constant alpha = 1, beta = 2
        sim = Simulation(prob, "ssph", kernel="wendland_c4", neighbours=7 * dim, av={})
        assert (sim.kernel_name, sim.n_ngb, sim.av) == ("wendland_c4", 7.0 * dim,
                                                        hydro.Viscosity())
    sim = Simulation(problems.get("kh", n=16), "mfm")
    assert sim.kernel_name == "cubic" and sim.n_ngb == 16.0


def test_2d_defaults_are_the_former_flow_settings_bitwise():
    flow = {"kernel": "quintic", "neighbours": 40, "av": {"switch": "mm97", "balsara": True}}
    prob = problems.get("kh", n=16)
    for s in ("ssph", "disph"):
        a = hydro.run(prob, scheme=s, t_end=0.05, progress=False)
        b = hydro.run(prob, scheme=s, t_end=0.05, progress=False, **flow)
        assert a.steps == b.steps > 3
        assert np.array_equal(a.state.x, b.state.x) and np.array_equal(a.state.v, b.state.v)
        assert np.array_equal(a.state.u, b.state.u)


def test_noh_planar_against_spheral():
    """ssph at the defaults: Spheral's grid-weighted L1(rho) in 0.05 <= x <= 0.35 (measured
    0.0544; the classic cubic / 8 / alpha = 1: 0.1013, the 1.9x of the issue)."""
    prob = problems.get("noh", dim=1, n=100)
    res = hydro.run(prob, scheme="ssph", progress=False)
    m = prob.measure(res.state)
    print(f"Noh planar ssph defaults: Spheral-norm L1(rho) {m['l1_rho_grid']:.4f}, particle mean "
          f"{m['l1_rho']:.4f}, v {m['l1_v_grid']:.4f}, p {m['l1_p_grid']:.4f}")
    assert m["l1_rho_grid"] <= 1.2 * SPHERAL_SPH_NOH
    assert m["l1_rho_grid"] == pytest.approx(0.0544, rel=0.05)
    classic = hydro.run(prob, scheme="ssph", kernel="cubic", av={}, progress=False)
    mc = prob.measure(classic.state)
    assert mc["l1_rho_grid"] == pytest.approx(0.1013, rel=0.05)


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_toro3_no_worse_than_the_classic_default(scheme):
    """Toro test 3, n = 400, t = 0.012: L1(rho) measured 0.0414 (ssph) and 0.257 (disph) at the
    defaults against the classic cubic / 8 / alpha = 1's 0.0636 and 0.451 (README headline)."""
    prob = problems.get("strong_shock", n=400)
    classic = {"ssph": 0.0636, "disph": 0.451}[scheme]
    res = hydro.run(prob, scheme=scheme, progress=False)
    l1 = prob.errors(res.state)["rho"]
    print(f"Toro 3 n=400 {scheme} defaults: L1(rho) {l1:.4f} (classic {classic})")
    assert l1 <= 1.1 * classic
    assert l1 == pytest.approx({"ssph": 0.0414, "disph": 0.257}[scheme], rel=0.1)


@pytest.mark.full
def test_gresho_64_ssph_defaults():
    """Gresho 64^2, t = 1, ssph with nothing passed: binned L1(v_phi) 0.0479 <= 0.05 (PySPH's
    tsph 0.046, the issue's figure); per particle 0.0604 (docs/defaults.md)."""
    prob = problems.get("gresho", n=64)
    res = hydro.run(prob, scheme="ssph", progress=False)
    m = prob.measure(res.state)
    print(f"Gresho 64^2 ssph defaults: L1(v_phi) binned {m['l1_vphi']:.4f}, per particle "
          f"{m['l1_vphi_particles']:.4f}")
    assert m["l1_vphi"] <= 0.05
    assert m["l1_vphi"] == pytest.approx(0.0479, rel=0.05)
