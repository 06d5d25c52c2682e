"""Every number of the README's results tables is asserted by a test (issue 12, item 3).

The values are read from README.md (``tests/readme_tables.py``) and compared with a run at the
size the README quotes, through the study functions that wrote the tables (``studies/*.py``
``run_case``): within 10% (orders: max(10%, 0.03); round-off-level cells: an upper bound).
Most cells are asserted next to the run that already happens in the default suite (the tests
named in ``COVERED``); the rest are here, marked ``slow``.
``test_every_results_number_is_asserted`` fails when a results table gains a number that no
test checks: add the test and its entry in ``COVERED``.

Not covered: the "What it costs" table (benchmarks/*.py wall-clock timings; the test suite
asserts no timings).
"""
import functools

import pytest
import readme_tables as readme

from meshless.study import load_study

CONS = "order, 32 neighbours"
SHOCK = "Sod order"
WEAK = "poisson-sine"
AIR = "ratio 10, near"
COND = "set, H/dx"

SCHEMES = ("ssph", "ssph-ac", "disph", "ydisph", "ve")
ESTIMATORS = ("sph", "sph-diff", "sph-corrected", "lanson-vila", "mls1", "mls2")


def _covered():
    c = {}

    def add(table, rows, cols, where):
        for r in rows:
            for col in cols:
                c[(table, r, col)] = where

    e2e = "tests/test_consistency_study.py::test_quick_study_end_to_end (slow)"
    add(CONS, ESTIMATORS, (CONS, "finest ratio", "order, growing neighbours"), e2e)
    add(CONS, ("fem-p1 (mesh, same DOF)", "fem-p2 (mesh, same DOF)"), (CONS, "finest ratio"), e2e)
    add(SHOCK, SCHEMES + ("spsph", "mfm"), ("Sod L1(rho), n = 800", "Sod order"),
        "tests/test_shocks.py::test_sod_readme_numbers (slow; ssph, disph L1 also test_sod_order)")
    add(SHOCK, ("efg",), ("Sod L1(rho), n = 800", "Sod order"),
        "tests/test_efg_hydro.py::test_sod_1d_order_200_to_1600 (slow)")
    add(SHOCK, SCHEMES + ("spsph", "mfm", "efg"), ("blip, contrast 4", "blip, contrast 10"),
        "tests/test_contact.py::test_blip_readme_numbers (slow; ssph, disph at 4 also "
        "test_contact_blip_disph_vs_ssph_1d)")
    add(SHOCK, ("ssph", "disph"), ("square shape error, t = 2",),
        "tests/test_contact.py::test_square_disph_vs_ssph")
    add(SHOCK, ("ssph-ac", "ydisph", "ve", "spsph", "mfm", "efg"), ("square shape error, t = 2",),
        "tests/test_contact.py::test_square_readme_numbers (slow)")
    add(WEAK, ("efg1", "efg2"), ("poisson-sine",),
        "tests/test_galerkin_core.py::test_poisson_sine_order{1,2}_converges")
    add(WEAK, ("efg1", "efg2"), ("cantilever",),
        "tests/test_galerkin_elasticity.py::test_cantilever_order{1,2}")
    add(WEAK, ("efg1", "efg2"), ("plate-hole",),
        "tests/test_galerkin_elasticity.py::test_plate_with_hole_order{1,2}")
    add(WEAK, ("efg1-plain", "efg1-split", "fem-p1"), ("interface-line",),
        "tests/test_galerkin_interface.py::test_line_interface_orders")
    add(WEAK, ("efg1-plain", "efg1-split", "fem-p1"), ("interface-circle",),
        "tests/test_galerkin_interface.py::test_circle_interface_orders")
    for cell in WEAK_SLOW:
        c[(WEAK,) + cell[::-1]] = "tests/test_readme_numbers.py::test_weak_form_orders (slow)"
    add(AIR, AIR_METHODS, (AIR, "ratio 10, far", "ratio 1000, near"),
        "tests/test_readme_numbers.py::test_air_water_table (slow)")
    one = "1D lattice, H = 4 dx"
    add(COND, (one,), ("cubic", "quintic", "wendland_c2", "wendland_c4"),
        "tests/test_conditioning_study.py::test_readme_table_1d")
    add(COND, ("2D lattice, H = 3 dx",), ("cubic", "quintic", "wendland_c2", "wendland_c4"),
        "tests/test_conditioning_study.py::test_readme_table_2d (slow)")
    add(COND, ("2D glass, H = 3 dx",), ("cubic", "wendland_c2"),
        "tests/test_conditioning_study.py::test_irregular_set_gives_negative_volumes_for_the_cubic")
    add(COND, ("2D glass, H = 3 dx",), ("quintic", "wendland_c4"),
        "tests/test_conditioning_study.py::test_readme_table_2d (slow)")
    from test_readme_headline import COLUMNS, headline_cells
    for method, prefix, col in headline_cells():
        c[(readme.headline_key(), method, col)] = "tests/test_readme_headline.py, via " + COLUMNS[prefix]
    return c


