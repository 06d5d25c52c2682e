"""meshless report (issue 10, item 4): the headline table, every study and method named, missing
ones shown as missing, the self-contained HTML, the README block, the studies' headline.json."""
import base64
import json
import pathlib
import re
import shutil

import numpy as np
import pytest

from meshless import cli, report, study

REPO = pathlib.Path(__file__).resolve().parents[1]

ALPHA = '''
"""Alpha: a study answering the consistency question for two methods."""
DESCRIPTION = "alpha measures a consistency order"
def cases(quick):
    return [{"n": n} for n in (1, 2)]
def run_case(p):
    return {"order": 1.0 + p["n"]}
def report(results, out, quick):
    from meshless.study import write_headline, write_table
    write_table([{"n": p["n"], "order": r["order"]} for p, r in results], out / "orders")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [0, 1])
    fig.savefig(out / "line.png", dpi=40)
    plt.close(fig)
    write_headline(out, {"consistency_order": {
        "label": "gradient order", "table": "orders.md", "better": "higher",
        "values": {"ssph": results[-1][1]["order"], "mfm": 1.5, "efg": float("nan")}}})
'''
BETA = 'DESCRIPTION = "beta is never run"\n' \
       'def cases(q): return [{"a": 1}]\ndef run_case(p): return {"a": 1}\n' \
       'def report(r, o, q): pass\n'


@pytest.fixture
def reduced(tmp_path):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "alpha.py").write_text(ALPHA)
    (d / "beta.py").write_text(BETA)
    out = tmp_path / "results"
    run = study.run_study("alpha", workers=1, out=out, directory=d, progress=False)
    assert run.ok
    return d, out


def _md_table(text, first_header):
    lines = text.splitlines()
    k = next(i for i, s in enumerate(lines) if s.startswith(f"| {first_header} |"))
    rows = []
    for s in lines[k:]:
        if not s.startswith("|"):
            break
        rows.append([c.strip() for c in re.split(r"(?<!\\)\|", s.strip()[1:-1])])
    return rows[0], rows[2:]


def test_report_names_every_method_and_study_and_shows_missing(reduced, capsys):
    d, out = reduced
    assert cli.main(["report", "--out", str(out), "--studies-dir", str(d)]) == 0
    md = (out / "report.md").read_text()
    head, rows = _md_table(md, "method")
    from meshless import hydro
    assert [r[0] for r in rows] == list(report.methods()) == list(hydro.SCHEMES)  # one order
    assert len(head) == 1 + len(report.QUESTIONS)
    assert head[1] == "gradient order (higher)"                   # the study's own label
    cells = {r[0]: dict(zip(head[1:], r[1:])) for r in rows}
    assert cells["ssph"]["gradient order (higher)"] == "**[3](alpha/orders.md)**"   # best: bold
    assert cells["mfm"]["gradient order (higher)"] == "[1.5](alpha/orders.md)"
    assert cells["efg"]["gradient order (higher)"] == "missing"   # NaN -> null -> missing
    assert cells["disph"]["gradient order (higher)"] == "missing"
    for q, label in report.QUESTIONS[1:]:                         # nobody answered these
        assert all(cells[m][label] == "missing" for m in cells), label
    assert all(c for r in rows for c in r)                        # never a blank cell
    # every study named; the one not run is missing
    shead, srows = _md_table(md, "study")
    status = {r[0]: r[1] for r in srows}
    assert set(status) == {"alpha", "beta"}
    assert status["alpha"].startswith("[run]") and status["beta"].startswith("missing (not run")
    assert "### alpha/orders" in md and "![alpha/line.png](alpha/line.png)" in md
    assert "study all: no record" in md

    html = (out / "report.html").read_text()
    assert "src='http" not in html and "href='http" not in html   # self-contained
    png = (out / "alpha" / "line.png").read_bytes()
    assert base64.b64encode(png).decode() in html
    assert "id='alpha-orders'" in html and "href='#alpha-orders'" in html
    assert html.count("<td class='missing'>missing</td>") == \
        sum(1 for r in rows for c in r[1:] if c == "missing")
    assert "beta" in html and "not run" in html


