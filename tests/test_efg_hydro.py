"""Must show (issue 9): the ``efg`` hydro scheme through the public API.

* operators on jittered 1D and 2D sets: Phi 1 = 1, sum_I b_IK = 0, sum_K b_IK = 0 (periodic), each
  to 1e-13, the SCNI linear patch test, and uniform pressure giving max |dv/dt| < 1e-12 p/(rho dx);
* kappa = 4 in 1D (SPH's 8 neighbours) raises a ValueError naming the fix;
* momentum to round-off at every evaluation and over a run for every ``mass`` option; total
  energy with ``mass="lu"`` over 600 Sod steps below 1e-13 relative, with ``cg`` / ``cg-ilu`` at
  tolerance tau below 100 tau;
* the moving contact in pressure equilibrium (contrast 4), 1D and 2D: pressure blip < 1e-12;
* Sod 1D n = 400 L1(rho) pinned, order >= 0.9 over n = 200..1600 (slow; the default run checks
  100..400), ``particle`` lumping (Phi -> I) and row-sum lumping measured worse;
* the square test (n = 24) at t = 2 per frame option (exact to round-off: uniform pressure exerts no
  force; the every-evaluation frame at t = 2 is slow, 16^2 to t = 0.1 in the default run);
* cg-ilu at most 10 iterations per solve on average at 1e-10 on Sod (1D, 2D tube) and the square;
* checkpoint / restart bitwise through ``hydro.run`` for the three frames;
* Gresho 64^2 L1(v_phi) pinned per frame option (slow: updated 0.127, windows 0.127, the total
  frame fails);
* beyond the list: the semi-discrete energy rate vanishes for every mass option, any EOS
  (stiffened gas), the order-2 basis, and the measured failure on Toro's strong shock.

Issue 19 (disorder control, a viscosity that spares shear, walls):

* the subcell operator (subcells.py): the subcells add up to the cell, rows sum to zero, the
  subcell patch test, zero centroid offsets on a lattice;
* momentum every evaluation and the semi-discrete energy identity with the subzonal pressures
  active (1D evolved, 2D geometric; lu and cg-ilu), and the accelerations differ without them;
* energy over 600 Sod steps (the term active) and uniform pressure on a jittered set (the term at
  its initial reference) as above;
* Toro 3 runs (n = 100 default, 200 slow, 400 full: L1 <= 0.1, max rho <= 1.5 x exact) and
  breaks down without the term; the linear sound wave second order with the limited viscosity,
  first order with the raw jump;
* walls: the hydrostatic column (v_rms/c_s <= 1e-4), Sod with walls, air on water ratio 10
  (slow, <= 2e-4) and 100 (full); an open axis refused;
* Gresho 16^2 pinned; 16/24/32 (slow): the issue's floors with hourglass=0, the default's values;
  64^2 in both frames (full); KH 24^2 to t = 2 (slow), 48^2 with and without the term (full).

Measured values are printed (``pytest -s``); the pins are within ~10% of them.
"""
import functools
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import hydro, problems, testing
from meshless.errors import Breakdown
from meshless.geometry import Box
from meshless.hydro.efg import cells as efg_cells
from meshless.hydro.efg.scheme import EFG, Operators
from meshless.hydro.integrate import Simulation
from meshless.metrics import convergence_order
from meshless.particles import lattice, perturbed

MASSES = ("lu", "cg", "cg-ilu", "ilu", "lumped", "particle")


def jittered(dim, n, amp=0.25, seed=3):
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    return perturbed(lattice((n,) * dim, box), amp, box, seed=seed), box


def uniform_problem(x, box, p0=1.0, v=None, gamma=5.0 / 3.0):
    """Equal masses on x, volumes = the cells, u so that p = p0 everywhere."""
    n = x.shape[0]
    vol = efg_cells.cells(x, box).volume
    m = np.full(n, 1.0 / n)
    rho = m / vol
    return SimpleNamespace(box=box, x=x, v=np.zeros_like(x) if v is None else v, m=m,
                           u=p0 / ((gamma - 1.0) * rho), gamma=gamma, t_end=1.0, fixed=None,
                           accel=None, rho=rho, name="uniform")


# ---------------------------------------------------------------------------- operators
@pytest.mark.parametrize("dim,n", [(1, 64), (2, 20)])
def test_operator_identities_on_jittered_sets(dim, n):
    x, box = jittered(dim, n)
    N = x.shape[0]
    l = (1.0 / N) ** (1.0 / dim)
    ops = Operators(x, 2.0 * l * np.ones(N), box, np.full(N, 1.0 / N), 1, "cubic", "lu", 1e-10,
                    100)
    phi1 = np.abs(ops.phi @ np.ones(N) - 1.0).max()
    area = ops.faces.area.max()
    rows = max(np.abs(b @ np.ones(N)).max() for b in ops.B) / area
    cols = max(np.abs(b.T @ np.ones(N)).max() for b in ops.B) / area
    print(f"{dim}D jittered N={N}: |Phi 1 - 1| {phi1:.2e}, |sum_I b_IK| {rows:.2e}, "
          f"|sum_K b_IK| {cols:.2e} (relative to the largest face)")
    assert phi1 < 1e-13 and rows < 1e-13 and cols < 1e-13
    assert abs(ops.vol.sum() - 1.0) < 1e-13
    # SCNI patch test: a linear velocity A x has D_K = tr(A) |Omega_K| on every cell whose
    # shape-function support does not wrap around the box
    A = np.arange(1.0, dim * dim + 1).reshape(dim, dim)
    c = x @ A.T
    D = sum(ops.B[a] @ c[:, a] for a in range(dim))
    inner = np.all((x > 0.25) & (x < 0.75), axis=1)
    err = np.abs(D[inner] - np.trace(A) * ops.vol[inner]).max() / ops.vol.mean()
    print(f"  patch test: max |D_K - tr(A)|Omega_K|| / |Omega| = {err:.2e}")
    assert err < 1e-12



