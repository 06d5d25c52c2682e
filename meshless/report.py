"""The results report: every study's tables and figures in one Markdown file and one HTML page.

``meshless report`` (:func:`write_report`) reads the results folder (``./results``) that
``meshless study`` writes and produces

* ``report.md``: the headline table, a list of every study (run or missing), then one section
  per study with its tables (the ``*.md`` files it wrote) and links to its figures;
* ``report.html``: the same in one self-contained page (figures embedded as base64 PNG, a small
  stylesheet, no external resource).

The headline table has a row per method (the schemes of ``meshless.hydro.SCHEMES``) and a column
per question of the talk (:data:`QUESTIONS`). Its cells come from the ``headline.json`` that a
study's ``report`` writes (the "Study headline contract", docs/usage.md): ``{question: {"label",
"table", "better", "values": {method: float | null}}}``. Each number links to the study table that
produced it (``NAME/TABLE.md`` in Markdown, the table's section in the HTML); a question whose
study has not been run, and a method without a value, show ``missing`` (never a blank). The best
value of each column (by the question's ``better``: lower, higher or closer to 1) is bold.

``meshless study all`` ends by writing the report; the wall time of that run
(``study_all.json``, :func:`record_study_all`) closes it. ``meshless report --readme`` rewrites
the README's results block (between ``<!-- results:begin -->`` and ``<!-- results:end -->``,
:func:`update_readme`) from the same results: the headline table and the README's tables, each
rebuilt from its study's CSV files; a table whose inputs are not in the results folder keeps its
current text, so a partial run never blanks the README.
"""
from __future__ import annotations

import base64
import csv
import datetime as _dt
import html as _html
import json
import math
import os
import pathlib
import re

from meshless.io import atomic_write_text

__all__ = ["QUESTIONS", "METHODS", "gather", "headline_rows", "write_report", "render_markdown",
           "render_html", "record_study_all", "update_readme", "readme_block", "BEGIN", "END"]

#: (question key, column label, study expected to answer it) in the column order of the
#: headline table; a study's headline.json may give its own label
QUESTIONS = (
    ("consistency_order", "gradient consistency order", "consistency"),
    ("e0_noise", "E0 noise", "noise"),
    ("contact_blip", "contact blip", "contact"),
    ("square_error", "square shape error", "contact"),
    ("strong_shock_l1", "strong-shock L1(rho)", "shocks"),
    ("kh_growth", "KH growth / grid", "kh"),
    ("kh_sharp_growth", "sharp KH growth / vortex sheet", "kh_sharp"),
    ("gresho_order", "Gresho order", "noise"),
    ("air_water_vrms", "air-on-water v_rms", "hydrostatic"),
    ("cost_per_particle_step", "cost per particle-step", "cost"),
)
#: methods in row order (registered schemes not listed here follow, sorted)
METHODS = ("ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph", "mfm", "efg")
MISSING = "missing"
BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"
_STUDY_ALL = "study_all.json"


def methods():
    """Row order of the headline table: :data:`METHODS`, then any other registered scheme."""
    try:
        from meshless.hydro import SCHEMES
        extra = sorted(set(SCHEMES) - set(METHODS))
    except ImportError:
        extra = []
    return tuple(METHODS) + tuple(extra)


# ------------------------------------------------------------------ gathering

def _study_list(out, directory):
    from meshless.study import list_studies
    known = list_studies(directory)
    names = [n for n, _ in known]
    desc = dict(known)
    if out.is_dir():   # result folders of studies not in the studies folder
        for d in sorted(p for p in out.iterdir() if p.is_dir()):
            if d.name not in desc and (list(d.glob("*.md")) or (d / "headline.json").exists()):
                names.append(d.name)
                desc[d.name] = "(no study file in the studies folder)"
    return names, desc


