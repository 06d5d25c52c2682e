"""meshless.testing (issue 21): every helper passes on a correct case and fails on a planted
defect with a message that names the measured number, the bound and what to try.

Planted defects (the issue's "must show"): a shape function with a perturbed weight
(``assert_reproduces_polynomials``), a pair force with one sign flipped
(``assert_antisymmetric_pairwise`` and ``assert_conserves``), an order-1 estimator
(``assert_order(expected=2)``), a run that depends on the global RNG
(``assert_restart_bitwise``); and for the others a drag on the absolute velocity (Galilean
invariance), a force on one particle of a lattice (uniform state), a Python step one ulp off
the compiled loop (engines agree).
"""
import doctest
import re
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import estimators, hydro, mls, neighbors, particles, problems, testing
from meshless.geometry import Box
from meshless.hydro import Scheme
from meshless.hydro.sph import SSPH
from meshless.testing._report import fmt

from examples.my_scheme import MyScheme
from examples.my_scheme_planted import GlobalRNGBug


def measured(exc) -> str:
    """The 'measured:' line of a helper's message."""
    line = next(ln for ln in str(exc.value).splitlines() if ln.startswith(" measured:"))
    return line


def number_in(text, value, rel=1e-3):
    """True when ``text`` contains ``value`` printed to 4 significant digits."""
    nums = [float(s) for s in re.findall(r"[-+]?\d*\.?\d+(?:e[-+]?\d+)?", text)]
    return any(abs(n - value) <= rel * abs(value) for n in nums)


# ------------------------------------------------------------------ reproduction
@pytest.mark.parametrize("dim,order", [(1, 2), (2, 1), (2, 2)])
def test_reproduces_polynomials_and_a_perturbed_weight_fails(dim, order):
    box = Box([0.0] * dim, [1.0] * dim)
    n = 21 if dim == 1 else 9
    x = particles.perturbed(particles.lattice(n if dim == 1 else (n, n), box), 0.2, box, seed=4)
    H = 2.2 * (order + 1) / n
    sf = mls.shape_functions(x, x, H, order=order)
    assert testing.assert_reproduces_polynomials(sf, x, degree=order) < 1e-10
    # one perturbed weight: the row of point p no longer sums to 1
    k = sf.phi.indptr[5] + 1
    w = sf.phi.data[k]
    sf.phi.data[k] *= 1.01
    expect = abs(0.01 * w)                 # the error of p = 1 at point 5
    with pytest.raises(AssertionError, match=r"monomial 1 \(degree 0\)") as exc:
        testing.assert_reproduces_polynomials(sf, x, degree=order)
    assert number_in(measured(exc), expect) and "at point 5" in measured(exc)
    assert " bound:    1e-10" in str(exc.value) and " try:" in str(exc.value)
    sf.phi.data[k] = w
    # a perturbed derivative weight fails the derivative check only
    sf.dphi[0].data[k] *= 1.01
    testing.assert_reproduces_polynomials(sf, x, degree=order, derivatives=False)
    with pytest.raises(AssertionError, match="derivative d/dx"):
        testing.assert_reproduces_polynomials(sf, x, degree=order)


def test_reproduces_polynomials_callable_and_matrix_forms():
    x = np.linspace(0.0, 1.0, 11)[:, None]
    sf = mls.shape_functions(x, x, 0.3, order=1)
    phi = sf.phi.toarray()
    assert testing.assert_reproduces_polynomials(phi, x, degree=1) < 1e-12
    assert testing.assert_reproduces_polynomials(lambda f: sf.phi @ f, x, degree=1) < 1e-12
    # order-1 shape functions do not reproduce x^2: the message names the monomial
    with pytest.raises(AssertionError, match=r"monomial x\^2 \(degree 2\)"):
        testing.assert_reproduces_polynomials(sf, x, degree=2)
    with pytest.raises(ValueError, match="maps 11 nodes to 11 points, but nodes has 5"):
        testing.assert_reproduces_polynomials(phi, x[:5], degree=1)


