"""Must show (issue 19, Deliver 4): efg's free surface, cells cut by vacuum generators.

* the cut cells on a jittered 2D slab with vacuum above and below: every cell closed (its area
  vectors, surface faces included, sum to zero), the lattice slab's cells tile it exactly, the
  SCNI patch test in every cell (a linear velocity's flux is its divergence times the volume),
  sum_I b_IK = 0 (momentum) and sum_K sum_I b_IK = 0; the surface cells' subcells add up to them;
* momentum to round-off at every evaluation and the semi-discrete energy identity on a jittered
  slab with free surfaces (no gravity), the subzonal pressures active;
* the stiffened-gas column (problems.free_surface, n = 32, t = 1): the top row moves < 0.05
  spacings on average, the top rows' pressure error <= 0.05 rho g D; the same run with the cut
  turned off (free_surface=False, grow=True: uncut cells reaching across the vacuum) breaks down;
* a free end is refused in 1D and with free_surface=False, naming the fix.

Measured values are printed (``pytest -s``).
"""
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import hydro, problems
from meshless.errors import Breakdown
from meshless.geometry import Box
from meshless.hydro.efg import cells as efg_cells
from meshless.hydro.efg.scheme import EFG, Operators
from meshless.hydro.efg.subcells import Subcells
from meshless.hydro.integrate import Simulation
from meshless.particles import lattice, perturbed


def slab(nx=12, ny=8, amp=0.2, seed=4):
    """A fluid slab y in [0.25, 0.25 + ny/nx) of a periodic unit box, vacuum above and below."""
    dx = 1.0 / nx
    strip = Box([0.0, 0.0], [1.0, ny * dx], periodic=True)
    x = lattice((nx, ny), strip)
    if amp:
        x = perturbed(x, amp, strip, seed=seed)
    x = x + np.array([0.0, 0.25])
    return x, Box([0.0, 0.0], [1.0, 1.0], periodic=True), dx


def closure(fc, n):
    dim = fc.normal.shape[1]
    out = np.zeros((n, dim))
    sf = fc.surface
    for a in range(dim):
        out[:, a] = (np.bincount(fc.owner, fc.area * fc.normal[:, a], minlength=n)
                     - np.bincount(fc.neigh, fc.area * fc.normal[:, a], minlength=n)
                     + np.bincount(sf.owner, sf.area * sf.normal[:, a], minlength=n))
    return out


def test_lattice_slab_cells_tile_it_and_close():
    x, box, dx = slab(amp=0.0)
    n = x.shape[0]
    fc = efg_cells.cells(x, box, free_surface=np.full(n, dx))
    sf = fc.surface
    print(f"lattice slab: {sf.n_faces} surface faces, total length {sf.area.sum():.15f}, "
          f"volumes {fc.volume.min() / dx**2:.15f}..{fc.volume.max() / dx**2:.15f} dx^2")
    assert abs(sf.area.sum() - 2.0) < 1e-13               # the top and bottom lines, width 1
    assert np.abs(fc.volume / dx ** 2 - 1.0).max() < 1e-12
    assert np.abs(closure(fc, n)).max() < 1e-15
    # the surface is half a spacing beyond the outer rows
    top = x[:, 1].max()
    ys = sf.qp[:, 1]
    assert np.abs(np.minimum(np.abs(ys - (top + dx / 2)), np.abs(ys - (0.25 - 0.0)))).max() < 1e-13


