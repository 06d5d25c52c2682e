"""efg's geometric-volume coupling (meshless/hydro/efg/volume_coupling.py; docs/methods/efg-hydro.md
sec. 11.5): the cell-volume derivative it acts through, and the conservation laws it keeps."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meshless import hydro, problems
from meshless.hydro.efg import cells as efg_cells, volume_coupling as vc
from meshless.hydro.efg.scheme import EFG
from meshless.hydro.integrate import Simulation
from tests.test_efg_hydro import jittered, run_efg, uniform_problem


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
        sim.state.extra["efg_vratio"] = sim.state.extra["efg_vratio"] * (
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
    # the t = 0 cells are the reference: a jittered set at uniform pressure stays at rest
    x, box = jittered(2, 16)
    sim = Simulation(uniform_problem(x, box, p0=2.5), scheme=EFG(volume_coupling=1.0))
    amax = np.abs(sim.state.a).max() * sim.state.rho.mean() * (1.0 / 16) / 2.5
    assert amax < 1e-12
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
    for kw in ({}, {"rebuild_every": 5}):
        res, _ = run_efg(problems.get("sod", n=200), volume_coupling=1.0, t_end=0.1, **kw)
        E = res.log["energy"]
        err = np.abs(E - E[0]).max() / E[0]
        print(f"Sod n=200 {kw}: {res.steps} steps, max |E - E0| / E0 = {err:.1e}")
        assert res.steps > 50 and err < 1e-13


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
