"""The meshless pytest plugin: the conformance suite on any scheme, and three fixtures.

Registered through the ``pytest11`` entry point (pyproject.toml), so it is active wherever
meshless is installed. The only module of :mod:`meshless.testing` that imports pytest.

``pytest --meshless-scheme mypackage.module:MyScheme`` (or a name of ``hydro.SCHEMES``; the
option repeats) runs the conformance suite of :mod:`meshless.testing.suite` on that
scheme from any folder, with no test file of the user's: one test id per property,
``test_meshless_conformance[<scheme>:<property>]``. A claimed property fails when its
measurement misses the bound; an unclaimed one is skipped with its measured value as the reason
(``pytest -rs`` lists them). ``--meshless-size default`` runs the larger sizes (< 60 s per
scheme), the default is ``ci`` (seconds).

Fixtures, for a user's own tests:

``scheme``
    a fresh Scheme object of the (first) ``--meshless-scheme``; without the option the test
    is skipped.
``problem``
    a factory, ``problem("soundwave", dim=1, n=32)``: :func:`meshless.problems.get`, plus
    ``"uniform"`` (:func:`meshless.testing.uniform_problem`) and ``"random-flow"`` (the
    conformance suite's random flow on a jittered lattice, ``n`` per side).
``converged``
    a convergence series, ``converged(scheme, "soundwave", [32, 64, 128], metric="l1_v_rel",
    dim=1, t_end=0.25)`` -> :class:`meshless.testing.Order` of the metric over the sizes.
"""
from __future__ import annotations

import importlib
import sys

import pytest

__all__ = ["pytest_addoption", "pytest_configure", "pytest_generate_tests", "load_scheme",
           "test_meshless_conformance"]


def load_scheme(spec):
    """``"package.module:ClassName"`` -> the class (or instance); a plain name of
    ``hydro.SCHEMES`` -> that name."""
    if ":" not in spec:
        from meshless.hydro import SCHEMES
        if spec in SCHEMES:
            return spec
        raise pytest.UsageError(f"--meshless-scheme {spec!r}: give module:Class (e.g. "
                                f"mypackage.schemes:MyScheme) or one of {', '.join(SCHEMES)}")
    mod_name, _, attr = spec.partition(":")
    if "" not in sys.path and "." not in sys.path:
        sys.path.insert(0, "")           # the folder pytest runs in, as ``python -m`` does
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise pytest.UsageError(f"--meshless-scheme {spec!r}: cannot import {mod_name!r} "
                                f"({exc}); run pytest where it is importable or set "
                                "PYTHONPATH") from None
    try:
        return getattr(mod, attr)
    except AttributeError:
        raise pytest.UsageError(f"--meshless-scheme {spec!r}: module {mod_name!r} has no "
                                f"attribute {attr!r}") from None


def pytest_addoption(parser):
    group = parser.getgroup("meshless", "meshless scheme conformance")
    group.addoption("--meshless-scheme", action="append", default=[], metavar="MODULE:CLASS",
                    help="run the meshless conformance suite on this scheme (module:Class or a "
                         "name of meshless.hydro.SCHEMES); repeat for several")
    group.addoption("--meshless-size", default="ci", choices=("ci", "default"),
                    help="sizes of the conformance suite: ci (seconds, default) or default "
                         "(larger, < 60 s per scheme)")


def pytest_configure(config):
    specs = config.getoption("meshless_scheme", default=[])
    config._meshless_schemes = [(s, load_scheme(s)) for s in specs]
    config._meshless_cache = {}
    if specs:
        # collect this module's test (the suite) whatever folder pytest runs in
        here = __file__
        if here not in config.args:
            config.args.append(here)


def _label(spec, obj):
    name = getattr(obj, "name", None)
    return name if isinstance(name, str) and name and name != "scheme" else spec


def pytest_generate_tests(metafunc):
    if metafunc.function.__name__ != "test_meshless_conformance" or \
            getattr(metafunc, "_meshless_done", False):
        return                  # (called as the plugin's hook and as the test module's)
    metafunc._meshless_done = True
    from meshless.testing.suite import PROPERTIES
    schemes = getattr(metafunc.config, "_meshless_schemes", [])
    params, ids = [], []
    for spec, obj in schemes:
        for name in PROPERTIES:
            params.append((spec, obj, name))
            ids.append(f"{_label(spec, obj)}:{name}")
    metafunc.parametrize("meshless_case", params, ids=ids)


def test_meshless_conformance(meshless_case, request):
    """One property of one scheme (see the module docstring)."""
    from meshless.testing._report import fmt
    from meshless.testing.suite import check_property

    spec, obj, name = meshless_case
    cache = request.config._meshless_cache.setdefault(spec, {})
    row = check_property(obj, name, request.config.getoption("meshless_size"), cache=cache)
    detail = f" ({row.detail})" if row.detail else ""
    if not row.claimed:
        verdict = "n/a" if row.passed is None else ("passes" if row.passed else "fails")
        pytest.skip(f"{name} not claimed: measured {fmt(row.measured)}, bound {row.bound}, "
                    f"{verdict}{detail}")
    if row.passed is None:
        pytest.skip(f"claimed but not applicable{detail}")
    if not row.passed:
        pytest.fail(f"{_label(spec, obj)} claims {name!r}: measured {fmt(row.measured)}, "
                    f"bound {row.bound}{detail}", pytrace=False)


# ------------------------------------------------------------------ fixtures
@pytest.fixture
def scheme(request):
    """A fresh Scheme object of the first ``--meshless-scheme``."""
    from meshless.testing.runs import scheme_object
    schemes = getattr(request.config, "_meshless_schemes", [])
    if not schemes:
        pytest.skip("no scheme given: run pytest --meshless-scheme module:Class")
    return scheme_object(schemes[0][1])


@pytest.fixture
def problem():
    """Factory: ``problem(name, **params)`` -> a hydro problem (see the module docstring)."""
    def make(name, **params):
        if name == "uniform":
            from meshless.testing.runs import uniform_problem
            return uniform_problem(**params)
        if name == "random-flow":
            from meshless.testing.suite import flow_problem
            return flow_problem(**params)
        from meshless import problems
        return problems.get(name, **params)
    return make


@pytest.fixture
def converged(problem):
    """``converged(scheme, name, sizes, metric, t_end=None, **params)`` -> Order of the
    problem's ``metric`` (a key of ``Problem.measure``) over the sizes ``n``."""
    def series(scheme, name, sizes, metric, t_end=None, run=None, **params):
        from meshless import hydro
        from meshless.testing.asserts import convergence_order
        from meshless.testing.runs import scheme_object
        errs = []
        for n in sizes:
            prob = problem(name, n=n, **params)
            res = hydro.run(prob, scheme=scheme_object(scheme), t_end=t_end, progress=False,
                            **(run or {}))
            errs.append(float(prob.measure(res.state, res.t)[metric]))
        return convergence_order(sizes, errs)
    return series