def test_jittered_slab_operator_identities():
    x, box, dx = slab()
    n = x.shape[0]
    V = efg_cells.cells(x, box, free_surface=np.full(n, dx)).volume
    ops = Operators(x, 2.0 * np.sqrt(V), box, np.full(n, 1.0 / n), 1, "cubic", "lu", 1e-10, 100,
                    subcells=True, surface=np.sqrt(V))
    fc = ops.faces
    assert fc.surface is not None and fc.surface.n_faces >= 2 * 12
    clo = np.abs(closure(fc, n)).max()
    B = ops.B
    rows = max(np.abs(B[a] @ np.ones(n)).max() for a in range(2))       # sum_I b_IK = 0
    tot = max(abs((B[a] @ np.ones(n)).sum()) for a in range(2))
    # the patch test: v = A x + b, D_K = tr(A) |Omega_K| in every cell (surface cells included)
    # whose support does not cross the periodic x-wrap (a linear field is not periodic)
    A = np.array([[0.3, -0.7], [0.5, 1.1]])
    v = x @ A.T + np.array([0.2, -0.4])
    c = v            # the nodal values are the coefficients of v itself (linear reproduction)
    D = B[0] @ c[:, 0] + B[1] @ c[:, 1]
    mid = (x[:, 0] > 0.35) & (x[:, 0] < 0.65)
    surf = np.zeros(n, bool)
    surf[fc.surface.owner] = True
    assert (mid & surf).sum() >= 6
    patch = np.abs(D / ops.vol - np.trace(A))[mid].max()
    sub = ops.sub
    Dsub = sub.flux(ops.psi_all, c)
    subsum = np.abs(np.bincount(sub.cell, weights=Dsub, minlength=n) - D).max()
    ok = (sub.omega > 1e-12 * dx ** 2) & mid[sub.cell]
    subpatch = np.abs(Dsub / sub.omega - np.trace(A))[ok].max()
    print(f"jittered slab: closure {clo:.1e}, rows {rows:.1e}, total {tot:.1e}, patch {patch:.1e}, "
          f"subcells: sum {subsum:.1e}, patch {subpatch:.1e}")
    assert clo < 1e-15 and rows < 1e-13 and tot < 1e-13
    assert patch < 1e-11 and subsum < 1e-12 and subpatch < 1e-9
    # a surface cell's columns do not sum to zero: uniform pressure pushes the surface out
    assert max(np.abs(B[a].T @ np.ones(n)).max() for a in range(2)) > 0.1 * dx


def slab_problem(amp=0.2, v=None):
    x, box, dx = slab(amp=amp)
    n = x.shape[0]
    V = efg_cells.cells(x, box, free_surface=np.full(n, dx)).volume
    m = np.full(n, 1.0 / n)
    rho = m / V
    rng = np.random.default_rng(2)
    return SimpleNamespace(box=box, x=x, v=0.3 * rng.standard_normal(x.shape) if v is None else v,
                           m=m, u=(1.0 + 0.3 * rng.random(n)) / ((2.0 / 3.0) * rho),
                           gamma=5.0 / 3.0, t_end=1.0, fixed=None, accel=None, rho=rho,
                           name="slab")


@pytest.mark.parametrize("mass", ["lu", "ilu"])
def test_free_slab_conserves_momentum_and_the_energy_identity(mass):
    prob = slab_problem()
    sch = EFG(free_surface=True, mass=mass, tol=1e-12)
    sim = Simulation(prob, scheme=sch)
    rate, scale = sim.rates_at()
    assert sch.hourglass > 0
    P0 = prob.m @ prob.v
    res = hydro.run(slab_problem(), scheme=EFG(free_surface=True, mass=mass, tol=1e-12),
                    max_steps=5, progress=False)
    drift = np.abs(res.log["momentum"][-1] - P0).max() / np.abs(prob.m[:, None] * prob.v).sum()
    print(f"free slab mass={mass}: energy rate {rate:.1e} of {scale:.1e}, momentum drift "
          f"over 5 steps {drift:.1e}")
    assert abs(rate) < 1e-13 * scale
    assert drift < 1e-14


@pytest.fixture(scope="module")
def column():
    prob = problems.get("free_surface", dim=2, n=32)
    res = hydro.run(prob, scheme="efg", t_end=1.0, progress=False)
    return prob, prob.metrics["surface"](prob, res.state, 1.0)


