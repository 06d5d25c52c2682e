"""Conservation by every scheme of the (Z, y) family (issue 3, "must show").

Random periodic particle sets in 2D and 3D with random velocities and internal energies, the
artificial viscosity on (alpha = 1, beta = 2 plus the Balsara factor): total momentum to
round-off over 100 steps, the semi-discrete energy rate identity, and the total-energy error
of fixed-dt runs falling ~4x when dt is halved (KDK leapfrog is second order).
"""
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import testing
from meshless.geometry import Box
from meshless.hydro import SCHEMES, Simulation

CASES = {2: dict(n=200, neighbours=32, dt=2e-3), 3: dict(n=300, neighbours=32, dt=2e-3)}
AV = {"alpha": 1.0, "beta": 2.0, "balsara": True}


def random_problem(dim, n, seed=3):
    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    return SimpleNamespace(
        box=box, x=rng.random((n, dim)), v=0.3 * rng.standard_normal((n, dim)),
        m=(1.0 + 0.5 * rng.random(n)) / n, u=1.0 + 0.5 * rng.random(n), gamma=5.0 / 3.0,
        fixed=None, accel=None, rho=None, name="random")


def options(scheme, dim):
    """Keywords of the test's simulations: its neighbour number for schemes that solve H from
    one (a scheme with its own support, e.g. efg, keeps its default), tight ydisph relaxation."""
    kw = {"tol": 1e-12} if scheme == "ydisph" else {}
    if SCHEMES[scheme].adaptive_h:
        kw["neighbours"] = CASES[dim]["neighbours"]
        kw["kernel"] = "cubic"          # the test's configuration, not the library default
    return kw


def make(scheme, dim):
    return Simulation(random_problem(dim, CASES[dim]["n"]), scheme, av=AV, **options(scheme, dim))


def energy_error(sim, dt, steps):
    """max_k |E_k - E_0| / E_0 over ``steps`` fixed steps (meshless.testing.assert_conserves)."""
    states = [sim.state.copy()]
    for _ in range(steps):
        sim.step(dt)
        states.append(sim.state.copy())
    return testing.assert_conserves(states, energy=np.inf)["energy"]


#: every scheme but efg, which needs a quasi-uniform node set (uniformly random points make its
#: MLS matrix Phi singular at kappa = 2); its momentum and energy are tested on jittered lattices
#: in tests/test_efg_hydro.py (test_momentum_every_evaluation_and_over_a_run, test_energy_*)
RANDOM_SET_SCHEMES = sorted(s for s in SCHEMES if s != "efg")
#: schemes whose step conserves the total energy exactly (no leapfrog error to measure)
EXACT_ENERGY = {"mfm"}


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("scheme", RANDOM_SET_SCHEMES)
def test_conservation(scheme, dim):
    dt = CASES[dim]["dt"]
    sim = make(scheme, dim)
    st = sim.state
    # semi-discrete energy identity at the initial state (AV acting: random velocities)
    rate, scale = sim.rates_at()
    assert scale > 0
    assert abs(rate) < 1e-12 * scale, (rate, scale)
    # the viscosity acts here: switching it off changes the heating substantially (a scheme
    # that ignores the artificial viscosity, uses_viscosity = False, e.g. mfm, is exempt)
    if SCHEMES[scheme].uses_viscosity:
        du_av = st.du.copy()
        off = Simulation(random_problem(dim, CASES[dim]["n"]), scheme, av=False,
                         **options(scheme, dim))
        assert np.linalg.norm(du_av - off.state.du) > 0.05 * np.linalg.norm(du_av)
    initial = st.copy()
    err1 = energy_error(sim, dt, 100)
    drift = testing.assert_conserves([initial, sim.state], momentum=1e-12)["momentum"]
    err2 = energy_error(make(scheme, dim), dt / 2, 200)
    print(scheme, dim, "energy errors", err1, err2, "momentum drift", drift)
    if scheme in EXACT_ENERGY:
        # the step kicks the total energy itself (mfm's conserved-variable KDK, issue 20):
        # round-off at both steps (measured 1.3e-16 / 1.3e-16 in 2D, 1.3e-16 in 3D); its
        # (v, u) leapfrog's O(dt^2) ratio is tests/test_mfm.py::test_conservation
        assert err1 < 1e-13 and err2 < 1e-13, (err1, err2)
    else:
        ratio = err1 / err2
        assert 3.0 < ratio < 5.0, (err1, err2, ratio)


def test_time_dependent_viscosity_conserves():
    """The Morris & Monaghan 1997 switch keeps momentum and the energy identity."""
    sim = Simulation(random_problem(2, 300), "disph", neighbours=32,
                     av={"switch": "mm97", "balsara": True})
    assert np.allclose(sim.state.alpha_visc, 0.1)
    initial = sim.state.copy()
    for _ in range(50):
        sim.step(2e-3)
    assert sim.state.alpha_visc.max() > 0.2      # compressions raised alpha
    assert np.all(sim.state.alpha_visc <= 1.5)
    rate, scale = sim.rates_at()
    assert abs(rate) < 1e-12 * scale
    testing.assert_conserves([initial, sim.state], momentum=1e-12)
