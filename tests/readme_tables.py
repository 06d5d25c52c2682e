"""The README's results tables, read from README.md itself (a helper module, not a test file).

Tests that reproduce a README number compare with the number printed in README.md, so the
README cannot drift from what the tests assert: ``check(measured, "Sod order", "ssph", "Sod
order")`` finds the table whose header has the cell "Sod order", the row whose first cell is
"ssph", and asserts the measured value lies within the band (default +-10%) of the printed one.
``numeric_cells()`` lists every number of the results tables; ``tests/test_readme_numbers.py``
checks that each one is asserted somewhere (``COVERED``).
"""
from __future__ import annotations

import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"
_NUM = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
#: the results tables this module serves, by a cell of their header
RESULTS_TABLES = ("order, 32 neighbours", "Sod order", "poisson-sine", "ratio 10, near",
                  "set, H/dx")


def _tables(text=None):
    text = README.read_text(encoding="utf-8") if text is None else text
    out, cur = [], None
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|") and s.endswith("|"):
            cells = [c.strip() for c in s.strip("|").split("|")]
            if cur is None:
                cur = {"header": cells, "rows": []}
                out.append(cur)
            elif not all(set(c) <= set("-: ") for c in cells):
                cur["rows"].append(cells)
        else:
            cur = None
    return out


def table(header_cell: str) -> dict:
    """{first cell of a row: {header cell: cell text}} of the table with that header cell."""
    found = [t for t in _tables() if header_cell in t["header"]]
    if len(found) != 1:
        raise LookupError(f"README.md has {len(found)} tables with a header cell {header_cell!r}")
    t = found[0]
    return {r[0]: dict(zip(t["header"], r)) for r in t["rows"]}


def cell(header_cell: str, row: str, col: str) -> str:
    t = table(header_cell)
    if row not in t or col not in t[row]:
        raise LookupError(f"README.md table {header_cell!r} has no cell ({row!r}, {col!r})")
    return t[row][col]


def number(header_cell: str, row: str, col: str, index: int = 0) -> float:
    """The ``index``-th number printed in that README cell (``"cond 2.5e5, 29% negative"``)."""
    nums = _NUM.findall(cell(header_cell, row, col))
    if len(nums) <= index:
        raise LookupError(f"README.md cell ({row!r}, {col!r}) of {header_cell!r} holds no number "
                          f"#{index}: {cell(header_cell, row, col)!r}")
    return float(nums[index])


def check(measured: float, header_cell: str, row: str, col: str, rel: float = 0.1,
          abs_tol: float = 0.0, index: int = 0) -> float:
    """Assert |measured - README| <= max(rel |README|, abs_tol); returns the README value."""
    want = number(header_cell, row, col, index)
    tol = max(rel * abs(want), abs_tol)
    assert abs(measured - want) <= tol, (
        f"README.md {header_cell!r} ({row}, {col}) says {want:g}, measured {measured:.6g} "
        f"(band +-{tol:.3g})")
    return want


def check_below(measured: float, header_cell: str, row: str, col: str, factor: float = 3.0,
                index: int = 0) -> float:
    """For round-off-level cells (1.6e-14, 6.79e-11, cond 2.3e17 of a singular matrix): the
    printed digits are not reproducible across machines, so assert the value stays below
    ``factor`` times the printed one (or, with factor < 1, above it)."""
    want = number(header_cell, row, col, index)
    if factor >= 1:
        assert measured <= factor * want, (
            f"README.md {header_cell!r} ({row}, {col}) says {want:g}, measured {measured:.3g} "
            f"(> {factor:g}x)")
    else:
        assert measured >= factor * want, (
            f"README.md {header_cell!r} ({row}, {col}) says {want:g}, measured {measured:.3g} "
            f"(< {factor:g}x)")
    return want


#: the first column label of the headline table (``meshless report --readme``)
HEADLINE_FIRST = "gradient consistency order"


def headline_key() -> str:
    """The exact header cell of the headline table's first column (its label carries the
    study's wording and the "(better)" suffix)."""
    for t in _tables():
        if t["header"][0] == "method" and len(t["header"]) > 1 \
                and t["header"][1].startswith(HEADLINE_FIRST):
            return t["header"][1]
    raise LookupError(f"README.md has no headline table (a column {HEADLINE_FIRST!r}...)")


def headline_column(prefix: str) -> str:
    """The headline header cell that starts with ``prefix`` ("E0 noise", "KH M(", ...)."""
    cols = [c for c in next(iter(table(headline_key()).values())) if c.startswith(prefix)]
    if len(cols) != 1:
        raise LookupError(f"README.md headline has {len(cols)} columns starting {prefix!r}")
    return cols[0]


def numeric_cells() -> set:
    """{(table header cell, row, column)} of every cell with a number in the results tables
    (the headline table is keyed by :func:`headline_key`)."""
    out = set()
    for key in RESULTS_TABLES + (headline_key(),):
        for row, cols in table(key).items():
            for col, text in list(cols.items())[1:]:
                if _NUM.search(text):
                    out.add((key, row, col))
    return out
