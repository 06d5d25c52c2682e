"""Meshless finite mass (issue 7, item 2): the "must show" list, through ``meshless.hydro``.

* conservation (2D, 3D random periodic sets as in test_hydro_conservation.py): total momentum to
  round-off over 100 steps, masses bitwise unchanged, the semi-discrete energy identity, and
  the total-energy error of the KDK leapfrog falling 3-5x when dt halves (docs/methods/mfm.md);
* the gradient (Lanson & Vila / Hopkins 2015 eq. 6) exact for linear fields on a glass;
* the sound wave: L1(v) of mfm converges at order >= 1.8 in 1D and 2D; ssph and disph do not
  (first order in 1D, stalling in 2D at a fixed neighbour number);
* Sod (n = 400): mfm's L1(rho) below ssph's; the contact at contrast 4: mfm's blip >= 5x
  smaller than ssph's; the square test (n = 24, t = 2): the measured shape errors (see the
  docstring of the square tests: the default mfm does NOT beat ssph at n = 24, it does at 48);
* Toro test 3 (n = 400): no density above 1.5x the exact maximum at 4, 5, 8, 10 neighbours;
  L1(rho) pinned.

Numbers in the asserts were measured with the defaults of docs/methods/mfm.md.
"""
import functools

import numba
import numpy as np
import pytest

from meshless import hydro, neighbors, particles, problems
from meshless.estimators import lanson_vila_gradient, partition_of_unity
from meshless.geometry import Box
from meshless.hydro import SCHEMES, Simulation
from meshless.hydro.mfm import riemann as hllc, scheme as mfm
from meshless.hydro.integrate import threads_for
from meshless.reference import riemann

from test_hydro_conservation import random_problem


# ------------------------------------------------------------------ Riemann star states
def test_exact_star_is_the_reference_solver():
    rng = np.random.default_rng(0)
    for _ in range(300):
        L = (rng.uniform(0.1, 10), rng.normal(0, 2), 10 ** rng.uniform(-3, 3))
        R = (rng.uniform(0.1, 10), rng.normal(0, 2), 10 ** rng.uniform(-3, 3))
        p, s = hllc.star(L, R, 1.4, "exact")
        pr, sr = riemann.star(L, R, 1.4)
        assert abs(p - pr) <= 1e-12 * pr and abs(s - sr) <= 1e-12 * (1 + abs(sr))


def test_hllc_star_is_consistent_and_mirror_symmetric():
    # a weak wave: HLLC's star state agrees with the exact one to second order in the jump
    for eps in (1e-2, 1e-3):
        L, R = (1.0, eps, 1.0 + eps), (1.0 - eps, 0.0, 1.0)
        pe, se = riemann.star(L, R, 5 / 3)
        ph, sh = hllc.star(L, R, 5 / 3)
        assert abs(ph - pe) < 2 * eps ** 2 and abs(sh - se) < 2 * eps ** 2
    # mirror image: (L, R) -> (R, L) with u -> -u gives the same P*, opposite S*
    L, R = (1.0, 0.3, 2.0), (0.2, -0.7, 0.5)
    p1, s1 = hllc.star(L, R, 1.4)
    p2, s2 = hllc.star((R[0], -R[1], R[2]), (L[0], -L[1], L[2]), 1.4)
    assert p1 == pytest.approx(p2, rel=1e-14) and s1 == pytest.approx(-s2, rel=1e-14)
    # a contact (equal p, u): P* = p, S* = u exactly
    assert hllc.star((4.0, 0.25, 1.0), (1.0, 0.25, 1.0), 5 / 3) == pytest.approx((1.0, 0.25))
    with pytest.raises(ValueError, match="solver"):
        hllc.star(L, R, 1.4, "roe")


# ------------------------------------------------------------------ conservation
CASES = {2: dict(n=200, dt=2e-3), 3: dict(n=300, dt=2e-3)}


def _energy_error(sim, dt, steps):
    e0 = sim.state.energy()
    dev = 0.0
    for _ in range(steps):
        sim.step(dt)
        dev = max(dev, abs(sim.state.energy() - e0))
    return dev / e0