def test_free_surface_column_stays_at_rest(column):
    prob, m = column
    par = prob.params
    print(f"free surface efg n=32 t=1: top row mean {m['surface_mean'] / par['dx']:.2e} dx, max "
          f"{m['surface_displacement_dx']:.2e} dx, pressure error {m['l1_p_surface']:.2e} rho g D, "
          f"max |v|/c0 {m['mach_max']:.2e}")
    # the floors; measured 1.4e-7 dx and 9.8e-4 at the defaults (the free-surface
    # defaults of the subzonal reference and a liquid's edge viscosity; 7.7e-6 dx with the
    # linear viscosity term, 2.1e-5 and 1.2e-3 with the geometric reference)
    assert abs(m["surface_mean"]) / par["dx"] < 0.05
    assert m["surface_displacement_dx"] < 0.05
    assert m["l1_p_surface"] <= 0.05
    assert m["mach_max"] < 1e-4


def test_free_surface_without_the_cut_breaks_down():
    # the same column with the cells left uncut: the top row's cells reach across the vacuum
    # (a small headroom so that the periodic images still close them) and grow=True builds the
    # shape functions there; measured: a breakdown at t = 0.43 (0.81 with the linear viscosity
    # term)
    prob = problems.get("free_surface", dim=2, n=32, headroom=0.125)
    with pytest.raises(Breakdown) as err:
        hydro.run(prob, scheme="efg", t_end=1.0, free_surface=False, grow=True, progress=False)
    print(f"free surface efg without the cut: {err.value}")
    assert err.value.t < 1.0


def test_a_free_end_is_refused_where_it_is_not_built():
    prob = problems.get("free_surface", dim=2, n=16)
    with pytest.raises(ValueError, match=r"upper end of axis 1 is not a wall .*free_surface=False"):
        hydro.run(prob, scheme="efg", free_surface=False, progress=False, max_steps=1)
    with pytest.raises(ValueError, match=r"upper end of axis 2 is not a wall .*free_surface=False"):
        hydro.run(problems.get("free_surface", dim=3, n=16), scheme="efg", free_surface=False,
                  progress=False, max_steps=1)
    with pytest.raises(ValueError, match="free_surface='yes'"):
        hydro.run(prob, scheme="efg", free_surface="yes", progress=False, max_steps=1)


# ---------------------------------------------------------------------------- 3D
def slab_3d(nx=6, nz=3, amp=0.2, seed=4):
    """A 3D fluid slab z in [0.25, 0.25 + nz/nx) of a periodic unit box, vacuum above and below."""
    dx = 1.0 / nx
    strip = Box([0.0, 0.0, 0.0], [1.0, 1.0, nz * dx], periodic=True)
    x = lattice((nx, nx, nz), strip)
    if amp:
        x = perturbed(x, amp, strip, seed=seed)
    return x + np.array([0.0, 0.0, 0.25]), Box([0.0] * 3, [1.0] * 3, periodic=True), dx


def test_3d_slab_cells_and_operator_identities():
    # 3D free surfaces: the cells cut by vacuum generators in 26 directions (cells.py); the
    # lattice slab's two surfaces (area 1 each) half a spacing beyond its outer layers, every
    # cell dx^3; on a jittered slab the cut cells close, sum_I b_IK = 0 and the patch test holds
    x, box, dx = slab_3d(amp=0.0)
    n = x.shape[0]
    fc = efg_cells.cells(x, box, free_surface=True)
    sf = fc.surface
    top = x[:, 2].max()
    zs = sf.qp[:, 2]
    half = np.abs(np.minimum(np.abs(zs - (top + dx / 2)), np.abs(zs - 0.25))).max()
    print(f"3D lattice slab: {sf.n_faces} surface faces, area {sf.area.sum():.15f}, volumes "
          f"{fc.volume.min() / dx**3:.15f}..{fc.volume.max() / dx**3:.15f} dx^3, surface at "
          f"+-{half:.1e} of half a spacing")
    assert sf.n_faces == 2 * 36 and abs(sf.area.sum() - 2.0) < 1e-13
    assert np.abs(fc.volume / dx ** 3 - 1.0).max() < 1e-12
    assert np.abs(closure(fc, n)).max() < 1e-15 and half < 1e-13
    x, box, dx = slab_3d()
    V = efg_cells.cells(x, box, free_surface=True).volume
    ops = Operators(x, 2.0 * V ** (1 / 3), box, np.full(n, 1.0 / n), 1, "cubic", "lu", 1e-10, 100,
                    grow=True, surface=True)
    fc = ops.faces
    outer = np.zeros(n, bool)
    outer[fc.surface.owner] = True
    B = ops.B
    clo = np.abs(closure(fc, n)).max()
    rows = max(np.abs(B[a] @ np.ones(n)).max() for a in range(3))
    A = np.array([[0.3, -0.7, 0.2], [0.5, 1.1, -0.4], [-0.6, 0.1, 0.8]])
    c = x @ A.T + np.array([0.2, -0.4, 0.1])
    D = sum(B[a] @ c[:, a] for a in range(3))
    mid = np.all((x[:, :2] > 0.3) & (x[:, :2] < 0.7), axis=1)
    patch = np.abs(D / ops.vol - np.trace(A))[mid].max()
    print(f"3D jittered slab: {fc.surface.n_faces} surface faces on {outer.sum()} cells, closure "
          f"{clo:.1e}, rows {rows:.1e}, patch {patch:.1e} on {(mid & outer).sum()} surface cells "
          f"and {(mid & ~outer).sum()} others")
    assert (mid & outer).sum() >= 8
    assert clo < 1e-15 and rows < 1e-13 and patch < 1e-11


