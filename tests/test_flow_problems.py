"""The 2D flow problems of issue 8: initial states as promised, metrics, one short run each.

* every problem builds in 2D with finite fields of the right shapes;
* KH: the stretched lattice puts equal mass in every row (rows at equal steps of the cumulative
  mass, to round-off), M(0) = 0.01 exactly (the seed alone), M doubles with v_y;
* Gresho: dp/dr = rho v_phi^2 / r at the particles, p continuous, L1(v_phi) zero on the exact
  state and 0.1 <|v_phi|> for v scaled by 1.1;
* shear: Keplerian balance at the particles, dispersion = 0.01 for v scaled by 1.01;
* hydrostatic: dp/dy = -rho g in both layers and p continuous to round-off, exact column mass;
  the wall test (Must-show): the single-fluid isothermal column held at rest,
  v_rms / c_s < 1e-3 at t = 1;
* free surface: p = 0 at the surface, hydrostatic balance, stiffened gas and Tait agree;
* acoustic contact: R, T from the impedances, the pulse realised by displacements to O(amp^2),
  amplitudes measured back from the exact state to round-off, a short run through the contact.
"""
import numpy as np
import pytest

from meshless import hydro, problems
from meshless.hydro.eos import StiffenedGas, Tait
from meshless.problems import gresho, hydrostatic, kh, shear
from meshless.reference import acoustic

NEW = ["kh", "gresho", "shear", "hydrostatic", "free_surface", "acoustic_contact"]
SMALL = {"kh": 16, "gresho": 16, "shear": 16, "hydrostatic": 16, "free_surface": 16,
         "acoustic_contact": 32}


@pytest.mark.parametrize("name", NEW)
def test_builds_in_2d(name):
    p = problems.get(name, dim=2, n=SMALL[name])
    N = p.n_particles
    assert p.dim == 2 and p.x.shape == (N, 2) and p.v.shape == (N, 2)
    assert np.all(np.isfinite(p.u)) and np.all(p.m > 0) and p.t_end > 0
    p.box.check(p.x)
    assert p.description and p.params["n_particles"] == N
    out = p.measure(p.initial_state() | ({"p": p.eos.pressure(p.rho, p.u)}
                                         if hasattr(p, "eos") else {}), 0.0)
    assert all(np.isfinite(v) for v in out.values())


# ------------------------------------------------------------------------------ KH

def test_kh_stretched_lattice_and_mode_amplitude():
    n = 32
    p = problems.get("kh", n=n)
    y = p.x[:, 1].reshape(n, n)[:, 0]                   # one particle of every row
    total = kh.mcnally_mass(1.0)
    assert total == pytest.approx(1.5, abs=1e-14)       # the exponential tails cancel
    np.testing.assert_allclose(kh.mcnally_mass(np.sort(y)), (np.arange(n) + 0.5) * 1.5 / n,
                               rtol=0, atol=1e-14)
    assert p.m[0] * n * n == pytest.approx(1.5, rel=1e-14)
    rho, vx = kh.mcnally_profile(p.x[:, 1])
    np.testing.assert_array_equal(p.rho, rho)
    np.testing.assert_array_equal(p.v[:, 0], vx)
    assert p.rho.min() == pytest.approx(1.0, abs=1e-4) and p.rho.max() == pytest.approx(2.0, abs=1e-4)
    # row spacing 1.5/(n rho): 1.5/n at rho = 1, 0.75/n at rho = 2
    assert p.params["row_spacing_max"] * n == pytest.approx(1.5, rel=2e-3)
    assert p.params["row_spacing_min"] * n == pytest.approx(0.75, rel=2e-3)
    np.testing.assert_allclose((p.gamma - 1) * p.rho * p.u, 2.5, rtol=1e-14)
    for lat in ("square", "hex"):
        q = problems.get("kh", n=n, lattice=lat)
        assert q.measure(q.initial_state())["M"] == pytest.approx(0.01, rel=1e-12)
    s = p.initial_state()
    s["v"][:, 1] *= 2.0
    assert p.measure(s)["M"] == pytest.approx(0.02, rel=1e-12)
    s["v"][:, 1] = 0.0
    assert p.measure(s)["M"] == 0.0
    q3 = problems.get("kh", dim=3, n=16)
    assert q3.measure(q3.initial_state())["M"] == pytest.approx(0.01, rel=1e-12)


