"""Scheme conformance: every scheme of ``hydro.SCHEMES`` through ``meshless.testing.conformance``.

One case per scheme: the conformance suite (:mod:`meshless.testing.suite`) at the ``ci`` size
(quick) or the ``default`` size (full). Each property is measured whether or not the scheme
claims it (its ``claims`` class attribute); a claimed property that misses its bound is a
broken promise, an unclaimed one is a measurement.

Tables: ``conformance.md`` (a row per scheme, a column per property; a cell is the measured
value and ``yes`` / ``no`` for the bound, ``*`` where the scheme claims the property, ``n/a``
where it does not apply), ``errors.md`` (the bad inputs of docs/reliability.md: how many are a
ValueError naming the value), ``properties.md`` (what each property measures and its bound),
``conformance_long.csv`` (every row: scheme, property, claimed, passed, measured, bound,
detail) and ``cost.md`` (seconds per scheme). No headline question of the results table
belongs to this study.
"""
from __future__ import annotations

import pathlib
import time

from meshless.study import load_helper

DESCRIPTION = ("scheme conformance (meshless.testing.conformance): momentum, energy, uniform "
               "state, Galilean invariance, consistency, sound-wave orders, contact blip, restart, "
               "bad inputs, every scheme; a cell is yes / no (within the bound), * where the "
               "scheme claims the property, then the measured value")
VERSION = 1

_flows = load_helper(__file__, "_flows")


def cases(quick=True):
    """One case per scheme registered now (a scheme registered after this module was loaded
    is included)."""
    size = "ci" if quick else "default"
    return [{"scheme": s, "size": size} for s in _flows.schemes()]


def run_case(params):
    from meshless.testing import conformance

    t0 = time.process_time()
    table = conformance(params["scheme"], size=params["size"],
                        properties=params.get("properties"))
    rows = [{k: v for k, v in r.items() if k != "scheme"} for r in table.as_dicts()]
    return {"rows": rows, "seconds": table.seconds, "cpu_s": time.process_time() - t0}


def _cell(row):
    from meshless.testing._report import fmt
    if row["passed"] is None:
        return "n/a" + ("*" if row["claimed"] else "")
    verdict = ("yes" if row["passed"] else "no") + ("*" if row["claimed"] else "")
    return f"{verdict} {fmt(row['measured'])}"


def report(results, out, quick):
    """conformance.md, errors.md, properties.md, conformance_long.csv, cost.md, headline.json."""
    from meshless.study import write_headline, write_table
    from meshless.testing.suite import PROPERTIES

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    measured = {row["property"] for _, r in results for row in r["rows"]}
    main = [p for p in PROPERTIES if not p.startswith("error:") and p in measured]
    errs = [p for p in PROPERTIES if p.startswith("error:") and p in measured]
    wide, errors, long, cost = [], [], [], []
    for p, r in results:
        by = {row["property"]: row for row in r["rows"]}
        wide.append({"scheme": p["scheme"], **{k: _cell(by[k]) for k in main if k in by}})
        ok = [k for k in errs if k in by and by[k]["passed"]]
        bad = [k.split(":", 1)[1] for k in errs if k in by and not by[k]["passed"]]
        errors.append({"scheme": p["scheme"], "clear errors": f"{len(ok)} / {len(errs)}",
                       "not clear": ", ".join(bad) or "-"})
        for row in r["rows"]:
            long.append({"scheme": p["scheme"], **row})
        cost.append({"scheme": p["scheme"], "size": p["size"], "seconds": r["seconds"],
                     "cpu_s": r["cpu_s"]})
    write_table(wide, out / "conformance", ["scheme"] + main)
    write_table(errors, out / "errors", ["scheme", "clear errors", "not clear"])
    write_table([{"property": k, "claim": v.claim or k, "measures": v.description,
                  "bound": v.bound} for k, v in PROPERTIES.items() if k in main],
                out / "properties", ["property", "claim", "measures", "bound"])
    write_table(long, out / "conformance_long",
                ["scheme", "property", "claimed", "passed", "measured", "bound", "detail"])
    (out / "conformance_long.md").unlink(missing_ok=True)     # the long table is CSV only
    write_table(cost, out / "cost", ["scheme", "size", "seconds", "cpu_s"])
    write_headline(out, {})