def _read_headline(path):
    """``(dict, None)`` or ``({}, reason)`` for a missing or malformed headline.json."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}, None
    except (OSError, ValueError) as exc:
        return {}, f"{path.name} unreadable ({type(exc).__name__}: {str(exc)[:80]})"
    if not isinstance(doc, dict):
        return {}, f"{path.name} holds a JSON {type(doc).__name__}, not an object"
    good, bad = {}, []
    for q, entry in doc.items():
        if isinstance(entry, dict) and isinstance(entry.get("values", {}), dict):
            good[q] = entry
        else:
            bad.append(q)
    return good, (f"{path.name}: entries {bad} are not objects with a 'values' dict" if bad else None)


def gather(out="results", directory=None):
    """What the report shows, as a dict.

    Returns
    -------
    dict with
        ``studies``: list of ``{"name", "description", "run" (bool), "tables": [Path],
        "figures": [Path], "headline": dict, "problem": str | None}`` for every study of the
        studies folder (and every result folder without a study file);
        ``answers``: ``{question: (study name, headline entry)}``, the first study (in list
        order) that answers each question;
        ``study_all``: the record of the last ``meshless study all`` (or None).
    """
    out = pathlib.Path(out)
    names, desc = _study_list(out, directory)
    studies, answers = [], {}
    for name in names:
        d = out / name
        tables = sorted(p for p in d.glob("*.md")) if d.is_dir() else []
        figures = sorted(d.glob("*.png")) if d.is_dir() else []
        headline, problem = _read_headline(d / "headline.json")
        run = bool(tables or figures or headline)
        studies.append({"name": name, "description": desc.get(name, ""), "run": run,
                        "tables": tables, "figures": figures, "headline": headline,
                        "problem": problem})
        for q, entry in headline.items():
            answers.setdefault(q, (name, entry))
    rec = None
    try:
        rec = json.loads((out / _STUDY_ALL).read_text(encoding="utf-8"))
        if not isinstance(rec, dict):
            rec = None
    except (OSError, ValueError):
        rec = None
    return {"out": out, "studies": studies, "answers": answers, "study_all": rec}


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _fmt(v):
    if not _finite(v):
        return MISSING
    a = abs(v)
    if a != 0 and (a < 1e-3 or a >= 1e4):
        return f"{v:.2e}"
    return f"{v:.3g}"


def _best(values, better):
    vals = {m: v for m, v in values.items() if _finite(v)}
    if not vals:
        return set()
    key = {"lower": lambda v: v, "higher": lambda v: -v,
           "closer to 1": lambda v: abs(v - 1.0)}.get(better)
    if key is None:
        return set()
    b = min(key(v) for v in vals.values())
    return {m for m, v in vals.items() if key(v) == b}


def headline_rows(data):
    """The headline table as ``(columns, rows)``: columns ``[(question, label, better, study,
    table)]``; rows ``[(method, [cell, ...])]`` with cell ``{"text", "value", "study", "table",
    "best"}`` (``text`` is ``"missing"`` when the study or the value is absent)."""
    cols = []
    for q, label, expected in QUESTIONS:
        study, entry = data["answers"].get(q, (expected, None))
        if entry is None:
            cols.append((q, label, None, study, None, {}))
        else:
            cols.append((q, entry.get("label") or label, entry.get("better"), study,
                         entry.get("table"), entry.get("values") or {}))
    rows = []
    for m in methods():
        cells = []
        for q, label, better, study, table, values in cols:
            v = values.get(m)
            cells.append({"text": _fmt(v), "value": v if _finite(v) else None, "study": study,
                          "table": table if _finite(v) else None,
                          "best": m in _best(values, better)})
        rows.append((m, cells))
    return [(q, lab, b, s, t) for q, lab, b, s, t, _ in cols], rows


# ------------------------------------------------------------------ markdown

def _md_escape(s):
    return str(s).replace("|", "\\|")


#: headline columns left out of the README: wall-clock timings, which no test can assert
#: (they stay in report.md / report.html)
README_EXCLUDE = ("cost_per_particle_step",)


def _headline_md(data, prefix="", exclude=()):
    cols, rows = headline_rows(data)
    keep = [k for k, c in enumerate(cols) if c[0] not in exclude]
    cols = [cols[k] for k in keep]
    rows = [(m, [cells[k] for k in keep]) for m, cells in rows]
    head = "| method | " + " | ".join(_md_escape(lab) + (f" ({b})" if b else "")
                                      for _, lab, b, _, _ in cols) + " |"
    lines = [head, "|" + "---|" * (len(cols) + 1)]
    for m, cells in rows:
        out = []
        for c in cells:
            if c["value"] is None:
                out.append(MISSING)
                continue
            t = c["text"]
            if c["table"]:
                t = f"[{t}]({prefix}{c['study']}/{c['table']})"
            out.append(f"**{t}**" if c["best"] else t)
        lines.append(f"| {m} | " + " | ".join(out) + " |")
    return "\n".join(lines)


def _sources_md(data):
    out = []
    for q, label, expected in QUESTIONS:
        study, entry = data["answers"].get(q, (expected, None))
        if entry is None:
            who = f"study `{expected}`" if expected else "no study yet"
            out.append(f"- {label}: {MISSING} ({who} has not written it: "
                       f"`meshless study {expected or 'NAME'}`)")
        else:
            out.append(f"- {entry.get('label') or label}: study `{study}`, table "
                       f"`{study}/{entry.get('table', '?')}`"
                       + (f", {entry['better']} is better" if entry.get("better") else ""))
    return "\n".join(out)


def _timing_line(data):
    rec = data.get("study_all")
    if not rec or not _finite(rec.get("seconds")):
        return None
    when = rec.get("finished", "")
    size = "quick" if rec.get("quick", True) else "full"
    return (f"study all took {rec['seconds'] / 60:.1f} min ({size} sizes, "
            f"{len(rec.get('studies', []))} studies, {rec.get('cpus', '?')} cores"
            + (f", finished {when}" if when else "") + ")")


def render_markdown(data):
    """The text of ``report.md``."""
    lines = ["# meshless results", "",
             f"Gathered by `meshless report` from `{data['out']}` on "
             f"{_dt.date.today().isoformat()}. `report.html` is the same report in one page "
             "with the figures embedded.", "",
             "## Headline", "",
             "A row per method, a column per question of the talk; each number links to the "
             "study table that produced it; the best of each column is bold; "
             f"\"{MISSING}\": the study has not been run or has no value for that method.", "",
             _headline_md(data), "", _sources_md(data), "",
             "## Studies", "", "| study | status | what it measures |", "|---|---|---|"]
    for s in data["studies"]:
        status = "run" if s["run"] else f"{MISSING} (not run: `meshless study {s['name']}`)"
        if s["run"]:
            status = f"[run](#{_anchor(s['name'])})"
        lines.append(f"| {s['name']} | {status} | {_md_escape(s['description'])} |")
    lines.append("")
    for s in data["studies"]:
        if not s["run"]:
            continue
        lines += [f"## {s['name']}", ""]
        if s["description"]:
            lines += [s["description"], ""]
        if s["problem"]:
            lines += [f"(warning: {s['problem']})", ""]
        for t in s["tables"]:
            lines += [f"### {s['name']}/{t.stem}", "", t.read_text(encoding="utf-8").rstrip(), ""]
        for f in s["figures"]:
            lines += [f"![{s['name']}/{f.name}]({s['name']}/{f.name})", ""]
    timing = _timing_line(data)
    lines += ["---", "", timing or "study all: no record (run `meshless study all` to time it)", ""]
    return "\n".join(lines)


# ------------------------------------------------------------------ html

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2em auto;
       max-width: 74em; padding: 0 1em; color: #222; line-height: 1.45; }
h1, h2, h3 { line-height: 1.2; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em;
       margin-top: 2em; } h3 { margin-top: 1.5em; font-size: 1.05em; }
table { border-collapse: collapse; margin: .6em 0 1.2em; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: right; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
tr:nth-child(even) td { background: #fafafa; }
td.missing { color: #a33; font-style: italic; } td.best { font-weight: bold; background: #e8f4e8; }
img { max-width: 100%; border: 1px solid #ddd; margin: .5em 0; }
a { color: #1a5fb4; text-decoration: none; } a:hover { text-decoration: underline; }
.note { color: #555; font-size: .9em; } .scroll { max-height: 32em; overflow: auto; }
"""

