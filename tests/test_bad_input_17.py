"""Issue 17: the hostile-input probe's second round, each item a regression test.

Every case asserts that the message names the offending value (and the file / field where one
is read), and, where the CLI is the entry, that the user sees one line and no traceback.
Families are parametrised: every problem for ``n``, every snapshot defect, every validated
problem field, every EOS constant.
"""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import cli, hydro, problems
from meshless import io as mio
from meshless.geometry import Box
from meshless.hydro.eos import IdealGas, StiffenedGas, Tait


def one_line(capsys, rc, code=2):
    err = capsys.readouterr().err
    assert rc == code, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


# ------------------------------------------------------------------ meshless plot
def _snapshot(tmp_path, dim=2, n=200, name="s", **over):
    rng = np.random.default_rng(0)
    arrays = {"x": rng.random((n, dim)) if dim > 1 else rng.random(n),
              "v": np.zeros((n, dim)), "m": np.full(n, 1.0 / n), "u": np.ones(n),
              "rho": np.ones(n), "p": np.ones(n), "H": np.full(n, 0.1)}
    meta = {"problem": "sod", "problem_args": {"n": 100}, "t": 0.1, "scheme": {"name": "ssph"}}
    meta.update(over.pop("meta", {}))
    arrays.update(over)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    return mio.save_snapshot(tmp_path / name, arrays, meta)


PLOT_BAD = {
    "2D rho of 10 for 200": (dict(rho=np.ones(10)), 2, r"field 'rho' has shape \(10,\), expected "
                                                      r"\(200,\) for 200 particles in 2D"),
    "1D rho shorter than x": (dict(rho=np.ones(150)), 1, r"field 'rho' has shape \(150,\)"),
    "0-d m": (dict(m=np.float64(1.0)), 1, r"field 'm' has shape \(\); the masses must be a 1-D"),
    "x of another length": (dict(x=np.zeros((199, 2))), 2, r"field 'x' has shape \(199, 2\) for "
                                                           r"200 particles"),
    "x with 4 columns": (dict(x=np.zeros((200, 4))), 2, r"field 'x' has shape \(200, 4\)"),
    "v of 1 column in 2D": (dict(v=np.zeros(200)), 2, r"field 'v' has shape \(200,\), expected "
                                                      r"\(200, 2\)"),
    "p as text": (dict(p=np.array(["a"] * 200)), 2, r"field 'p' holds <U1 values, not numbers"),
    "H of 2 rows": (dict(H=np.ones((2, 200))), 2, r"field 'H' has shape \(2, 200\)"),
    "empty m": (dict(m=np.zeros(0), x=np.zeros((0, 2))), 2, r"field 'm' has shape \(0,\)"),
}


@pytest.mark.parametrize("case", sorted(PLOT_BAD))
def test_plot_refuses_snapshots_whose_arrays_disagree(case, tmp_path, capsys):
    over, dim, match = PLOT_BAD[case]
    path = _snapshot(tmp_path, dim=dim, **over)
    err = one_line(capsys, cli.main(["plot", str(path), "--out", str(tmp_path / "o.png")]))
    import re
    assert re.search(match, err), err
    assert str(path) in err                        # names the file
    assert not (tmp_path / "o.png").exists()       # never drawn


@pytest.mark.parametrize("args,match", [
    ({"n": 100, "nonsense": 3}, r"meta field 'problem_args' = \{'n': 100, 'nonsense': 3\} does "
                                r"not build problem 'sod' \(.*nonsense"),
    ({"n": 2.5}, r"meta field 'problem_args' = \{'n': 2.5\} does not build problem 'sod': "
                 r"n=2.5 is not an integer"),
    ({"n": 100, "dim": 2}, r"the snapshot is 1D but its meta rebuilds a 2D 'sod'"),
])
def test_plot_reference_with_bad_problem_args(args, match, tmp_path, capsys):
    path = _snapshot(tmp_path, dim=1, meta={"problem_args": args})
    err = one_line(capsys, cli.main(["plot", str(path), "--reference"]))
    import re
    assert re.search(match, err) and str(path) in err, err


