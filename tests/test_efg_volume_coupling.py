"""efg's geometric-volume coupling (meshless/hydro/efg/volume_coupling.py; docs/methods/efg-hydro.md
sec. 11.5): the cell-volume derivative it acts through, and the conservation laws it keeps."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meshless import hydro, problems
from meshless.hydro.efg import cells as efg_cells, volume_coupling as vc
from meshless.hydro.efg.scheme import EFG
from meshless.hydro.integrate import Simulation
from tests.test_efg_hydro import jittered, kh128_to_t2, run_efg, uniform_problem


def _fd_check(dim, n, seed, amp=0.25):
    x, box = jittered(dim, n, amp=amp, seed=seed)
    f = efg_cells.cells(x, box)
    eKL, eLK = vc.face_gradients(f, x, box)
    rng = np.random.default_rng(seed)
    dx = rng.standard_normal(x.shape) * 1e-6 / n
    lin = vc.volume_change(f.owner, f.neigh, eKL, eLK, dx, x.shape[0])
    fd = 0.5 * (efg_cells.cells(box.wrap(x + dx), box).volume
                - efg_cells.cells(box.wrap(x - dx), box).volume)
    return lin, fd, f.volume


@pytest.mark.parametrize("dim,n", [(1, 40), (2, 10), (3, 5)])
def test_face_gradients_are_the_cell_volume_derivative(dim, n):
    """(G2) against central differences of the midpoint / Voronoi volumes of a jittered set
    (a displacement of 1e-6 spacings: the differences are exact to O(dx^3) plus round-off of
    the cells, ~1e-16 / 1e-6 relative)."""
    lin, fd, vol = _fd_check(dim, n, seed=4)
    err = np.abs(lin - fd).max() / np.abs(fd).max()
    print(f"{dim}D: |dG - FD| / |FD| = {err:.1e} (|FD| up to {np.abs(fd).max() / vol.mean():.1e} V)")
    assert err < 1e-6


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10 ** 6), amp=st.floats(0.05, 0.45))
def test_volume_changes_sum_to_zero_and_match_the_cells(seed, amp):
    """The cells tile the periodic box, so their linearised volume changes sum to zero for any
    displacement (the faces of each cell close), and agree with the cells' own change. (A
    perfect lattice is excluded: four cocircular generators make a degenerate vertex, where the
    Voronoi volume is not differentiable.)"""
    lin, fd, vol = _fd_check(2, 8, seed, amp)
    assert abs(lin.sum()) < 1e-13 * np.abs(lin).sum() + 1e-30
    assert np.abs(lin - fd).max() < 1e-6 * np.abs(fd).max()


def coupled_sim(dim, n, mass, k=1.0, seed=5):
    """A random compressing, shearing state on a jittered set with the geometric volumes 30%
    away from their reference (q up to 0.3 k rho c^2)."""
    x, box = jittered(dim, n, seed=seed)
    rng = np.random.default_rng(1)
    prob = uniform_problem(x, box, v=0.3 * rng.standard_normal(x.shape))
    prob.u = prob.u * (1.0 + 0.3 * rng.random(x.shape[0]))
    sim = Simulation(prob, scheme=EFG(mass=mass, tol=1e-12, volume_coupling=k))
    if k > 0:
        sim.state.extra["efg_v0"] = sim.state.extra["efg_v0"] * (
            1.0 + 0.3 * rng.uniform(-1.0, 1.0, x.shape[0]))
    return sim


@pytest.mark.parametrize("dim,n", [(1, 48), (2, 14), (3, 6)])
@pytest.mark.parametrize("mass", ["lu", "ilu"])
def test_coupling_keeps_momentum_and_the_energy_identity(dim, n, mass):
    sim = coupled_sim(dim, n, mass)
    rate, scale = sim.rates_at()
    st_ = sim.state
    F = st_.m[:, None] * st_.a
    mom = np.abs(F.sum(axis=0)).max() / np.abs(F).sum()
    a_on = st_.a.copy()
    off = coupled_sim(dim, n, mass, k=0.0)
    off.rates_at()
    moved = np.abs(off.state.a - a_on).max() / np.abs(a_on).max()
    print(f"{dim}D {mass}: momentum {mom:.1e}, energy rate {rate:.1e} of {scale:.1e}, the term "
          f"moves a by {moved:.2f} of max |a|")
    assert moved > 0.01                                  # the term is on
    assert mom < 1e-15
    assert abs(rate) < (1e-12 if mass == "ilu" else 1e-14) * scale


def test_coupling_exerts_no_force_at_rest_and_keeps_a_moving_contact_exact():
    # the t = 0 cells are the reference: a jittered set at uniform pressure stays at rest, and
    # q is exactly 0 there (written as (V G0 - V0 G) / (V0 G), not with r G, whose last digit
    # seeded a growing motion of the square at rest: shape error 9e-11 at t = 2), so the
    # acceleration is bitwise that without the coupling
    x, box = jittered(2, 16)
    sim = Simulation(uniform_problem(x, box, p0=2.5), scheme=EFG(volume_coupling=1.0))
    amax = np.abs(sim.state.a).max() * sim.state.rho.mean() * (1.0 / 16) / 2.5
    assert amax < 1e-12
    off = Simulation(uniform_problem(x, box, p0=2.5), scheme=EFG(volume_coupling=0.0))
    assert np.array_equal(sim.state.a, off.state.a) and np.array_equal(sim.state.du, off.state.du)
    # a translating contact leaves cells and volumes unchanged: q stays 0 (G1)
    prob = problems.get("contact", dim=2, n=16, contrast=4.0, velocity=1.0)
    res, _ = run_efg(prob, t_end=0.1, volume_coupling=1.0)
    m = prob.measure(res.state, 0.1)
    print(f"at rest: max |a| {amax:.1e} p/(rho dx); contact blip {m['blip']:.1e}, "
          f"L1(rho) {m['l1_rho']:.1e}")
    assert m["blip"] < 1e-12 and m["l1_rho"] < 1e-12


def test_coupling_conserves_energy_over_a_sod_run_in_both_frames():
    # the fully discrete RK2-average identity (sec. 3) holds with the term on: every evaluation
    # (1D default) and in frozen windows (the linearised G of volume_coupling.py)
    # (issue 19's must-show: mass="lu" over 600 Sod steps to 1e-13, with the new term on)
    runs = ((400, {"t_end": 0.3, "max_steps": 600}), (200, {"rebuild_every": 5, "t_end": 0.1}))
    for n, kw in runs:
        res, _ = run_efg(problems.get("sod", n=n), volume_coupling=1.0, mass="lu", **kw)
        E = res.log["energy"]
        err = np.abs(E - E[0]).max() / E[0]
        print(f"Sod n={n} {kw}: {res.steps} steps, max |E - E0| / E0 = {err:.1e}")
        assert res.steps >= (600 if n == 400 else 50) and err < 1e-13


def test_coupling_errors_name_the_value_and_the_fix(tmp_path):
    prob = problems.get("sod", n=50)
    for bad in (-1.0, float("nan"), True, "1"):
        with pytest.raises(ValueError, match=r"volume_coupling=.* must be a number >= 0"):
            hydro.run(prob, scheme="efg", volume_coupling=bad, progress=False, max_steps=1)
    with pytest.raises(ValueError, match="needs frame='updated'"):
        hydro.run(prob, scheme="efg", volume_coupling=1.0, frame="total", progress=False,
                  max_steps=1)
    ck = tmp_path / "run.npz"
    hydro.run(prob, scheme="efg", progress=False, max_steps=3, checkpoint=str(ck))
    with pytest.raises(ValueError, match="restart with volume_coupling=0"):
        hydro.run(prob, scheme="efg", volume_coupling=1.0, progress=False, t_end=0.01,
                  restart=str(ck))


# ---------------------------------------------------------------------------- flows (sec. 11.5)
def gresho(n, **kw):
    from meshless.problems import gresho as gresho_problem
    from meshless.study import load_study
    prob = problems.get("gresho", n=n)
    res = hydro.run(prob, scheme="efg", t_end=1.0, progress=False, **kw)
    noise = load_study("noise")                 # E0 as the noise study measures it
    rr, _ = gresho_problem.polar(res.state.x, prob.box)
    e0 = noise.e0_stats(res.state.x, prob.box, rr < noise.E0_R)[0]
    return prob.measure(res.state, 1.0)["l1_vphi"], float(e0)


def test_the_2d_default_is_the_coupling_with_the_quarter_term():
    """Since stop 34 efg's 2D default is volume_coupling=0.1 with shear_alpha=0.25 (sec. 11.5);
    1D, 3D, the total frame and a liquid keep k = 0, and without the coupling the full linear
    term is the default (the quarter alone breaks Gresho 64^2 down in the total frame at
    t = 0.98, measured stop 34, and KH 128^2 at t = 1.33)."""
    from meshless.hydro.efg.scheme import SHEAR_ALPHA, VOLUME_COUPLING
    assert VOLUME_COUPLING == {1: 0.0, 2: 0.1, 3: 0.0} and SHEAR_ALPHA == {1: 1.0, 2: 0.25, 3: 1.0}
    for dim, n, kw, (k, a) in [(1, 32, {}, (0.0, 1.0)), (2, 8, {}, (0.1, 0.25)),
                               (3, 6, {}, (0.0, 1.0)), (2, 8, {"frame": "total"}, (0.0, 1.0)),
                               (2, 8, {"volume_coupling": 0.0}, (0.0, 1.0)),
                               (2, 8, {"volume_coupling": 0.0, "shear_alpha": 0.25}, (0.0, 0.25))]:
        x, box = jittered(dim, n, seed=1)
        sim = Simulation(uniform_problem(x, box), scheme=EFG(**kw))
        assert (sim.scheme.volume_k, sim.scheme.shear_alpha) == (k, a), (dim, kw)
    # a liquid (the stiffened-gas column under its free surface) keeps k = 0: its c is the
    # stiffness's (the standing wave's rms deviation 0.053 -> 0.444 with k = 0.1)
    sim = Simulation(problems.get("free_surface", n=8), scheme=EFG())
    assert sim.scheme.volume_k == 0.0 and sim.scheme.shear_alpha == 1.0
    assert Simulation(problems.get("free_surface", n=8),
                      scheme=EFG(volume_coupling=0.1)).scheme.volume_k == 0.1


def test_gresho_16_with_the_coupling():
    # measured 2026-12-21: 0.196 (k = 0.1 with the full linear term), 0.142 (k = 0.1 and
    # shear_alpha=0.25, the 2D default since stop 34); without the coupling and with the full
    # term (the earlier default) 0.188 (test_efg_hydro.py::test_gresho_16)
    l1, _ = gresho(16, volume_coupling=0.1, shear_alpha=1.0)
    l1s, _ = gresho(16)
    print(f"Gresho 16^2 L1(v_phi): k = 0.1 {l1:.4f}, with shear_alpha=0.25 (default) {l1s:.4f}")
    assert l1 == pytest.approx(0.196, rel=0.1) and l1s == pytest.approx(0.142, rel=0.1)


@pytest.mark.full
def test_gresho_floors_with_the_coupling_and_the_shear_switch():
    """Issue 19's Gresho floors (L1 at 32^2 <= 0.087, order >= 1.0 over 16..32) with
    volume_coupling=0.1 and shear_alpha=0.25 (measured 0.142 / 0.0985 / 0.0653, order 1.12;
    E0 0.116), the setting under which KH 128^2 is measured too (sec. 11.5)."""
    from meshless.metrics import convergence_order
    ns = np.array([16, 24, 32])
    res = [gresho(int(n)) for n in ns]          # the 2D default since stop 34
    l1 = np.array([r[0] for r in res])
    order = convergence_order(1.0 / ns, l1)
    print(f"Gresho L1 {l1.round(4).tolist()}, order {order:.2f}, E0(32) {res[-1][1]:.3f}")
    assert l1[-1] <= 0.087 and order >= 1.0
    assert l1[-1] == pytest.approx(0.0653, rel=0.1)


@pytest.mark.full
def test_the_coupling_lowers_the_vortex_noise():
    """E0 within r < 0.4 of the Gresho vortex at 32^2, t = 1 (the noise study's measure): 0.227
    without the coupling, 0.115 at k = 0.1, 0.031 at k = 1 (the SPH family: 0.027-0.030; the full
    linear term in all three), while L1
    rises (0.107, 0.118, 0.283): the trade of sec. 11.5."""
    l1_0, e0_0 = gresho(32, volume_coupling=0.0, shear_alpha=1.0)
    l1_1, e0_1 = gresho(32, volume_coupling=0.1, shear_alpha=1.0)
    l1_k, e0_k = gresho(32, volume_coupling=1.0, shear_alpha=1.0)
    print(f"Gresho 32^2 E0 / L1: k = 0 {e0_0:.3f} / {l1_0:.3f}, 0.1 {e0_1:.3f} / {l1_1:.3f}, "
          f"1 {e0_k:.3f} / {l1_k:.3f}")
    assert e0_k < 0.04 and e0_k < 0.2 * e0_0 and e0_1 < 0.7 * e0_0
    assert l1_k > l1_1 > l1_0


@pytest.mark.full
@pytest.mark.parametrize("kw,expected", [
    ({"volume_coupling": 0.1, "shear_alpha": 1.0}, (0.952, 0.823)),
    ({}, (0.972, 0.869))])
def test_kh_128_runs_to_t2_with_the_coupling(kw, expected):
    """Issue 19's KH 128^2 to t = 2 at the default Courant factor (0.3), with
    volume_coupling=0.1 (sec. 11.5; the default k = 0 breaks down at t = 1.569, shear_alpha=0.25
    alone at 1.145). Measured 2026-12-21, one core, 21 / 32 min, 1873 / 1982 steps, M/grid
    (192^2 pyro) at t = 0.5 / 1 / 1.5 / 2: 0.952 / 0.823 / 0.672 / 0.594 (k = 0.1), 0.972 /
    0.869 / 0.740 / 0.696 (with shear_alpha=0.25, the setting that also meets the Gresho
    floors: the 2D default since stop 34, the ``{}`` case). Round-off audit (tests/roundoff_audit.py efg-kh128-vc0.1*, one-ulp starts): k = 0.1
    survives from seeds 0 and 1, M(1) moved by 9e-7, M(2) by 0.8% (docs/testing.md)."""
    res, ratio, dE = kh128_to_t2(**kw)
    assert res.t == pytest.approx(2.0) and dE < 1e-11
    assert abs(ratio[1.0] - 1.0) < 0.2
    assert ratio[0.5] == pytest.approx(expected[0], abs=0.03)
    assert ratio[1.0] == pytest.approx(expected[1], abs=0.03)