_CELL_SPLIT = re.compile(r"(?<!\\)\|")


def _anchor(text):
    return re.sub(r"[^a-z0-9]+", "-", str(text).lower()).strip("-")


def _parse_md_table(text):
    """Rows of the first pipe table in ``text`` (header first), unescaping ``\\|``."""
    rows = []
    for line in text.splitlines():
        s = line.strip()
        if not (s.startswith("|") and s.endswith("|")):
            if rows:
                break
            continue
        cells = [c.strip().replace("\\|", "|") for c in _CELL_SPLIT.split(s[1:-1])]
        if all(set(c) <= set("-: ") and c for c in cells):
            continue
        rows.append(cells)
    return rows


def _html_table(rows, cls=""):
    if not rows:
        return "<p class='note'>(empty table)</p>"
    e = _html.escape
    out = [f"<table class='{cls}'>" if cls else "<table>", "<tr>" +
           "".join(f"<th>{e(c)}</th>" for c in rows[0]) + "</tr>"]
    for r in rows[1:]:
        out.append("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def render_html(data):
    """The text of ``report.html`` (self-contained)."""
    e = _html.escape
    cols, rows = headline_rows(data)
    body = ["<h1>meshless results</h1>",
            f"<p class='note'>Gathered by <code>meshless report</code> from "
            f"<code>{e(str(data['out']))}</code> on {_dt.date.today().isoformat()}.</p>",
            "<h2 id='headline'>Headline</h2>",
            "<p>A row per method, a column per question of the talk; each number links to the "
            "study table that produced it; the best of each column is bold; "
            f"<i>{MISSING}</i>: the study has not been run or has no value for that method.</p>",
            "<table class='headline'><tr><th>method</th>" +
            "".join(f"<th>{e(lab)}" + (f"<br><small>{e(b)} is better</small>" if b else "") +
                    "</th>" for _, lab, b, _, _ in cols) + "</tr>"]
    for m, cells in rows:
        tds = []
        for c in cells:
            if c["value"] is None:
                tds.append(f"<td class='missing'>{MISSING}</td>")
                continue
            t = e(c["text"])
            if c["table"]:
                t = f"<a href='#{_anchor(c['study'] + '-' + pathlib.Path(c['table']).stem)}'>{t}</a>"
            tds.append(f"<td class='best'>{t}</td>" if c["best"] else f"<td>{t}</td>")
        body.append(f"<tr><td>{e(m)}</td>" + "".join(tds) + "</tr>")
    body.append("</table>")
    body.append("<ul class='note'>" + "".join(
        f"<li>{e(line[2:])}</li>" for line in _sources_md(data).splitlines()) + "</ul>")
    body += ["<h2 id='studies'>Studies</h2>",
             "<table><tr><th>study</th><th>status</th><th>what it measures</th></tr>"]
    for s in data["studies"]:
        status = (f"<a href='#{_anchor(s['name'])}'>run</a>" if s["run"] else
                  f"<span class='missing'>{MISSING}</span> (not run: "
                  f"<code>meshless study {e(s['name'])}</code>)")
        cls = "" if s["run"] else " class='missing'"
        body.append(f"<tr><td>{e(s['name'])}</td><td{cls}>{status}</td>"
                    f"<td>{e(s['description'])}</td></tr>")
    body.append("</table>")
    for s in data["studies"]:
        if not s["run"]:
            continue
        body.append(f"<h2 id='{_anchor(s['name'])}'>{e(s['name'])}</h2>")
        if s["description"]:
            body.append(f"<p>{e(s['description'])}</p>")
        if s["problem"]:
            body.append(f"<p class='note'>warning: {e(s['problem'])}</p>")
        for t in s["tables"]:
            rows_t = _parse_md_table(t.read_text(encoding="utf-8"))
            body.append(f"<h3 id='{_anchor(s['name'] + '-' + t.stem)}'>{e(s['name'])}/"
                        f"{e(t.stem)}</h3>")
            body.append("<div class='scroll'>" + _html_table(rows_t) + "</div>"
                        if len(rows_t) > 40 else _html_table(rows_t))
        for f in s["figures"]:
            try:
                b64 = base64.b64encode(f.read_bytes()).decode("ascii")
            except OSError as exc:
                body.append(f"<p class='note'>{e(f.name)}: unreadable ({e(str(exc))})</p>")
                continue
            body.append(f"<figure><img alt='{e(f.name)}' src='data:image/png;base64,{b64}'>"
                        f"<figcaption class='note'>{e(s['name'])}/{e(f.name)}</figcaption></figure>")
    timing = _timing_line(data)
    body.append(f"<hr><p>{e(timing or 'study all: no record (run meshless study all to time it)')}</p>")
    return ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>meshless results</title><style>{_CSS}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


# ------------------------------------------------------------------ entry points

def record_study_all(out, seconds, studies, quick=True):
    """Write ``out/study_all.json``: the wall time of a ``meshless study all`` run (the report's
    last line)."""
    out = pathlib.Path(out)
    rec = {"seconds": float(seconds), "studies": list(studies), "quick": bool(quick),
           "cpus": os.cpu_count(),
           "finished": _dt.datetime.now().isoformat(timespec="seconds")}
    return atomic_write_text(out / _STUDY_ALL, json.dumps(rec, indent=1) + "\n")


def write_report(out="results", directory=None):
    """Write ``out/report.md`` and ``out/report.html``; returns both paths."""
    from meshless.study import check_writable
    out = pathlib.Path(out)
    check_writable(out, "results folder (--out)")
    data = gather(out, directory)
    md = atomic_write_text(out / "report.md", render_markdown(data))
    html = atomic_write_text(out / "report.html", render_html(data))
    return md, html


# ------------------------------------------------------------------ README block

def _read_csv(path):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))
    except OSError:
        return None


