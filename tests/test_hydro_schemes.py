"""The (Z, y) kernel and the schemes: grad-h consistency, scheme identities, K V = 1 conditioning."""
from types import SimpleNamespace

import numpy as np
import pytest

from meshless.geometry import Box
from meshless.hydro import IdealGas, Simulation, implicit_volume
from meshless.hydro.sph import schemes as sch
from meshless.hydro import scheme as hydro_scheme


def random_problem(dim=2, n=200, seed=5, equal_mass=False):
    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    m = np.full(n, 1.0 / n) if equal_mass else (1.0 + rng.random(n)) / n
    return SimpleNamespace(box=box, x=rng.random((n, dim)), v=0.3 * rng.standard_normal((n, dim)),
                           m=m, u=1.0 + 0.5 * rng.random(n), gamma=1.4, fixed=None, accel=None,
                           rho=None, name="random")


def fd_rates(sim, eps=1e-6):
    """d(Z_i / y_i)/dt at fixed Z and dH_i/dt by central differences along x + eps v."""
    st = sim.state
    x0, v, u, H0 = st.x.copy(), st.v.copy(), st.u.copy(), st.H.copy()
    Vs, Hs = [], []
    for s in (1.0, -1.0):
        st.H = H0.copy()
        sim.evaluate(sim.box.wrap(x0 + s * eps * v), v, u, st.V, st.alpha_visc, 0.0)
        Vs.append(st.Z / st.y)
        Hs.append(st.H.copy())
    st.H = H0
    sim.evaluate(x0, v, u, st.V, st.alpha_visc, 0.0)
    return (Vs[0] - Vs[1]) / (2 * eps), (Hs[0] - Hs[1]) / (2 * eps)


@pytest.mark.parametrize("scheme,h_from", [("ssph", "number"), ("ssph", "mass"), ("disph", "number"),
                                           ("ydisph", "number")])
def test_grad_h_volume_rate_matches_finite_differences(scheme, h_from):
    """dV_i/dt = -(Z_i/y_i^2) sum_j Z_j f_ij v_ij.grad W_ij(H_i) is the true rate with H(x)."""
    kw = {"alpha": 1.0} if scheme == "ydisph" else {}
    sim = Simulation(random_problem(), scheme, neighbours=20, av=False, h_from=h_from, **kw)
    dV, dH = sim.state.dV.copy(), sim.state.dH.copy()
    fd, fdH = fd_rates(sim)
    err = np.max(np.abs(dV - fd)) / np.max(np.abs(fd))
    assert err < 1e-6, err
    # the H rate used as the next Newton start is the true dH/dt too
    assert np.max(np.abs(dH - fdH)) < 1e-6 * np.max(np.abs(fdH))
    # without the grad-h factor the rate is wrong at the percent level: the test can fail
    g = sim.state.Z * 0.0
    from meshless.hydro.sph.volume_element import forces
    st = sim.state
    _, _, dV0, _, _ = forces(st.x, st.v, st.m, st.u, st.H, st.Z, sim.Zt, g, st.y, st.p, st.rho, st.c,
                          st.alpha_visc * 0, sim.pairs, sim.box, sim.kid)
    assert np.max(np.abs(dV0 - fd)) / np.max(np.abs(fd)) > 100 * err


def test_ssph_reduces_to_springel_hernquist():
    """Z = Zt = m: f_ij = [1 + H_i/(d rho_i) drho_i/dH]^-1 for every j (SH02 eq. 8)."""
    sim = Simulation(random_problem(), "ssph", neighbours=20, h_from="mass")
    st = sim.state
    s = sim.sums(st.x, st.v, st.m)
    g = sim.grad_h(s)
    f_sh02 = 1.0 / (1.0 + st.H / (2 * s["y"]) * s["dy"])
    # f_ij = 1 - (Zt_j / Z_j) g_i = 1 - g_i
    assert np.allclose(1.0 - g, f_sh02, rtol=1e-13, atol=0)
    # and ssph with number-density H equals it for equal masses
    a = Simulation(random_problem(equal_mass=True), "ssph", neighbours=20, h_from="mass").state
    b = Simulation(random_problem(equal_mass=True), "ssph", neighbours=20, h_from="number").state
    assert np.allclose(a.a, b.a, rtol=1e-9, atol=1e-9 * np.abs(a.a).max())