def test_a_vacuum_bordered_set_is_refused_with_the_cause_and_grow_closes_its_cells():
    """The Keplerian disc fills an annulus of its periodic box: the Voronoi cells of its edge
    particles reach the box corners. free_surface=False refuses with the cause (the farthest
    face point, its distance from every particle); the default cuts the cells there (free
    surfaces, tests/test_efg_free_surface.py); grow=True dilates the supports at the uncovered
    face points, and the SCNI identities then hold on every cell: closure and the column sums
    to round-off, the linear patch test on the cells with no dilated face point."""
    prob = problems.get("shear", dim=2, n=24)
    with pytest.raises(ValueError, match=r"do not fill the box.*reaches x = .*from the nearest "
                                         r"particle.*free_surface=None or True.*grow=True"):
        hydro.run(prob, scheme="efg", progress=False, max_steps=1, free_surface=False)
    sch = EFG()
    hydro.run(prob, scheme=sch, progress=False, max_steps=1)
    assert sch.free_surface and sch._ops.faces.surface.n_faces > 0
    with pytest.raises(ValueError, match=r"efg grow='yes' must be True or False"):
        hydro.run(prob, scheme="efg", progress=False, max_steps=1, grow="yes")
    x, box = prob.x, prob.box
    N = x.shape[0]
    V = prob.m / prob.rho
    H = 2.0 * np.sqrt(V)
    ops = Operators(x, H, box, prob.m, 1, "cubic", "lu", 1e-10, 100, grow=True)
    nq = ops.faces.qp.shape[0]
    dil = ops.dilation[N:N + nq]
    assert dil.max() > 4.0 and np.mean(dil > 1.0) > 0.1     # the corners: dilated, not refused
    area = ops.faces.area.max()
    rows = max(np.abs(b @ np.ones(N)).max() for b in ops.B) / area
    cols = max(np.abs(b.T @ np.ones(N)).max() for b in ops.B) / area
    assert rows < 1e-11 and cols < 1e-13
    face_dilated = np.zeros(ops.faces.n_faces, bool)
    face_dilated[ops.faces.qface[dil > 1.0]] = True
    touched = np.zeros(N, bool)
    touched[ops.faces.owner[face_dilated]] = touched[ops.faces.neigh[face_dilated]] = True
    A = np.array([[1.0, 2.0], [3.0, 4.0]])
    D = sum(ops.B[a] @ (x @ A.T)[:, a] for a in range(2))
    err = np.abs(D[~touched] - np.trace(A) * ops.vol[~touched]).max() / V.mean()
    assert (~touched).sum() > 0.5 * N and err < 1e-11

@pytest.mark.parametrize("dim,n", [(1, 64), (2, 20)])
def test_uniform_pressure_exerts_no_force_on_a_jittered_set(dim, n):
    x, box = jittered(dim, n)
    prob = uniform_problem(x, box, p0=2.5)
    sim = Simulation(prob, scheme="efg")
    st = sim.state
    dx = (1.0 / st.n) ** (1.0 / dim)
    scale = 2.5 / (st.rho.mean() * dx)
    amax = np.abs(st.a).max() / scale
    print(f"{dim}D uniform p on a jittered set: max |dv/dt| = {amax:.2e} p/(rho dx)")
    assert amax < 1e-12
    assert np.abs(st.du).max() == 0.0                 # at rest: no heating, no volume change


def test_sph_support_is_rejected_with_the_fix():
    prob = problems.get("sod", n=100)
    with pytest.raises(ValueError, match=r"smallest singular value .* kappa = H / spacing = 4 .*"
                                         r"use kappa about 2"):
        hydro.run(prob, scheme="efg", kappa=4.0, progress=False, max_steps=1)
    with pytest.raises(ValueError, match="singular"):        # SPH's 8 neighbours = kappa 4
        hydro.run(prob, scheme="efg", neighbours=8, progress=False, max_steps=1)
    with pytest.raises(ValueError, match="mass='nope'"):
        hydro.run(prob, scheme="efg", mass="nope", progress=False, max_steps=1)
    # issue 19: walls of fixed ghost rows are supported (Sod with walls: L1 8.48e-3, periodic
    # 8.74e-3); a non-periodic axis without them is a free surface at both ends (cut cells,
    # tests/test_efg_free_surface.py), or with free_surface=False refused with the fix
    x, box = jittered(1, 32)
    prob = uniform_problem(x, box)
    prob.box = Box([0.0], [1.0], periodic=False)
    with pytest.raises(ValueError, match="fixed ghost particles.*free_surface=False"):
        hydro.run(prob, scheme="efg", progress=False, max_steps=1, free_surface=False)
    sch = EFG()
    hydro.run(prob, scheme=sch, progress=False, max_steps=1)
    assert sch.free_surface


# ---------------------------------------------------------------------------- conservation
def run_efg(prob, **kw):
    """hydro.run with an EFG object, so its per-step history is kept."""
    engine = {k: kw.pop(k) for k in ("t_end", "max_steps", "checkpoint", "restart", "av", "cfl",
                                      "snapshots") if k in kw}
    sch = EFG(**kw)
    res = hydro.run(prob, scheme=sch, progress=False, **engine)
    return res, sch.history


@pytest.mark.parametrize("mass", MASSES)
def test_momentum_every_evaluation_and_over_a_run(mass):
    # a moving Sod tube (bulk velocity 0.3): the total momentum is not zero, and must not move
    prob = problems.get("sod", n=40)
    prob.v[:, 0] += 0.3
    P0 = prob.m @ prob.v[:, 0]
    res, hist = run_efg(prob, mass=mass, max_steps=20, tol=1e-6)
    rate = max(h["momentum_rate"] for h in hist)
    drift = np.abs(res.log["momentum"][:, 0] - P0).max() / abs(P0)
    print(f"mass={mass}: max |sum F| / sum |g| per evaluation {rate:.2e}, momentum drift {drift:.2e}")
    assert rate < 1e-13 and drift < 1e-13


@pytest.mark.parametrize("mass", MASSES)
def test_semi_discrete_energy_rate_vanishes(mass):
    # sum_K m_K (v_K . a_K + du_K/dt) = v . g - p . D + viscous work - heating = 0 identically
    # (docs/methods/efg-hydro.md sec. 3), at a random compressing, shearing state
    x, box = jittered(2, 14, seed=5)
    rng = np.random.default_rng(1)
    prob = uniform_problem(x, box, v=0.3 * rng.standard_normal(x.shape))
    prob.u = prob.u * (1.0 + 0.3 * rng.random(x.shape[0]))
    sim = Simulation(prob, scheme=EFG(mass=mass, tol=1e-12))
    rate, scale = sim.rates_at()
    print(f"mass={mass}: energy rate {rate:.2e} of {scale:.2e}")
    # exact solves: round-off; CG and the ILU refinement at tol 1e-12: O(tol) (measured
    # 5.6e-14 cg, 3.4e-15 cg-ilu)
    assert abs(rate) < (1e-11 if mass in ("cg", "cg-ilu", "ilu") else 1e-14) * scale


