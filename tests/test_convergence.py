"""Issue 17, Deliver 2: every iterative solve reports non-convergence.

* efg's iterative mass solves (``mass="cg"``, ``"cg-ilu"``, ``"ilu"``): a solve that stops at ``maxiter``
  above its goal is a :class:`~meshless.errors.ConvergenceWarning` naming the solve, the
  residual and the step, once per solve and run, carried by ``res.info["warnings"]`` (updated
  with the count and the worst residual); at or above the hard threshold (no progress) a
  :class:`~meshless.errors.ConvergenceError`; ``maxiter`` < 1 or not an integer is a ValueError.
  Before: ``maxiter=0`` gave zero forces (Sod never moved) and ``maxiter=1`` rho off by 0.12
  without a word.
* ydisph's relaxation: the same (once per run, the package class), ``max_iter`` checked.
* the Galerkin CGs (``solve_linear``, the theta scheme, the L2 projection): a warning between
  rtol and ``HARD_RESIDUAL``, a ConvergenceError above, ``maxiter`` checked.
* default settings warn nowhere: efg on Sod, Gresho and the square.
* ``meshless run`` prints each distinct warning once, one line, no Python ``file:line``.
"""
import warnings

import numpy as np
import pytest

from meshless import cli, hydro, problems
from meshless.errors import ConvergenceError, ConvergenceWarning, warn_convergence
from meshless.hydro.efg import mass as efg_mass


def run_sod(**kw):
    """efg's Sod (n = 100) to t = 0.1: with maxiter=1 and mass='cg' the wrong accelerations
    tangle the nodes by t ~ 0.2 (the MLS basis then fails with its own clear error, since the
    subzonal pressures of issue 19); to t = 0.1 both CG options run and are measurably wrong
    (rho off by 1.0e-3 against the converged run)."""
    prob = problems.get("sod", n=100)
    return prob, hydro.run(prob, scheme="efg", progress=False, **{"t_end": 0.1, **kw})


@pytest.mark.parametrize("mass", ["cg", "cg-ilu", "ilu"])
def test_efg_maxiter_1_on_sod_warns_naming_the_residual(mass):
    with pytest.warns(ConvergenceWarning) as rec:
        prob, res = run_sod(mass=mass, maxiter=1)
    msgs = [str(w.message) for w in rec if issubclass(w.category, ConvergenceWarning)]
    # once per solve and run: the kinematics solve (and, for cg, the forces) -- never per step
    assert 1 <= len(msgs) <= 2 and len(set(msgs)) == len(msgs), msgs
    kin = next(m for m in msgs if "kinematics" in m)
    assert f"mass='{mass}'" in kin and "maxiter=1" in kin and "step 0 (t=0)" in kin
    assert "relative residual" in kin and "tol=1e-10" in kin
    first = float(kin.split("relative residual ")[1].split(" ")[0])
    assert 1e-10 < first < efg_mass.HARD_RESIDUAL
    # the run's info carries one summary line per solve, with the count of evaluations
    info = [w for w in res.info["warnings"] if "kinematics" in w]
    assert len(info) == 1 and len(res.info["warnings"]) == len(msgs)
    count = int(info[0].split(" evaluation(s)")[0].rsplit("(", 1)[1])
    assert count == res.steps           # the kinematics solve fails in every step
    worst = float(info[0].split("worst residual ")[1].split(")")[0])
    assert worst >= first
    # and the answer is measurably wrong (the reason for the warning): rho off against lu
    good = problems.get("sod", n=100)
    ref = hydro.run(good, scheme="efg", progress=False, t_end=0.1)
    assert abs(prob.errors(res.state)["rho"] - good.errors(ref.state)["rho"]) > 1e-4


@pytest.mark.parametrize("maxiter", [0, -5, 2.5, True, "10", None])
def test_efg_maxiter_below_one_or_not_an_integer_is_a_value_error(maxiter):
    with pytest.raises(ValueError, match=r"efg maxiter=.* must be an integer >= 1"):
        run_sod(mass="cg", maxiter=maxiter, max_steps=1)