def test_kh_sharp_equal_masses():
    for c, got in ((2.0, 2.015625), (10.0, 9.9609375)):     # integer counts: 45 x 23, 102 x 50
        p = problems.get("kh", n=32, variant="sharp", contrast=c)
        assert np.ptp(p.m) == 0.0
        assert p.params["contrast"] == pytest.approx(got, rel=1e-12)
        assert p.params["contrast"] == pytest.approx(c, rel=1e-2)
        inner = np.abs(p.x[:, 1] - 0.5) < 0.25
        assert p.rho[inner].min() == p.params["contrast"] and p.rho[~inner].max() == 1.0
        # mass in the middle layer / outer layers = contrast (equal masses, exact counts)
        assert inner.sum() / (~inner).sum() == pytest.approx(p.params["contrast"], rel=1e-12)
    with pytest.raises(ValueError, match="multiple of 4"):
        problems.get("kh", n=30, variant="sharp")


# ------------------------------------------------------------------------------ Gresho

def test_gresho_pressure_balance():
    p = problems.get("gresho", n=64)
    r, _ = gresho.polar(p.x, p.box)
    vphi = gresho.vphi_exact(r)
    eps = 1e-6
    ok = (np.abs(r - 0.2) > 2 * eps) & (np.abs(r - 0.4) > 2 * eps) & (r > 2 * eps)
    dpdr = (gresho.pressure_exact(r + eps) - gresho.pressure_exact(r - eps)) / (2 * eps)
    np.testing.assert_allclose(dpdr[ok], (vphi ** 2 / r)[ok], rtol=0, atol=2e-8)
    for rk in (0.2, 0.4):                                   # p continuous at the kinks
        assert gresho.pressure_exact(rk - 1e-13) == pytest.approx(gresho.pressure_exact(rk), abs=1e-11)
    np.testing.assert_allclose((p.gamma - 1) * p.rho * p.u, gresho.pressure_exact(r), rtol=1e-14)
    m = p.measure(p.initial_state(), 0.0)
    assert m["l1_vphi"] < 1e-15 and m["l1_vphi_particles"] < 1e-15 and m["l1_p"] < 1e-15
    s = p.initial_state()
    s["v"] *= 1.1
    full = gresho.vphi_l1(s["x"], s["v"], p.box)
    assert full["l1_vphi"] == pytest.approx(0.1 * np.nanmean(np.abs(full["vphi_exact_binned"])),
                                            rel=1e-12)
    assert full["l1_vphi"] > 0.03


# ------------------------------------------------------------------------------ shear

def test_shear_keplerian_balance():
    p = problems.get("shear", n=64)
    r = np.hypot(p.x[:, 0], p.x[:, 1])
    assert r.min() >= 0.5 and r.max() <= 2.0 and p.n_particles == 3020
    a = p.accel(p.x, 0.0)
    v2 = np.sum(p.v ** 2, axis=1)
    er = p.x / r[:, None]
    np.testing.assert_allclose(-np.sum(a * er, axis=1), v2 / r, rtol=1e-13)   # centripetal
    np.testing.assert_allclose(np.sum(p.v * er, axis=1), 0.0, atol=1e-15)
    m0 = p.measure(p.initial_state(), 0.0)
    assert m0["dispersion"] == 0.0 and m0["broken"] == 0.0 and m0["fraction_out"] == 0.0
    assert m0["e0_mean"] < 5e-4                  # the lattice interior is E0-free
    s = p.initial_state()
    s["v"] *= 1.01
    m1 = p.measure(s, 0.0)
    assert m1["dispersion"] == pytest.approx(0.01, rel=1e-10)
    assert m1["l1_v_ring"] == pytest.approx(0.01, rel=1e-10)
    s["x"] = s["x"] + np.random.default_rng(1).uniform(-0.3, 0.3, s["x"].shape) * p.params["dx"]
    assert p.measure(s, 0.0)["e0_mean"] > 20 * m0["e0_mean"]
    assert shear.break_up_time([0, 1, 2, 3], [0, 0.005, 0.015, 0.1]) == pytest.approx(1.5)
    assert shear.break_up_time([0, 1], [0, 0.001]) == np.inf


# ------------------------------------------------------------------------------ hydrostatic