def test_any_equation_of_state():
    # p and c come from the problem's EOS (sim.eos): a stiffened gas at uniform pressure on a
    # jittered set exerts no force, and the semi-discrete energy identity still holds
    from meshless.hydro.eos import StiffenedGas
    x, box = jittered(2, 12, seed=2)
    prob = uniform_problem(x, box)
    prob.eos = eos = StiffenedGas(gamma=4.4, p_inf=10.0)
    prob.u = eos.internal_energy(prob.rho, np.full(x.shape[0], 1.0))
    sim = Simulation(prob, scheme="efg")
    a0 = np.abs(sim.state.a).max() * prob.rho.mean() * (1.0 / x.shape[0]) ** 0.5   # p/(rho dx)
    rng = np.random.default_rng(3)
    rate, scale = sim.rates_at(v=0.2 * rng.standard_normal(x.shape))
    print(f"stiffened gas: max |a| {a0:.1e} p/(rho dx) at rest, energy rate {rate:.1e} of {scale:.1e}")
    assert a0 < 1e-12 and abs(rate) < 1e-14 * scale


# ---------------------------------------------------------------------------- issue 19 terms
def hourglass_sim(dim, n, mass="lu", seed=5, **kw):
    """A random compressing, shearing state on a jittered set with the subzonal pressures
    active: 1D (evolved xi) a random xi, 2D (geometric xi) the reference offsets set to zero so
    that xi = the jitter's offsets from the cell centroids."""
    x, box = jittered(dim, n, seed=seed)
    rng = np.random.default_rng(1)
    prob = uniform_problem(x, box, v=0.3 * rng.standard_normal(x.shape))
    prob.u = prob.u * (1.0 + 0.3 * rng.random(x.shape[0]))
    sim = Simulation(prob, scheme=EFG(mass=mass, tol=1e-12, **kw))
    ex = sim.state.extra
    if dim == 1:
        ex["efg_xi"] = 0.05 * rng.standard_normal(x.shape) / n
    else:
        ex["efg_xi_ref"] = np.zeros_like(x)
    return sim


@pytest.mark.parametrize("dim,n", [(1, 48), (2, 14)])
@pytest.mark.parametrize("mass", ["lu", "cg-ilu", "ilu"])
def test_subzonal_pressures_conserve(dim, n, mass):
    # momentum every evaluation and the semi-discrete energy identity with the new term on
    # (subcells.py: conservation holds for any field dp_r, the force and the heating share S1)
    sim = hourglass_sim(dim, n, mass)
    rate, scale = sim.rates_at()
    st = sim.state
    hg = sim.scheme
    ev_dp = hg._stage(sim, hg._build(sim, st.x, st.V), st.x, st.v, st.u, st.V, None, None,
                      True, hg._xi_geometric(sim, hg._build(sim, st.x, st.V)) if dim == 2
                      else st.extra["efg_xi"])["dp"]
    mom = np.abs((st.m[:, None] * st.a).sum(axis=0)).max() / np.abs(st.m[:, None] * st.a).sum()
    print(f"{dim}D {mass}: |dp| / p up to {np.abs(ev_dp).max() / st.p.mean():.2e}; momentum "
          f"{mom:.1e}, energy rate {rate:.1e} of {scale:.1e}")
    assert np.abs(ev_dp).max() > 1e-3 * st.p.mean()          # the term is on
    assert mom < 1e-15
    assert abs(rate) < (1e-12 if mass in ("cg-ilu", "ilu") else 1e-14) * scale
    # and off: the same state without the term has different accelerations
    a_on = st.a.copy()
    sim0 = hourglass_sim(dim, n, mass, hourglass=0)
    sim0.rates_at()
    assert np.abs(sim0.state.a - a_on).max() > 1e-6 * np.abs(a_on).max()


def test_linear_term_outside_compressions_conserves_and_is_gated():
    """shear_alpha (docs/methods/efg-hydro.md sec. 11.4): c_L [a_s + (1 - a_s) g_f] on each face,
    g_f the compression switch at SHEAR_GATE. At a random compressing, shearing 2D state:
    momentum to round-off and the energy identity (the factor is inside q_f, whose work is the
    heat); a gate open on every face gives the full term bitwise, a gate shut on every face the
    constant c_L a_s (to round-off: the factor is applied to the jump, not to c_L), and
    shear_alpha=0.25 at SHEAR_GATE (the 2D default with the coupling) lies in between (1 is the
    full term, the default without the coupling). The volume coupling is off, so that the
    faces' viscosity is alone."""
    from meshless.hydro.efg.scheme import SHEAR_ALPHA, SHEAR_GATE
    assert SHEAR_ALPHA == {1: 1.0, 2: 0.25, 3: 1.0} and SHEAR_GATE == (0.1, 0.5)
    x, box = jittered(2, 14, seed=5)
    v = 0.3 * np.random.default_rng(1).standard_normal(x.shape)

    def accel(av=None, **kw):
        kw.setdefault("volume_coupling", 0.0)
        prob = uniform_problem(x, box, v=v)
        prob.u = prob.u * (1.0 + 0.3 * np.random.default_rng(2).random(x.shape[0]))
        sim = Simulation(prob, scheme=EFG(**kw), **({} if av is None else {"av": av}))
        rate, scale = sim.rates_at()
        st = sim.state
        mom = np.abs((st.m[:, None] * st.a).sum(axis=0)).max() / np.abs(st.m[:, None] * st.a).sum()
        print(f"{kw} {av}: energy rate {rate:.1e} of {scale:.1e}, momentum {mom:.1e}")
        assert abs(rate) < 1e-14 * scale and mom < 1e-15
        return sim, st.a.copy()

    sim, a_def = accel(shear_alpha=0.25)
    assert sim.scheme.shear_alpha == 0.25 and sim.scheme.shear_gate == SHEAR_GATE
    sim, a_full = accel()
    assert sim.scheme.shear_alpha == 1.0              # uncoupled: the full term by default
    _, a_open = accel(shear_alpha=0.25, shear_gate=(-1e9, -1e9 + 1.0))
    _, a_shut = accel(shear_alpha=0.25, shear_gate=(1e8, 1e9))
    _, a_const = accel(shear_alpha=1.0, av={"alpha": 0.25, "beta": 2.0})
    assert np.array_equal(a_open, a_full)
    assert np.abs(a_shut - a_const).max() < 1e-12 * np.abs(a_const).max()
    scale = np.abs(a_full).max()
    assert np.abs(a_def - a_full).max() > 1e-3 * scale
    assert np.abs(a_def - a_shut).max() > 1e-3 * scale
    with pytest.raises(ValueError, match=r"shear_alpha=1.5 must be in \[0, 1\]"):
        Simulation(uniform_problem(x, box), scheme=EFG(shear_alpha=1.5))
    with pytest.raises(ValueError, match=r"shear_gate=\(0.5, 0.1\) must be two compressions"):
        Simulation(uniform_problem(x, box), scheme=EFG(shear_gate=(0.5, 0.1)))


