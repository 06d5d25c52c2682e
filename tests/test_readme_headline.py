"""The README's headline table (``meshless report --readme``): every number in it is one a test
reproduces.

Each headline cell is a value of a study table, so it is asserted against the number that the
test of that study pins by a run (``MEASURED*`` of the study tests, each compared with a fresh
run there) or against the README's detailed table it repeats (whose cells are asserted by
reproduction, ``tests/test_readme_numbers.py``). The strong-shock column is asserted next to its
runs (``tests/test_shocks.py::test_strong_shock_no_density_spike_n400`` at the library defaults,
``tests/test_mfm.py::test_strong_shock_n400`` at 4, ``tests/test_efg_hydro.py::test_strong_shock_400``
for efg, full tier). Bands: 10%, orders max(10%, 0.03).
"""
import pytest
import readme_tables as readme
from test_hydrostatic_study import MEASURED as MEASURED_AIR
from test_hydrostatic_study import ROUNDOFF_SEEDED as SEEDED_AIR
from test_kh_sharp import C10_32
from test_kh_study import MEASURED_M1
from test_noise_study import MEASURED_E0, MEASURED_L1

#: the KH grid reference M(1) (pyro 192^2; ``tests/test_kh_study.py::test_grid_reference_value``)
GRID_M1 = 0.04718
#: the estimator whose gradient order is each method's consistency (studies/consistency.py)
ESTIMATOR = {"mfm": "lanson-vila", "efg": "mls1"}

#: (column prefix, the test or table that reproduces the value)
COLUMNS = {
    "gradient consistency order": "the 'Consistent?' table (order, 32 neighbours)",
    "E0 noise": "tests/test_noise_study.py (MEASURED_E0)",
    "contact blip": "the 'Sod order' table (blip, contrast 4)",
    "square shape error": "the 'Sod order' table (square shape error, t = 2)",
    "strong-shock L1": "tests/test_shocks.py / tests/test_mfm.py / tests/test_efg_hydro.py "
                       "strong-shock n = 400 (slow; efg full)",
    "KH M(": "tests/test_kh_study.py (MEASURED_M1 / grid M(1))",
    "sharp KH growth": "tests/test_kh_sharp.py (C10_32: rate / sigma at contrast 10, n = 32)",
    "Gresho order": "tests/test_noise_study.py (MEASURED_L1 order)",
    "air/water": "tests/test_hydrostatic_study.py (MEASURED)",
}


def headline_cells():
    """[(method, column prefix, column label)] of every numeric headline cell."""
    key = readme.headline_key()
    out = []
    for method, cols in readme.table(key).items():
        for col, text in list(cols.items())[1:]:
            if readme._NUM.search(text):
                (prefix,) = [p for p in COLUMNS if col.startswith(p)]
                out.append((method, prefix, col))
    return out


def _value(method, prefix, col):
    return readme.number(readme.headline_key(), method, col)


@pytest.mark.parametrize("method,prefix,col",
                         [c for c in headline_cells() if c[1] != "strong-shock L1"])
def test_headline_cell(method, prefix, col):
    got = _value(method, prefix, col)
    if prefix == "gradient consistency order":
        want = readme.number("order, 32 neighbours", ESTIMATOR.get(method, "sph"),
                             "order, 32 neighbours")
        # the headline prints 3 digits, the table 2
        assert got == pytest.approx(want, abs=0.006)
    elif prefix == "contact blip":
        assert got == pytest.approx(readme.number("Sod order", method, "blip, contrast 4"),
                                    rel=0.01, abs=1e-12)
    elif prefix == "square shape error":
        assert got == pytest.approx(readme.number("Sod order", method,
                                                  "square shape error, t = 2"), rel=0.01, abs=1e-12)
    elif prefix == "E0 noise":
        assert got == pytest.approx(MEASURED_E0[method], rel=0.1)
    elif prefix == "KH M(":
        assert "M(1)" in col
        assert got == pytest.approx(MEASURED_M1[method] / GRID_M1, rel=0.1)
    elif prefix == "Gresho order":
        assert got == pytest.approx(MEASURED_L1[method][3], abs=max(0.1 * MEASURED_L1[method][3],
                                                                    0.03))
    elif prefix == "air/water":
        if method in SEEDED_AIR:   # round-off-seeded at t = 1: the bound its test pins
            assert MEASURED_AIR["disph"] < got < MEASURED_AIR["ssph"]
        else:
            assert got == pytest.approx(MEASURED_AIR[method], rel=0.1)
    elif prefix == "sharp KH growth":
        assert got == pytest.approx(C10_32[method], abs=0.02)
    else:  # pragma: no cover - COLUMNS and this test go together
        raise AssertionError(prefix)


def test_every_headline_column_is_known():
    labels = list(next(iter(readme.table(readme.headline_key()).values())))[1:]
    for lab in labels:
        assert sum(lab.startswith(p) for p in COLUMNS) == 1, lab
    assert len(headline_cells()) >= 50


def strong_cell(scheme):
    """The README headline's strong-shock L1 of ``scheme`` (None when it says missing)."""
    col = readme.headline_column("strong-shock L1")
    try:
        return readme.number(readme.headline_key(), scheme, col)
    except LookupError:
        return None