@pytest.mark.parametrize("dim", [2, 3])
def test_conservation(dim):
    c = CASES[dim]
    sim = Simulation(random_problem(dim, c["n"]), "mfm")
    st = sim.state
    m0 = st.m.copy()
    # semi-discrete identity: sum_i m_i (v_i . a_i + du_i/dt) = -sum_ij F_E,ij = 0
    rate, scale = sim.rates_at()
    assert scale > 0 and abs(rate) < 1e-13 * scale, (rate, scale)
    p0 = st.momentum()
    pscale = float(np.sum(st.m * np.linalg.norm(st.v, axis=1)))
    err1 = _energy_error(sim, c["dt"], 100)
    drift = np.max(np.abs(sim.state.momentum() - p0)) / pscale
    assert drift <= 1e-13, drift
    assert np.array_equal(sim.state.m, m0)             # finite mass: no mass ever moves
    # the random flow is violent enough to use the Riemann solver's dissipation
    assert sim.state.thermal_energy() > np.sum(m0 * random_problem(dim, c["n"]).u) + 1e-4
    err2 = _energy_error(Simulation(random_problem(dim, c["n"]), "mfm"), c["dt"] / 2, 200)
    ratio = err1 / err2
    print(f"mfm {dim}D: momentum drift {drift:.2e}, energy error {err1:.3e} / {err2:.3e} "
          f"= {ratio:.2f}")
    # measured 3.48 (2D) and 3.81 (3D): KDK leapfrog, second order
    assert 3.0 < ratio < 5.0, (err1, err2, ratio)


def test_parallel_rows_are_race_free():
    """The same evaluation on 1 and 2 threads is bitwise identical (no cross-row writes)."""
    sim = Simulation(random_problem(2, 400), "mfm")
    st = sim.state
    outs = []
    old = numba.get_num_threads()
    try:
        for k in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(k)
            outs.append(sim.scheme.evaluate(sim, st.x, st.v, st.u, st.V, st.alpha_visc, 0.0))
    finally:
        numba.set_num_threads(old)
    for key in ("F", "dU", "vsig", "rho"):
        assert np.array_equal(getattr(outs[0], key), getattr(outs[1], key)), key


# ------------------------------------------------------------------ gradient
@functools.lru_cache(maxsize=None)
def _glass(dim, n):
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    with threads_for(n):                 # small sets: one thread (a parallel region costs ms)
        return particles.glass(n, box, seed=2), box


@pytest.mark.parametrize("dim,n", [(2, 400), (3, 1000)])
def test_gradient_reproduces_linear_fields_on_a_glass(dim, n):
    x, box = _glass(dim, n)
    ngb = SCHEMES["mfm"].default_neighbours[dim]
    H = neighbors.adaptive_H(x, ngb, box=box)
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3, dim))
    f = x @ a.T + np.array([0.3, -1.0, 2.0])          # three linear fields
    # interior particles (the fields are not periodic): support away from the box faces
    inner = np.all((x > H.max()) & (x < 1.0 - H.max()), axis=1)
    g = mfm.gradients(x, H, f, box=box)
    assert inner.sum() > n // 8
    err = np.max(np.abs(g[inner] - a[None, :, :]))
    print(f"{dim}D glass: max |grad f - a| = {err:.2e} on {inner.sum()} interior particles")
    assert err < 1e-12 * np.abs(a).max()
    # the same estimator as meshless.estimators (Hopkins 2015 eqs. 5-6 with psi = W / omega)
    pl = neighbors.pairs(x, H, box=box, mode="gather")
    ref = lanson_vila_gradient(pl, f, partition_of_unity(pl, H))
    assert np.max(np.abs(g - ref)) < 1e-10 * np.abs(a).max()
    # well conditioned: no regularisation touched these matrices
    omega, fgh, B, ncond, lam = mfm.geometry(x, H, pl.indptr, pl.indices, box, 0)
    assert np.all(lam == 0) and ncond.max() < 10


# ------------------------------------------------------------------ sound wave
def wave_errors(scheme, dim, sizes, **kw):
    out = []
    for n in sizes:
        prob = problems.get("soundwave", dim=dim, n=n)
        res = hydro.run(prob, scheme=scheme, progress=False, **kw)
        out.append(prob.measure(res.state)["l1_v_rel"])
    return np.array(out)


def order(sizes, errs):
    return -np.polyfit(np.log(sizes), np.log(errs), 1)[0]


def test_soundwave_second_order_1d():
    sizes = (64, 128, 256)
    e = wave_errors("mfm", 1, sizes)
    q = order(sizes, e)
    print(f"mfm 1D sound wave L1(v)/A {e}, order {q:.2f}")      # measured 1.93
    assert q >= 1.8
    assert e[-1] < 7e-4                                       # measured 5.40e-4