def test_ydisph_alpha_one_is_disph_bitwise():
    runs = {}
    for name, kw in (("disph", {}), ("ydisph", {"alpha": 1.0})):
        sim = Simulation(random_problem(), name, neighbours=20, **kw)
        for _ in range(15):
            sim.step(2e-3)
        runs[name] = sim
    for k in ("x", "v", "u", "H", "Z", "y"):
        assert np.array_equal(getattr(runs["disph"].state, k), getattr(runs["ydisph"].state, k)), k
    assert runs["ydisph"].last["iterations"] == 1


def test_ydisph_relaxation_converges_to_fixed_point():
    """y_i = sum_j Z_j W_ij with Z = E y^(1 - 1/alpha), so p = y^(1/alpha) = E y / Z."""
    sim = Simulation(random_problem(), "ydisph", neighbours=20, alpha=0.5, tol=1e-12)
    st = sim.state
    E = (sim.gamma - 1) * st.m * st.u
    assert sim.last["residual"] < 1e-12
    assert 2 <= sim.last["iterations"] < 200
    assert np.allclose(st.Z, E * st.y ** (1 - 1 / 0.5), rtol=1e-10)
    assert np.allclose(st.p, st.y ** 2, rtol=1e-10)
    y = sim.sums(st.x, st.v, st.Z)["y"]
    assert np.array_equal(y, st.y)       # y is exactly the sum of the Z it is used with
    # smaller alpha: slower relaxation (the volume-element limit is ill-conditioned)
    it = {a: Simulation(random_problem(), "ydisph", neighbours=20, alpha=a, tol=1e-10).last["iterations"]
          for a in (0.8, 0.3)}
    assert it[0.3] > it[0.8]