#: (problem, method) of the weak-form cells asserted here (the others sit in the galerkin tests)
WEAK_SLOW = ([(p, m) for p in ("poisson-sine", "cantilever", "plate-hole") for m in ("fem-p1", "fem-p2")]
             + [("heat", m) for m in ("efg1", "efg2", "fem-p1", "fem-p2")]
             + [(p, m) for p in ("interface-line", "interface-circle") for m in ("efg2-split", "fem-p2")])
AIR_METHODS = ("sph-eq13", "sph-diff", "disph-eq13", "disph-diff", "disph-eom", "mls1", "mls2",
               "efg1-plain", "efg1-split", "efg2-split")
COVERED = _covered()


def test_every_results_number_is_asserted():
    cells = readme.numeric_cells()
    missing = sorted(cells - set(COVERED))
    stale = sorted(set(COVERED) - cells)
    assert not missing, f"README results cells without a test: {missing}"
    assert not stale, f"COVERED lists cells the README no longer has: {stale}"
    assert len(cells) >= 150


# ------------------------------------------------------------------ weak form (slow part)

@functools.lru_cache(maxsize=None)
def _galerkin_orders(problem, method):
    """L2 order of one (problem, method) over the galerkin study's quick sizes, as it fits it."""
    mod = load_study("galerkin")
    cases = [c for c in mod.cases(True) if c.get("problem") == problem and c.get("method") == method
             and c.get("mass", "consistent") == "consistent"]
    assert len(cases) == 3, cases
    results = [(c, mod.run_case(c)) for c in cases]
    orders = {(o["method"], o["norm"]): o["order"] for o in mod._fit_orders(mod._error_rows(results))}
    return orders[(method, "l2")]


@pytest.mark.slow
@pytest.mark.parametrize("problem,method", WEAK_SLOW)
def test_weak_form_orders(problem, method):
    """README "Weak form" L2 orders (measured fem-p1 1.98 / 1.58 / 1.82 / 1.98 / 1.99 / 1.96,
    fem-p2 3.00 / 3.54 / 3.62 / 3.02 / 3.01 / 3.02, heat efg1 2.31, efg2 3.44, interfaces
    efg2-split 3.54 / 3.27)."""
    readme.check(_galerkin_orders(problem, method), WEAK, method, problem, abs_tol=0.03)


# ------------------------------------------------------------------ air on water (slow)

#: cells at round-off: the printed digits are not portable, an upper bound (3x) is asserted
ROUNDOFF = {("mls1", "ratio 10, far"), ("mls2", "ratio 10, far")} | {
    (m, c) for m in ("efg1-split", "efg2-split") for c in (AIR, "ratio 10, far", "ratio 1000, near")}


@functools.lru_cache(maxsize=None)
def _air_water(ratio):
    mod = load_study("galerkin")
    (case,) = [c for c in mod.cases(True) if c["kind"] == "air_water" and c["ratio"] == ratio]
    assert case["n"] == 48
    return {r["method"]: r for r in mod.run_case(case)["rows"]}


@pytest.mark.slow
@pytest.mark.parametrize("col", [AIR, "ratio 10, far", "ratio 1000, near"])
def test_air_water_table(col):
    """README "Air on water" (lattice n = 48): max relative error of grad p near / far."""
    ratio = 1000.0 if col.startswith("ratio 1000") else 10.0
    key = "err_far" if col.endswith("far") else "err_near"
    rows = _air_water(ratio)
    for m in AIR_METHODS:
        if (m, col) in ROUNDOFF:
            readme.check_below(rows[m][key], AIR, m, col, factor=3.0)
        else:
            readme.check(rows[m][key], AIR, m, col)
