"""hydro.run: snapshots, bitwise checkpoint/restart, errors, walls, external acceleration, CLI."""
import argparse
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import hydro, io, problems, testing
from meshless.geometry import Box


def random_problem(dim=2, n=150, seed=7, t_end=0.05):
    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    return SimpleNamespace(box=box, x=rng.random((n, dim)), v=0.2 * rng.standard_normal((n, dim)),
                           m=np.full(n, 1.0 / n), u=1.0 + 0.5 * rng.random(n), gamma=5 / 3,
                           t_end=t_end, fixed=None, accel=None, rho=None, name="random")


def test_result_interface_and_snapshots():
    res = hydro.run(random_problem(), scheme="disph", neighbours=20, snapshots=(0.0, 0.02, 0.05),
                    progress=False)
    assert res.t == 0.05 and res.steps == len(res.log["dt"]) > 5
    assert [t for t, _ in res.snapshots] == [0.0, 0.02, 0.05]
    for k in ("x", "v", "m", "u", "rho", "p"):
        assert getattr(res.state, k).shape[0] == 150
    assert np.allclose(res.state.p, 2 / 3 * res.state.rho * res.state.u, rtol=1e-12)
    assert np.all(np.diff(res.log["t"]) > 0) and res.log["momentum"].shape == (res.steps, 2)
    # CFL step: dt = 0.3 min (H/2) / v_sig, never larger than the sound-crossing bound
    st = res.state
    assert np.max(res.log["dt"]) <= 0.3 * np.min(st.H / 2) / np.min(2 * st.c) * 1.5


@pytest.mark.parametrize("scheme", ["ssph", "ydisph", "ve"])
def test_restart_is_bitwise(tmp_path, scheme):
    # x, v, u, H, rho, p, Z, y, V, alpha_visc, a, du and the energy log, bitwise, after a
    # restart at half the steps (meshless.testing.assert_restart_bitwise)
    kw = dict(neighbours=20, av={"switch": "mm97"})
    testing.assert_restart_bitwise(random_problem(), scheme, tmpdir=tmp_path, **kw)
    with pytest.raises(ValueError, match="different run"):
        hydro.run(random_problem(), restart=tmp_path / "part.npz", scheme=scheme, progress=False,
                  **{**kw, "neighbours": 22})


def test_time_step_collapse_names_the_particle():
    """A step 1e-12 below the run's time scale is a collapse (a Breakdown naming the particle
    that limits dt); a huge t_end is not a collapse but the step budget (issue 17)."""
    from meshless.errors import Breakdown
    for engine in ("python", "compiled"):
        sim = hydro.Simulation(random_problem(), "ssph", neighbours=20, engine=engine)
        sim.advance_to(2 * sim.dt_next)
        sim.dt_next = 1e-15 * sim.dt_next
        with pytest.raises(Breakdown, match=r"time step collapsed to dt=.* limited by particle \d+") as e:
            sim.advance_to(1.0)
        assert e.value.quantity == "dt" and e.value.particle == sim.dt_limiter >= 0
    with pytest.raises(ValueError, match=r"projects .* more steps to t_end=1e\+13, above step_budget"):
        hydro.run(random_problem(t_end=1e13), scheme="ssph", neighbours=20, progress=False)
    # a fixed dt is held to the budget too (1e9 steps, known at once)
    with pytest.raises(ValueError, match=r"projects 1e\+09 more steps .* set by the fixed dt"):
        hydro.run(random_problem(t_end=1.0), scheme="ssph", neighbours=20, dt=1e-9,
                  progress=False)


def test_walls_stay_fixed_and_gravity_adds_momentum():
    prob = problems.get("sod", n=100, boundary="walls")
    res = hydro.run(prob, scheme="disph", t_end=0.02, progress=False)
    f = prob.fixed
    assert f.sum() > 4
    assert np.array_equal(res.state.x[f], prob.x[f]) and np.array_equal(res.state.u[f], prob.u[f])
    # constant acceleration on a periodic set: total momentum grows by M g t exactly
    p = random_problem(t_end=0.03)
    g = np.array([0.0, -2.0])
    p.accel = lambda x, t: np.broadcast_to(g, x.shape)
    p0 = np.sum(p.m[:, None] * p.v, axis=0)
    res = hydro.run(p, scheme="ssph", neighbours=20, progress=False)
    expect = p0 + p.m.sum() * g * res.t
    assert np.allclose(res.state.momentum(), expect, rtol=0, atol=1e-12 * np.abs(expect).max())


def test_cli_writes_npz(tmp_path):
    args = argparse.Namespace(problem="sod", scheme="ssph", n=60, dim=None, kernel=None,
                              neighbours=None, t_end=0.02, snapshots=[0.01], out=str(tmp_path),
                              checkpoint_every=None, restart=None)
    from meshless.cli_run import run_command
    assert run_command(args) == 0
    arrays, meta = io.load_snapshot(tmp_path / "final.npz")
    assert {"x", "v", "m", "u", "rho", "p"} <= set(arrays)
    assert meta["t"] == 0.02 and meta["scheme"]["name"] == "ssph" and meta["problem"] == "sod"
    snap, smeta = io.load_snapshot(tmp_path / "snapshot_000.npz")
    assert smeta["t"] == 0.01 and snap["x"].shape == arrays["x"].shape


def test_an_infinite_time_step_says_why():
    """dt = inf is never reported as a 'collapse' (issue 17): every particle fixed is named as
    such; a zero signal speed (a stiffened gas below its floor, p + p_inf <= 0, so c = 0) names
    the particle and the equation of state's floor."""
    from meshless.hydro.eos import StiffenedGas
    prob = problems.get("sod", n=60)
    prob.fixed = np.ones(len(prob.m), dtype=bool)
    with pytest.raises(ValueError, match="every particle of the problem is fixed"):
        hydro.run(prob, scheme="ssph", progress=False)
    n = 64
    box = Box([0.0], [1.0], periodic=True)
    eos = StiffenedGas(7.0, 100.0)
    cold = SimpleNamespace(box=box, x=(np.arange(n) + 0.5)[:, None] / n, v=np.zeros((n, 1)),
                           m=np.full(n, 1.0 / n), u=np.full(n, 0.5 * eos.internal_energy(1.0, -100.0)),
                           gamma=7.0, eos=eos, t_end=0.1, fixed=None, accel=None, rho=None,
                           name="tension")
    with pytest.raises(ValueError, match=r"signal speed is 0 .*p \+ p_inf <= 0") as e:
        hydro.run(cold, scheme="ssph", progress=False)
    assert "collapsed to dt=inf" in str(e.value) and e.value.particle is not None