def test_ydisph_tol_halves_the_passes_on_a_shock_but_not_below_a_sound_wave():
    """ydisph's tol (YDISPH docstring, docs/hydro.md "The tolerance"): on a Sod tube tol = 1e-6
    needs at most 0.65 of the passes of the default 1e-10 (with the Chebyshev default, n = 180
    to t = 0.1: 7.30 against 12.56; plain relaxation on 720 particles: 9.2 against 17.3) and
    moves L1(rho) by less than 1e-5 of itself (measured 3e-7), the energy error not at all (the
    energy identity holds at any iterate); but the sound wave of relative amplitude 1e-6 sees
    the algebraic error: its 2D order moves by more than 0.1 at 1e-6 (measured 1.295 -> 1.525
    with Chebyshev, -> 1.718 plain) and by less than 0.01 at 1e-8 (1.2952), which is why the
    default is 1e-10. Those claims are for warm="last" (the warm start they were measured
    with). The predicted warm start (the default since 2026-12-21) starts so close to the fixed
    point of a linear wave that tol = 1e-6 moves the order by 0.024 only (1.2950 -> 1.3186):
    asserted below 0.05."""
    from meshless import problems
    from meshless.hydro.scheme import make
    from meshless.testing import conformance
    prob = problems.get("sod", n=180)
    sims = {tol: Simulation(prob, "ydisph", warm="last", **({} if tol is None else {"tol": tol}))
            for tol in (None, 1e-6)}
    for sim in sims.values():
        sim.advance_to(0.1)
    its = {k: float(np.mean(sim.log["iterations"])) for k, sim in sims.items()}
    l1 = {k: prob.errors(sim.output_state(), t=sim.t)["rho"] for k, sim in sims.items()}
    dE = {k: abs(sim.log["energy"][-1] / sim.log["energy"][0] - 1.0) for k, sim in sims.items()}
    print(f"ydisph Sod n=180 t=0.1: iterations {its}, L1(rho) {l1}, |dE|/E {dE}")
    assert sims[None].scheme.params["tol"] == 1e-10
    assert its[1e-6] <= 0.65 * its[None]
    assert abs(l1[1e-6] / l1[None] - 1.0) < 1e-5
    assert dE[1e-6] == pytest.approx(dE[None], rel=1e-3)
    def order(tol, warm):
        sch = make("ydisph", tol=tol, warm=warm)
        return conformance(sch, properties=["soundwave_2d"])["soundwave_2d"].measured
    q = {tol: order(tol, "last") for tol in (1e-10, 1e-8, 1e-6)}
    print(f"ydisph 2D sound-wave order by tol (warm='last'): {q}")
    assert abs(q[1e-8] - q[1e-10]) < 0.01 and abs(q[1e-6] - q[1e-10]) > 0.1
    q6 = order(1e-6, "predict")
    print(f"  warm='predict' at tol 1e-6: {q6}")
    assert abs(q6 - q[1e-10]) < 0.05


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.8])
def test_ydisph_chebyshev_fewer_passes_same_fixed_point(alpha):
    """The Chebyshev semi-iteration (YDISPH docstring; Varga 1962 ch. 5) reaches the fixed
    point of the plain optimal-step relaxation (Z to 1e-9 at tol 1e-12) in fewer passes, from a
    cold start and warm-started along a Sod run (measured 720 particles: 17.30 -> 12.14 a step),
    with the same L1(rho) to 1e-9; alpha = 1 stays plain (sigma = 0: DISPH bitwise, tested
    above)."""
    runs = {c: Simulation(random_problem(), "ydisph", neighbours=20, alpha=alpha, tol=1e-12,
                          chebyshev=c) for c in (False, True)}
    its = {c: r.last["iterations"] for c, r in runs.items()}
    print(f"ydisph alpha={alpha} cold start: iterations plain {its[False]}, chebyshev {its[True]}")
    # the warm-started part with the warm start it was measured with (warm="last"; the
    # predicted start leaves fewer passes for either to save: test_ydisph_warm_start_predictor)
    assert its[True] < its[False]
    assert np.allclose(runs[True].state.Z, runs[False].state.Z, rtol=1e-9, atol=0)
    from meshless import problems
    prob = problems.get("sod", n=180)
    sod = {c: Simulation(prob, "ydisph", alpha=alpha, chebyshev=c, warm="last")
           for c in (False, True)}
    for sim in sod.values():
        sim.advance_to(0.1)
    warm = {c: float(np.mean(sim.log["iterations"])) for c, sim in sod.items()}
    l1 = {c: prob.errors(sim.output_state(), t=sim.t)["rho"] for c, sim in sod.items()}
    print(f"  Sod n=180 to t=0.1: iterations a step plain {warm[False]:.2f}, chebyshev "
          f"{warm[True]:.2f}; L1(rho) {l1}")
    assert warm[True] <= 0.9 * warm[False]
    assert l1[True] == pytest.approx(l1[False], rel=1e-9)
    with pytest.raises(ValueError, match=r"chebyshev='yes' must be True or False"):
        Simulation(random_problem(), "ydisph", neighbours=20, chebyshev="yes")


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_ydisph_relaxation_pass_from_stored_weights_is_bitwise(dim):
    """ydisph's relaxation passes after the first sum Z_j w_ij from the kernel values the first
    pass stored (``_density`` mode 0 with the buffer, then mode -1): bitwise the y of a pass
    that evaluates the kernel, on a Verlet list with a skin (pairs outside H_i store 0) and for
    a Z the stored pass never saw."""
    from meshless import kernels, neighbors
    from meshless.hydro.sph.volume_element import _box_arrays, _density
    rng = np.random.default_rng(dim)
    n = {1: 60, 2: 300, 3: 600}[dim]
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    x = rng.random((n, dim))
    H = (12.0 / n) ** (1.0 / dim) * rng.uniform(0.8, 1.3, n)
    pl = neighbors.pairs(x, 1.3 * H, box=box, mode="symmetric", geometry=False)
    L, per = _box_arrays(box, dim)
    kid = kernels.kernel_id("wendland_c4")
    v = np.zeros((n, dim))
    Z1, Z2 = rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
    s = [np.empty(n) for _ in range(7)]

    def y_of(Z, mode, store):
        y = np.empty(n)
        _density(x, v, H, Z, Z, Z, pl.indptr, pl.indices, L, per, kid, mode, y, *s[1:], store)
        return y

    buf = np.full(pl.npairs, np.nan)
    first = y_of(Z1, 0, buf)
    assert np.array_equal(first, y_of(Z1, 0, np.empty(0)))     # storing changes nothing
    assert np.mean(buf == 0.0) > 0.2                             # the skin: stored zeros
    for Z in (Z1, Z2):
        assert np.array_equal(y_of(Z, -1, buf), y_of(Z, 0, np.empty(0)))
    # the last pass (modes 3, 4 = 1, 2 from the stored w and w'): with room for both in the
    # buffer, a mode 0 pass stores w' too, and every sum of the last pass (y, dy/dH, yt, dyt/dH,
    # the mass density, div v, |curl v|) and the w' it leaves for the force pass are bitwise
    # those of an evaluating pass, for a Z the first pass never saw
    v = rng.standard_normal((n, dim))
    two = np.full(2 * pl.npairs, np.nan)
    assert np.array_equal(y_of(Z1, 0, two), first)
    for mode in (1, 2):
        ref = [np.empty(n) for _ in range(7)]
        got = [np.empty(n) for _ in range(7)]
        dw_ref, dw_got = np.empty(pl.npairs), two.copy()
        _density(x, v, H, Z2, Z1, Z1, pl.indptr, pl.indices, L, per, kid, mode, *ref, dw_ref)
        _density(x, v, H, Z2, Z1, Z1, pl.indptr, pl.indices, L, per, kid, mode + 2, *got, dw_got)
        written = (0, 1, 2, 3, 6) if mode == 1 else range(7)     # y dy yt dyt [div curl] ym
        for k in written:
            assert np.array_equal(ref[k], got[k]), (mode, k)
        assert np.array_equal(dw_ref, dw_got[:pl.npairs])

