"""Bad input to the hydro engine: one clear ValueError where a run starts, never a crash deep in
a loop, a silent NaN or a hang (issue 11, items 2, 3, 6, 9 and 10).

Every check is parametrized over ``meshless.hydro.SCHEMES``, so a scheme that registers itself
(mfm, efg, ...) inherits the whole file by name.
"""
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import hydro, problems
from meshless.geometry import Box

SCHEMES = sorted(hydro.SCHEMES)


def blob(dim=2, n=64, **over):
    """A small periodic problem-like object (not a Problem: validation must not rely on one)."""
    rng = np.random.default_rng(1)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    d = dict(box=box, x=rng.random((n, dim)), v=np.zeros((n, dim)), m=np.full(n, 1.0 / n),
             u=np.ones(n), gamma=5.0 / 3.0, name="blob")
    d.update(over)
    return SimpleNamespace(**d)


BAD = {
    "no particles": (dict(x=np.zeros((0, 2)), v=np.zeros((0, 2)), m=np.zeros(0), u=np.zeros(0)),
                     r"at least one particle"),
    "x with 4 columns": (dict(x=np.random.default_rng(0).random((64, 4))), r"dim 1, 2 or 3"),
    "1D x in a 2D box": (dict(x=np.random.default_rng(0).random(64)), r"box is 2D but x has 1"),
    "m of the wrong length": (dict(m=np.ones(63)), r"m \(mass\) has shape \(63,\), expected \(64,\)"),
    "NaN velocity": (dict(v=np.where(np.arange(128).reshape(64, 2) == 7, np.nan, 0.0)),
                     r"v \(velocity\) of particle 3"),
    "NaN mass": (dict(m=np.where(np.arange(64) == 5, np.nan, 1 / 64)), r"m \(mass\) of particle 5"),
    "NaN position": (dict(x=np.where(np.arange(128).reshape(64, 2) == 9, np.nan, 0.5)),
                     r"position x of particle 4"),
    "negative energy": (dict(u=np.where(np.arange(64) == 2, -1.0, 1.0)), r"particle 2 has u=-1"),
    "box not a Box": (dict(box=(0, 1)), r"not a meshless.geometry.Box"),
}


@pytest.mark.parametrize("scheme", SCHEMES)
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_problem_is_one_clear_error(scheme, case):
    over, match = BAD[case]
    with pytest.raises(ValueError, match=match):
        hydro.run(blob(**over), scheme=scheme, t_end=0.01, progress=False)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_scalar_energy_is_broadcast(scheme):
    """A scalar u (or m) is a uniform field, not an error; the run conserves what it should."""
    prob = problems.get("contact", dim=1, n=32)
    ns = SimpleNamespace(box=prob.box, x=prob.x, v=prob.v, m=prob.m[0], u=float(prob.u.mean()),
                         gamma=prob.gamma, rho=None, name="scalar-u")
    res = hydro.run(ns, scheme=scheme, t_end=0.01, progress=False)
    assert np.all(res.state.m == prob.m[0])
    assert abs(res.state.momentum()[0] - np.sum(prob.m) * 1.0) < 1e-12


@pytest.mark.parametrize("scheme", [s for s in SCHEMES if hydro.SCHEMES[s].adaptive_h])
def test_neighbour_number_below_the_self_count(scheme):
    # the cubic spline alone counts 2.67 in 1D: 2 neighbours can never be reached
    with pytest.raises(ValueError, match=r"neighbours=2.*self-count 2.67 in 1D"):
        hydro.run(problems.get("sod", n=50), scheme=scheme, kernel="cubic", neighbours=2,
                  t_end=0.01, progress=False)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_absurd_projected_step_count_names_the_particle(scheme):
    """Issue 11 item 6: one particle at v = 1e8 gave ~7e8 steps and hung; now it stops at once."""
    prob = problems.get("sod", n=100)
    prob.v[17, 0] = 1e8
    with pytest.raises(ValueError, match=r"above step_budget=1e\+07; dt is set by particle 17"):
        hydro.run(prob, scheme=scheme, progress=False)


@pytest.mark.parametrize("kw, match", [
    (dict(max_steps=-5), r"max_steps=-5 must be a non-negative integer"),
    (dict(max_steps=2.5), r"max_steps=2.5"),
    (dict(checkpoint="c.npz", checkpoint_every=-1), r"checkpoint_every=-1 must be >= 0"),
    (dict(step_budget=0), r"step_budget=0 must be positive"),
    (dict(cfl=2.0), r"cfl=2.0 must be in \(0, 1\]"),
    (dict(h_from="volume"), r"h_from='volume'"),
    (dict(t_end=-1.0), r"t_end=-1.0 must be a positive time"),
])
def test_bad_run_options(kw, match, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=match):
        hydro.run(problems.get("sod", n=50), scheme="ssph", progress=False, **kw)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_restart_refuses_another_problem(scheme, tmp_path):
    """Issue 11 item 2: a checkpoint of n = 100 was continued as n = 300 and mislabelled."""
    ck = tmp_path / "a.npz"
    hydro.run(problems.get("sod", n=100), scheme=scheme, t_end=0.01, checkpoint=ck,
              progress=False)
    with pytest.raises(ValueError, match=r"different run|another problem"):
        hydro.run(problems.get("sod", n=300), scheme=scheme, t_end=0.02, restart=ck,
                  progress=False)
    # same n, different initial conditions
    with pytest.raises(ValueError, match=r"another problem or other initial conditions.*params"):
        hydro.run(problems.get("sod", n=100, right=(0.125, 0.0, 0.2)), scheme=scheme,
                  t_end=0.02, restart=ck, progress=False)
    # past t_end
    with pytest.raises(ValueError, match=r"already past t_end=0.005"):
        hydro.run(problems.get("sod", n=100), scheme=scheme, t_end=0.005, restart=ck,
                  progress=False)
    # the matching problem continues
    res = hydro.run(problems.get("sod", n=100), scheme=scheme, t_end=0.02, restart=ck,
                    progress=False)
    assert res.t == pytest.approx(0.02, rel=1e-12)


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "meshless", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_cli_unwritable_out_fails_before_computing(tmp_path):
    """Issue 11 item 3: the folder was created only after computing, losing the run."""
    (tmp_path / "afile").write_text("x")
    for out in ("/proc/meshless-x", str(tmp_path / "afile" / "sub")):
        r = _cli("run", "sod", "--scheme", "ssph", "--n", "100", "--t-end", "10", "--out", out,
                 cwd=tmp_path)
        assert r.returncode == 2, r.stderr
        assert "cannot write the run folder (--out)" in r.stderr and out in r.stderr
        assert "Traceback" not in r.stderr
        assert "steps to t" not in r.stdout   # nothing was computed (t_end = 10 would take long)


def test_cli_warns_about_stale_snapshots_and_bad_restart(tmp_path):
    out = tmp_path / "run"
    r = _cli("run", "sod", "--scheme", "ssph", "--n", "60", "--t-end", "0.02", "--snapshots",
             "0.01,0.02", "--out", str(out), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = _cli("run", "sod", "--scheme", "ssph", "--n", "60", "--t-end", "0.01", "--out", str(out),
             cwd=tmp_path)
    assert r.returncode == 0 and "2 snapshot file(s) of an earlier run" in r.stderr
    r = _cli("run", "sod", "--scheme", "ssph", "--n", "60", "--restart", str(tmp_path / "none.npz"),
             "--out", str(tmp_path / "r2"), cwd=tmp_path)
    assert r.returncode in (1, 2) and "Traceback" not in r.stderr and "none.npz" in r.stderr