def test_3d_free_slab_conserves_momentum_and_the_energy_identity():
    x, box, dx = slab_3d()
    n = x.shape[0]
    V = efg_cells.cells(x, box, free_surface=True).volume
    m = np.full(n, 1.0 / n)
    rng = np.random.default_rng(2)
    prob = SimpleNamespace(box=box, x=x, v=0.3 * rng.standard_normal(x.shape), m=m,
                           u=(1.0 + 0.3 * rng.random(n)) / ((2.0 / 3.0) * m / V),
                           gamma=5.0 / 3.0, t_end=1.0, fixed=None, accel=None, rho=m / V,
                           name="slab3d")
    sim = Simulation(prob, scheme=EFG(free_surface=True, mass="lu", tol=1e-12))
    rate, scale = sim.rates_at()
    P0 = m @ prob.v
    res = hydro.run(prob, scheme=EFG(free_surface=True, mass="lu", tol=1e-12), max_steps=3,
                    progress=False)
    drift = np.abs(res.log["momentum"][-1] - P0).max() / np.abs(m[:, None] * prob.v).sum()
    print(f"3D free slab: energy rate {rate:.1e} of {scale:.1e}, momentum drift over 3 steps "
          f"{drift:.1e}")
    assert abs(rate) < 1e-13 * scale and drift < 1e-14


@pytest.mark.full
def test_3d_free_surface_column_stays_at_rest():
    # the stiffened-gas column in 3D (n = 16: 8 x 8 columns, 16 layers, ghost rows at the
    # floor), its cells cut at the surface; no subzonal pressures in 3D, so the linear edge
    # viscosity stays on for a liquid (EFG.liquid_av has no 3D entry). Measured at t = 0.5:
    # top layer 2.75e-5 spacings, pressure error of the top rows 2.4e-3 rho g D, max |v|/c0
    # 2.2e-6 (96 s); the 2D tests above hold the control (the same run uncut breaks down)
    prob = problems.get("free_surface", dim=3, n=16)
    res = hydro.run(prob, scheme="efg", t_end=0.5, progress=False)
    m = prob.metrics["surface"](prob, res.state, 0.5)
    print(f"3D free surface efg n=16 t=0.5: top layer mean {m['surface_mean'] / prob.params['dx']:.2e}"
          f" dx, max {m['surface_displacement_dx']:.2e} dx, pressure error {m['l1_p_surface']:.2e}, "
          f"max |v|/c0 {m['mach_max']:.2e}")
    assert abs(m["surface_mean"]) / prob.params["dx"] < 0.05 and m["surface_displacement_dx"] < 0.05
    assert m["l1_p_surface"] <= 0.05 and m["mach_max"] < 1e-3