def test_partition_of_unity_pairs_and_matrix():
    box = Box([0, 0], [1, 1], periodic=True)
    x = particles.perturbed(particles.lattice(12, box), 0.2, box, seed=1)
    pl = neighbors.pairs(x, 0.25, box=box)
    psi = estimators.partition_of_unity(pl, 0.25)
    assert testing.assert_partition_of_unity(psi, pl) < 1e-13
    sf = mls.shape_functions(x, x, 0.3, order=1, box=box)
    assert testing.assert_partition_of_unity(sf.phi) < 1e-13
    bad = psi.copy()
    bad[pl.indptr[7]] += 0.02
    with pytest.raises(AssertionError, match="not a partition of unity") as exc:
        testing.assert_partition_of_unity(bad, pl)
    assert "= 0.02 at point 7" in measured(exc)


def test_linear_gradient_lanson_vila_exact_sph_not():
    box = Box([0, 0], [1, 1])
    x = particles.perturbed(particles.lattice(16, box), 0.2, box, seed=2)
    H = 0.2
    pl = neighbors.pairs(x, H)
    psi = estimators.partition_of_unity(pl, H)
    inner = np.all((x > H) & (x < 1 - H), axis=1)
    lv = testing.assert_linear_gradient(lambda f: estimators.lanson_vila_gradient(pl, f, psi), x,
                                        inner=inner)
    assert lv < 1e-12
    V = estimators.volumes(pl, H)
    sph = lambda f: estimators.sph_gradient(pl, f, V, H)          # noqa: E731
    err = testing.assert_linear_gradient(sph, x, inner=inner, tol=np.inf)
    assert err > 0.05                        # the O(1) error of talk eq. 13 on an irregular set
    with pytest.raises(AssertionError, match="not exact for linear fields") as exc:
        testing.assert_linear_gradient(sph, x, inner=inner)
    assert number_in(measured(exc), err)


# ------------------------------------------------------------------ pair forces
class PairForce(Scheme):
    """A user's toy scheme: a central repulsion f_ij = k (x_i - x_j) (1 - r/h)^2 / r between
    pairs (no thermodynamics), written pair by pair; ``flip`` plants one sign error."""

    name = "toy-pair-force"
    adaptive_h = False
    uses_viscosity = False
    defaults = {"flip": False}
    reach = 0.3

    def setup(self, sim):
        sim.state.H = np.full(sim.state.n, self.reach)

    def pair_terms(self, x, box):
        pl = neighbors.pairs(x, self.reach, box=box, mode="symmetric")
        f = 0.05 * pl.dx * ((1 - pl.r / self.reach) ** 2 / np.maximum(pl.r, 1e-300))[:, None]
        if self.params["flip"]:
            f[0] = -f[0]                     # one sign flipped (row 0, its first neighbour)
        return pl, f

    def evaluate(self, sim, x, v, u, V, alpha, t):
        pl, f = self.pair_terms(x, sim.box)
        F = np.zeros_like(x)
        np.add.at(F, pl.rows(), f)
        n = x.shape[0]
        c = np.sqrt(sim.gamma * (sim.gamma - 1) * u)
        return dict(F=F, dU=np.zeros(n), rho=np.ones(n), P=(sim.gamma - 1) * u, c=c, vsig=2 * c,
                    h=np.full(n, 0.05))

    def output(self, sim):
        n = sim.state.n
        return {"Z": np.ones(n), "y": np.ones(n), "rho": np.ones(n), "V": np.full(n, 1.0 / n)}


def toy_problem():
    box = Box([0, 0], [1, 1], periodic=True)
    x = particles.perturbed(particles.lattice(10, box), 0.3, box, seed=5)
    n = x.shape[0]
    return SimpleNamespace(box=box, x=x, v=np.zeros((n, 2)), m=np.full(n, 1.0 / n),
                           u=np.ones(n), gamma=5 / 3, name="toy", fixed=None, accel=None, rho=None)