def test_soundwave_second_order_2d():
    sizes = (16, 24, 32)
    e = wave_errors("mfm", 2, sizes)
    q = order(sizes, e)
    print(f"mfm 2D sound wave L1(v)/A {e}, order {q:.2f}")      # measured 1.86
    assert q >= 1.8


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_soundwave_sph_first_order_in_1d(scheme):
    """SPH with its constant alpha = 1 viscosity damps the wave at first order (measured 0.98
    ssph, 1.03 disph over 64..256)."""
    sizes = (64, 128, 256)
    q = order(sizes, wave_errors(scheme, 1, sizes))
    print(f"{scheme} 1D sound wave order {q:.2f}")
    assert 0.8 < q < 1.2


@pytest.mark.slow
@pytest.mark.parametrize("scheme,lo,hi", [("mfm", 1.8, 2.2), ("ssph", 0.0, 0.8),
                                          ("disph", 0.0, 0.8)])
def test_soundwave_orders_2d_slow(scheme, lo, hi):
    """2D at 16, 32, 64 per side: mfm measured 1.85; ssph 0.45 and disph 0.45 (stalling)."""
    sizes = (16, 32, 64)
    e = wave_errors(scheme, 2, sizes)
    q = order(sizes, e)
    print(f"{scheme} 2D sound wave L1(v)/A {e}, order {q:.2f}")
    assert lo <= q <= hi


@pytest.mark.slow
def test_soundwave_second_order_1d_fine():
    sizes = (256, 512, 1024)
    q = order(sizes, wave_errors("mfm", 1, sizes))
    assert q >= 1.9


def test_first_order_reconstruction_is_first_order():
    """Without the linear reconstruction the same scheme is a first-order Godunov method."""
    sizes = (64, 128, 256)
    q = order(sizes, wave_errors("mfm", 1, sizes, reconstruction="constant"))
    print(f"mfm (constant reconstruction) 1D sound wave order {q:.2f}")
    assert 0.8 < q < 1.3


# ------------------------------------------------------------------ shocks and contacts
@functools.lru_cache(maxsize=None)
def measure(name, scheme, t_end=None, neighbours=None, **pkw):
    prob = problems.get(name, **pkw)
    res = hydro.run(prob, scheme=scheme, t_end=t_end, neighbours=neighbours, progress=False)
    m = prob.measure(res.state, t=t_end)
    m["rho_max"] = float(res.state.rho.max())
    return m


def test_sod_mfm_below_ssph():
    s, f = measure("sod", "ssph", n=400), measure("sod", "mfm", n=400)
    print(f"Sod n=400 L1(rho): ssph {s['l1_rho']:.3e}, mfm {f['l1_rho']:.3e}")
    assert f["l1_rho"] < s["l1_rho"]
    assert f["l1_rho"] == pytest.approx(2.92e-3, rel=0.1)


def test_contact_blip_five_times_smaller_than_ssph():
    kw = dict(dim=1, n=200, contrast=4)
    s, f = measure("contact", "ssph", 0.5, **kw), measure("contact", "mfm", 0.5, **kw)
    print(f"contact contrast 4 t=0.5: blip ssph {s['blip']:.3f}, mfm {f['blip']:.3f}")
    assert s["blip"] > 0.4                                   # measured 0.510
    assert 5 * f["blip"] <= s["blip"]                        # measured 0.062
    assert f["blip"] == pytest.approx(0.062, rel=0.1)


def test_square_shape_error_n24():
    """The square test at n = 24, t = 2 (measured: ssph 0.227, mfm 0.271, mfm with the entropic
    energy switch 0.173). At this resolution the default (Riemann) energy flux of MFM diffuses
    entropy across the contact during the start-up transient (the kernel-smoothed density is out
    of pressure equilibrium at t = 0), so its shape error is NOT below ssph's; the entropic
    switch of GIZMO (``entropic_below=0.5``) is, at the price of the 1D contact blip
    (docs/methods/mfm.md, "energy"); at n = 48 the default mfm is below ssph (slow tests)."""
    f = measure("square", "mfm", 2.0, n=24)["shape_error"]
    print(f"square n=24 t=2 shape error: mfm {f:.4f}")
    assert f == pytest.approx(0.271, rel=0.1)


@pytest.mark.slow
def test_square_entropic_switch_below_ssph_n24():
    prob = problems.get("square", n=24)
    res = hydro.run(prob, scheme="mfm", t_end=2.0, progress=False, entropic_below=0.5)
    e = prob.measure(res.state, t=2.0)["shape_error"]
    s = measure("square", "ssph", 2.0, n=24)["shape_error"]
    print(f"square n=24 t=2 shape error: mfm entropic {e:.4f}, ssph {s:.4f}")
    assert e < s and e == pytest.approx(0.173, rel=0.1)