@pytest.mark.parametrize("dim,n", [(1, 64), (2, 20)])
def test_subcell_operator_identities(dim, n):
    # S1: the subcells of a cell add up to the cell (internal sides cancel), the rows sum to
    # zero (momentum), the subcell patch test (D_r = tr(A) omega_r for a linear field), and xi
    # of a lattice is zero
    x, box = jittered(dim, n)
    N = x.shape[0]
    l = (1.0 / N) ** (1.0 / dim)
    ops = Operators(x, 2.0 * l * np.ones(N), box, np.full(N, 1.0 / N), 1, "cubic", "lu",
                    1e-10, 100, subcells=True)
    sub = ops.sub
    c = np.random.default_rng(0).standard_normal((N, dim))
    D = sum(ops.B[a] @ c[:, a] for a in range(dim))
    Ds = sum(ops.Bsub[a] @ c[:, a] for a in range(dim))
    add = np.abs(np.bincount(sub.cell, weights=Ds, minlength=N) - D).max() / np.abs(D).max()
    rows = max(np.abs(b @ np.ones(N)).max() for b in ops.Bsub) / ops.faces.area.max()
    A = np.arange(1.0, dim * dim + 1).reshape(dim, dim)
    Dl = sum(ops.Bsub[a] @ (x @ A.T)[:, a] for a in range(dim))
    inner = np.all((x > 0.25) & (x < 0.75), axis=1)[sub.cell]
    patch = np.abs(Dl - np.trace(A) * sub.omega)[inner].max() / sub.omega.mean()
    lat = lattice((n,) * dim, box)
    xi_lat = np.abs(Operators(lat, 2.0 * l * np.ones(N), box, np.full(N, 1.0 / N), 1, "cubic",
                              "lu", 1e-10, 100, subcells=True).sub.offset).max() / l
    print(f"{dim}D: |sum_r D_r - D_K| {add:.1e}, |sum_I b_Ir| {rows:.1e}, patch {patch:.1e}, "
          f"lattice offsets {xi_lat:.1e}")
    assert add < 1e-13 and rows < 1e-13 and patch < 1e-11 and xi_lat < 1e-12


def wave_l1(n, **kw):
    prob = problems.get("soundwave", n=n)
    res, _ = run_efg(prob, **kw)
    return prob.measure(res.state, res.t)["l1_v_rel"]


def test_limited_viscosity_keeps_a_sound_wave_second_order():
    # issue 20's complaint: the raw edge viscosity made the linear wave first order (0.87 over
    # 32..128 here); the jump left by the limited linear reconstruction is O(l^2) in a smooth
    # wave. Measured L1(v)/A at n = 32, 64: 1.03e-2, 2.70e-3 (order 1.93; 128: 6.60e-4, order
    # 1.98 over 32..128); raw jump 1.54e-1, 8.63e-2; inviscid (av=False) 2.77e-3, 6.91e-4
    ns = np.array([32, 64])
    lim = np.array([wave_l1(int(n)) for n in ns])
    raw = np.array([wave_l1(int(n), limiter="none") for n in ns])
    o_lim = convergence_order(1.0 / ns, lim)
    o_raw = convergence_order(1.0 / ns, raw)
    print(f"sound wave L1(v)/A: limited {lim} (order {o_lim:.2f}), raw {raw} (order {o_raw:.2f})")
    assert o_lim >= 1.8 and o_raw < 1.0 and np.all(lim < 0.2 * raw)


def column(ratio, n=32, t_end=1.0, **kw):
    prob = problems.get("hydrostatic", dim=2, n=n, ratio=ratio, t_end=t_end)
    res, _ = run_efg(prob, t_end=t_end, **kw)
    m = prob.measure(res.state, res.t)
    print(f"hydrostatic ratio {ratio:g} n={n} {kw}: v_rms/c_s {m['mach_rms']:.2e} at t = {res.t}, "
          f"interface moved {m['interface_displacement_dx']:.1e} dx, l1_p_rel {m['l1_p_rel']:.1e}")
    return res, m


def test_walls_hold_a_hydrostatic_column():
    # issue 19 walls: the ghost rows of fixed particles are nodes and cells like any other (the
    # box made periodic on every axis for the cells, the two walls' outer rows facing each
    # other across the wrap, eight rows from the fluid); measured v_rms/c_s 8.6e-7 at t = 1
    res, m = column(1.0)
    assert res.t == pytest.approx(1.0) and m["mach_rms"] <= 1e-4
    assert m["mach_rms"] < 5e-6                              # measured 8.6e-7
    prob = problems.get("sod", n=100, boundary="walls")
    res, _ = run_efg(prob)
    l1 = prob.errors(res.state)["rho"]
    print(f"Sod with walls n=100: L1(rho) {l1:.3e}")
    assert l1 == pytest.approx(8.48e-3, rel=0.1)


@pytest.mark.full
def test_air_on_water_ratio_10():
    # the floor: ratio 10 <= 2e-4 (disph 1.98e-4); measured 3.2e-5 (1196 steps: the
    # subzonal stiffness across the mass contrast sets the time step, scheme.py)
    res, m = column(10.0)
    assert res.t == pytest.approx(1.0) and m["mach_rms"] <= 2e-4
    assert m["mach_rms"] < 1e-4