def test_pair_force_with_one_sign_flipped_fails_antisymmetry_and_conservation():
    prob = toy_problem()
    good, bad = PairForce(), PairForce(flip=True)
    pl, f = good.pair_terms(prob.x, prob.box)
    assert testing.assert_antisymmetric_pairwise(f, pl) < 1e-15
    pl, fb = bad.pair_terms(prob.x, prob.box)
    i, j = 0, int(pl.indices[0])
    with pytest.raises(AssertionError, match="not antisymmetric") as exc:
        testing.assert_antisymmetric_pairwise(fb, pl)
    # f_ij + f_ji = 2 f_ij for the flipped pair: relative to max |f|
    expect = 2 * np.abs(f[0]).max() / np.abs(f).max()
    assert f"at pair ({i}, {j})" in measured(exc) or f"at pair ({j}, {i})" in measured(exc)
    assert number_in(measured(exc), expect)
    assert "pairs failing: 2 of" in str(exc.value)
    # the run: momentum to round-off with the good force, not with the flipped one
    kw = dict(t_end=0.05, dt=5e-3, progress=False)
    # (the set starts at rest: without ``initial`` the momentum scale is the final state's)
    res = hydro.run(toy_problem(), scheme=good, **kw)
    assert testing.assert_conserves(res, momentum=1e-12, mass=0.0)["momentum"] < 1e-13
    res = hydro.run(toy_problem(), scheme=bad, **kw)
    with pytest.raises(AssertionError, match="total momentum not conserved") as exc:
        testing.assert_conserves(res, momentum=1e-12)
    scale = float(np.sum(res.state.m * np.linalg.norm(res.state.v, axis=1)))
    drift = np.linalg.norm(res.log["momentum"] - res.log["momentum"][0], axis=1).max() / scale
    assert drift > 1e-7 and number_in(measured(exc), drift)


def test_conserves_on_a_hydro_run_and_its_messages():
    from meshless.testing.suite import AV, flow_problem
    # 10^2 particles (the conformance suite's "ci" flow): 8^2 = 64 cannot hold the SPH
    # family's default 40 neighbours (quintic, 2D) in the periodic unit box (issue 20 defaults;
    # the energy error moved from 4.6e-7 (cubic / 32, n = 8) to 1.1e-6, inside the same band)
    prob = flow_problem(10)
    res = hydro.run(prob, scheme="ssph", dt=2e-3, t_end=0.04, av=AV, progress=False)
    d = testing.assert_conserves(res, momentum=1e-12, energy=1e-4, mass=0.0, initial=prob)
    assert d["momentum"] < 1e-14 and d["mass"] == 0.0 and 1e-8 < d["energy"] < 1e-4
    with pytest.raises(AssertionError, match="total energy not conserved") as exc:
        testing.assert_conserves(res, energy=d["energy"] / 2, initial=prob)
    assert number_in(measured(exc), d["energy"])
    with pytest.raises(ValueError, match="at least one bound"):
        testing.assert_conserves(res)


# ------------------------------------------------------------------ convergence
def test_order_one_estimator_fails_expected_two():
    ns = np.array([16, 32, 64, 128])
    f, df = np.sin, np.cos
    x0 = 0.3
    forward = [abs((f(x0 + 1 / n) - f(x0)) * n - df(x0)) for n in ns]          # first order
    central = [abs((f(x0 + 1 / n) - f(x0 - 1 / n)) * n / 2 - df(x0)) for n in ns]
    o = testing.assert_order(ns, central, expected=2, band=0.05)
    assert abs(o.order - 2) < 0.01 and o.stderr < 0.01 and len(o.pairwise) == 3
    q1 = testing.convergence_order(ns, forward)
    with pytest.raises(AssertionError, match=r"outside \[1\.9, 2\.1\] \(expected 2\)") as exc:
        testing.assert_order(ns, forward, expected=2)
    assert number_in(measured(exc), q1.order) and abs(q1.order - 1) < 0.05
    # at least 0.9: a one-sided band
    testing.assert_order(ns, forward, expected=1, band=(0.1, np.inf))


