"""The time step and exact momentum conservation with mass-defined H (issue 12, item 1).

* ``sim.dt_next`` after one evaluation equals its formula (docs/hydro.md sec. 3, integrate.py)
  dt = C_cfl min_i h_i / v_sig,i,   h_i = H_i / 2,
  v_sig,i = max(2 c_i, max_j [c_i + c_j - beta min(w_ij, 0)]) over pairs with r < max(H_i, H_j),
  and with an external acceleration also dt <= C_cfl sqrt(h_i / |a_i|): recomputed here from
  the state by numpy pair sums, to 1e-12 (the old check sat 4x above the value);
* ``hydro.run`` takes that step: the first logged dt is ``dt_next`` of the initial state;
* ``h_from="mass"`` (Zt = m) with unequal masses: the grad-h terms f_ij = 1 - (Zt_j/Z_j) g_i
  differ per pair, and total momentum is still conserved to round-off over 100 steps (a
  wrong Zt index in the j-side term drifts it by ~1e-3).
"""
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from meshless import hydro, testing
from meshless.geometry import Box
from meshless.hydro import Simulation

#: the (Z, y) family, whose grad-h factor f_ij = 1 - (Zt_j / Z_j) g_i involves Zt
ZY_SCHEMES = ("ssph", "ssph-ac", "disph", "ydisph", "ve")


def random_problem(dim=2, n=150, seed=21, accel=None, t_end=0.05):
    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    return SimpleNamespace(box=box, x=rng.random((n, dim)), v=0.5 * rng.standard_normal((n, dim)),
                           m=(1.0 + rng.random(n)) / n, u=0.5 + rng.random(n), gamma=5.0 / 3.0,
                           fixed=None, accel=accel, rho=None, t_end=t_end, name="random")


def reference_dt(st, box, cfl, beta, accel=None):
    """C_cfl min_i h_i / v_sig,i (and the acceleration bound), h = H/2, from the state arrays."""
    x, v, c, H = st.x, st.v, st.c, st.H
    L = box.length
    tree = cKDTree(x, boxsize=L)
    vsig = 2.0 * c
    for i in range(st.n):
        j = np.array(tree.query_ball_point(x[i], H.max()))
        j = j[j != i]
        dx = x[i] - x[j]
        dx -= L * np.rint(dx / L)
        r = np.linalg.norm(dx, axis=1)
        ok = r < np.maximum(H[i], H[j])
        j, dx, r = j[ok], dx[ok], r[ok]
        w = np.sum((v[i] - v[j]) * dx, axis=1) / r
        vsig[i] = max(vsig[i], np.max(c[i] + c[j] - beta * np.minimum(w, 0.0)))
    h = 0.5 * H
    dt = cfl * h / vsig
    if accel is not None:
        an = np.linalg.norm(st.a, axis=1)
        dt = np.minimum(dt, cfl * np.sqrt(h / an))
    return float(dt.min()), vsig


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_dt_next_is_the_cfl_formula(scheme):
    sim = Simulation(random_problem(), scheme, neighbours=20, cfl=0.25, av={"beta": 1.5})
    st = sim.state
    dt, vsig = reference_dt(st, sim.box, 0.25, 1.5)
    assert np.all(vsig > 2 * st.c * 1.01)         # approaching pairs raise v_sig everywhere
    assert sim.dt_next == pytest.approx(dt, rel=1e-12)
    # the limiting particle is named correctly (its own time step is the minimum)
    k = sim.dt_limiter
    assert 0.25 * 0.5 * st.H[k] / vsig[k] == pytest.approx(dt, rel=1e-12)


@pytest.mark.parametrize("g", [2.0, 2e4])
def test_dt_next_with_external_acceleration(g):
    """Weak gravity: the CFL bound limits; strong gravity: cfl sqrt(h/|a|) limits."""
    acc = np.array([0.0, -g])
    prob = random_problem(accel=lambda x, t: np.broadcast_to(acc, x.shape))
    sim = Simulation(prob, "ssph", neighbours=20)
    st = sim.state
    dt, _ = reference_dt(st, sim.box, 0.3, 2.0, accel=True)
    dt_cfl, _ = reference_dt(st, sim.box, 0.3, 2.0)
    assert sim.dt_next == pytest.approx(dt, rel=1e-12)
    # st.a is the total acceleration: internal force / m plus the external one
    internal = Simulation(random_problem(), "ssph", neighbours=20).state.a
    assert np.allclose(st.a, internal + acc, rtol=0, atol=1e-12 * np.abs(st.a).max())
    if g < 10:
        assert dt == dt_cfl                        # the sound-speed bound limits
    else:
        assert dt < 0.5 * dt_cfl                   # the acceleration bound limits


def test_run_takes_the_cfl_step():
    prob = random_problem(t_end=1.0)
    sim = Simulation(random_problem(t_end=1.0), "disph", neighbours=20)
    res = hydro.run(prob, scheme="disph", neighbours=20, max_steps=3, progress=False)
    assert res.log["dt"][0] == sim.dt_next
    dt, _ = reference_dt(sim.state, sim.box, 0.3, 2.0)
    assert res.log["dt"][0] == pytest.approx(dt, rel=1e-12)


@pytest.mark.parametrize("scheme", ZY_SCHEMES)
def test_momentum_conserved_with_mass_defined_h(scheme):
    """Zt = m, masses spread by a factor 2, viscosity on: momentum to 1e-13 over 100 steps."""
    rng = np.random.default_rng(8)
    prob = random_problem(n=200, seed=9)
    prob.m = (1.0 + rng.random(200)) / 200
    kw = {"tol": 1e-12} if scheme == "ydisph" else {}
    sim = Simulation(prob, scheme, neighbours=32, h_from="mass", av={"balsara": True}, **kw)
    initial = sim.state.copy()
    for _ in range(100):
        sim.step(1e-3)
    drift = testing.assert_conserves([initial, sim.state], momentum=1e-13)["momentum"]
    print(f"{scheme}: h_from=mass momentum drift {drift:.3g}")
    rate, scale = sim.rates_at()
    assert abs(rate) < 1e-12 * scale