def test_plot_reference_with_a_non_string_problem(tmp_path, capsys):
    path = _snapshot(tmp_path, dim=1, meta={"problem": 7})
    err = one_line(capsys, cli.main(["plot", str(path), "--reference"]))
    assert "meta field 'problem' is 7, not a problem name" in err


def test_plot_caps_the_pixel_count(tmp_path, capsys):
    path = _snapshot(tmp_path, dim=2)
    err = one_line(capsys, cli.main(["plot", str(path), "--dpi", "100000"]))
    assert "dpi=100000 gives a 1100000 x 480000 pixel image (5.28e+11 pixels), above the cap of " \
           "5e+07: use dpi <= 973" in err
    err = one_line(capsys, cli.main(["plot", str(path), "--dpi", "974"]))
    assert "above the cap" in err and "use dpi <= 973" in err
    assert cli.main(["plot", str(path), "--dpi", "100", "--out", str(tmp_path / "ok.png")]) == 0
    assert (tmp_path / "ok.png").stat().st_size > 1000


# ------------------------------------------------------------------ paths used as given
def _checkpoint(tmp_path):
    prob = problems.get("sod", n=40)
    hydro.run(prob, scheme="ssph", t_end=0.01, checkpoint=tmp_path / "run" / "checkpoint.npz",
              progress=False)
    return tmp_path / "run" / "checkpoint.npz"