@pytest.mark.parametrize("ratio", [1.0, 10.0, 1000.0])
def test_hydrostatic_initial_equilibrium(ratio):
    p = problems.get("hydrostatic", dim=2, n=32, ratio=ratio)
    par = p.params
    lay = hydrostatic.Layers(par["g"], par["gamma"], par["p0"], par["rho_lower"], ratio,
                             par["interface"])
    y = p.x[:, 1]
    k = (y > par["interface"]).astype(int)
    pk = np.where(k == 0, lay.p(y, 0), lay.p(y, 1))
    np.testing.assert_allclose((p.gamma - 1) * p.rho * p.u, pk, rtol=1e-14)
    dp = np.where(k == 0, lay.dpdy(y, 0), lay.dpdy(y, 1))
    np.testing.assert_allclose(dp, -p.rho * par["g"], rtol=1e-14)       # dp/dy = -rho g
    assert lay.p(par["interface"], 0) == lay.p(par["interface"], 1) == par["p0"]
    assert lay.rho(par["interface"], 0) / lay.rho(par["interface"], 1) == pytest.approx(ratio, rel=1e-14)
    # exact column mass: width x int rho dy over both layers
    h0, h1 = par["scale_height_lower"], par["scale_height_upper"]
    mass = par["width"] * (par["rho_lower"] * h0 * (np.exp(par["depth_lower"] / h0) - 1)
                           + par["rho_upper"] * h1 * (1 - np.exp(-par["depth_upper"] / h1)))
    assert par["column_mass"] == pytest.approx(mass, rel=1e-12)
    assert par["n_fixed"] == 2 * par["wall_rows"] * 16 and p.fixed.sum() == par["n_fixed"]
    m = p.measure(p.initial_state(), 0.0)
    assert m["mach_rms"] == 0.0 and m["interface_displacement"] == 0.0 and m["l1_p_rel"] < 1e-15
    s = p.initial_state()
    s["v"][:, 1] = 1e-3 * par["c_lower"]
    s["p"] = s["p"] * 1.01
    m = p.measure(s, 0.0)
    assert m["mach_rms_lower"] == pytest.approx(1e-3, rel=1e-12)
    assert m["l1_p_rel"] == pytest.approx(0.01, rel=1e-10)


def test_wall_holds_isothermal_column_at_rest():
    """Must-show: the fixed ghost rows hold a single-fluid isothermal column at rest."""
    p = problems.get("hydrostatic", dim=2, n=32, ratio=1.0)
    res = hydro.run(p, scheme="ssph", t_end=1.0, progress=False)
    m = p.measure(res.state, 1.0)
    print(f"isothermal column, ssph, n=32, t=1: v_rms/c_s {m['mach_rms']:.3e}, "
          f"max |dy| {m['interface_displacement_dx']:.2e} dx, L1 p {m['l1_p_rel']:.2e}")
    assert m["mach_rms"] < 1e-3
    assert m["mach_rms"] < 1e-4                                   # measured 1.0e-5
    assert m["interface_displacement_dx"] < 1e-2                  # measured 1.3e-4


# ------------------------------------------------------------------------------ free surface

def test_free_surface_initial_state():
    for eos in ("stiffened", "tait"):
        p = problems.get("free_surface", dim=2, n=32, eos=eos)
        par = p.params
        law = p.eos
        assert isinstance(law, StiffenedGas if eos == "stiffened" else Tait)
        assert law.gamma == p.gamma == 7.0
        ref = p.reference(p.x, 0.0)
        np.testing.assert_allclose(law.pressure(p.rho, p.u), ref["p"], rtol=0,
                                   atol=1e-14 * par["p_inf"])
        top = p.reference(np.array([[0.1, par["depth"]]]), 0.0)
        assert abs(top["p"][0]) < 1e-14 * par["p_inf"] and top["rho"][0] == pytest.approx(1.0)
        assert float(law.sound_speed(1.0, law.internal_energy(1.0, 0.0))) == pytest.approx(10.0)
        y = np.linspace(0.05, 0.95, 19)
        xx = np.column_stack([np.zeros_like(y), y])
        e = 1e-5
        dp = (p.reference(xx + [0, e], 0)["p"] - p.reference(xx - [0, e], 0)["p"]) / (2 * e)
        np.testing.assert_allclose(dp, -p.reference(xx, 0)["rho"] * par["g"], rtol=1e-7)
    s = p.initial_state()
    s["p"] = p.reference(p.x, 0.0)["p"]
    assert p.measure(s, 0.0)["mach_max"] == 0.0
    s["x"][:, 1] += 1e-3
    assert p.measure(s, 0.0)["surface_displacement"] == pytest.approx(1e-3, rel=1e-9)


