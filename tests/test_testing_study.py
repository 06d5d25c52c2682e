"""studies/conformance.py (issue 21, Deliver 4): the conformance table as a study of the report.

A reduced run (two schemes, a few properties) through the study runner writes the tables with
the stated columns and cells; the study's quick cases are the suite at the "ci" size for every
scheme in hydro.SCHEMES (the full table is pinned in tests/test_testing_conformance.py).
"""
import csv

from meshless import study
from meshless.hydro import SCHEMES

PROPS = ["momentum", "mass", "contact", "engines", "error:cfl"]


def test_cases_cover_every_scheme():
    mod = study.load_study("conformance")
    assert set(c["scheme"] for c in mod.cases(True)) == set(SCHEMES)
    assert len(mod.cases(True)) == len(SCHEMES)
    assert {c["size"] for c in mod.cases(True)} == {"ci"}
    assert {c["size"] for c in mod.cases(False)} == {"default"}


def test_reduced_study_tables(tmp_path, monkeypatch):
    mod = study.load_study("conformance")
    small = [{"scheme": s, "size": "ci", "properties": PROPS} for s in ("ssph", "disph")]
    monkeypatch.setattr(mod, "cases", lambda quick: small)
    run = study.run_study(mod, quick=True, workers=1, out=tmp_path, progress=False)
    assert run.ok, run.failed
    d = tmp_path / "conformance"
    md = (d / "conformance.md").read_text()
    assert md.splitlines()[0] == "| scheme | momentum | mass | contact | engines |"
    ssph = next(ln for ln in md.splitlines() if ln.startswith("| ssph |"))
    # ssph claims momentum and mass (yes*), does not claim the contact and fails it (no 0.502;
    # 0.49 before the issue-20 defaults: tests/test_testing_conformance.py has the pinned rows)
    cells = [c.strip() for c in ssph.strip("|").split("|")]
    assert cells[1].startswith("yes* ") and cells[2] == "yes* 0"
    assert cells[3].startswith("no 0.50") and cells[4] == "yes* 0"
    disph = next(ln for ln in md.splitlines() if ln.startswith("| disph |"))
    assert "yes* 0.1017" in disph          # disph's blip (0.09234 before the issue-20 defaults)
    with open(d / "conformance_long.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["scheme", "property", "claimed", "passed", "measured", "bound",
                             "detail"]
    assert len(rows) == 2 * len(PROPS)
    assert "| ssph | 1 / 1 | - |" in (d / "errors.md").read_text()
    assert (d / "properties.md").exists() and (d / "cost.md").exists()
    assert (d / "headline.json").read_text().strip() == "{}"