@pytest.mark.full
def test_air_on_water_ratio_100():
    # ratio 100 runs (measured v_rms/c_s 1.17e-5 at t = 1, 11763 steps, ~15 min): without the
    # mass-contrast time-step factor it broke down at t = 0.017 (the light row above the
    # interface oscillating, u < 0 in the dense row below)
    res, m = column(100.0)
    assert res.t == pytest.approx(1.0) and m["mach_rms"] <= 1e-4


@functools.lru_cache(maxsize=None)
def sod_400():
    """Sod n = 400 with mass="lu": 600 steps (t ~ 0.22), L1 from the snapshot at t = 0.2."""
    prob = problems.get("sod", n=400)
    res, _ = run_efg(prob, mass="lu", t_end=0.3, max_steps=600, snapshots=(0.2,))
    (t, snap), = res.snapshots
    return prob, res, prob.errors(snap, t)["rho"]


def test_energy_lu_over_600_sod_steps():
    _, res, _ = sod_400()
    E = res.log["energy"]
    err = np.abs(E - E[0]).max() / E[0]
    print(f"Sod n=400, mass=lu, {res.steps} steps: max |E - E0| / E0 = {err:.2e}")
    assert res.steps == 600 and err < 1e-13


@pytest.mark.parametrize("mass", ["cg", "cg-ilu", "ilu"])
def test_energy_cg_within_100_tau(mass):
    tau = 1e-8
    prob = problems.get("sod", n=50)
    res, hist = run_efg(prob, mass=mass, tol=tau, t_end=0.2)
    E = res.log["energy"]
    err = np.abs(E - E[0]).max() / E[0]
    its = sum(h["iterations"] for h in hist) / sum(h["solves"] for h in hist)
    print(f"Sod n=50, mass={mass}, tol {tau:g}, {res.steps} steps: max |E - E0| / E0 = "
          f"{err:.2e} ({err / tau:.2f} tau), {its:.1f} iterations per solve")
    assert err < 100 * tau


# ---------------------------------------------------------------------------- contact
@pytest.mark.parametrize("dim,n,mass,frame", [(1, 48, "lu", {}), (1, 48, "cg-ilu", {}),
                                              (2, 16, "cg-ilu", {}), (2, 16, "ilu", {}),
                                              (2, 16, "lu", {"rebuild_every": 0}),
                                              (2, 16, "cg", {"frame": "total"})])
def test_moving_contact_has_no_pressure_blip(dim, n, mass, frame):
    t_end = 0.1
    prob = problems.get("contact", dim=dim, n=n, contrast=4.0, velocity=1.0)
    res, _ = run_efg(prob, mass=mass, t_end=t_end, **frame)
    m = prob.measure(res.state, t_end)
    print(f"contact {dim}D n={n} mass={mass} {frame}: blip {m['blip']:.2e}, L1(rho) {m['l1_rho']:.2e}")
    assert m["blip"] < 1e-12 and m["l1_rho"] < 1e-12


# ---------------------------------------------------------------------------- Sod
@functools.lru_cache(maxsize=None)
def sod_l1(n, **kw):
    prob = problems.get("sod", n=n)
    res, hist = run_efg(prob, **kw)
    if not kw:
        SOD_STATES[n] = res.state
    return prob.errors(res.state)["rho"], hist


SOD_STATES = {}   #: end states of sod_l1 at the default options, by n


def test_sod_1d_pinned_and_particle_lumping_worse():
    l1_400 = sod_400()[2]
    l1_100, _ = sod_l1(100)
    lumped, _ = sod_l1(100, mass="lumped")
    particle, _ = sod_l1(100, mass="particle")
    order = convergence_order(1.0 / np.array([100, 400]), np.array([l1_100, l1_400]))
    print(f"Sod 1D L1(rho): n=100 {l1_100:.3e}, 400 {l1_400:.3e} (order {order:.2f}); n=100 "
          f"lumped {lumped:.3e}, particle {particle:.3e}")
    # issue 19 (limited edge viscosity, subzonal pressures): 2.45e-3 / 8.74e-3 (issue 9:
    # 2.86e-3 / 9.70e-3; prototype 2.94e-3 at 400; ssph 5.78e-3)
    assert l1_400 == pytest.approx(2.45e-3, rel=0.1)
    assert l1_100 == pytest.approx(8.74e-3, rel=0.1)
    assert order > 0.85
    assert particle > 1.3 * l1_100 and lumped > 1.3 * l1_100


def test_sod_order_2_basis():
    # order 2 defaults to kappa = 2.5 (at 2 a point next to Sod's 8:1 spacing jump sees 2 nodes
    # for 3 coefficients); measured L1(rho) 9.42e-3 at n = 100 (order 1: 9.70e-3)
    prob = problems.get("sod", n=100)
    res, _ = run_efg(prob, order=2)
    E = res.log["energy"]
    l1 = prob.errors(res.state)["rho"]
    print(f"Sod n=100 order 2: L1(rho) {l1:.3e}, |dE|/E {abs(E[-1] - E[0]) / E[0]:.1e}")
    assert l1 == pytest.approx(9.42e-3, rel=0.1) and abs(E[-1] - E[0]) < 1e-13 * E[0]
    with pytest.raises(ValueError, match="too few nodes"):
        run_efg(problems.get("sod", n=100), order=2, kappa=2.0, max_steps=1)


def strong_shock(n, **kw):
    prob = problems.get("strong_shock", n=n)
    res, _ = run_efg(prob, **kw)
    rho_max = float(prob.reference(res.state.x, res.t)["rho"].max())
    l1 = prob.errors(res.state)["rho"]
    E = res.log["energy"]
    dE = float(np.abs(E - E[0]).max() / E[0])
    print(f"Toro 3 n={n} {kw}: L1(rho) {l1:.4f}, max rho {res.state.rho.max():.3f} (exact "
          f"{rho_max:.3f}), |dE|/E {dE:.1e}, t = {res.t}")
    return res, l1, res.state.rho.max() / rho_max, dE


def test_strong_shock_runs_with_the_subzonal_pressures():
    # issue 19: the subzonal pressures (subcells.py) resist the pairing of the post-shock
    # particles; measured n = 100: L1(rho) 0.128, max rho 1.15 x exact, |dE|/E 2e-16
    res, l1, peak, dE = strong_shock(100)
    assert res.t == pytest.approx(0.012) and l1 < 0.14 and peak < 1.2 and dE < 1e-14
    # without them the particles pair up (the saw-tooth displacement changes no D_K) until a
    # midpoint cell collapses (issue 9's measured failure, t ~ 0.003-0.007)
    with pytest.raises(ValueError, match=r"efg: particle \d+ has u="):
        run_efg(problems.get("strong_shock", n=100), hourglass=0)