def test_convergence_order_spread_and_kinds():
    h = np.array([0.1, 0.05, 0.025, 0.0125])
    e = 3 * h ** 2 * np.array([1.0, 1.1, 0.95, 1.02])
    o = testing.convergence_order(h, e)
    x, y = np.log(h), np.log(e)
    q, c = np.polyfit(x, y, 1)
    r = y - (q * x + c)
    se = np.sqrt(np.sum(r ** 2) / 2 / np.sum((x - x.mean()) ** 2))
    assert o.order == pytest.approx(q, abs=1e-12) and o.stderr == pytest.approx(se, rel=1e-10)
    assert o.spread == (min(o.pairwise), max(o.pairwise)) and float(o) == o.order
    # n (particles per side) and h give the same order
    assert testing.convergence_order(1 / h, e, kind="n").order == pytest.approx(o.order)
    assert testing.convergence_order([10, 20, 40], [1.0, 0.25, 0.0625]).order == pytest.approx(2)
    with pytest.raises(ValueError, match="kind"):
        testing.convergence_order(h, e, kind="spacing")


# ------------------------------------------------------------------ runs
def test_restart_bitwise_and_a_global_rng_fails():
    wave = problems.get("soundwave", dim=1, n=32)
    assert testing.assert_restart_bitwise(wave, MyScheme, t_end=0.1) > 5
    with pytest.raises(AssertionError, match="not bitwise the uninterrupted run") as exc:
        testing.assert_restart_bitwise(wave, GlobalRNGBug, t_end=0.1)
    assert re.search(r"measured: \w+ differs by up to [0-9.e-]+ \(particle \d+, \d+ differ\)",
                     measured(exc))
    assert "numpy.random.Generator" in str(exc.value)


class Drag(SSPH):
    """A force on the absolute velocity (a drag): not Galilean invariant."""

    name = "ssph-with-drag"

    def evaluate(self, sim, x, v, u, V, alpha, t):
        out = super().evaluate(sim, x, v, u, V, alpha, t)
        out.F = out.F - 0.1 * sim.state.m[:, None] * v
        return out


class Pushed(SSPH):
    """A force on particle 0 only: a uniform state does not stay uniform."""

    name = "ssph-pushed"

    def evaluate(self, sim, x, v, u, V, alpha, t):
        out = super().evaluate(sim, x, v, u, V, alpha, t)
        out.F[0] += 1e-6 * sim.state.m[0]
        return out


def test_galilean_invariance_and_a_drag_fails():
    wave = problems.get("soundwave", dim=1, n=32, amplitude=1e-3)
    assert testing.assert_galilean_invariant(wave, "ssph", boost=0.5, t_end=0.05) < 1e-12
    with pytest.raises(AssertionError, match="not Galilean invariant") as exc:
        testing.assert_galilean_invariant(wave, Drag, boost=0.5, t_end=0.05)
    m = re.search(r"= ([0-9.e+-]+) at t", measured(exc))
    assert m and float(m.group(1)) > 1e-4


def test_uniform_state_and_a_pushed_particle_fails():
    for dim in (1, 2, 3):
        assert testing.assert_uniform_state_stays_uniform("ssph", dim, steps=5) < 1e-12
    with pytest.raises(AssertionError, match="does not keep a uniform state uniform") as exc:
        testing.assert_uniform_state_stays_uniform(Pushed, 2, steps=5)
    assert "velocity of particle 0" in measured(exc)