def test_restart_paths_used_as_given(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    ck = _checkpoint(tmp_path)
    # a directory holding a checkpoint: named as a directory, with the file to give
    with pytest.raises(ValueError, match=rf"load_checkpoint: {tmp_path / 'run'} is a directory, "
                                         rf"not a file; did you mean {ck}\?"):
        mio.load_checkpoint(tmp_path / "run")
    with pytest.raises(ValueError, match=r"is a directory, not a file; give the checkpoint file"):
        mio.load_checkpoint(tmp_path)
    # a checkpoint renamed without .npz loads as it is
    plain = tmp_path / "ck_without_suffix"
    plain.write_bytes(ck.read_bytes())
    assert mio.load_checkpoint(plain)["steps"] == mio.load_checkpoint(ck)["steps"]
    res = hydro.run(problems.get("sod", n=40), scheme="ssph", t_end=0.02, restart=plain,
                    progress=False)
    assert res.t == pytest.approx(0.02)
    # the old behaviour, a name without the suffix meaning NAME.npz, still works
    assert mio.load_checkpoint(tmp_path / "run" / "checkpoint")["steps"] > 0
    # an HDF5 snapshot given as a checkpoint is named as such
    pytest.importorskip("h5py")
    h5 = mio.save_snapshot(tmp_path / "final.h5", {"x": np.zeros(3)}, {})
    with pytest.raises(ValueError, match=r"final.h5 is an HDF5 file \(a snapshot written with "
                                         r"--format h5\), not a checkpoint"):
        mio.load_checkpoint(h5)
    for target, match in ((tmp_path / "run", "is a directory, not a file; did you mean"),
                          (h5, "is an HDF5 file"), (tmp_path / "none", "none is missing")):
        err = one_line(capsys, cli.main(["run", "sod", "--scheme", "ssph", "--n", "40",
                                         "--restart", str(target), "--quiet",
                                         "--out", str(tmp_path / "o")]), code=1)
        assert match in err and str(target) in err and ".npz.npz" not in err
        assert "none.npz" not in err


def test_snapshot_paths_used_as_given(tmp_path):
    p = mio.save_snapshot(tmp_path / "snapshot_000", {"x": np.zeros(3)}, {"t": 1})
    plain = tmp_path / "renamed"
    plain.write_bytes(p.read_bytes())
    arrays, meta = mio.load_snapshot(plain)
    assert meta == {"t": 1} and arrays["x"].shape == (3,)
    with pytest.raises(ValueError, match=r"load_snapshot: .* is a directory, not a file; give a "
                                         r"snapshot file in it, e.g. .*snapshot_000.npz"):
        mio.load_snapshot(tmp_path)


# ------------------------------------------------------------------ validate_problem
def blob(n=64, **over):
    rng = np.random.default_rng(1)
    d = dict(box=Box([0.0, 0.0], [1.0, 1.0], periodic=True), x=rng.random((n, 2)),
             v=np.zeros((n, 2)), m=np.full(n, 1.0 / n), u=np.ones(n), gamma=5.0 / 3.0,
             name="blob")
    d.update(over)
    return SimpleNamespace(**d)


def _accel_raises(x, t):
    raise KeyError("g")


VALIDATE_BAD = {
    "rho of wrong length": (dict(rho=np.ones(10)), r"rho \(nominal density\) has shape \(10,\), "
                                                   r"expected \(64,\)"),
    "rho NaN": (dict(rho=np.where(np.arange(64) == 3, np.nan, 1.0)),
                r"rho \(nominal density\) of particle 3 is nan"),
    "rho negative": (dict(rho=np.where(np.arange(64) == 5, -2.0, 1.0)),
                     r"rho \(nominal density\) of particle 5 is -2.0"),
    "rho text": (dict(rho="dense"), r"rho \(nominal density\) is not numeric"),
    "accel not callable": (dict(accel=9.81), r"accel is a float, not a callable accel\(x, t\)"),
    "accel wrong shape": (dict(accel=lambda x, t: np.zeros(3)),
                          r"accel\(x, t=0\) returned shape \(3,\), expected \(64, 2\)"),
    "accel NaN": (dict(accel=lambda x, t: np.where(np.arange(128).reshape(64, 2) == 11, np.nan,
                                                   0.0)),
                  r"accel\(x, t=0\) of particle 5 is \[0.0, nan\]"),
    "accel raises": (dict(accel=_accel_raises), r"accel\(x, t=0\) raised KeyError"),
    "eos a string": (dict(eos="tait"), r"eos='tait' is not an equation of state"),
    "eos without sound speed": (dict(eos=object()), r"is not an equation of state \(it has no "
                                                    r"gamma, pressure, sound_speed\)"),
    "all fixed": (dict(fixed=np.ones(64, bool)), r"every particle of the problem is fixed \(all 64\)"),
    "stiffened gas below its floor": (
        dict(eos=StiffenedGas(7.0, 100.0), rho=np.ones(64), u=np.full(64, 50.0)),
        r"particle 0 has sound speed 0.0 at rho=1.0, u=50.0 .* u must exceed p_inf / rho = 100"),
}


@pytest.mark.parametrize("scheme", ["ssph", "disph", "mfm"])
@pytest.mark.parametrize("case", sorted(VALIDATE_BAD))
def test_validate_problem_covers_rho_accel_eos(scheme, case):
    over, match = VALIDATE_BAD[case]
    with pytest.raises(ValueError, match=match):
        hydro.run(blob(**over), scheme=scheme, t_end=0.01, progress=False)


def test_a_valid_accel_and_rho_still_run():
    # 256 particles: 64 random ones cannot hold the SPH family's default 40 neighbours
    # (quintic, 2D; issue 20) in the periodic unit box (H would exceed half the box)
    r = hydro.run(blob(n=256, rho=1.0, accel=lambda x, t: np.tile([0.0, -1.0], (len(x), 1))),
                  scheme="ssph", max_steps=2, t_end=0.1, progress=False)
    assert r.steps == 2 and np.mean(r.state.v[:, 1]) < -0.5 * r.t


# ------------------------------------------------------------------ problem builders
ALL = problems.names()


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("n,match", [(16.5, r"n=16.5 is not an integer"),
                                     (float("nan"), r"n=nan must be a finite integer"),
                                     (float("inf"), r"n=inf must be a finite integer"),
                                     ("16", r"n='16' must be an integer resolution .* not a str"),
                                     (True, r"n=True must be an integer resolution")])
def test_builders_reject_non_integer_n(name, n, match):
    with pytest.raises(ValueError, match=match):
        problems.get(name, n=n)


def test_integer_valued_float_n_is_accepted():
    assert problems.get("kh", n=16.0).n_particles == problems.get("kh", n=16).n_particles == 256


@pytest.mark.parametrize("name,kw,match", [
    ("shear", {"force_range": (2, 1)}, r"force_range=\(2, 1\) must be \(r_min, r_max\) with "
                                       r"0 <= r_min < r_max"),
    ("shear", {"force_range": (0.6, 2.1)}, r"force_range=\(0.6, 2.1\) must cover the disc"),
    ("shear", {"force_range": 3}, r"force_range=3 must be a pair"),
    ("shear", {"orbits": -1}, r"orbits=-1 must be a positive number of orbits"),
    ("shear", {"orbits": float("nan")}, r"orbits=nan must be a positive number"),
    ("shear", {"dim": 1}, r"dim=1: the Keplerian disc is 2D"),
    ("kh", {"dim": 1}, r"dim=1: the KH test is 2D"),
    ("gresho", {"dim": 1}, r"dim=1: the Gresho vortex is 2D"),
    ("square", {"dim": 3}, r"the square test is 2D; got dim=3"),
    ("square", {"dim": 1}, r"the square test is 2D; got dim=1"),
    ("sod", {"dim": 4}, r"dim=4 must be 1, 2 or 3"),
    ("acoustic_contact", {"x0": 5}, r"x0=5.0 is outside the light medium \[-1, 0\)"),
    ("acoustic_contact", {"width": -0.1}, r"width=-0.1 must be a positive pulse width"),
    ("soundwave", {"direction": "diagonal"}, r"direction='diagonal' needs dim >= 2"),
])
def test_builders_reject_nonsense_parameters(name, kw, match):
    with pytest.raises(ValueError, match=match):
        problems.get(name, **kw)


def test_cli_shear_dim_1_is_one_line(capsys, tmp_path):
    err = one_line(capsys, cli.main(["run", "shear", "--scheme", "ssph", "--n", "16", "--dim",
                                     "1", "--out", str(tmp_path / "o")]))
    assert "dim=1: the Keplerian disc is 2D" in err


def test_efg_order_true_is_refused():
    with pytest.raises(ValueError, match=r"efg order=True: the MLS basis order must be 1"):
        hydro.run(problems.get("sod", n=40), scheme="efg", order=True, max_steps=1,
                  progress=False)


# ------------------------------------------------------------------ equations of state
@pytest.mark.parametrize("make,match", [
    (lambda: StiffenedGas("7", 1), r"StiffenedGas: gamma='7' must be a real number, not a str"),
    (lambda: StiffenedGas(7, "1"), r"StiffenedGas: p_inf='1' must be a real number"),
    (lambda: StiffenedGas(7, math.inf), r"p_inf = inf must be finite"),
    (lambda: Tait(c0=1e200), r"c0 = 1e\+200 with rho0 = 1.0 gives B = c0\^2 rho0 / gamma = inf"),
    (lambda: Tait(c0=1e150), r"B = c0\^2 rho0 / gamma = 1.43e\+299: the pressures"),
    (lambda: Tait(rho0=None), r"Tait: rho0=None must be a real number, not a NoneType"),
    (lambda: Tait(gamma=True), r"Tait: gamma=True must be a real number, not a bool"),
    (lambda: IdealGas([1.4]), r"IdealGas: gamma=\[1.4\] must be a real number, not a list"),
])
def test_eos_constructors_validate_their_constants(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_eos_constants_stored_as_floats():
    assert StiffenedGas(7, 1) == StiffenedGas(7.0, 1.0)
    assert isinstance(Tait(7, 1, 10).B, float) and Tait(7, 1, 10).B == pytest.approx(100 / 7)


# ------------------------------------------------------------------ stale snapshots
@pytest.mark.parametrize("old,new", [("npz", "h5"), ("h5", "npz"), ("npz", "npz")])
def test_stale_snapshot_warning_covers_every_format(old, new, tmp_path, capsys):
    if "h5" in (old, new):
        pytest.importorskip("h5py")
    out = tmp_path / "run"
    out.mkdir()
    for k in range(3):
        mio.save_snapshot(out / f"snapshot_{k:03d}.{old}", {"x": np.zeros(2)}, {}, format=old)
    rc = cli.main(["run", "sod", "--scheme", "ssph", "--n", "40", "--t-end", "0.01", "--quiet",
                   "--format", new, "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 0, err
    assert f"holds 3 snapshot file(s) of an earlier run (snapshot_000.{old} ...)" in err