@pytest.mark.slow
def test_strong_shock_200():
    # measured L1 0.0658, max rho 6.900 (1.15 x exact)
    res, l1, peak, dE = strong_shock(200)
    assert res.t == pytest.approx(0.012) and l1 <= 0.1 and peak <= 1.5 and dE < 1e-14
    assert l1 == pytest.approx(0.0658, rel=0.1)


@pytest.mark.full
def test_strong_shock_400():
    # the floor: n = 400 no breakdown, max rho <= 1.5 x exact, L1(rho) <= 0.1; measured
    # L1 0.0332, max rho 6.900 (1.15 x 5.999), |dE|/E 4e-16, 150 s (loaded machine)
    res, l1, peak, dE = strong_shock(400)
    assert res.t == pytest.approx(0.012) and l1 <= 0.1 and peak <= 1.5 and dE < 1e-14
    assert l1 == pytest.approx(0.0332, rel=0.1)
    import readme_tables as readme
    # the README headline's strong-shock column is this run (efg at its defaults)
    readme.check(l1, readme.headline_key(), "efg", readme.headline_column("strong-shock L1"))


@pytest.mark.full
def test_sod_1d_order_200_to_1600():
    ns = np.array([200, 400, 800, 1600])
    l1 = np.array([sod_l1(int(n))[0] for n in ns])
    order = convergence_order(1.0 / ns, l1)
    print("Sod 1D L1(rho):", dict(zip(ns.tolist(), l1.tolist())), f"order {order:.3f}")
    assert order >= 0.9
    # 1.47e-3 (order 0.95) before issue 19; its limited edge viscosity: 1.22e-3 (order 0.99)
    assert l1[2] == pytest.approx(1.22e-3, rel=0.1)
    # the README's efg row of the Sod table is the shocks study's quick run of these sizes
    import readme_tables as readme
    readme.check(l1[2], "Sod order", "efg", "Sod L1(rho), n = 800")
    readme.check(order, "Sod order", "efg", "Sod order", abs_tol=0.03)
    # docs/fidelity.md: the star state within 0.15% of Toro's (measured 2026-12-20 after issue
    # 19: p* 0.30304, u* 0.92765, rho*L 0.42619, rho*R 0.26551)
    from sod_star import assert_star_within
    print("efg n=800 star state", assert_star_within(SOD_STATES[800], 1.5e-3, "efg"))
    lumped, particle = sod_l1(400, mass="lumped")[0], sod_l1(400, mass="particle")[0]
    print(f"n=400: lumped {lumped:.3e}, particle {particle:.3e}")
    assert particle > 1.3 * l1[1] and lumped > 1.5 * l1[1]


@pytest.mark.parametrize("mass,most", [("cg-ilu", (10, 10)), ("ilu", (10, 2.5))])
def test_ilu_iterations_on_sod_1d_and_2d(mass, most):
    # cg-ilu: CG iterations per column solve; ilu: refinement sweeps (each one triangular pair,
    # half a CG iteration's) plus the CG iterations of a column handed on, both at tol 1e-10.
    # 1D rebuilds at every evaluation and reuses an ILU for ilu_every steps (measured 4.53
    # cg-ilu, 4.54 ilu: the stale ILU hands most columns to CG); the 2D tube's windows build
    # the ILU with Phi (measured 2.00 and 2.00: ilu's 2 sweeps cost one CG iteration)
    _, hist = sod_l1(100, mass=mass, tol=1e-10)
    its1 = sum(h["iterations"] for h in hist) / sum(h["solves"] for h in hist)
    prob = problems.get("sod", dim=2, n=40, n_cross=6)
    res, hist2 = run_efg(prob, mass=mass, tol=1e-10, t_end=0.02)
    its2 = sum(h["iterations"] for h in hist2) / sum(h["solves"] for h in hist2)
    print(f"{mass} at 1e-10: {its1:.2f} iterations per solve on Sod 1D n=100, {its2:.2f} on the "
          f"2D tube (N={prob.n_particles}, {res.steps} steps)")
    assert its1 <= most[0] and its2 <= most[1]


# ---------------------------------------------------------------------------- square
FRAMES = {"updated": {"rebuild_every": 0}, "rebuild_every=10": {}, "total": {"frame": "total"}}
#: efg's 2D settings before stop 34 (no geometric-volume pressure, the full linear viscosity
#: term): the runs measured and audited with them keep them explicitly
UNCOUPLED = {"volume_coupling": 0.0, "shear_alpha": 1.0}


def square(n, t_end, frame):
    prob = problems.get("square", n=n)
    res, hist = run_efg(prob, t_end=t_end, **FRAMES[frame])
    m = prob.measure(res.state, t_end)
    its = sum(h["iterations"] for h in hist) / max(1, sum(h["solves"] for h in hist))
    print(f"square n={n} t={t_end} frame {frame}: shape error {m['shape_error']:.2e}, blip "
          f"{m['blip']:.2e}, {its:.2f} mass-solve iterations per solve, {res.steps} steps")
    return m, its


@pytest.mark.parametrize("frame,n,t_end", [("rebuild_every=10", 24, 2.0), ("total", 24, 2.0),
                                           ("updated", 16, 0.1)])
def test_square_stays_exact(frame, n, t_end):
    # uniform pressure exerts no force on any periodic set (sum_K b_IK = 0) and the velocity
    # is zero: the square stays exactly in place whatever the density contrast
    m, its = square(n, t_end, frame)
    assert m["shape_error"] < 1e-13 and m["blip"] < 1e-12 and its <= 10


@pytest.mark.full
def test_square_exact_at_t2_updated():
    m, its = square(24, 2.0, "updated")
    assert m["shape_error"] < 1e-13 and m["blip"] < 1e-12 and its <= 10


# ---------------------------------------------------------------------------- retaken steps
def _energy(st):
    return float(st.m @ (0.5 * (st.v * st.v).sum(axis=1) + st.u))