def test_engines_agree_and_a_python_step_one_ulp_off_fails(monkeypatch):
    sod = problems.get("sod", n=100)
    assert testing.assert_engines_agree(sod, "ssph", t_end=0.02) > 10
    with pytest.raises(ValueError, match="has no compiled hooks"):
        testing.assert_engines_agree(sod, "mfm", t_end=0.02)
    # the Python step's evaluation one ulp off (the compiled loop calls the flavour directly)
    from meshless.hydro.sph.schemes import ZYScheme
    real = ZYScheme.evaluate

    def off(self, *a, **k):
        out = real(self, *a, **k)
        out.F = out.F * (1 + 2 ** -52)
        return out
    monkeypatch.setattr(ZYScheme, "evaluate", off)
    with pytest.raises(AssertionError, match="compiled step loop and the Python step differ"):
        testing.assert_engines_agree(sod, "ssph", t_end=0.02)


# ------------------------------------------------------------------ doctests, imports
@pytest.mark.parametrize("module", ["asserts", "runs", "suite", "_report"])
def test_doctests(module):
    import importlib
    mod = importlib.import_module(f"meshless.testing.{module}")
    res = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert res.failed == 0, res
    assert res.attempted > 0 or module == "_report"


def test_every_helper_has_an_example():
    for name in testing.__all__:
        obj = getattr(testing, name)
        if callable(obj) and name.startswith(("assert_", "convergence", "conformance")):
            assert ">>>" in (obj.__doc__ or ""), name


def test_imports_without_pytest():
    """Installing without the test extra still imports meshless.testing (pytest only in the
    plugin module)."""
    code = ("import sys; sys.modules['pytest'] = None\n"
            "import meshless.testing, meshless.testing.suite, meshless.testing.runs\n"
            "try:\n    import meshless.testing.plugin\nexcept ImportError:\n    print('plugin"
            " needs pytest')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "plugin needs pytest"


def test_fmt():
    assert fmt(0.000348712) == "0.0003487" and fmt(3) == "3" and fmt(2.0) == "2"
    assert fmt(None) == "None" and fmt("x") == "x"


def test_plugin_fixtures_problem_and_converged(problem, converged):
    """The plugin's fixtures (active in this suite through the pytest11 entry point)."""
    o = converged("ssph", "soundwave", [32, 64, 128], "l1_v_rel", dim=1, t_end=0.25)
    # the conformance suite's soundwave_1d row of ssph (tests/test_testing_conformance.py):
    # 1.590 at ssph's 1D defaults (quintic, 6 neighbours, Morris & Monaghan switch with floor
    # 0.1; issue 20), was 0.9332 with the cubic at 8 and constant alpha = 1
    assert o.order == pytest.approx(1.590, abs=0.01) and len(o.errors) == 3
    u = problem("uniform", dim=2, n=8)
    assert u.name == "uniform" and u.x.shape == (64, 2) and np.all(u.v[:, 0] == 0.0)
    f = problem("random-flow", n=8)
    assert f.x.shape == (64, 2) and f.name == "random-flow"
    assert problem("sod", n=50).name == "sod"


def test_a_user_scheme_keeps_its_declared_kernel_and_neighbours():
    """MyScheme declares the Wendland C2 at 5 / 40 / 100 neighbours: the defaults table (issue
    20) gives the SPH family's kernel only to schemes that declare none (it gave MyScheme the
    cubic at 8 with the switch after the merge: the page's sound-wave order 0.99 became 1.14)."""
    assert hydro.defaults(MyScheme, 2) == {"kernel": "wendland_c2", "neighbours": 40.0, "av": {},
                                           "source": "own"}
    sim = hydro.Simulation(problems.get("soundwave", dim=1, n=32), MyScheme())
    assert sim.kernel_name == "wendland_c2" and sim.n_ngb == 5.0 and sim.av == hydro.Viscosity()
    assert hydro.defaults(SSPH, 2)["kernel"] == "quintic"      # declares none: the family's
