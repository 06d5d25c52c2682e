"""The results report: every study's section in one Markdown file and one HTML page.

``meshless report`` (:func:`write_report`) reads the results folder (``./results``) that
``meshless study`` writes and produces

* ``report.md``: the headline table, a list of every study (run or missing), then one section
  per study that has been run;
* ``report.html``: the same in one self-contained page (figures embedded as base64 PNG, a small
  stylesheet, no external resource).

**The report only gathers.** Each study writes its own section, next to its tables (the study
protocol, :mod:`meshless.study`): the optional hook ``report_section(out) -> str`` of a study
module returns the Markdown of its section from its result folder ``out`` (default
:func:`meshless.study.report_section`: every table, then every figure), and its optional
``README_SECTIONS`` lists the sections it contributes to the README's results block. This
module iterates over the studies and gathers what they return; it knows no study's tables.

The headline table has a row per method (the schemes of ``meshless.hydro.SCHEMES``, in their
one order) and a column per question of the talk (:data:`QUESTIONS`). Its cells come from the
``headline.json`` that a study's ``report`` writes (the "Study headline contract",
docs/usage.md): ``{question: {"label", "table", "better", "values": {method: float | null}}}``.
Each number links to the study table that produced it (``NAME/TABLE.md`` in Markdown, the
table's section in the HTML); a question whose study has not been run, and a method without a
value, show ``missing`` (never a blank). The best value of each column (by the question's
``better``: lower, higher or closer to 1) is bold.

**What it reads is validated**, and a malformed input never stops the report: every field of
a ``headline.json`` (an entry that is not an object, a ``label`` that is not a string, a
``better`` that is not one of the three directions, a ``table`` that is not a file name,
``values`` that is not an object or a value that is not a number), the fields of
``study_all.json`` and, through :func:`meshless.study.read_table`, each CSV a README section
reads (its columns, numeric cells, text encoding). Each problem is one :class:`ReportWarning`
naming the file and the field; the field (or entry, or section) is left out, and a README
section whose inputs are malformed keeps its current text. A study hook that raises is a
warning too (its section falls back to the default).

``meshless study all`` ends by writing the report; the wall time of that run
(``study_all.json``, :func:`record_study_all`) closes it. ``meshless report --readme`` rewrites
the README's results block (between ``<!-- results:begin -->`` and ``<!-- results:end -->``,
:func:`update_readme`) from the same results: the headline table and the studies' README
sections, in the order they have in the current block (new ones after them, in study order);
a section whose inputs are not in the results folder keeps its current text, so a partial run
never blanks the README.
"""
from __future__ import annotations

import base64
import datetime as _dt
import html as _html
import json
import math
import os
import pathlib
import re
import warnings

from meshless.io import atomic_write_text
from meshless.study import ReportWarning

__all__ = ["QUESTIONS", "methods", "gather", "headline_rows", "write_report", "render_markdown",
           "render_html", "record_study_all", "update_readme", "readme_block",
           "readme_sections", "ReportWarning", "BEGIN", "END"]

#: (question key, column label) in the column order of the headline table (the talk's
#: questions); a study's headline.json may give its own label, and a study declares the
#: questions it answers in its ``ANSWERS`` (named in the report while it has not been run)
QUESTIONS = (
    ("consistency_order", "gradient consistency order"),
    ("e0_noise", "E0 noise"),
    ("contact_blip", "contact blip"),
    ("square_error", "square shape error"),
    ("strong_shock_l1", "strong-shock L1(rho)"),
    ("kh_growth", "KH growth / grid"),
    ("kh_sharp_growth", "sharp KH growth / vortex sheet"),
    ("gresho_order", "Gresho order"),
    ("air_water_vrms", "air-on-water v_rms"),
    ("cost_per_particle_step", "cost per particle-step"),
)
#: the directions of a headline column's ``better``
BETTER = ("lower", "higher", "closer to 1")
MISSING = "missing"
BEGIN = "<!-- results:begin -->"
END = "<!-- results:end -->"
_STUDY_ALL = "study_all.json"