@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.8])
def test_ydisph_warm_start_predictor(alpha):
    """warm="predict" (flavour.warm_scale: the local fixed point Z ~ E^alpha n^(alpha - 1)
    with H^d n fixed by the H solve) starts each evaluation closer to the fixed point than
    warm="last" (Z/E of the last step): fewer passes along a Sod run and a 2D Gresho run, the
    same states to the tolerance, both engines bitwise the same. Measured 2026-12-21 at alpha
    0.5: Sod 720 to t = 0.15 12.19 -> 10.37 passes a step, KH 32^2 10.95 -> 9.55, Gresho 32^2
    10.45 -> 8.94 (docs/hydro.md "What the warm start leaves"); the evaluation at t = 0 is
    cold in both (Z^0 = E)."""
    from meshless import problems
    for prob, t in ((problems.get("sod", n=180), 0.1), (problems.get("gresho", n=16), 0.2)):
        sims = {}
        for warm in ("last", "predict"):
            for engine in ("python", "compiled"):
                sim = Simulation(prob, "ydisph", alpha=alpha, warm=warm, engine=engine)
                sim.advance_to(t)
                sims[warm, engine] = sim
        its = {w: np.asarray(sims[w, "python"].log["iterations"]) for w in ("last", "predict")}
        print(f"ydisph alpha={alpha} {prob.name}: passes a step last {its['last'].mean():.2f}, "
              f"predict {its['predict'].mean():.2f}")
        assert its["predict"].mean() <= 0.95 * its["last"].mean()
        for w in ("last", "predict"):
            a, b = sims[w, "python"].state, sims[w, "compiled"].state
            for k in ("x", "v", "u", "Z", "y"):
                assert np.array_equal(getattr(a, k), getattr(b, k)), (w, k)
        a, b = sims["last", "python"].state, sims["predict", "python"].state
        assert np.allclose(a.Z, b.Z, rtol=1e-8, atol=0) and np.allclose(a.x, b.x, rtol=0,
                                                                          atol=1e-9)
    with pytest.raises(ValueError, match=r"warm='first' must be 'predict'"):
        Simulation(random_problem(), "ydisph", neighbours=20, warm="first")


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.8])
def test_ydisph_optimal_relaxation_step(alpha):
    """The default step w = 2 / (1 + alpha) (YDISPH docstring: Richardson's optimal step for a
    spectrum in [alpha, 1]) reaches the same fixed point as w = 1 (to the tolerance) in fewer
    iterations. If the slowest mode had kernel response 0 (s = alpha), the rates would be
    (1 - alpha)/(1 + alpha) and 1 - alpha, the counts in the ratio
    ln(1 - alpha) / ln((1 - alpha)/(1 + alpha)) = 0.58 / 0.63 / 0.73 for alpha = 0.3 / 0.5 / 0.8;
    the particle-scale modes keep some response, so the gain is smaller: measured 2026-12-20
    from this cold start 46/70 = 0.66, 27/37 = 0.73, 14/16 = 0.875 (and warm-started steps:
    Sod 720 21.3 -> 17.4 iterations, 2D KH 32^2 18.6 -> 14.0, Gresho 32^2 19.4 -> 13.1).
    Asserted: fewer iterations at every alpha, at most 0.8 of w = 1's for alpha <= 0.5, the
    same Z to 1e-9. A step w >= 2 diverges and is refused."""
    runs = {w: Simulation(random_problem(), "ydisph", neighbours=20, alpha=alpha, tol=1e-12,
                          relax=w) for w in (1.0, None)}
    its = {w: r.last["iterations"] for w, r in runs.items()}
    print(f"ydisph alpha={alpha}: iterations w=1 {its[1.0]}, w=2/(1+alpha) {its[None]}")
    assert runs[None].scheme.relax == pytest.approx(2 / (1 + alpha))
    assert its[None] < its[1.0]
    if alpha <= 0.5:
        assert its[None] <= 0.8 * its[1.0]
    assert np.allclose(runs[None].state.Z, runs[1.0].state.Z, rtol=1e-9, atol=0)
    with pytest.raises(ValueError, match=r"relax=2\.0 must be in \(0, 2\)"):
        Simulation(random_problem(), "ydisph", neighbours=20, relax=2.0)
    with pytest.raises(ValueError, match=r"relax='fast' must be in \(0, 2\)"):
        Simulation(random_problem(), "ydisph", neighbours=20, relax="fast")