def _num(s):
    try:
        v = float(s)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def _row_order(names):
    order = {m: k for k, m in enumerate(methods())}
    return sorted(names, key=lambda m: (order.get(m, len(order)), m))


def _table_md(header, rows):
    return "\n".join(["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
                     + ["| " + " | ".join(r) + " |" for r in rows])


def _sec_consistency(out):
    rows = _read_csv(out / "consistency" / "orders.csv")
    if not rows:
        return None
    sel = [r for r in rows if r.get("dim") == "2" and r.get("quantity") == "gradient"]
    get = {(r["estimator"], r["arrangement"], r["neighbours"]): r for r in sel}
    ests = ("sph", "sph-diff", "sph-corrected", "lanson-vila", "mls1", "mls2")
    body = []
    for e in ests:
        fx, gr = get.get((e, "glass", "32")), get.get((e, "glass", "growing"))
        if fx is None:
            return None
        body.append([e, f"{float(fx['order']):.2f}", f"{float(fx['ratio_finest']):.2f}",
                     f"{float(gr['order']):.2f}" if gr else "-"])
    for e in ("fem-p1", "fem-p2"):
        r = get.get((e, "mesh", "-"))
        if r is not None:
            body.append([f"{e} (mesh, same DOF)", f"{float(r['order']):.2f}",
                         f"{float(r['ratio_finest']):.2f}", "-"])
    return ("**Consistent?** Gradient of sin(2 pi x) sin(2 pi y) on a 2D glass, n = 32..128 per "
            "side (`consistency/orders.csv`; order = least-squares slope of the error against h, "
            "ratio = error at the finest over the next-finest resolution):\n\n"
            + _table_md(["estimator", "order, 32 neighbours", "finest ratio",
                         "order, growing neighbours"], body))


def _sec_contact(out):
    l1 = _read_csv(out / "shocks" / "l1.csv")
    orders = _read_csv(out / "shocks" / "orders.csv")
    blip = _read_csv(out / "contact" / "blip.csv")
    square = _read_csv(out / "contact" / "square.csv")
    if not (l1 and orders and blip and square):
        return None
    L = {r["scheme"]: _num(r["l1"]) for r in l1
         if r["problem"] == "sod" and r["n"] == "800" and r["quantity"] == "rho"}
    O = {r["scheme"]: _num(r["order"]) for r in orders
         if r["problem"] == "sod" and r["quantity"] == "rho" and r.get("config", "default") == "default"}
    B = {(r["scheme"], _num(r["contrast"])): _num(r["blip"]) for r in blip}
    t_last = max((_num(r["t"]) or 0.0) for r in square)
    S = {r["scheme"]: _num(r["shape_error"]) for r in square if _num(r["t"]) == t_last}
    schemes = _row_order(set(L) | set(B_s for B_s, _ in B) | set(S))
    f = lambda v, spec: "-" if v is None else format(v, spec)   # noqa: E731
    body = [[s, f(L.get(s), ".2e"), f(O.get(s), ".2f"), f(B.get((s, 4.0)), ".3f"),
             f(B.get((s, 10.0)), ".3f"), f(S.get(s), ".3f")] for s in schemes]
    return ("**Quiet and honest at a contact?** 1D Sod (L1 of rho at n = 800, order over "
            "200..1600), pressure blip max|p - p0|/p0 of a 1D contact moving through the box "
            f"(contrast 4 and 10), and the 2D square test's shape error at t = {t_last:g} "
            "(`shocks/`, `contact/`):\n\n"
            + _table_md(["scheme", "Sod L1(rho), n = 800", "Sod order", "blip, contrast 4",
                         "blip, contrast 10", f"square shape error, t = {t_last:g}"], body))


_WEAK_METHODS = ("efg1", "efg2", "efg1-plain", "efg1-split", "efg2-split", "fem-p1", "fem-p2")
_WEAK_PROBLEMS = ("poisson-sine", "cantilever", "plate-hole", "heat", "interface-line",
                  "interface-circle")


def _sec_weak(out):
    rows = _read_csv(out / "galerkin" / "orders.csv")
    if not rows:
        return None
    O = {(r["method"], r["problem"]): _num(r["order"]) for r in rows if r.get("norm") == "l2"}
    body = []
    for m in _WEAK_METHODS:
        cells = [("-" if O.get((m, p)) is None else f"{O[(m, p)]:.2f}") for p in _WEAK_PROBLEMS]
        if any(c != "-" for c in cells):
            body.append([m] + cells)
    if not body:
        return None
    return ("**Weak form.** L2 convergence orders over three refinements "
            "(`galerkin/orders.csv`):\n\n" + _table_md(["method", *_WEAK_PROBLEMS], body))


def _sec_air(out):
    rows = _read_csv(out / "galerkin" / "air_water.csv")
    if not rows:
        return None
    near = {(r["method"], _num(r["density_ratio"])): r for r in rows}
    names = list(dict.fromkeys(r["method"] for r in rows))
    n = rows[0].get("n", "48")
    body = []
    for m in names:
        a, b = near.get((m, 10.0)), near.get((m, 1000.0))
        g = lambda r, k: "-" if r is None or _num(r[k]) is None else f"{_num(r[k]):.3g}"  # noqa: E731
        body.append([m, g(a, "err_near"), g(a, "err_far"), g(b, "err_near")])
    return (f"**Air on water** (static two-layer hydrostatic pressure, lattice, n = {n}; max "
            "relative error of grad p within 2H of the interface / far from it, "
            "`galerkin/air_water.csv`):\n\n"
            + _table_md(["method", "ratio 10, near", "ratio 10, far", "ratio 1000, near"], body))


def _cond(v):
    if v >= 1e3:
        m, e = f"{v:.1e}".split("e")
        return f"{m}e{int(e)}"
    return f"{v:.0f}"


def _sec_conditioning(out):
    rows = _read_csv(out / "conditioning" / "conditioning.csv")
    if not rows:
        return None
    kernels = ("cubic", "quintic", "wendland_c2", "wendland_c4")
    sets = (("1D lattice, H = 4 dx", "1", "lattice", 4.0), ("2D lattice, H = 3 dx", "2", "lattice", 3.0),
            ("2D glass, H = 3 dx", "2", "glass", 3.0))
    get = {(r["dim"], r["arrangement"], _num(r["H_over_dx"]), r["kernel"]): r for r in rows}
    body = []
    for label, dim, arr, ratio in sets:
        cells = []
        for j, k in enumerate(kernels):
            r = get.get((dim, arr, ratio, k))
            if r is None:
                return None
            c = ("cond " if j == 0 else "") + _cond(float(r["cond"]))
            if arr == "glass":
                neg = float(r["negative_fraction"])
                c += f", {100 * neg:.0f}% negative" if neg > 0 else ", none"
            cells.append(c)
        body.append([label] + cells)
    return ("**Does the implicit volume element work?** sum_j V_j W_ij = 1 solved directly "
            "(`conditioning/`,\n`meshless study conditioning`): cond(K) and the fraction of "
            "negative volumes V_i <= 0.\n\n" + _table_md(["set, H/dx", *kernels], body))


#: README sections in order: (key = the bold lead of the section, builder)
_SECTIONS = (("Consistent?", _sec_consistency), ("Quiet and honest at a contact?", _sec_contact),
             ("Weak form.", _sec_weak), ("Air on water", _sec_air),
             ("Does the implicit volume element work?", _sec_conditioning))


def _old_sections(block):
    """``{bold lead: text}`` of the sections of the current README block."""
    out, key, cur = {}, None, []
    for line in block.splitlines():
        m = re.match(r"\*\*(.+?)\*\*", line)
        if m:
            if key is not None:
                out[key] = "\n".join(cur).strip()
            key, cur = m.group(1), [line]
        elif key is not None:
            cur.append(line)
    if key is not None:
        out[key] = "\n".join(cur).strip()
    return out


def readme_block(out="results", old_block="", directory=None, link_root=None):
    """The README results block (without the markers): intro, headline table (links into
    ``link_root``, default ``out``), then every README table rebuilt from the results' CSV
    files, or kept from ``old_block`` when its inputs are missing."""
    out = pathlib.Path(out)
    data = gather(out, directory)
    rec = data.get("study_all") or {}
    when = (rec.get("finished") or "")[:10] or _dt.date.today().isoformat()
    took = f", {rec['seconds'] / 60:.0f} min on {rec.get('cpus', '?')} cores" \
        if _finite(rec.get("seconds")) else ""
    rel = (pathlib.Path(link_root) if link_root is not None else out).as_posix().rstrip("/") + "/"
    parts = [f"From `meshless study all` at the quick sizes ({when}{took}); "
             f"`{rel}report.md` gathers every table and figure (`{rel}report.html`: one page, "
             "figures embedded). Generated by `meshless report --readme`; edit the studies, "
             "not this block.",
             "**Headline.** A row per method, a column per question of the talk (each number "
             "links to its table; bold: best of the column; missing: not run, not supported or "
             "failed, see the table; the cost column, a wall-clock timing, is in the report):\n\n"
             + _headline_md(data, prefix=rel, exclude=README_EXCLUDE)]
    old = _old_sections(old_block)
    for key, build in _SECTIONS:
        text = build(out)
        if text is None:
            text = old.get(key)
        if text:
            parts.append(text)
    return "\n\n".join(parts)


def update_readme(readme="README.md", out="results", directory=None):
    """Rewrite the block between :data:`BEGIN` and :data:`END` of ``readme``; returns its path.

    Raises
    ------
    ValueError
        When the markers are missing, repeated or out of order (the message says how to add
        them).
    """
    path = pathlib.Path(readme)
    text = path.read_text(encoding="utf-8")
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"{path} must hold exactly one {BEGIN} followed by one {END} around its "
                         "results section; add them on lines of their own")
    a = text.index(BEGIN) + len(BEGIN)
    b = text.index(END)
    link_root = os.path.relpath(pathlib.Path(out).resolve(), path.resolve().parent)
    block = readme_block(out, text[a:b], directory, link_root=link_root)
    atomic_write_text(path, text[:a] + "\n" + block + "\n\n" + text[b:])
    return path