# ---------------------------------------------------------------------------- 1D
def test_1d_free_column_cells_and_conservation():
    # a jittered 1D column in a periodic line with vacuum on both sides: the two end cells
    # end half a spacing beyond their particles, the cells tile [first - l/2, last + l/2]
    # exactly, sum_I b_IK = 0, and the free column's energy identity and momentum hold
    rng = np.random.default_rng(7)
    n, dx = 40, 1.0 / 80
    x = (0.25 + dx * (np.arange(n) + 0.5 + 0.2 * rng.uniform(-1, 1, n)))[:, None]
    box = Box([0.0], [1.0], periodic=True)
    fc = efg_cells.cells(x, box, free_surface=True)
    sf = fc.surface
    lo, hi = np.argmin(x[:, 0]), np.argmax(x[:, 0])
    assert sorted(sf.owner.tolist()) == sorted([lo, hi]) and fc.n_faces == n - 1
    l_lo = np.sort(x[:, 0])[1] - x[lo, 0]
    l_hi = x[hi, 0] - np.sort(x[:, 0])[-2]
    span = (x[hi, 0] + 0.5 * l_hi) - (x[lo, 0] - 0.5 * l_lo)
    assert abs(fc.volume.sum() - span) < 1e-15
    V = fc.volume
    # the subcells of the end cells: they add up to the cell, and a linear velocity's flux
    # through each is its divergence times its length (1D: segments from the particle)
    ops = Operators(x, 2.0 * V, box, np.full(n, 1.0 / n), 1, "cubic", "lu", 1e-10, 100,
                    subcells=True, surface=True)
    lin = 0.7 * x - 0.2
    D = ops.B[0] @ lin[:, 0]
    Dsub = ops.sub.flux(ops.psi_all, lin)
    sub_sum = np.abs(np.bincount(ops.sub.cell, weights=Dsub, minlength=n) - D).max()
    sub_patch = np.abs(Dsub / ops.sub.omega - 0.7).max()
    patch = np.abs(D / ops.vol - 0.7).max()
    print(f"1D free column: patch {patch:.1e}, subcells: sum {sub_sum:.1e}, patch {sub_patch:.1e}")
    assert patch < 1e-12 and sub_sum < 1e-14 and sub_patch < 1e-11
    m = np.full(n, 1.0 / n)
    rho = m / V
    prob = SimpleNamespace(box=box, x=x, v=0.3 * rng.standard_normal(x.shape), m=m,
                           u=(1.0 + 0.3 * rng.random(n)) / ((2.0 / 3.0) * rho), gamma=5.0 / 3.0,
                           t_end=1.0, fixed=None, accel=None, rho=rho, name="column")
    sch = EFG(free_surface=True)
    sim = Simulation(prob, scheme=sch)
    rate, scale = sim.rates_at()
    print(f"1D free column: energy rate {rate:.1e} of {scale:.1e}")
    assert abs(rate) < 1e-13 * scale and sch.free_surface
    P0 = prob.m @ prob.v
    res = hydro.run(prob, scheme=EFG(free_surface=True), max_steps=20, progress=False)
    assert np.abs(res.log["momentum"][-1] - P0).max() < 1e-15


def test_1d_free_surface_column_at_rest_and_uncut():
    # problems.free_surface in 1D (n = 100, t = 1): measured top particle 9.6e-6 spacings,
    # pressure error of the top rows 3.8e-4 rho g D; uncut (free_surface=False, grow=True: the
    # top cell reaches across the vacuum to the floor's ghosts) the top moves 0.031 spacings
    # and the pressure error is 0.59 rho g D (1.1e-5, 3.8e-4; 0.034, 0.65 with the linear
    # edge viscosity term, before a liquid's default dropped it)
    prob = problems.get("free_surface", dim=1, n=100)
    cut = prob.metrics["surface"](prob, hydro.run(prob, scheme="efg", t_end=1.0,
                                                  progress=False).state, 1.0)
    uncut = prob.metrics["surface"](prob, hydro.run(prob, scheme="efg", t_end=1.0, progress=False,
                                                    free_surface=False, grow=True).state, 1.0)
    print(f"1D free surface efg: top {cut['surface_displacement_dx']:.2e} dx, p error "
          f"{cut['l1_p_surface']:.2e}; uncut {uncut['surface_displacement_dx']:.2e} dx, "
          f"{uncut['l1_p_surface']:.2e}")
    assert cut["surface_displacement_dx"] < 0.05 and cut["l1_p_surface"] <= 0.05
    assert uncut["l1_p_surface"] > 10 * cut["l1_p_surface"] and uncut["l1_p_surface"] > 0.1