def test_pcg_maxiter_checked_and_unconverged_columns_counted():
    A = np.diag(np.arange(1.0, 51.0))
    b = np.ones((50, 2))
    with pytest.raises(ValueError, match="pcg maxiter=0"):
        efg_mass.pcg(lambda X: A @ X, lambda R: R, b, 1e-10, 0)
    x, st = efg_mass.pcg(lambda X: A @ X, lambda R: R, b, 1e-10, 3)
    assert st.unconverged == 2 and 1e-10 < st.scaled < 1
    x, st = efg_mass.pcg(lambda X: A @ X, lambda R: R, b, 1e-10, 200)
    assert st.unconverged == 0 and st.scaled <= 1e-10
    np.testing.assert_allclose(A @ x, b, rtol=1e-9)


class _Sim:
    """The part of the engine a convergence report uses (Simulation and Context offer it)."""

    def __init__(self):
        self.warnings, self.steps, self.t = [], 7, 0.25

    def warn_convergence(self, key, template, value, where):
        warn_convergence(self, key, template, value, where)


def test_report_convergence_hard_threshold_is_an_error():
    sim = _Sim()
    with pytest.raises(ConvergenceError, match=r"kinematics.*relative residual 1\.5 >= 1 at "
                                                r"step 7 \(t=0\.25\)") as exc:
        efg_mass.report_convergence(sim, {"unconverged": {"kinematics": 1.5}}, "cg", 1e-10, 1)
    assert exc.value.quantity == "residual" and exc.value.value == 1.5 and exc.value.t == 0.25
    assert isinstance(exc.value, ValueError)
    efg_mass.report_convergence(sim, {"unconverged": {}}, "cg", 1e-10, 1)    # nothing to say
    assert sim.warnings == []


def test_warn_convergence_once_per_key_and_summary_updated():
    sim = _Sim()
    tpl = "solve X residual {res:.3g} at {first} ({count} evaluation(s), worst {worst:.3g})"
    with pytest.warns(ConvergenceWarning) as rec:
        for k, r in enumerate((0.1, 0.3, 0.2)):
            warn_convergence(sim, "X", tpl, r, f"step {k}")
    assert len(rec) == 1 and str(rec[0].message) == "solve X residual 0.1 at step 0 (1 " \
                                                     "evaluation(s), worst 0.1)"
    assert sim.warnings == ["solve X residual 0.1 at step 0 (3 evaluation(s), worst 0.3)"]


@pytest.mark.parametrize("name,kw,mass", [
    ("sod", {"n": 100}, None), ("sod", {"n": 100}, "cg"), ("sod", {"n": 100}, "cg-ilu"),
    ("sod", {"n": 100}, "ilu"),
    ("gresho", {"n": 16}, None), ("square", {"n": 16}, None)])
def test_efg_default_settings_emit_no_warning(name, kw, mass):
    prob = problems.get(name, **kw)
    t_end = None if name == "sod" else 0.1
    extra = {} if mass is None else {"mass": mass}
    with warnings.catch_warnings():
        warnings.simplefilter("error", ConvergenceWarning)
        res = hydro.run(prob, scheme="efg", t_end=t_end, progress=False, **extra)
    assert res.info["warnings"] == [] and res.t == pytest.approx(t_end or prob.t_end)


def test_ydisph_relaxation_warns_once_and_max_iter_checked():
    prob = problems.get("sod", n=60)
    with pytest.warns(ConvergenceWarning) as rec:
        res = hydro.run(prob, scheme="ydisph", max_iter=1, t_end=0.02, progress=False)
    msgs = [str(w.message) for w in rec if issubclass(w.category, ConvergenceWarning)]
    assert len(msgs) == 1 and "ydisph relaxation stopped at max_iter=1 with residual" in msgs[0]
    assert "step 0 (t=0)" in msgs[0]
    (summary,) = res.info["warnings"]
    # one report per evaluation (Python step) or per call of the compiled loop that had one
    assert 1 <= int(summary.split(" report(s)")[0].rsplit("(", 1)[1]) <= res.steps + 1
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match=r"ydisph max_iter=.* must be an integer >= 1"):
            hydro.run(problems.get("sod", n=60), scheme="ydisph", max_iter=bad, max_steps=1,
                      progress=False)
    with pytest.raises(ValueError, match="ydisph tol=0"):
        hydro.run(problems.get("sod", n=60), scheme="ydisph", tol=0, max_steps=1,
                  progress=False)
    with warnings.catch_warnings():     # the default settings converge
        warnings.simplefilter("error", ConvergenceWarning)
        assert hydro.run(problems.get("sod", n=60), scheme="ydisph", t_end=0.02,
                         progress=False).info["warnings"] == []