def test_free_surface_standing_wave_initial_state():
    # the velocity is the gradient of the potential a omega/k cos(kx) cosh(ky)/sinh(kD), with
    # omega^2 = g k tanh(k D): checked by finite differences of the potential at the particles;
    # the floor's ghost rows are at rest; the mode metric is 0 at t = 0 and 1 for the top row
    # displaced by the theory's f a cos(k x)
    p = problems.get("free_surface", dim=2, n=32, wave=0.3, wave_mode=2)
    par = p.params
    k, om, a, D = par["wave_k"], par["wave_omega"], 0.3 * par["dx"], par["depth"]
    assert k == pytest.approx(8 * np.pi) and om == pytest.approx(np.sqrt(k * np.tanh(k * D)))
    mv = p.mask()

    def phi(x):
        return a * om / k * np.cos(k * x[:, 0]) * np.cosh(k * x[:, 1]) / np.sinh(k * D)
    e = 1e-6
    for c in range(2):
        de = np.zeros(2)
        de[c] = e
        grad = (phi(p.x[mv] + de) - phi(p.x[mv] - de)) / (2 * e)
        # the potential's time factor cos(omega t) is 1 at t = 0 (eta = a cos(kx) sin(omega t))
        np.testing.assert_allclose(p.v[mv, c], grad, rtol=0, atol=1e-8 * a * om)
    assert np.all(p.v[~mv] == 0.0)
    s = p.initial_state()
    w = p.measure(s, 0.0)
    assert w["wave_amplitude"] == 0.0 and w["wave_noise_dx"] == 0.0 and w["wave_exact"] == 0.0
    top = np.isclose(p.x[:, 1], D - 0.5 * par["dx"]) & mv
    s["x"][top, 1] += par["wave_row_factor"] * a * np.cos(k * p.x[top, 0])
    w = p.measure(s, 0.25 * par["wave_period"])
    assert w["wave_amplitude"] == pytest.approx(1.0, rel=1e-12) and w["wave_noise_dx"] < 1e-12
    assert w["wave_exact"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="wave_mode=0"):
        problems.get("free_surface", dim=2, n=32, wave=0.3, wave_mode=0)
    with pytest.raises(ValueError, match="built in 2D"):
        problems.get("free_surface", dim=1, n=50, wave=0.3)


def test_free_surface_run_with_its_eos():
    p = problems.get("free_surface", dim=2, n=32)
    from meshless.hydro.integrate import Simulation
    sim = Simulation(p, scheme="ssph")
    assert sim.eos is p.eos
    # the stiffened gas gives p = 0 at the surface and the engine's pressure is the EOS's
    top = np.flatnonzero(p.x[:, 1] == p.x[:, 1].max())
    assert np.allclose(sim.state.p, p.eos.pressure(sim.state.rho, sim.state.u), rtol=0, atol=1e-12)
    # ssph's summed density halves at the surface and tears it (tests/test_spsph.py); DISPH
    # smooths the shifted pressure p + gamma p_inf, positive at the surface, and holds with a
    # constant alpha = 1: measured max Mach 0.0069, surface displacement 0.48 spacings at
    # t = 0.2 (the classic cubic / 32: 0.0075, 0.27). The library default (the switch: alpha
    # decays to 0.1 away from compression) lets the surface rows sink: 0.068, 2.67 spacings
    # (the trade of docs/defaults.md; the hydrostatic study measured the same with ``flow``)
    res = hydro.run(p, scheme="disph", t_end=0.2, progress=False, av={})
    m = p.measure(res.state, 0.2)
    print("free surface disph n=32 t=0.2 alpha = 1", m)
    assert m["mach_max"] == pytest.approx(0.0069, rel=0.15)
    assert m["surface_displacement_dx"] < 0.6
    res = hydro.run(p, scheme="disph", t_end=0.2, progress=False)
    m = p.measure(res.state, 0.2)
    print("free surface disph n=32 t=0.2 defaults", m)
    assert m["mach_max"] == pytest.approx(0.068, rel=0.15)
    assert m["surface_displacement_dx"] > 2.0
    assert len(top) > 0


# ------------------------------------------------------------------------------ acoustic contact

def test_acoustic_contact_coefficients_and_pulse():
    p4 = problems.get("acoustic_contact", dim=1, n=400, contrast=4)
    assert p4.params["R"] == pytest.approx(1.0 / 3.0, rel=1e-14)
    assert p4.params["T"] == pytest.approx(4.0 / 3.0, rel=1e-14)
    p10 = problems.get("acoustic_contact", dim=1, n=400, contrast=10)
    z = np.sqrt(10.0)
    assert p10.params["R"] == pytest.approx((z - 1) / (z + 1), rel=1e-14)
    assert p10.params["T"] == pytest.approx(2 * z / (z + 1), rel=1e-14)
    assert p10.params["c1"] == pytest.approx(1.0, rel=1e-14)
    # the displaced lattice carries rho' = p'/c1^2 to O(amp^2): Lagrangian density of the
    # light-medium particles, m / (half the distance between the neighbours)
    x = p4.x[:, 0]
    left = np.flatnonzero(x < -0.1)[1:-1]
    rho_lag = 2 * p4.m[left] / (x[left + 1] - x[left - 1])
    assert np.max(np.abs(rho_lag / p4.rho[left] - 1)) < 2e-6
    assert np.max(np.abs(p4.rho[left] - 1)) > 5e-4                       # the pulse is there
    for p in (p4, p10):
        ref = p.reference(p.x, 1.0)
        st = {"x": p.x, "p": ref["p"], "m": p.m, "rho": ref["rho"], "v": ref["v"]}
        m = p.measure(st, 1.0)
        assert m["R_err"] < 1e-12 and m["T_err"] < 1e-12 and m["l2_dp"] == 0.0
        st["p"] = p.params["p0"] + 1.02 * (ref["p"] - p.params["p0"])
        m = p.measure(st, 1.0)
        assert m["R_err"] == pytest.approx(0.02, rel=1e-9) and m["l2_dp"] > 0