@pytest.mark.slow
def test_contact_blip_entropic_switch():
    """The price of the entropic switch: the 1D contact keeps an SPH-size blip (measured 0.576)."""
    prob = problems.get("contact", dim=1, n=200, contrast=4)
    res = hydro.run(prob, scheme="mfm", t_end=0.5, progress=False, entropic_below=0.5)
    assert prob.measure(res.state, t=0.5)["blip"] == pytest.approx(0.576, rel=0.1)


@pytest.mark.parametrize("n,mfm_below", [pytest.param(24, False, marks=pytest.mark.slow),
                                         pytest.param(48, True, marks=pytest.mark.full)])
def test_square_against_ssph(n, mfm_below):
    """Measured shape errors at t = 2: n = 24 ssph 0.227, mfm 0.271; n = 48 ssph 0.167,
    mfm 0.153 (mfm's error falls faster with resolution)."""
    s = measure("square", "ssph", 2.0, n=n)["shape_error"]
    f = measure("square", "mfm", 2.0, n=n)["shape_error"]
    print(f"square n={n} t=2: ssph {s:.4f}, mfm {f:.4f}")
    assert (f < s) == mfm_below


def test_strong_shock_default():
    m = measure("strong_shock", "mfm", n=400)
    print(f"Toro 3 n=400 mfm: max rho {m['rho_max']:.3f}, L1(rho) {m['l1_rho']:.4f}")
    assert m["rho_max"] < 1.5 * 6.0
    assert m["l1_rho"] == pytest.approx(0.0641, rel=0.1)


@pytest.mark.parametrize("ngb", [5, 8, 10])
def test_strong_shock_no_density_spike_n200(ngb):
    m = measure("strong_shock", "mfm", neighbours=ngb, n=200)
    print(f"Toro 3 n=200 mfm at {ngb} neighbours: max rho {m['rho_max']:.3f}, L1 {m['l1_rho']:.4f}")
    assert m["rho_max"] < 1.5 * 6.0


@pytest.mark.slow
@pytest.mark.parametrize("ngb,l1", [(4, 0.0641), (5, 0.0630), (8, 0.0975), (10, 0.109)])
def test_strong_shock_n400(ngb, l1):
    m = measure("strong_shock", "mfm", neighbours=ngb, n=400)
    assert m["rho_max"] < 1.5 * 6.0
    assert m["l1_rho"] == pytest.approx(l1, rel=0.1)
    if ngb == SCHEMES["mfm"].default_neighbours[1]:
        import readme_tables as readme
        # the README headline's strong-shock column is mfm at its 1D default
        readme.check(m["l1_rho"], readme.headline_key(), "mfm",
                     readme.headline_column("strong-shock L1"))


# ------------------------------------------------------------------ interface
def test_output_is_the_partition_of_unity_volume():
    prob = problems.get("soundwave", dim=2, n=16)
    res = hydro.run(prob, scheme="mfm", progress=False, max_steps=3)
    st = res.state
    pl = neighbors.pairs(st.x, st.H, box=prob.box, mode="gather")
    _, omega = partition_of_unity(pl, st.H, return_omega=True)
    np.testing.assert_allclose(st.V, 1.0 / omega, rtol=1e-13)
    np.testing.assert_allclose(st.rho, st.m * omega, rtol=1e-13)
    np.testing.assert_allclose(st.p, (prob.gamma - 1) * st.rho * st.u, rtol=1e-14)


@pytest.mark.parametrize("kw,match", [
    (dict(riemann="roe"), "riemann"), (dict(psi1=-1.0), "psi1"),
    (dict(cell_reach=0.0), "cell_reach"), (dict(cond_max=0.5), "cond_max"),
    (dict(face="centroid"), "face"), (dict(reconstruction="quadratic"), "reconstruction"),
    (dict(entropic_below=-1.0), "entropic_below"),
    (dict(limitr=True), "no parameter"),
])
def test_bad_parameters_name_the_value(kw, match):
    with pytest.raises(ValueError, match=match):
        SCHEMES["mfm"](**kw)


def test_exact_solver_option_runs_and_agrees():
    a = measure("sod", "mfm", n=200)
    prob = problems.get("sod", n=200)
    res = hydro.run(prob, scheme="mfm", progress=False, riemann="exact")
    b = prob.measure(res.state)
    assert b["l1_rho"] == pytest.approx(a["l1_rho"], rel=0.1)