@pytest.mark.parametrize("kw", [{}, {"rebuild_every": 0}])
def test_free_surface_restart_is_bitwise(tmp_path, kw):
    # the cut cells are rebuilt from the stored positions (windows: the window's reference)
    from meshless import testing
    testing.assert_restart_bitwise(problems.get("free_surface", dim=2, n=16), EFG(**kw),
                                   tmpdir=tmp_path, stop=lambda n: n // 2 + 1, t_end=0.02)


def test_keplerian_disc_runs_with_cut_cells_and_breaks_down():
    # issue 19, Deliver 5: the disc's empty corners and centre are free surfaces (the default
    # cuts the cells there; it refused the disc before). Measured at n = 32: the ring velocity
    # error stays below the study's 0.01 threshold (0.0089 at 0.4 orbit), and the run breaks
    # down at 0.54 orbit (so does the noise study's run, whose ring error crosses its break-up
    # threshold at 0.443; with the geometric subzonal reference, before the free-surface
    # defaults, the breakdown came first, at 0.46 here and 0.43 in the study; ssph breaks up
    # at 0.56): a particle of the inner edge reaches V < 0 or u < 0.
    # The breakdown time is round-off seeded: 0.54 on the machine of stop 30, 0.7725 on stop
    # 31's (the same commit, other library builds), 0.719 and 0.632 from two starts moved by one
    # ulp of the box (tests/roundoff_audit.py perturb_roundoff, seeds 0, 1). What is robust, and
    # pinned: the run breaks down, within the orbit and not before 0.3 of it (the ring error
    # stays below the threshold to 0.4).
    prob = problems.get("shear", n=32, orbits=1.0)
    P = prob.params["orbit"]
    sch = EFG()
    with pytest.raises(Breakdown) as err:
        hydro.run(prob, scheme=sch, t_end=P, progress=False)
    orbit = err.value.t / P
    r = np.hypot(*(sch._ops.x[err.value.particle] - prob.box.lo - 0.5 * prob.box.length))
    print(f"disc efg n=32: breakdown at {orbit:.4f} orbits, particle at r = {r:.3f}")
    assert sch.free_surface
    assert 0.3 < orbit < 1.0


def test_free_surface_defaults_are_the_relaxed_evolved_reference():
    # with a free surface in 2D the subzonal reference defaults to the evolved xi relaxed on
    # 5 l / c (SURFACE_HOURGLASS; docs/methods/efg-hydro.md sec. 7.1); given values are kept,
    # and periodic, walled and 1D runs keep their defaults
    # and a liquid's edge viscosity (hydro.defaults.resolve with the EOS: EFG.liquid_av, the
    # quadratic term only, 1D and 2D)
    def used(prob, av=None, **kw):
        sch = EFG(**kw)
        hydro.run(prob, scheme=sch, max_steps=1, progress=False, av=av)
        return sch.free_surface, sch.hourglass_ref, sch.hourglass_tau, sch.cL
    surf = problems.get("free_surface", dim=2, n=16)
    assert used(surf) == (True, "evolved", 5.0, 0.0)
    assert used(surf, av={}, hourglass_ref="geometric", hourglass_tau=2.0) == \
        (True, "geometric", 2.0, 1.0)
    assert used(problems.get("gresho", n=16)) == (False, "geometric", None, 1.0)
    assert used(problems.get("free_surface", dim=1, n=32)) == (True, "evolved", None, 0.0)
    assert used(problems.get("free_surface", dim=3, n=16))[3] == 1.0


@pytest.mark.full
def test_a_standing_gravity_wave_keeps_its_period_and_amplitude():
    # the cut cells move with the surface: a standing wave of amplitude 0.3 spacings
    # (problems.free_surface(wave=0.3), n = 32, wavelength = the width 0.5, T = 1.77) at the
    # defaults: the free-surface defaults of the subzonal reference and a liquid's edge
    # viscosity (the quadratic term only, EFG.liquid_av). Measured: the mode amplitude at T/4 is
    # 1.011 of the linear theory's, at 3T/4 -0.923 (spsph at its defaults -0.89), what it leaves
    # of the top row 0.012 spacings. The controls: the geometric reference (the periodic
    # default) breaks down at 0.18 T (the rows below the surface disorder); with the linear
    # term (av={}: c_L = 1) the run is stable but damped, 0.83 at T/4 and -0.47 at 3T/4 (rho c_L c
    # times the limiter's O(l^2) residual jump outweighs rho g a in a stiff liquid)
    prob = problems.get("free_surface", dim=2, n=32, wave=0.3)
    T = prob.params["wave_period"]
    res = hydro.run(prob, scheme="efg", t_end=0.75 * T, snapshots=[0.25 * T, 0.75 * T],
                    progress=False)
    (t1, s1), (t2, s2) = res.snapshots
    q, h = prob.metrics["wave"](prob, s1, t1), prob.metrics["wave"](prob, s2, t2)
    print(f"standing wave efg: amplitude at T/4 {q['wave_amplitude']:.4f} (exact 1), at 3T/4 "
          f"{h['wave_amplitude']:+.4f} (exact -1), rest of the top row {h['wave_noise_dx']:.4f} dx")
    assert abs(q["wave_amplitude"] - 1.0) < 0.05
    assert abs(h["wave_amplitude"] + 1.0) < 0.15
    assert max(q["wave_noise_dx"], h["wave_noise_dx"]) < 0.05
    with pytest.raises((Breakdown, ValueError)) as err:
        hydro.run(prob, scheme="efg", t_end=0.5 * T, hourglass_ref="geometric", progress=False)
    print(f"standing wave efg, geometric reference: {type(err.value).__name__} {err.value}")
    lin = hydro.run(prob, scheme="efg", t_end=0.25 * T, av={}, progress=False)
    a_lin = prob.metrics["wave"](prob, lin.state, 0.25 * T)["wave_amplitude"]
    print(f"standing wave efg with the linear edge viscosity: amplitude at T/4 {a_lin:.4f}")
    assert a_lin < 0.9


def test_a_particle_cut_off_by_vacuum_has_a_closed_cell_and_no_face_maximum():
    # a droplet 2.5 spacings above a slab of 4 rows (vacuum 8 spacings deep around the wrap):
    # its cut cell has surface faces only (no neighbour across a face), is closed, and its face
    # maximum (the time step's signal speed) is its own floor; found by the standing wave at
    # c0 = 3, where face_max indexed past its array
    x, box, dx = slab(ny=4, amp=0.0)
    drop = np.array([[0.5 + 0.5 * dx, x[:, 1].max() + 2.5 * dx]])
    x = np.concatenate([x, drop])
    n = x.shape[0]
    fc = efg_cells.cells(x, box, free_surface=True)
    assert n - 1 not in set(fc.owner) | set(fc.neigh)
    assert np.abs(closure(fc, n)[n - 1]).max() < 1e-14 * fc.surface.area.max()
    # supports of 5 spacings, so that the slab's nodes reach the droplet's face points
    ops = Operators(x, np.full(n, 5.0 * dx), box, np.full(n, 1.0 / n), 1, "cubic", "lu", 1e-10,
                    100, surface=True)
    floor = np.arange(n, dtype=float)
    got = ops.face_max(np.full(ops.faces.n_faces, 1e3), floor)
    assert got[n - 1] == n - 1 and np.all(got[:n - 1] == 1e3)