def test_ydisph_relaxation_that_does_not_contract_is_an_error():
    """After 5 iterations (each contracts every mode by at least 1 - w alpha = 0.5 at the
    defaults) a last change of Z still >= 1 is no convergence: an error; with fewer iterations,
    or a smaller change, a warning (the first change from the DISPH start is 2.16 on Sod)."""
    from meshless.hydro.sph import schemes
    with pytest.raises(ConvergenceError, match=r"does not converge: after max_iter=5 iterations "
                                               r"the last change of Z is 1.2 >= 1 at step 7"):
        schemes._relaxation_unconverged(_Sim(), 5, 1.2, 1e-10)
    sim = _Sim()
    with pytest.warns(ConvergenceWarning, match="residual 2.16 > tol=1e-10 at step 7"):
        schemes._relaxation_unconverged(sim, 4, 2.16, 1e-10)
    with pytest.warns(ConvergenceWarning):
        schemes._relaxation_unconverged(_Sim(), 50, 0.4, 1e-10)


def test_galerkin_cg_warns_errors_and_checks_maxiter():
    import scipy.sparse as sp
    from meshless.galerkin import boundary
    n = 200
    A = sp.diags([-np.ones(n - 1), 2.0 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csr")
    rhs = np.ones(n)
    with pytest.raises(ValueError, match="solve_linear maxiter=0"):
        boundary.solve_linear(A, rhs, method="cg", maxiter=0)
    with pytest.raises(ValueError, match="rtol=2"):
        boundary.solve_linear(A, rhs, method="cg", rtol=2)
    with pytest.raises(ConvergenceError, match=r"Galerkin CG \(cg\) did not converge: relative "
                                               r"residual .* >= 1e-05 after maxiter=3"):
        boundary.solve_linear(A, rhs, method="cg", maxiter=3)
    # a near-converged stop: between rtol and the hard threshold, a warning naming the residual
    # (a diagonally dominant system whose Jacobi-CG residual falls to 4e-11 in 10 iterations)
    B = sp.diags(np.linspace(1, 100, n)) + sp.diags([0.3 * np.ones(n - 1)] * 2, [-1, 1])
    b = np.random.default_rng(0).random(n)
    with pytest.warns(ConvergenceWarning, match=r"Galerkin CG \(cg\) stopped at maxiter=10 "
                                                r"with relative residual 4\.\d+e-11 > rtol=1e-12"):
        y = boundary.solve_linear(B, b, method="cg", rtol=1e-12, maxiter=10)
    assert np.linalg.norm(B @ y - b) < 1e-10 * np.linalg.norm(b)


def test_theta_scheme_cg_names_the_step():
    import scipy.sparse as sp
    from meshless import timestepping
    n = 50
    # M = 0 and a Neumann Laplacian K: A = theta dt K is singular and a uniform load is not in
    # its range, so no CG converges
    d = np.r_[1.0, 2.0 * np.ones(n - 2), 1.0]
    K = sp.diags([-np.ones(n - 1), d, -np.ones(n - 1)], [-1, 0, 1], format="csr")
    M = sp.csr_matrix((n, n))
    with pytest.raises(ConvergenceError, match=r"theta-scheme CG of M \+ theta dt K \(size 50\) "
                                               r"did not converge at step 1 \(t=0\.1\)"):
        timestepping.theta_scheme(M, K, np.ones(n), 0.1, 0.2, solver="cg",
                                  load=lambda t: np.ones(n))


def test_cli_prints_each_distinct_warning_once(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc = cli.main(["run", "sod", "--scheme", "efg", "--n", "60", "--t-end", "0.02", "--quiet",
                   "--set", "mass=cg", "--set", "maxiter=1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert rc == 0, err
    lines = [ln for ln in err.splitlines() if "ConvergenceWarning" in ln]
    assert len(lines) == len(set(lines)) >= 1
    assert all(ln.startswith("meshless run: warning (ConvergenceWarning): efg mass solve")
               for ln in lines)
    assert "Traceback" not in err and "scheme.py:" not in err and "integrate.py:" not in err