def test_a_step_that_breaks_down_is_retaken_in_halves(monkeypatch):
    # Sod n = 100 (1D, mass lu): after a step of 6e-3, one of 1e-2 (7x the CFL step) leaves a
    # negative volume at its end state; it is retaken in halves and lands on t + dt with the
    # energy of the start (the sub-steps are ordinary steps: the identity holds in each)
    prob = problems.get("sod", n=100)
    sim = Simulation(prob, "efg")
    E0 = _energy(sim.state)
    sim.step(6e-3)
    sim.step(1e-2)
    parts = sim.scheme.history[-1]["substeps"]
    err = abs(_energy(sim.state) - E0) / E0
    print(f"retaken as {parts} sub-steps; t = {sim.t!r}; |E - E0| / E0 = {err:.2e}")
    assert parts >= 2 and abs(sim.t - 0.016) < 1e-15 and err < 1e-13
    assert (sim.state.V > 0).all() and (sim.state.u > 0).all()
    # the same two steps without retakes break down: the retake is what carried it
    monkeypatch.setattr("meshless.hydro.efg.scheme.RETRY_DEPTH", 0)
    sim = Simulation(prob, "efg")
    sim.step(6e-3)
    with pytest.raises(Breakdown, match="time step is too large"):
        sim.step(1e-2)


def test_a_step_that_still_breaks_down_is_refused_with_the_start_state():
    prob = problems.get("sod", n=100)
    sim = Simulation(prob, "efg")
    sim.step(1e-3)
    before = {k: np.array(getattr(sim.state, k)) for k in ("x", "v", "u", "V")}
    with pytest.raises(Breakdown, match=r"retaken down to dt/16") as exc:
        sim.step(1.0)
    print(exc.value)
    assert exc.value.particle is not None and exc.value.quantity in ("u", "V")
    assert sim.t == 1e-3
    for k, val in before.items():
        assert np.array_equal(getattr(sim.state, k), val), k


# ---------------------------------------------------------------------------- restart
@pytest.mark.parametrize("dim,kw", [(1, {}), (1, {"mass": "cg-ilu", "ilu_every": 3}),
                                    (2, {"rebuild_every": 4}), (2, {"frame": "total", "mass": "lu"}),
                                    (2, {"rebuild_every": 0, "mass": "cg-ilu", "ilu_every": 3}),
                                    (2, {"rebuild_every": 0, "mass": "ilu", "ilu_every": 3}),
                                    (2, {"rebuild_every": 4, "volume_coupling": 0.1})])
def test_restart_is_bitwise(tmp_path, dim, kw):
    prob = (lambda: problems.get("sod", n=40)) if dim == 1 else \
        (lambda: problems.get("sod", dim=2, n=24, n_cross=8))
    # every state array and the energy log bitwise (meshless.testing.assert_restart_bitwise)
    testing.assert_restart_bitwise(prob(), EFG(**kw), tmpdir=tmp_path, stop=lambda n: n // 2 + 1,
                                   t_end=0.02 if dim == 2 else 0.04)


# ---------------------------------------------------------------------------- Gresho
def gresho_l1(n, t_end=1.0, **kw):
    prob = problems.get("gresho", n=n)
    res, hist = run_efg(prob, t_end=t_end, **kw)
    return prob.measure(res.state, t_end)["l1_vphi"]


def test_gresho_16():
    # the 2D default since stop 34 (volume_coupling=0.1, shear_alpha=0.25; sec. 11.5): measured
    # 0.142 at 16^2; without the coupling and with the full linear viscosity term (UNCOUPLED,
    # the issue 19 defaults before it: limited viscosity, subzonal pressures k = 0.3 geometric,
    # shear trigger) 0.188 (issue 9: 0.250)
    l1 = gresho_l1(16)
    l1u = gresho_l1(16, **UNCOUPLED)
    print(f"Gresho 16^2 t=1: L1(v_phi) {l1:.4f}, uncoupled {l1u:.4f}")
    assert l1 == pytest.approx(0.142, rel=0.1)
    assert l1u == pytest.approx(0.188, rel=0.1)


@pytest.mark.full
def test_gresho_order_16_24_32():
    """The issue's floors (L1(v_phi) at 32^2 <= 0.087, ssph's; order >= 1.0 over 16..32) are met
    with the linear viscosity term at 0.25 outside compressions alone (shear_alpha=0.25 without
    the coupling, sec. 11.4): measured 0.1334 / 0.0930 / 0.0615, order 1.10. The uncoupled
    full term (the 2D default before stop 34, kept for KH 128^2, which breaks down at t = 1.33
    with 0.25 alone) gives 0.188 / 0.127 / 0.107 (order 0.81), still half issue 9's 0.1995
    (order 0.30); hourglass=0 gives 0.113 / 0.065 / 0.0525 but KH 48^2 breaks down at t = 1.31.
    The 2D default since stop 34 (both): tests/test_efg_volume_coupling.py."""
    ns = np.array([16, 24, 32])
    l1 = np.array([gresho_l1(int(n), volume_coupling=0.0, shear_alpha=0.25) for n in ns])
    order = convergence_order(1.0 / ns, l1)
    uncoupled = gresho_l1(32, **UNCOUPLED)
    print(f"Gresho t=1 L1(v_phi) shear_alpha=0.25 {dict(zip(ns.tolist(), l1.round(4).tolist()))}, "
          f"order {order:.2f}; uncoupled at 32^2: {uncoupled:.4f}")
    assert l1[-1] <= 0.087 and order >= 1.0
    assert l1[-1] == pytest.approx(0.0615, rel=0.1) and uncoupled == pytest.approx(0.107, rel=0.1)
    assert uncoupled < 0.6 * 0.1995


def kh(n, t_end=2.0, **kw):
    prob = problems.get("kh", n=n)
    res, hist = run_efg(prob, t_end=t_end, snapshots=(1.0,), **kw)
    (t1, s1), = res.snapshots
    M1 = prob.metrics["mode"](prob, s1, t1)["M"]
    E = res.log["energy"]
    dE = float(np.abs(E - E[0]).max() / E[0])
    print(f"KH McNally {n}^2 {kw}: t = {res.t}, M(1) {M1:.4f}, |dE|/E {dE:.1e}, "
          f"{sum(h['builds'] for h in hist)} builds in {res.steps} steps")
    return res, M1, dE


@pytest.mark.slow
def test_kh_24_runs_to_t2():
    # issue 19: KH runs to t = 2 (issue 9 broke down at t = 1.48 at 48^2); measured 24^2: M(1)
    # 0.0053 (0.11 of the 192^2 grid's), energy 4e-14
    res, M1, dE = kh(24)
    assert res.t == pytest.approx(2.0) and dE < 1e-11 and M1 > 0.0