def test_acoustic_contact_run_1d():
    """A short run through the contact, pulse-free background subtracted (no viscosity: the
    standard alpha = 1 acts as a bulk viscosity alpha c h and damps the pulse by half)."""
    out = {}
    for amp in (1e-3, 0.0):
        p = problems.get("acoustic_contact", dim=1, n=100, contrast=4, amp=amp, width=0.08)
        out[amp] = hydro.run(p, scheme="ssph", t_end=1.0, progress=False, av=False)
    p = problems.get("acoustic_contact", dim=1, n=100, contrast=4, width=0.08)
    m = p.metrics["pulse"](p, out[1e-3].state, 1.0, background=out[0.0].state)
    print(f"acoustic contact 1D n=100 ssph (av off): R {m['R']:.4f} (exact 1/3), "
          f"T {m['T']:.4f} (exact 4/3), L2 {m['l2_dp_away']:.3f}")
    # measured at the library's 1D kernel (quintic, 6 neighbours): T 1.322, R 0.310 (exact 4/3,
    # 1/3); the classic cubic at 8 neighbours gave 1.285 and 0.276
    assert 1.29 < m["T"] < 1.35
    assert 0.29 < m["R"] < 0.33


# ------------------------------------------------------------------------------ short runs

def test_short_runs():
    """KH, Gresho, shear, air on water go through ssph for a few steps with bounded numbers."""
    k = problems.get("kh", n=32)
    r = hydro.run(k, scheme="ssph", t_end=0.1, progress=False)
    M = k.measure(r.state, 0.1)["M"]
    g = problems.get("gresho", n=32)
    rg = hydro.run(g, scheme="ssph", t_end=0.1, progress=False)
    lg = g.measure(rg.state, 0.1)
    s = problems.get("shear", n=32)
    rs = hydro.run(s, scheme="ssph", t_end=1.0, progress=False)
    ms = s.measure(rs.state, 1.0)
    h = problems.get("hydrostatic", dim=2, n=32, ratio=10.0)
    rh = hydro.run(h, scheme="ssph", t_end=0.2, progress=False)
    mh = h.measure(rh.state, 0.2)
    print(f"KH M(0.1) {M:.5f}; Gresho L1(v_phi) {lg['l1_vphi']:.3e}; shear dispersion "
          f"{ms['dispersion']:.3e}; air on water mach {mh['mach_rms']:.3e}")
    # measured at the library defaults (docs/defaults.md; the classic alpha = 1 / cubic / 32 in
    # brackets): the switch and Balsara keep the shear flows (Gresho 7x, shear 16x lower) and
    # let ssph's air-on-water interface noise ring longer (1.45x higher)
    assert 0.0081 < M < 0.0095                  # 0.00880 (0.00784; the grid's early dip 0.0083)
    assert 0.0036 < lg["l1_vphi"] < 0.0044      # 0.00400 (0.0272)
    assert 0.0010 < ms["dispersion"] < 0.0013   # 0.00112 (0.0184)
    assert 0.034 < mh["mach_rms"] < 0.042       # 0.0381 (0.0263)


def test_bad_input():
    with pytest.raises(ValueError, match="variant"):
        problems.get("kh", variant="smooth")
    with pytest.raises(ValueError, match="ratio"):
        problems.get("hydrostatic", dim=2, ratio=0.5)
    with pytest.raises(ValueError, match="eos"):
        problems.get("free_surface", dim=2, eos="ideal")
    with pytest.raises(ValueError, match="integer"):
        problems.get("acoustic_contact", dim=1, n=101, contrast=2.5)
    with pytest.raises(ValueError, match="p_inf"):
        StiffenedGas(4.4, -1.0)