def test_study_all_ends_with_the_report_and_its_wall_time(tmp_path, capsys):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "alpha.py").write_text(ALPHA)
    (d / "beta.py").write_text(BETA)
    out = tmp_path / "res"
    assert cli.main(["study", "all", "--studies-dir", str(d), "--out", str(out), "--workers", "1",
                     "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert re.search(r"study all took \d+\.\d min", printed)
    md = (out / "report.md").read_text()
    last = md.strip().splitlines()[-1]
    assert re.match(r"study all took \d+\.\d min \(quick sizes, 2 studies, \d+ cores", last), last
    assert "study all took" in (out / "report.html").read_text()
    rec = json.loads((out / "study_all.json").read_text())
    assert rec["studies"] == ["alpha", "beta"] and rec["seconds"] > 0



def test_the_report_says_where_the_time_went(reduced):
    """The cases' recorded seconds summed per method and per study (issue 19: efg's share of
    the study time): planted seconds come back as the table's CPU minutes and shares; a case
    of an older version of the study, or outside the grid the last study all ran, is left out."""
    d, out = reduced
    cases = sorted((out / "alpha" / "cases").glob("*.json"))
    assert len(cases) == 2
    for f, (scheme, sec) in zip(cases, [("efg", 90.0), ("ssph", 30.0)]):
        doc = json.loads(f.read_text())
        doc["params"]["scheme"], doc["seconds"] = scheme, sec
        f.write_text(json.dumps(doc))
    stale = json.loads(cases[0].read_text())
    stale["version"], stale["seconds"] = "old", 1e6
    (cases[0].parent / "0stale.json").write_text(json.dumps(stale))
    data = report.gather(out, d)
    ct = report.case_time(data)
    assert ct["by_method"] == {"efg": 90.0, "ssph": 30.0} and ct["total"] == 120.0
    assert ct["by_study"] == {"alpha": 120.0}
    report.write_report(out, d)
    md = (out / "report.md").read_text()
    assert "The cases of these results took 2.0 CPU min" in md
    head, rows = _md_table(md[md.index("## Where the time went"):], "method")
    assert head == ["method", "CPU min", "share"]
    assert rows == [["efg", "1.50", "75.0%"], ["ssph", "0.50", "25.0%"]]
    assert "Where the time went" in (out / "report.html").read_text()
    # with a study all record, only the cases of its grid count (a full-only case drops out)
    report.record_study_all(out, 60.0, ["alpha"], quick=True)
    extra = json.loads(cases[1].read_text())
    (cases[0].parent / "ffffffff.json").write_text(json.dumps({**extra, "seconds": 500.0}))
    assert report.case_time(report.gather(out, d))["total"] == 120.0

# ------------------------------------------------------------------ README block

def _readme_copy(tmp_path):
    p = tmp_path / "README.md"
    shutil.copy(REPO / "README.md", p)
    return p


def _sections(text):
    a, b = text.index(report.BEGIN), text.index(report.END)
    return report._old_sections(text[a + len(report.BEGIN):b])


def _write_csv(path, header, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = [",".join(header)] + [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")


def _results_from_readme(out):
    """CSV files, in the studies' formats, holding the numbers the README prints."""
    import readme_tables as rt
    num = lambda s: float(rt._NUM.findall(s)[0])   # noqa: E731
    cons = rt.table("order, 32 neighbours")
    rows = []
    for est, r in cons.items():
        name = est.split(" ")[0]
        arr, ngb = ("mesh", "-") if name.startswith("fem") else ("glass", "32")
        rows.append([name, arr, "gradient", ngb, num(r["order, 32 neighbours"]), 2,
                     num(r["finest ratio"])])
        if r["order, growing neighbours"] != "-":
            rows.append([name, "glass", "gradient", "growing",
                         num(r["order, growing neighbours"]), 2, 1.0])
    _write_csv(out / "consistency" / "orders.csv",
               ["estimator", "arrangement", "quantity", "neighbours", "order", "dim",
                "ratio_finest"], rows)
    sh = rt.table("Sod order")
    _write_csv(out / "shocks" / "l1.csv", ["scheme", "problem", "n", "quantity", "l1"],
               [[s, "sod", 800, "rho", r["Sod L1(rho), n = 800"]] for s, r in sh.items()])
    _write_csv(out / "shocks" / "orders.csv", ["scheme", "problem", "quantity", "order", "config"],
               [[s, "sod", "rho", r["Sod order"], "default"] for s, r in sh.items()])
    _write_csv(out / "contact" / "blip.csv", ["scheme", "contrast", "blip", "width"],
               [[s, c, r[f"blip, contrast {c}"], 0.1] for s, r in sh.items() for c in (4, 10)])
    _write_csv(out / "contact" / "square.csv", ["scheme", "t", "shape_error"],
               [[s, t, r["square shape error, t = 2"] if t == 2.0 else 0.5]
                for s, r in sh.items() for t in (0.0, 2.0)])
    weak = rt.table("poisson-sine")
    _write_csv(out / "galerkin" / "orders.csv", ["method", "problem", "norm", "order"],
               [[m, p, "l2", v] for m, r in weak.items() for p, v in list(r.items())[1:]
                if v != "-"])
    air = rt.table("ratio 10, near")
    _write_csv(out / "galerkin" / "air_water.csv",
               ["method", "density_ratio", "n", "err_near", "err_far"],
               [[m, 10.0, 48, r["ratio 10, near"], r["ratio 10, far"]] for m, r in air.items()]
               + [[m, 1000.0, 48, r["ratio 1000, near"], 1.0] for m, r in air.items()])
    cond = rt.table("set, H/dx")
    sets = {"1D lattice, H = 4 dx": (1, "lattice", 4.0), "2D lattice, H = 3 dx": (2, "lattice", 3.0),
            "2D glass, H = 3 dx": (2, "glass", 3.0)}
    rows = []
    for label, r in cond.items():
        dim, arr, ratio = sets[label]
        for k, v in list(r.items())[1:]:
            nums = rt._NUM.findall(v)
            neg = float(nums[1]) / 100 if len(nums) > 1 else 0.0
            rows.append([dim, k, arr, ratio, float(nums[0]), neg])
    _write_csv(out / "conditioning" / "conditioning.csv",
               ["dim", "kernel", "arrangement", "H_over_dx", "cond", "negative_fraction"], rows)


#: the README sections and the study that writes each (README_SECTIONS of studies/*.py)
README_KEYS = {"Consistent?": "consistency", "Quiet and honest at a contact?": "contact",
               "Weak form.": "galerkin", "Air on water": "galerkin",
               "Does the implicit volume element work?": "conditioning"}


def test_readme_block_rebuilt_from_the_csvs_reproduces_the_readme_tables(tmp_path):
    readme = _readme_copy(tmp_path)
    orig_text = readme.read_text()
    before = _sections(orig_text)
    assert set(before) >= set(README_KEYS)
    out = tmp_path / "results"
    _results_from_readme(out)
    built = {k: (text, who) for k, text, who in report.readme_sections(out)}
    assert {k: who for k, (_, who) in built.items()} == README_KEYS   # each study its own
    for key in README_KEYS:                             # rebuilt, not kept from the old text
        assert built[key][0] is not None, key
        assert built[key][0] == before[key], key        # the same text, number for number
    report.update_readme(readme, out)
    text = readme.read_text()
    after = _sections(text)
    assert list(after) == list(before)                  # the sections keep their order
    for key in README_KEYS:
        assert after[key] == before[key], key
    assert "**Headline.**" in text and "| method |" in text
    # outside the markers nothing changed
    orig = (REPO / "README.md").read_text()
    assert text[:text.index(report.BEGIN)] == orig[:orig.index(report.BEGIN)]
    assert text[text.index(report.END):] == orig[orig.index(report.END):]
    report.update_readme(readme, out)                   # idempotent
    assert readme.read_text() == text


def test_readme_block_keeps_tables_whose_results_are_missing(tmp_path):
    readme = _readme_copy(tmp_path)
    before = _sections(readme.read_text())
    report.update_readme(readme, tmp_path / "empty")
    after = _sections(readme.read_text())
    for key in README_KEYS:
        assert after[key] == before[key], key
    head, rows = _md_table(readme.read_text(), "method")
    assert all(c == "missing" for r in rows for c in r[1:])
    bad = tmp_path / "bad.md"
    bad.write_text("no markers here\n")
    with pytest.raises(ValueError, match="results:begin"):
        report.update_readme(bad, tmp_path / "empty")


# ------------------------------------------------------------------ the studies' headline.json

def test_study_headlines_pick_the_contract_values():
    shocks = study.load_study("shocks")
    strong = []
    for s in shocks.SCHEMES:
        # the study's list: the table's neighbour numbers plus each scheme's own default
        # (studies/shocks.py cases; issue 20 made ssph's 1D default 6, not among (4, 5, 8, 10):
        # this list had no row at 6, so ssph's headline was None)
        nbs = tuple(sorted({4, 5, 8, 10, int(shocks.default_neighbours_1d(s))})) \
            if s not in ("efg",) else (None,)
        alphas = (0.5, 0.3) if s == "ydisph" else (None,)
        for a in alphas:
            for nb in nbs:
                used = nb if nb is not None else shocks.default_neighbours_1d(s)
                strong.append(({"scheme": s, "n": 400, "neighbours": nb, "alpha": a},
                               {"neighbours": float(used), "l1": {"rho": 1000 * (a or 1) + used}}))
    vals = shocks.headline(strong)["strong_shock_l1"]["values"]
    for s in shocks.SCHEMES:
        want = shocks.default_neighbours_1d(s)
        assert vals[s] == pytest.approx(1000 * (0.5 if s == "ydisph" else 1) + want), s
    # issue 20: the SPH family's 1D default is the quintic at 6 neighbours (was the cubic at 8)
    assert shocks.default_neighbours_1d("ssph") == 6.0

    contact = study.load_study("contact")
    blips = [({"scheme": s, "contrast": c}, {"blip": 0.1 * k + c}) for k, s in
             enumerate(contact.SCHEMES) for c in (4, 10)]
    squares = [({"scheme": s, "moving": mv, "t_end": 2.0}, {"shape_error": [0.9, 0.2 + k + mv]})
               for k, s in enumerate(contact.SCHEMES) for mv in (False, True)]
    h = contact.headline(blips, squares)
    assert h["contact_blip"]["values"]["ssph"] == pytest.approx(4.0)
    assert h["square_error"]["values"][contact.SCHEMES[1]] == pytest.approx(1.2)
    assert h["square_error"]["label"].endswith("t = 2")

    cons = study.load_study("consistency")
    orders = [{"estimator": e, "arrangement": a, "quantity": "gradient", "neighbours": ngb,
               "order": float(k) + (0.5 if a == "glass" and ngb == "32" else 0), "dim": 2}
              for k, e in enumerate(cons.ESTIMATORS) for a in ("lattice", "glass")
              for ngb in ("32", "growing")]
    v = cons.headline(orders)["consistency_order"]["values"]
    assert v["ssph"] == v["ve"] == 0.5 and v["mfm"] == 3.5 and v["efg"] == 4.5


def test_write_headline_stores_nan_as_null(tmp_path):
    p = study.write_headline(tmp_path, {"e0_noise": {"label": "E0", "table": "t.md",
                                                     "better": "lower",
                                                     "values": {"a": np.float64(0.25),
                                                                "b": float("inf"), "c": None}}})
    doc = json.loads(p.read_text())
    assert doc["e0_noise"]["values"] == {"a": 0.25, "b": None, "c": None}


def _headlines_from_readme(out):
    """headline.json files, one per study, holding the README's headline table (its labels,
    directions, links and printed values), and the study_all.json its intro quotes."""
    import readme_tables as rt
    key = rt.headline_key()
    tab = rt.table(key)
    header = list(next(iter(tab.values())))[1:]
    questions = [q for q, _ in report.QUESTIONS if q not in report.README_EXCLUDE]
    assert len(header) == len(questions)
    docs = {}
    for q, col in zip(questions, header):
        label, better = re.fullmatch(r"(.*) \((lower|higher|closer to 1)\)", col).groups()
        link = next(re.search(r"\]\(results/(\w+)/([\w.]+)\)", r[col]) for r in tab.values()
                    if "](" in r[col])
        study_name, table = link.groups()
        values = {}
        for m, r in tab.items():
            nums = rt._NUM.findall(r[col])
            values[m] = float(nums[0]) if nums and r[col] != "missing" else None
        docs.setdefault(study_name, {})[q] = {"label": label, "better": better, "table": table,
                                              "values": values}
    for study_name, doc in docs.items():
        (out / study_name).mkdir(parents=True, exist_ok=True)
        study.write_headline(out / study_name, doc)
    intro = (REPO / "README.md").read_text().split(report.BEGIN)[1].split("\n\n")[0]
    when, minutes, cpus = re.search(r"\((\d{4}-\d\d-\d\d), (\d+) min on (\d+) cores\)",
                                    intro).groups()
    (out / "study_all.json").write_text(json.dumps(
        {"seconds": 60.0 * float(minutes), "studies": sorted(docs), "quick": True,
         "cpus": int(cpus), "finished": f"{when}T12:00:00"}))


def test_readme_report_reproduces_the_whole_results_block(tmp_path):
    """``meshless report --readme`` over results holding the README's numbers rewrites the
    block to exactly what it is: intro, headline (links, bold best values, missing cells) and
    every study's section, in order."""
    readme = _readme_copy(tmp_path)
    out = tmp_path / "results"
    _results_from_readme(out)
    _headlines_from_readme(out)
    assert cli.main(["report", "--out", str(out), "--readme", str(readme)]) == 0
    assert readme.read_text() == (REPO / "README.md").read_text()


# ------------------------------------------------------------------ malformed inputs (issue 17)

def _report_warnings(capsys, out, readme=None, studies=None):
    """``meshless report`` on ``out``: exit 0, no traceback; the warning lines it printed
    (each once), and they are ReportWarnings of the API too."""
    argv = ["report", "--out", str(out)] + (["--readme", str(readme)] if readme else []) \
        + (["--studies-dir", str(studies)] if studies else [])
    capsys.readouterr()
    assert cli.main(argv) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [s[len("meshless report: warning: "):] for s in err.splitlines()
             if s.startswith("meshless report: warning: ")]
    assert lines and len(lines) == len(set(lines)), err
    with pytest.warns(report.ReportWarning) as rec:
        report.write_report(out, studies)
        if readme:
            report.update_readme(readme, out, studies)
    assert {str(w.message) for w in rec} == set(lines)
    return lines, err


@pytest.mark.parametrize("field,value,says", [
    ("better", ["lower"], "better is [\"lower\"], not one of"),
    ("label", 3, "label is 3, not a string"),
    ("table", 7, "table is 7, not the file name"),
    ("table", "../../etc/passwd", "not the file name"),
    ("values", [1, 2], "values is a JSON list, not an object"),
])
def test_malformed_headline_field_is_named_and_left_out(tmp_path, capsys, field, value, says):
    out = tmp_path / "results"
    d = out / "contact"
    d.mkdir(parents=True)
    entry = {"label": "contact blip", "table": "blip.md", "better": "lower",
             "values": {"ssph": 0.5, "disph": 0.1}}
    entry[field] = value
    (d / "headline.json").write_text(json.dumps({"contact_blip": entry}))
    msgs, err = _report_warnings(capsys, out)
    hit = [m for m in msgs if f"contact_blip.{field}" in m]
    assert hit and says in hit[0] and str(d / "headline.json") in hit[0], msgs
    assert says in err                                  # the CLI prints it once
    md = (out / "report.md").read_text()
    head, rows = _md_table(md, "method")
    cells = {r[0]: r[1 + [q for q, _ in report.QUESTIONS].index("contact_blip")] for r in rows}
    if field == "values":                               # the entry is skipped
        assert set(cells.values()) == {"missing"}
    else:                                               # only the field is left out
        assert cells["disph"].strip("*").split("](")[0].lstrip("[") == "0.1"
        assert ("**" in cells["disph"]) == (field != "better")   # no best without a direction
        assert ("](" in cells["disph"]) == (field != "table")    # no link without a table
    assert "## Warnings" in md and says in md


def test_malformed_headline_documents_and_values(tmp_path, capsys):
    out = tmp_path / "results"
    for name, text in (("noise", "[1, 2]"), ("kh", "{not json"), ("shocks", b"\xff\xfe\0\0"),
                       ("contact", json.dumps({"contact_blip": 5, "square_error": {
                           "better": "lower", "values": {"ssph": "0.3", "disph": True, "ve": 0.2}}}))):
        (out / name).mkdir(parents=True)
        p = out / name / "headline.json"
        p.write_bytes(text) if isinstance(text, bytes) else p.write_text(text)
    msgs, _ = _report_warnings(capsys, out)
    text = "\n".join(msgs)
    assert "noise/headline.json: holds a JSON list" in text
    assert "kh/headline.json: not JSON" in text and "shocks/headline.json: not JSON" in text
    assert "entry 'contact_blip' is a JSON int, not an object; skipped" in text
    assert "square_error.values['ssph'] is \"0.3\", not a finite number" in text
    assert "square_error.values['disph'] is true" in text
    head, rows = _md_table((out / "report.md").read_text(), "method")
    k = 1 + [q for q, _ in report.QUESTIONS].index("square_error")
    cells = {r[0]: r[k] for r in rows}
    assert cells["ve"] == "**0.2**" and cells["ssph"] == cells["disph"] == "missing"


@pytest.mark.parametrize("doc,says", [
    ({"seconds": 60.0, "studies": 3, "cpus": 2}, "field 'studies' is 3, not a list"),
    ({"seconds": "long", "studies": ["a"]}, "field 'seconds' is \"long\", not a number"),
    ({"seconds": 60.0, "cpus": 0}, "field 'cpus' is 0, not a positive integer"),
    ({"seconds": 60.0, "quick": "yes"}, "field 'quick' is \"yes\", not true or false"),
    (7, "holds a JSON int, not an object"),
])
def test_malformed_study_all_is_named_and_left_out(tmp_path, capsys, doc, says):
    out = tmp_path / "results"
    out.mkdir()
    (out / "study_all.json").write_text(json.dumps(doc))
    readme = _readme_copy(tmp_path)
    msgs, _ = _report_warnings(capsys, out, readme)
    assert any(says in m and "study_all.json" in m for m in msgs), msgs
    last = (out / "report.md").read_text().strip().splitlines()[-1]
    if isinstance(doc, dict) and isinstance(doc.get("seconds"), float):
        assert last.startswith("study all took 1.0 min (quick sizes, ")   # the rest is used
    else:
        assert last.startswith("study all: no record")


@pytest.mark.parametrize("problem", ["missing column", "non-numeric", "binary", "not utf-8",
                                     "extra cells"])
def test_malformed_csv_keeps_the_readme_section(tmp_path, capsys, problem):
    """A README section whose CSV is malformed keeps its current text, with one warning naming
    the file, the column and the row; the other sections are rebuilt."""
    readme = _readme_copy(tmp_path)
    before = _sections(readme.read_text())
    out = tmp_path / "results"
    _results_from_readme(out)
    bad = out / "consistency" / "orders.csv"
    good = bad.read_text().splitlines()
    if problem == "missing column":
        bad.write_text("\n".join(",".join(c for c in line.split(",")[:-1]) for line in good))
        says = "no column 'ratio_finest'"
    elif problem == "non-numeric":
        bad.write_text("\n".join([good[0], good[1].rsplit(",", 1)[0] + ",abc"] + good[2:]))
        says = "line 2: column 'ratio_finest' holds 'abc', not a number"
    elif problem == "binary":
        bad.write_bytes(b"\x89PNG\r\n\x1a\n\0\0\0")
        says = "a binary file, not a CSV table"
    elif problem == "not utf-8":
        bad.write_bytes(good[0].encode() + b"\n\xe9t\xe9,x\n")
        says = "not UTF-8 text"
    else:
        bad.write_text("\n".join([good[0], good[1] + ",1,2"] + good[2:]))
        says = "line 2: 9 cells for 7 columns"
    # the rebuilt sections differ from the README's so that "kept" is visible
    sq = out / "contact" / "square.csv"
    sq.write_text(sq.read_text().replace(",0.5\n", ",0.25\n"))
    msgs, err = _report_warnings(capsys, out, readme)
    hit = [m for m in msgs if "Consistent?" in m]
    assert hit and says in hit[0] and str(bad) in hit[0], msgs
    assert "its current text is kept" in hit[0]
    after = _sections(readme.read_text())
    assert after["Consistent?"] == before["Consistent?"]
    for key in README_KEYS:
        if key != "Consistent?":
            assert after[key] == before[key], key


def test_broken_study_hooks_fall_back(tmp_path, capsys):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "alpha.py").write_text(ALPHA + '''
def report_section(out):
    raise RuntimeError("hook bug")
def _boom(root):
    raise KeyError("x")
README_SECTIONS = (("Alpha?", _boom), ("Beta?", lambda root: 5))
''')
    (d / "broken.py").write_text("def cases(:\n")
    out = tmp_path / "results"
    run = study.run_study("alpha", workers=1, out=out, directory=d, progress=False)
    assert run.ok
    (out / "broken").mkdir()
    (out / "broken" / "t.md").write_text("| a |\n|---|\n| 1 |\n")
    readme = tmp_path / "R.md"
    readme.write_text(f"x\n{report.BEGIN}\n**Alpha?** old alpha\n{report.END}\n")
    msgs, _ = _report_warnings(capsys, out, readme, d)
    text = "\n".join(msgs)
    assert "study alpha: report_section raised RuntimeError: hook bug" in text
    assert "README section 'Alpha?' of study alpha: KeyError" in text
    assert "README section 'Beta?' of study alpha: TypeError: returned a int" in text
    assert "study broken" in text and "does not import (SyntaxError" in text
    md = (out / "report.md").read_text()
    assert "### alpha/orders" in md and "![alpha/line.png](alpha/line.png)" in md  # default
    assert "### broken/t" in md
    assert "**Alpha?** old alpha" in readme.read_text()


def test_study_sections_render_in_html(tmp_path):
    """A study's own section (report_section): its paragraphs, tables in its order and its
    figures embedded; an image outside the results folder is not embedded."""
    d = tmp_path / "studies"
    d.mkdir()
    (d / "alpha.py").write_text(ALPHA + '''
def report_section(out):
    from meshless.study import report_section as section
    return section(out, ["Intro with `code` and **bold**.", ("figure", "line.png", "A line."),
                         ("table", "orders", "The orders."), "![x](../../secret.png)"])
''')
    (tmp_path / "secret.png").write_bytes(b"\x89PNG secret")
    out = tmp_path / "results"
    study.run_study("alpha", workers=1, out=out, directory=d, progress=False)
    report.write_report(out, d)
    md = (out / "report.md").read_text()
    sec = md.split("## alpha\n", 1)[1]
    assert sec.index("Intro with") < sec.index("![alpha/line.png]") < sec.index("### alpha/orders")
    html = (out / "report.html").read_text()
    assert "<p>Intro with <code>code</code> and <b>bold</b>.</p>" in html
    png = (out / "alpha" / "line.png").read_bytes()
    assert base64.b64encode(png).decode() in html
    assert base64.b64encode(b"\x89PNG secret").decode() not in html
    assert "not a PNG of the results folder" in html
    assert "<p>The orders.</p>" in html and "id='alpha-orders'" in html
    assert "<p class='note'>A line.</p>" in html


def test_unanswered_questions_name_the_study_that_answers_them(tmp_path):
    """A question not yet answered names the study whose ANSWERS lists it (the report knows no
    study); each study's headline writes exactly the questions its ANSWERS lists."""
    out = tmp_path / "results"
    out.mkdir()
    report.write_report(out)
    md = (out / "report.md").read_text()
    want = {"consistency_order": "consistency", "e0_noise": "noise", "contact_blip": "contact",
            "square_error": "contact", "strong_shock_l1": "shocks", "kh_growth": "kh",
            "gresho_order": "noise", "air_water_vrms": "hydrostatic"}
    labels = dict(report.QUESTIONS)
    for q, name in want.items():
        assert f"- {labels[q]}: missing (study `{name}` has not written it: `meshless study " \
               f"{name}`)" in md, q
    assert "- cost per particle-step: missing (no study answers it yet" in md
    cons = study.load_study("consistency")
    assert set(cons.headline([])) == set(cons.ANSWERS)
    contact = study.load_study("contact")
    assert set(contact.headline([], [])) == set(contact.ANSWERS)
    shocks = study.load_study("shocks")
    assert set(shocks.headline([])) == set(shocks.ANSWERS)


def test_unreadable_tables_and_figures_are_left_out_with_a_warning(tmp_path, capsys):
    out = tmp_path / "results"
    d = out / "contact"
    d.mkdir(parents=True)
    (d / "blip.md").write_bytes(b"\x89PNG\r\n\x1a\n\0\0")
    (d / "square.md").write_bytes(b"| a |\n|---|\n| \xe9 |\n")
    (d / "ok.md").write_text("| a |\n|---|\n| 1 |\n")
    msgs, _ = _report_warnings(capsys, out)
    text = "\n".join(msgs)
    assert f"{d / 'blip.md'}: a binary file, not text; left out of the report" in text
    assert f"{d / 'square.md'}: not UTF-8 text (byte 14)" in text
    md = (out / "report.md").read_text()
    assert "### contact/ok" in md and "### contact/blip" not in md
    assert "<td>1</td>" in (out / "report.html").read_text()


def _json_values():
    from hypothesis import strategies as st
    leaf = st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=False) \
        | st.text(max_size=8) | st.sampled_from(["lower", "higher", "closer to 1", "t.md"])
    return st.recursive(leaf, lambda kids: st.lists(kids, max_size=3)
                        | st.dictionaries(st.sampled_from(["values", "label", "better", "table",
                                                           "ssph", "mfm", "seconds", "studies",
                                                           "contact_blip", "x"]), kids,
                                          max_size=4), max_leaves=12)


def test_any_json_in_headline_or_study_all_never_crashes(tmp_path_factory):
    """Whatever JSON a headline.json or study_all.json holds, ``meshless report`` and the README
    block are written (the malformed parts left out with warnings), never an exception."""
    import warnings

    from hypothesis import HealthCheck, given, settings

    @settings(max_examples=60, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(head=_json_values(), rec=_json_values())
    def check(head, rec):
        out = tmp_path_factory.mktemp("fuzz") / "results"
        (out / "contact").mkdir(parents=True)
        (out / "contact" / "headline.json").write_text(json.dumps({"contact_blip": head,
                                                                   "square_error": head}))
        (out / "study_all.json").write_text(json.dumps(rec))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", report.ReportWarning)
            md, html = report.write_report(out)
            block = report.readme_block(out)
        assert md.read_text().startswith("# meshless results") and "| method |" in block
        assert html.read_text().rstrip().endswith("</html>")

    check()