@pytest.mark.full
def test_kh_48_runs_and_needs_the_subzonal_pressures():
    # measured (loaded machine, ~12 min) without the coupling and with the full linear term (the
    # 2D default before stop 34): M(1) 0.0227 (0.48 of the grid), runs to t = 2; hourglass=0
    # breaks down at t = 1.31 (u < 0)
    res, M1, dE = kh(48, **UNCOUPLED)
    assert res.t == pytest.approx(2.0) and dE < 1e-11
    with pytest.raises(ValueError, match=r"efg: particle \d+ has u="):
        kh(48, hourglass=0, **UNCOUPLED)


def kh128_to_t2(**kw):
    """KH McNally 128^2 by efg to t = 2: (result, M / M of the 192^2 pyro grid at t = 0.5, 1,
    1.5, 2 by time, max |E - E0| / E0), printed."""
    from meshless.problems import kh as kh_problem
    prob = problems.get("kh", n=128)
    res = hydro.run(prob, scheme="efg", t_end=2.0, snapshots=(0.5, 1.0, 1.5, 2.0),
                    progress=False, **kw)
    ref = kh_problem.grid_reference(192, compute=False)
    ratio = {t: prob.metrics["mode"](prob, st, t)["M"] / float(np.interp(t, ref["t"], ref["M"]))
             for t, st in res.snapshots}
    E = res.log["energy"]
    dE = float(np.abs(E - E[0]).max() / E[0])
    print(f"KH 128^2 efg {kw}: t = {res.t}, {res.steps} steps, M/grid {ratio}, |dE|/E {dE:.1e}")
    return res, ratio, dE


@pytest.mark.full
def test_kh_128_runs_to_t2_at_half_the_courant_factor():
    """Issue 19's KH 128^2 to t = 2 (docs/methods/efg-hydro.md sec. 10). At the default cfl
    (0.3) efg breaks down late in the roll-up (t = 1.569 on this path, 1.65 on the study's): a
    local mode grows beyond the RK2-average's limit. At cfl = 0.15 the same run reaches t = 2
    (measured 2026-12-21, one core, 31 min, 3827 steps): M/grid (192^2 pyro) 0.949 / 0.828 /
    0.623 / 0.517 at t = 0.5 / 1 / 1.5 / 2, the default's to 1.5 within 2%; cfl = 0.2 breaks
    down at t = 1.787, so the margin is not measured to be wide. One trajectory:
    whether the survival holds from starts moved at round-off is not measured (the M values
    before t = 1.5 are not round-off seeded)."""
    res, ratio, dE = kh128_to_t2(cfl=0.15, **UNCOUPLED)     # the 2D settings before stop 34
    assert res.t == pytest.approx(2.0) and dE < 1e-11            # measured 3.7e-13
    assert abs(ratio[1.0] - 1.0) < 0.2                      # the floor (measured 0.828)
    assert ratio[1.0] == pytest.approx(0.828, abs=0.03) and ratio[0.5] == pytest.approx(0.949, abs=0.03)


@pytest.mark.full
@pytest.mark.parametrize("frame,expected", [("rebuild_every=10", 0.0498), ("total", 0.215)])
def test_gresho_64_per_frame(frame, expected):
    """Gresho 64^2 to t = 1 in the default frame and in the total frame, from the exact start
    and from two starts moved at round-off (tests/roundoff_audit.py: perturb_roundoff, one ulp
    of the box scale, seeds 0 and 1).

    The round-off audit (docs/testing.md, 2026-12-20) found the default frame marginal: the
    exact start and seed 0 run to t = 1 (L1(v_phi) 0.0504, 0.0499), seed 1 breaks down at
    t = 0.898. So "runs" is not pinned from one start (a coin toss on another machine); what is
    robust: every start either ends within 10% of the measured L1 or breaks down late (t > 0.8;
    issue 9's broke down at t = 0.47), and at least one of the three runs to the end. The total
    frame runs from all three (0.2152, moved 2e-4)."""
    from roundoff_audit import perturb_roundoff
    outcomes = []
    for seed in (None, 0, 1):
        prob = problems.get("gresho", n=64)
        if seed is not None:
            prob = perturb_roundoff(prob, seed)
        try:
            res, _ = run_efg(prob, t_end=1.0, **FRAMES[frame], **UNCOUPLED)
        except ValueError as exc:
            outcomes.append(("failed", getattr(exc, "t", None)))
            continue
        outcomes.append(("ok", prob.measure(res.state, 1.0)["l1_vphi"]))
    print(f"Gresho 64^2 t=1 efg frame {frame}: {outcomes}")
    assert any(k == "ok" for k, _ in outcomes)
    for kind, value in outcomes:
        if kind == "ok":
            assert value == pytest.approx(expected, rel=0.1)
        else:
            assert value is not None and value > 0.8


def test_singular_phi_in_the_ilu_is_a_clear_error():
    """At 1e5 particles and SPH's 32 neighbours (benchmarks/bench_schemes.py) SuperLU's spilu
    raised a bare RuntimeError "Factor is exactly singular"; it is a ValueError naming the fix."""
    import scipy.sparse as sp
    from meshless.hydro.efg import mass as efg_mass
    phi = sp.csr_matrix(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    with pytest.raises(ValueError, match="kappa about 2"):
        efg_mass.ilu(phi)
    with pytest.raises(ValueError, match="kappa about 2"):
        efg_mass.MassSolver(phi, np.ones(3), method="lu")


def test_rebuild_shear_trigger_off_and_on():
    """``rebuild_shear`` (the face-shear rebuild trigger of the windowed frame): None switches it
    off (it raised a TypeError inside the step until stop 34), so only the window of 10 steps
    and the volume-strain trigger rebuild; a tiny threshold rebuilds the operators at every
    step of a shearing flow."""
    def builds(rs, steps=12):
        sim = Simulation(problems.get("kh", n=16), scheme=EFG(rebuild_shear=rs))
        b0 = sim.scheme._builds
        for _ in range(steps):
            sim.step(sim.dt_next)
        return sim.scheme._builds - b0
    off, tiny = builds(None), builds(1e-9)
    print(f"operator builds in 12 steps: rebuild_shear=None {off}, 1e-9 {tiny}")
    assert off <= 2 and tiny >= 11