def methods():
    """Row order of the headline table: the one scheme order, ``meshless.hydro.SCHEMES``
    (registration order; a scheme a user registers gets a row)."""
    from meshless.hydro import SCHEMES
    return tuple(SCHEMES)


class _Warnings:
    """Collects the report's warnings (each also issued as a :class:`ReportWarning`)."""

    def __init__(self):
        self.lines = []

    def __call__(self, msg):
        if msg not in self.lines:
            self.lines.append(msg)
            warnings.warn(msg, ReportWarning, stacklevel=3)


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


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _read_json(path, warn):
    """The JSON document of ``path``, None when absent or unreadable (with a warning)."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        warn(f"{path}: unreadable ({exc.strerror or type(exc).__name__}); ignored")
        return None
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        warn(f"{path}: not JSON ({type(exc).__name__}: {str(exc)[:80]}); ignored")
        return None


def _valid_table_name(t):
    return (isinstance(t, str) and t.endswith(".md") and "/" not in t and "\\" not in t
            and t not in (".md", "..md") and not t.startswith("."))


def _read_headline(path, warn):
    """The valid entries of a study's headline.json, field by field (each bad field warned
    about, naming the file and the field, and left out)."""
    doc = _read_json(path, warn)
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        warn(f"{path}: holds a JSON {type(doc).__name__}, not an object of questions; ignored")
        return {}
    good = {}
    for q, entry in doc.items():
        if not isinstance(entry, dict):
            warn(f"{path}: entry {q!r} is a JSON {type(entry).__name__}, not an object; skipped")
            continue
        e = {}
        values = entry.get("values", {})
        if not isinstance(values, dict):
            warn(f"{path}: {q}.values is a JSON {type(values).__name__}, not an object "
                 "{method: number}; the entry is skipped")
            continue
        e["values"] = {}
        for m, v in values.items():
            if v is None or _finite(v):
                e["values"][m] = v
            else:
                warn(f"{path}: {q}.values[{m!r}] is {json.dumps(v)[:40]}, not a finite number "
                     "or null; shown as missing")
                e["values"][m] = None
        label = entry.get("label")
        if label is not None and not isinstance(label, str):
            warn(f"{path}: {q}.label is {json.dumps(label)[:40]}, not a string; the default "
                 "label is shown")
        elif label:
            e["label"] = label
        better = entry.get("better")
        if better is not None and better not in BETTER:
            warn(f"{path}: {q}.better is {json.dumps(better)[:40]}, not one of "
                 f"{', '.join(map(repr, BETTER))}; no best value is marked")
        elif better is not None:
            e["better"] = better
        table = entry.get("table")
        if table is not None and not _valid_table_name(table):
            warn(f"{path}: {q}.table is {json.dumps(table)[:60]}, not the file name of a .md "
                 "table of the study's folder; the values are not linked")
        elif table is not None:
            e["table"] = table
        good[q] = e
    return good


def _read_study_all(path, warn):
    """The record of the last ``meshless study all``, each field validated (bad ones left
    out with a warning), or None."""
    doc = _read_json(path, warn)
    if doc is None:
        return None
    if not isinstance(doc, dict):
        warn(f"{path}: holds a JSON {type(doc).__name__}, not an object; ignored")
        return None
    checks = {"seconds": (lambda v: _finite(v) and v >= 0, "a number of seconds >= 0"),
              "studies": (lambda v: isinstance(v, list) and all(isinstance(x, str) for x in v),
                          "a list of study names"),
              "quick": (lambda v: isinstance(v, bool), "true or false"),
              "cpus": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
                       "a positive integer"),
              "finished": (lambda v: isinstance(v, str), "a date string")}
    rec = {}
    for key, (ok, what) in checks.items():
        if key not in doc:
            continue
        if ok(doc[key]):
            rec[key] = doc[key]
        else:
            warn(f"{path}: field {key!r} is {json.dumps(doc[key])[:40]}, not {what}; left out")
    return rec


def _load_studies(names, directory, warn):
    """{name: module} of the studies that import (one warning for each that does not)."""
    from meshless.study import load_study, studies_dir
    mods = {}
    folder = studies_dir(directory)
    for name in names:
        if not (folder / f"{name}.py").is_file():
            continue
        try:
            mods[name] = load_study(name, directory)
        except Exception as exc:   # noqa: BLE001 - a broken study file must not stop the report
            warn(f"study {name} ({folder / (name + '.py')}) does not import "
                 f"({type(exc).__name__}: {str(exc)[:100]}); its section is the default one")
    return mods


def _section(mod, name, d, warn):
    """The Markdown of study ``name``'s section from its folder ``d``: its ``report_section``
    hook, else (or when the hook fails) :func:`meshless.study.report_section`."""
    from meshless.study import report_section
    hook = getattr(mod, "report_section", None) if mod is not None else None
    if callable(hook):
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", ReportWarning)
                text = hook(d)
            for w in caught:            # the hook's own warnings join the report's list
                if issubclass(w.category, ReportWarning):
                    warn(str(w.message))
                else:
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            if isinstance(text, str):
                return text
            warn(f"study {name}: report_section returned a {type(text).__name__}, not a "
                 "string of Markdown; the default section is shown")
        except Exception as exc:   # noqa: BLE001 - a study's hook must not stop the report
            warn(f"study {name}: report_section raised {type(exc).__name__}: "
                 f"{str(exc)[:120]}; the default section is shown")
    return report_section(d, warn=warn)


def gather(out="results", directory=None, sections=True):
    """What the report shows, as a dict.

    Returns
    -------
    dict with
        ``studies``: list of ``{"name", "description", "run" (bool), "tables": [Path],
        "figures": [Path], "headline": dict, "section": str (Markdown; "" when not run or
        ``sections`` is False)}`` for every study of the studies folder (and every result
        folder without a study file);
        ``answers``: ``{question: (study name, headline entry)}``, the first study (in list
        order) that answers each question;
        ``study_all``: the validated record of the last ``meshless study all`` (or None);
        ``warnings``: every problem met, one line each (also issued as ReportWarning);
        ``modules``: {name: the imported study module} (empty when ``sections`` is False);
        ``warn``: the callable that records a warning (for the renderers).
    """
    out = pathlib.Path(out)
    warn = _Warnings()
    names, desc = _study_list(out, directory)
    mods = _load_studies(names, directory, warn) if sections else {}
    studies, answers = [], {}
    for name in names:
        d = out / name
        tables = sorted(d.glob("*.md")) if d.is_dir() else []
        figures = sorted(d.glob("*.png")) if d.is_dir() else []
        headline = _read_headline(d / "headline.json", warn)
        run = bool(tables or figures or headline)
        section = _section(mods.get(name), name, d, warn) if (run and sections) else ""
        studies.append({"name": name, "description": desc.get(name, ""), "run": run,
                        "tables": tables, "figures": figures, "headline": headline,
                        "section": section})
        for q, entry in headline.items():
            answers.setdefault(q, (name, entry))
    rec = _read_study_all(out / _STUDY_ALL, warn)
    return {"out": out, "studies": studies, "answers": answers, "study_all": rec,
            "warnings": warn.lines, "modules": mods, "warn": warn}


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


def _expected(data):
    """{question: the first study (in list order) whose ``ANSWERS`` names it}."""
    out = {}
    for name, mod in (data.get("modules") or {}).items():
        answers = getattr(mod, "ANSWERS", ())
        for q in answers if isinstance(answers, (tuple, list)) else ():
            out.setdefault(q, name)
    return out


def headline_rows(data):
    """The headline table as ``(columns, rows)``: columns ``[(question, label, better, study,
    table)]``; rows ``[(method, [cell, ...])]`` with cell ``{"text", "value", "study", "table",
    "best"}`` (``text`` is ``"missing"`` when the study or the value is absent)."""
    cols = []
    expected = _expected(data)
    for q, label in QUESTIONS:
        study, entry = data["answers"].get(q, (expected.get(q), None))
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
        lines.append(f"| {_md_escape(m)} | " + " | ".join(out) + " |")
    return "\n".join(lines)


def _sources_md(data):
    out = []
    expected = _expected(data)
    for q, label in QUESTIONS:
        study, entry = data["answers"].get(q, (expected.get(q), None))
        if entry is None:
            if study:
                out.append(f"- {label}: {MISSING} (study `{study}` has not written it: "
                           f"`meshless study {study}`)")
            else:
                out.append(f"- {label}: {MISSING} (no study answers it yet: a study lists "
                           f"`{q}` in its ANSWERS and writes it to its headline.json)")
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
    parts = [f"{size} sizes"]
    if "studies" in rec:
        parts.append(f"{len(rec['studies'])} studies")
    parts.append(f"{rec.get('cpus', '?')} cores")
    if when:
        parts.append(f"finished {when}")
    return f"study all took {rec['seconds'] / 60:.1f} min ({', '.join(parts)})"


def case_time(data):
    """Where the studies' time went: the recorded seconds of each case (its own run time, one
    numba thread a worker) summed per method and per study, over the cases the last
    ``meshless study all`` ran (its quick or full grid; every cached case of the study's
    current version when there is no record or the study does not import).

    Returns ``{"total": s, "by_method": {method: s}, "by_study": {study: s}}`` (methods by
    the case's ``scheme`` or ``method`` parameter, "other" for cases that name neither), or
    None when no case was found."""
    from meshless.study import _study_cases
    rec = data.get("study_all") or {}
    quick = bool(rec.get("quick", True))
    by_method, by_study = {}, {}
    for st in data["studies"]:
        folder = pathlib.Path(data["out"]) / st["name"] / "cases"
        if not folder.is_dir():
            continue
        mod = data.get("modules", {}).get(st["name"])
        want, version, check = None, None, mod is not None
        if mod is not None:
            try:
                _, version, _, hashes = _study_cases(mod, quick)
                want = set(hashes) if rec else None
            except Exception:   # noqa: BLE001 - a broken grid: fall back to every case
                want = None
        for f in sorted(folder.glob("*.json")):
            if want is not None and f.stem not in want:
                continue
            try:
                doc = json.loads(f.read_text())
                sec = float(doc["seconds"])
                params = doc.get("params") or {}
            except (OSError, ValueError, KeyError, TypeError):
                continue
            if (check and doc.get("version") != version) or not _finite(sec):
                continue
            m = params.get("scheme") or params.get("method") or "other"
            by_method[str(m)] = by_method.get(str(m), 0.0) + sec
            by_study[st["name"]] = by_study.get(st["name"], 0.0) + sec
    if not by_study:
        return None
    return {"total": sum(by_study.values()), "by_method": by_method, "by_study": by_study}


def _case_time_md(data):
    ct = case_time(data)
    if ct is None:
        return []
    tot = ct["total"]
    rows = sorted(ct["by_method"].items(), key=lambda kv: -kv[1])
    out = ["## Where the time went", "",
           f"The cases of these results took {tot / 60:.1f} CPU min in all (each case's own "
           "run time, summed; `meshless study all` runs them on the machine's cores at once, "
           "so its wall time is shorter). By method (the case's scheme, or its method for the "
           "grid and Galerkin studies):", "", "| method | CPU min | share |", "|---|---|---|"]
    out += [f"| {m} | {v / 60:.2f} | {100 * v / tot:.1f}% |" for m, v in rows]
    out += ["", "By study:", "", "| study | CPU min | share |", "|---|---|---|"]
    out += [f"| {k} | {v / 60:.2f} | {100 * v / tot:.1f}% |"
            for k, v in sorted(ct["by_study"].items(), key=lambda kv: -kv[1])]
    return out + [""]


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
        if s["section"]:
            lines += [s["section"].rstrip(), ""]
    lines += _case_time_md(data)
    if data.get("warnings"):
        lines += ["## Warnings", "", "Inputs the report could not use (left out):", ""]
        lines += [f"- {_md_escape(w)}" for w in data["warnings"]] + [""]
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


_INLINE = re.compile(r"`([^`]+)`|\*\*([^*]+)\*\*|\[([^\]]+)\]\(([^)\s]+)\)|\*([^*]+)\*")


def _inline_html(text):
    """Markdown inline code, bold, links and emphasis as HTML (everything else escaped); a
    link to a table of the report (``NAME/STEM.md``) points at its section of the page."""
    e = _html.escape
    out, k = [], 0
    for m in _INLINE.finditer(text):
        out.append(e(text[k:m.start()]))
        code, bold, label, href, em = m.groups()
        if code is not None:
            out.append(f"<code>{e(code)}</code>")
        elif bold is not None:
            out.append(f"<b>{e(bold)}</b>")
        elif label is not None:
            local = re.fullmatch(r"([\w.-]+)/([\w.-]+)\.md", href)
            target = f"#{_anchor(local.group(1) + '-' + local.group(2))}" if local else href
            if target.startswith(("#", "http://", "https://")) or local:
                out.append(f"<a href='{e(target)}'>{e(label)}</a>")
            else:
                out.append(e(label))
        else:
            out.append(f"<i>{e(em)}</i>")
        k = m.end()
    out.append(e(text[k:]))
    return "".join(out)


def _figure_html(root, src, alt, warn):
    e = _html.escape
    path = (root / src).resolve()
    try:
        inside = path.is_relative_to(root.resolve())
    except (OSError, ValueError):
        inside = False
    if not inside or path.suffix.lower() != ".png":
        return f"<p class='note'>{e(alt)}: not a PNG of the results folder ({e(src)})</p>"
    try:
        b64 = base64.b64encode(path.read_bytes()).decode("ascii")
    except OSError as exc:
        warn(f"{path}: unreadable ({exc.strerror or type(exc).__name__}); not embedded")
        return f"<p class='note'>{e(src)}: unreadable ({e(str(exc))})</p>"
    return (f"<figure><img alt='{e(alt)}' src='data:image/png;base64,{b64}'>"
            f"<figcaption class='note'>{e(alt)}</figcaption></figure>")


def _md_to_html(md, root, warn):
    """The HTML of a study section's Markdown: ``#``-headings, pipe tables, image lines
    (embedded from ``root``, the results folder), ``*...*`` caption lines, list items and
    paragraphs with inline code, bold and links."""
    lines = md.splitlines()
    body, para, k = [], [], 0

    def flush():
        if para:
            body.append(f"<p>{_inline_html(' '.join(para))}</p>")
            para.clear()

    while k < len(lines):
        s = lines[k].strip()
        if not s:
            flush()
            k += 1
            continue
        h = re.fullmatch(r"(#{1,6})\s+(.*)", s)
        img = re.fullmatch(r"!\[([^\]]*)\]\(([^)\s]+)\)", s)
        if h:
            flush()
            level = min(max(len(h.group(1)), 3), 6)
            body.append(f"<h{level} id='{_anchor(h.group(2))}'>{_html.escape(h.group(2))}"
                        f"</h{level}>")
        elif img:
            flush()
            body.append(_figure_html(root, img.group(2), img.group(1), warn))
        elif s.startswith("|"):
            flush()
            block = []
            while k < len(lines) and lines[k].strip().startswith("|"):
                block.append(lines[k])
                k += 1
            rows = _parse_md_table("\n".join(block))
            tab = _html_table(rows)
            body.append(f"<div class='scroll'>{tab}</div>" if len(rows) > 40 else tab)
            continue
        elif s.startswith(("- ", "* ")):
            flush()
            items = []
            while k < len(lines) and lines[k].strip().startswith(("- ", "* ")):
                items.append(f"<li>{_inline_html(lines[k].strip()[2:])}</li>")
                k += 1
            body.append("<ul>" + "".join(items) + "</ul>")
            continue
        elif re.fullmatch(r"\*[^*].*\*", s) and not para:
            body.append(f"<p class='note'>{_inline_html(s[1:-1])}</p>")
        else:
            para.append(s)
        k += 1
    flush()
    return "\n".join(body)


def render_html(data):
    """The text of ``report.html`` (self-contained)."""
    e = _html.escape
    warn = data.get("warn") or (lambda msg: None)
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
        f"<li>{_inline_html(line[2:])}</li>" for line in _sources_md(data).splitlines()) + "</ul>")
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
        if s["section"]:
            body.append(_md_to_html(s["section"], pathlib.Path(data["out"]), warn))
    ct_md = _case_time_md(data)
    if ct_md:
        body.append(_md_to_html("\n".join(ct_md), pathlib.Path(data["out"]), warn))
    if data.get("warnings"):
        body.append("<h2 id='warnings'>Warnings</h2><p>Inputs the report could not use (left "
                    "out):</p><ul class='note'>"
                    + "".join(f"<li>{e(w)}</li>" for w in data["warnings"]) + "</ul>")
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
    """Write ``out/report.md`` and ``out/report.html``; returns both paths.

    Malformed inputs are :class:`ReportWarning` s (and listed at the end of the report), never
    an error; only an ``out`` that cannot be written raises (ValueError)."""
    from meshless.study import check_writable
    out = pathlib.Path(out)
    check_writable(out, "results folder (--out)")
    data = gather(out, directory)
    html = render_html(data)          # may add warnings (an unreadable figure)
    md = atomic_write_text(out / "report.md", render_markdown(data))
    html = atomic_write_text(out / "report.html", html)
    return md, html


# ------------------------------------------------------------------ README block

def _old_sections(block):
    """``{bold lead: text}`` of the sections of the current README block, in their order."""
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


def readme_sections(out="results", directory=None, data=None):
    """The README sections the studies contribute: ``[(key, text or None, study)]`` in study
    order, ``key`` the section's bold lead.

    Each study module may define ``README_SECTIONS = ((key, build), ...)``, ``build(root) ->
    str or None`` making the section's text from the results folder ``root`` (None: its inputs
    are not there).  A builder that raises (a :class:`meshless.study.TableError` for a
    malformed CSV, or anything else) gives None and a :class:`ReportWarning` naming the study
    and the section."""
    out = pathlib.Path(out)
    if data is None:
        data = gather(out, directory, sections=False)
        data["modules"] = _load_studies([s["name"] for s in data["studies"]], directory,
                                        data["warn"])
    warn = data["warn"]
    found = []
    for name, mod in data["modules"].items():
        entries = getattr(mod, "README_SECTIONS", ())
        try:
            entries = [(str(k), b) for k, b in entries]
        except (TypeError, ValueError):
            warn(f"study {name}: README_SECTIONS must be ((key, build), ...); ignored")
            continue
        for key, build in entries:
            try:
                text = build(out)
                if text is not None and not isinstance(text, str):
                    raise TypeError(f"returned a {type(text).__name__}, not a string")
            except Exception as exc:   # noqa: BLE001 - never a crash (docs/reliability.md)
                warn(f"README section {key!r} of study {name}: {type(exc).__name__}: "
                     f"{str(exc)[:200]}; its current text is kept")
                text = None
            found.append((key, text, name))
    return found


def readme_block(out="results", old_block="", directory=None, link_root=None):
    """The README results block (without the markers): intro, headline table (links into
    ``link_root``, default ``out``), then every study's README section, rebuilt from the
    results, or kept from ``old_block`` when its inputs are missing or malformed.  Sections
    keep the order they have in ``old_block``; new ones follow in study order; a section of
    ``old_block`` that no study builds any more is kept where it was."""
    out = pathlib.Path(out)
    data = gather(out, directory, sections=False)
    data["modules"] = _load_studies([s["name"] for s in data["studies"]], directory, data["warn"])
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
    built = {key: text for key, text, _ in readme_sections(out, directory, data)}
    keys = [k for k in old if k != "Headline."] + [k for k in built if k not in old]
    for key in keys:
        text = built.get(key)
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