def test_ve_first_law_per_particle():
    """ve: m_i du_i/dt = -p_i dV_i/dt exactly (no viscosity), and V drifts from sum V W = 1."""
    sim = Simulation(random_problem(), "ve", neighbours=20, av=False)
    st = sim.state
    assert np.allclose(st.m * st.du, -st.p * st.dV, rtol=1e-12, atol=1e-14 * np.abs(st.m * st.du).max())
    # on a lattice the Shepard start satisfies sum_j V_j W_ij = 1; nothing keeps it there
    g = (np.arange(14) + 0.5) / 14
    lat = random_problem(n=196)
    lat.x = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    sim = Simulation(lat, "ve", neighbours=20)
    assert sim.last["constraint"] < 1e-12
    for _ in range(20):
        sim.step(2e-3)
    assert sim.last["constraint"] > 1e-3


def test_conductivity_diffuses_u_and_conserves_energy():
    """Price 2008 AC at rest: heat flows from hot to cold, sum_i m_i du_i = 0."""
    n = 64
    box = Box([0.0], [1.0], periodic=True)
    x = ((np.arange(n) + 0.5) / n)[:, None]
    u = np.where(x[:, 0] < 0.5, 2.0, 1.0)
    prob = SimpleNamespace(box=box, x=x, v=np.zeros((n, 1)), m=np.full(n, 1.0 / n), u=u,
                           gamma=1.4, fixed=None, accel=None, rho=None)
    plain = Simulation(prob, "ssph").state
    ac = Simulation(prob, "ssph-ac").state
    assert np.all(plain.du == 0.0)
    hot_edge = np.argmin(np.abs(x[:, 0] - (0.5 - 0.5 / n)))
    cold_edge = hot_edge + 1
    assert ac.du[hot_edge] < 0 < ac.du[cold_edge]
    assert abs(np.sum(ac.m * ac.du)) < 1e-13 * np.sum(ac.m * np.abs(ac.du))
    assert np.all(ac.du[(x[:, 0] > 0.1) & (x[:, 0] < 0.4)] == 0.0)


def test_implicit_volume_ill_conditioned_for_cubic_on_lattice():
    """K V = 1 on a 1D lattice with H = 4 spacings: the cubic's transform zero makes K singular."""
    n = 64
    box = Box([0.0], [1.0], periodic=True)
    x = ((np.arange(n) + 0.5) / n)[:, None]
    cubic = implicit_volume(x, 4.0 / n, box=box, kernel="cubic")
    wend = implicit_volume(x, 4.0 / n, box=box, kernel="wendland_c2")
    assert cubic.cond > 1e12
    assert wend.cond < 1e3
    assert wend.negative == 0 and np.ptp(wend.V) < 1e-12 * wend.V.mean()   # uniform volumes
    # off the resonance the cubic is fine
    assert implicit_volume(x, 2.0 / n, box=box, kernel="cubic").cond < 10
    # on a random set the solve gives negative volumes: the talk's "does this work? NO"
    rnd = random_problem(n=200)
    sol = implicit_volume(rnd.x, 0.2, box=rnd.box, kernel="cubic")
    assert sol.negative > 10 and sol.residual < 1e-8
    with pytest.raises(ValueError, match="ill-conditioned"):
        Simulation(rnd, "ve", neighbours=20, v_init="solve")
    # large-N path: 1-norm estimate
    est = implicit_volume(x, 3.0 / n, box=box, kernel="cubic", method="onenormest")
    assert est.method == "onenormest" and 10 < est.cond < 1e3


def test_unknown_names_raise():
    with pytest.raises(ValueError, match="unknown scheme"):
        hydro_scheme.make("nope")
    with pytest.raises(ValueError, match="has no parameter"):
        hydro_scheme.make("ssph", alpha=0.5)
    with pytest.raises(ValueError, match="gamma"):
        IdealGas(1.0)
