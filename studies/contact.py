"""Contact discontinuities: the pressure blip (1D contact) and the square test for every scheme.

The talk's first claim made measurable: standard SPH (``ssph``) has a pressure blip at a contact
discontinuity in pressure equilibrium and rounds off the Saitoh & Makino (2013) square; DISPH and
its generalisations do not; artificial conductivity (``ssph-ac``) smears the contact instead.
Cases: the 1D moving contact at density contrast 4 and 10, and the 2D square (static and moving
with Hopkins' bulk velocity), for every registered scheme.
Tables: ``blip.csv`` (scheme, contrast, blip, width), ``square.csv`` (scheme, t, shape_error;
static square), ``square_moving.csv`` (same columns, moving square) and ``failed.csv`` (the
cases a scheme broke down on or refused, with the time, particle and quantity). Figures: p/p0
at the contacts, density and pressure maps of the square side by side at the final time, shape
error vs time.
"""
from __future__ import annotations

import time

import numpy as np

from meshless.study import load_helper

DESCRIPTION = "pressure blip at a 1D/2D contact and the 2D square test for every scheme"
#: 3: efg's 2D default takes the geometric-volume coupling (stop 34)
VERSION = 3
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("contact_blip", "square_error")

_flows = load_helper(__file__, "_flows")
#: every scheme of the engine, in table order (new schemes join by name; studies/_flows.py)
SCHEMES = _flows.schemes()
warm_up = _flows.warm_up
CONTRASTS = (4, 10)


def cases(quick: bool) -> list[dict]:
    """Blip cases (1D contact) and square cases (static and moving) for every scheme."""
    out = []
    for dim, (n_contact, t_contact) in ((1, (200, 0.5) if quick else (400, 2.0)),
                                        (2, (32, 0.5) if quick else (64, 2.0))):
        for scheme in SCHEMES:
            for c in CONTRASTS:
                out.append({"test": "blip", "dim": dim, "scheme": scheme, "contrast": c,
                            "n": n_contact, "t_end": t_contact, "kernel": None,
                            "neighbours": None})
    n_sq, t_sq = (24, 2.0) if quick else (64, 8.0)
    for scheme in SCHEMES:
        for moving in (False, True):
            out.append({"test": "square", "scheme": scheme, "n": n_sq, "t_end": t_sq,
                        "moving": moving, "dt_out": 0.25 if quick else 0.5,
                        "kernel": None, "neighbours": None})
    return out


def _options(kernel, neighbours):
    kw = {}
    if kernel is not None:
        kw["kernel"] = kernel
    if neighbours is not None:
        kw["neighbours"] = neighbours
    return kw


def run_snapshots(problem, scheme, times, kernel=None, neighbours=None):
    """Run ``problem`` with ``scheme`` to ``max(times)``; states at each of ``times``.

    Uses ``meshless.hydro.run(..., snapshots=times)``; returns ``(result, [(t, state), ...])``.
    """
    times = sorted(float(t) for t in times)
    res = _flows.run(problem, scheme, t_end=times[-1], snapshots=times,
                     **_options(kernel, neighbours))
    snaps = _snapshot_list(res)
    if not snaps or abs(snaps[-1][0] - times[-1]) > 1e-9 * max(1.0, times[-1]):
        snaps = [s for s in snaps if abs(s[0] - times[-1]) > 1e-12] + [(times[-1], res.state)]
    return res, snaps


def _snapshot_list(res):
    """``[(t, state)]`` from a hydro result's ``snapshots`` (a list of states or (t, state))."""
    snaps = getattr(res, "snapshots", None) or []
    out = []
    for s in (snaps.items() if isinstance(snaps, dict) else snaps):
        if isinstance(s, tuple) and len(s) == 2:
            t, st = s
        else:
            st = s
            t = getattr(s, "t", None)
            if t is None and isinstance(s, dict):
                t = s.get("t")
        out.append((float(np.asarray(t)), st))
    return sorted(out, key=lambda ts: ts[0])


def run_blip(params):
    """Moving contact (1D or 2D slab): blip and width at t_end, plus p/p0 and rho along x."""
    from meshless import problems
    from meshless.problems import state_arrays
    prob = problems.get("contact", dim=params.get("dim", 1), n=params["n"],
                        contrast=params["contrast"])
    warm_up(params["scheme"], params.get("dim", 1))
    t0 = time.perf_counter()
    res = _flows.run(prob, params["scheme"], t_end=params["t_end"],
                     **_options(params.get("kernel"), params.get("neighbours")))
    cpu = time.perf_counter() - t0
    m = prob.measure(res.state, params["t_end"])
    s = state_arrays(res.state)
    # position relative to the advected slab (the contacts at +-1/4)
    x = prob.box.wrap(s["x"] - np.asarray(prob.params["velocity"]) * params["t_end"])[:, 0]
    order = np.argsort(x)
    return {"blip": m["blip"], "width": m["width"], "l1_rho": m["l1_rho"], "l1_p": m["l1_p"],
            "steps": int(res.steps), "cpu_s": cpu, "n_particles": prob.n_particles,
            "profile": {"x": x[order], "p": s["p"][order] / prob.params["p0"],
                        "rho": s["rho"][order]}}


def run_square(params):
    """Square test: shape error (and blip) every dt_out, final density and pressure maps."""
    from meshless import problems
    from meshless.problems import state_arrays
    vel = "hopkins" if params["moving"] else (0.0, 0.0)
    prob = problems.get("square", n=params["n"], velocity=vel)
    t_end, dt = float(params["t_end"]), float(params["dt_out"])
    times = list(np.round(np.arange(0.0, t_end + 0.5 * dt, dt), 12))
    warm_up(params["scheme"], 2)
    t0 = time.perf_counter()
    res, snaps = run_snapshots(prob, params["scheme"], times, params.get("kernel"),
                               params.get("neighbours"))
    cpu = time.perf_counter() - t0
    series = [(t, prob.measure(st, t)) for t, st in snaps]
    s = state_arrays(res.state)
    # final maps in the frame moving with the flow (so the square sits at the centre)
    v0 = np.asarray(prob.params["velocity"])
    xc = prob.box.wrap(s["x"] - v0 * t_end)
    return {"t": [t for t, _ in series],
            "shape_error": [m["shape_error"] for _, m in series],
            "blip": [m["blip"] for _, m in series],
            "steps": int(res.steps), "cpu_s": cpu, "n_particles": prob.n_particles,
            "map": {"x": xc[:, 0], "y": xc[:, 1], "rho": s["rho"], "p": s["p"]}}


def run_case(params: dict) -> dict:
    """Dispatch on ``params["test"]``: ``blip`` or ``square``. A scheme that breaks down (the
    engine's Breakdown) or refuses the problem is a measured result, the record of
    :func:`meshless.study.failure_record` (``failed.csv``)."""
    if params["test"] not in ("blip", "square"):
        raise ValueError(f"unknown test {params['test']!r}: 'blip' or 'square'")
    try:
        return run_blip(params) if params["test"] == "blip" else run_square(params)
    except _flows.CaseFailed as fail:
        return fail.record
    except _flows.FAILURES as exc:      # a measure refusing the final state
        return _flows.failure_record(exc, "failed", t=params["t_end"])


#: columns of ``failed.csv``: the case, then its record (meshless.study.failure_record)
FAILED_COLUMNS = ["test", "dim", "scheme", "contrast", "moving", "n", "status", "t_fail",
                  "particle", "quantity", "error"]


def report(results, out, quick):
    """blip.csv, square.csv, square_moving.csv and the figures."""
    import matplotlib.pyplot as plt

    from meshless.study import case_outcome, write_headline, write_table
    out.mkdir(parents=True, exist_ok=True)
    failed = [(p, case_outcome(r)) for p, r in results if case_outcome(r)["status"] != "ok"]
    write_table([{"test": p["test"], "dim": p.get("dim", 2), "scheme": p["scheme"],
                  "contrast": p.get("contrast"), "moving": p.get("moving"), "n": p["n"], **o}
                 for p, o in failed], out / "failed", FAILED_COLUMNS)
    results = [(p, r) for p, r in results if case_outcome(r)["status"] == "ok"]
    blips = [(p, r) for p, r in results if p["test"] == "blip" and p.get("dim", 1) == 1]
    blips2 = [(p, r) for p, r in results if p["test"] == "blip" and p.get("dim", 1) == 2]
    squares = [(p, r) for p, r in results if p["test"] == "square"]
    write_table([{"scheme": p["scheme"], "contrast": p["contrast"], "blip": r["blip"],
                  "width": r["width"]} for p, r in blips],
                out / "blip", ["scheme", "contrast", "blip", "width"])
    write_table([{"scheme": p["scheme"], "contrast": p["contrast"], "blip": r["blip"],
                  "width": r["width"]} for p, r in blips2],
                out / "blip_2d", ["scheme", "contrast", "blip", "width"])
    for moving, stem in ((False, "square"), (True, "square_moving")):
        rows = [{"scheme": p["scheme"], "t": t, "shape_error": e}
                for p, r in squares if p["moving"] == moving
                for t, e in zip(r["t"], r["shape_error"])]
        write_table(rows, out / stem, ["scheme", "t", "shape_error"])
    write_headline(out, headline(blips, squares))
    write_table([{"test": p["test"], "scheme": p["scheme"],
                  "case": f'{p.get("dim", 1)}D contrast {p["contrast"]}' if p["test"] == "blip"
                  else ("moving" if p["moving"] else "static"),
                  "n_particles": r["n_particles"], "steps": r["steps"], "cpu_s": r["cpu_s"]}
                 for p, r in results], out / "cost",
                ["test", "scheme", "case", "n_particles", "steps", "cpu_s"])

    for sub, stem, dim in ((blips, "blip_profiles", 1), (blips2, "blip_profiles_2d", 2)):
        if not sub:
            continue
        fig, axes = plt.subplots(2, len(CONTRASTS), figsize=(6 * len(CONTRASTS), 7),
                                 squeeze=False)
        for j, c in enumerate(CONTRASTS):
            for p, r in sub:
                if p["contrast"] != c:
                    continue
                pr = r["profile"]
                style = ".-" if dim == 1 else "."
                axes[0, j].plot(pr["x"], pr["p"], style, ms=2, lw=0.6, label=p["scheme"])
                axes[1, j].plot(pr["x"], pr["rho"], ".", ms=2, label=p["scheme"])
            axes[0, j].set_title(f"{dim}D contact, contrast {c}: p / p0 at t_end")
            axes[0, j].set_ylabel("p / p0")
            axes[1, j].set_ylabel("rho")
            axes[1, j].set_xlabel("x - v t")
            axes[0, j].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / f"{stem}.png", dpi=110)
        plt.close(fig)

    for moving, stem in ((False, "square"), (True, "square_moving")):
        sub = [(p, r) for p, r in squares if p["moving"] == moving]
        if not sub:
            continue
        fig, axes = plt.subplots(len(sub), 2, figsize=(8, 3.6 * len(sub)), squeeze=False)
        for i, (p, r) in enumerate(sub):
            mp = r["map"]
            for j, (q, lim) in enumerate((("rho", (0.8, 4.2)), ("p", (2.0, 3.0)))):
                ax = axes[i, j]
                sc = ax.scatter(mp["x"], mp["y"], c=mp[q], s=3, cmap="viridis",
                                vmin=lim[0], vmax=lim[1], linewidths=0)
                ax.set_aspect("equal")
                ax.set_xlim(-0.5, 0.5)
                ax.set_ylim(-0.5, 0.5)
                ax.set_title(f'{p["scheme"]}: {q} at t = {p["t_end"]:g}', fontsize=9)
                fig.colorbar(sc, ax=ax, shrink=0.8)
        fig.tight_layout()
        fig.savefig(out / f"{stem}_maps.png", dpi=100)
        plt.close(fig)
        fig, ax = plt.subplots(figsize=(6, 4))
        for p, r in sub:
            ax.plot(r["t"], r["shape_error"], "o-", ms=3, label=p["scheme"])
        ax.set_xlabel("t")
        ax.set_ylabel("shape error (area-weighted L1 of rho)")
        ax.set_title(f'square test ({"moving" if moving else "static"})')
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / f"{stem}_error.png", dpi=110)
        plt.close(fig)


#: the contrast of the headline blip (the square test's contrast too)
HEADLINE_CONTRAST = 4


def headline(blips, squares) -> dict:
    """``contact_blip``: max|p - p0|/p0 of the 1D moving contact at contrast 4 (``blip.md``);
    ``square_error``: the static square's shape error at its last time (``square.md``); lower
    is better for both."""
    blip = {p["scheme"]: r["blip"] for p, r in blips if p["contrast"] == HEADLINE_CONTRAST}
    sq = {p["scheme"]: r["shape_error"][-1] for p, r in squares
          if not p["moving"] and r["shape_error"]}
    t_sq = max((p["t_end"] for p, _ in squares if not p["moving"]), default=None)
    return {"contact_blip": {"label": f"contact blip (1D, contrast {HEADLINE_CONTRAST})",
                             "table": "blip.md", "better": "lower",
                             "values": {s: blip.get(s) for s in SCHEMES}},
            "square_error": {"label": "square shape error" + (f", t = {t_sq:g}" if t_sq else ""),
                             "table": "square.md", "better": "lower",
                             "values": {s: sq.get(s) for s in SCHEMES}}}


# ------------------------------------------------------------------ report and README sections

def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "The pressure blip max|p - p0|/p0 of a contact in pressure equilibrium moving "
        "through a periodic box, and the square test's shape error (area-weighted L1 of "
        "rho against the initial square).",
        ("table", "blip", "1D moving contact: blip and width of the contact at t_end."),
        ("figure", "blip_profiles.png", "p/p0 and rho across the 1D contacts."),
        ("table", "blip_2d", "The same contact as a 2D slab."),
        ("figure", "blip_profiles_2d.png", None),
        ("table", "square", "Static square: shape error against time."),
        ("figure", "square_maps.png", "Density and pressure of the static square at the end."),
        ("figure", "square_error.png", None),
        ("table", "square_moving", "Moving square (Hopkins' bulk velocity)."),
        ("figure", "square_moving_maps.png", None),
        ("figure", "square_moving_error.png", None),
        ("table", "failed", "Cases a scheme broke down on (with the time, particle and "
                            "quantity) or refused."),
        ("table", "cost", "Particles, steps and CPU seconds per case.")])


def readme_contact(root):
    """The README's "Quiet and honest at a contact?" section: the Sod L1 and order of the
    shocks study (``root/shocks/l1.csv``, ``orders.csv``) beside this study's blips and square
    error (``root/contact/blip.csv``, ``square.csv``); None unless all four are there."""
    from meshless.study import markdown_table, read_table, scheme_order
    l1 = read_table(root / "shocks" / "l1.csv", ["scheme", "problem", "n", "quantity"], ["l1"])
    orders = read_table(root / "shocks" / "orders.csv", ["scheme", "problem", "quantity"],
                        ["order"])
    blip = read_table(root / "contact" / "blip.csv", ["scheme"], ["contrast", "blip"])
    square = read_table(root / "contact" / "square.csv", ["scheme"], ["t", "shape_error"])
    if not (l1 and orders and blip and square):
        return None
    L = {r["scheme"]: r["l1"] for r in l1
         if r["problem"] == "sod" and r["n"] == "800" and r["quantity"] == "rho"}
    O = {r["scheme"]: r["order"] for r in orders
         if r["problem"] == "sod" and r["quantity"] == "rho"
         and r.get("config", "default") == "default"}
    B = {(r["scheme"], r["contrast"]): r["blip"] for r in blip}
    t_last = max((r["t"] or 0.0) for r in square)
    S = {r["scheme"]: r["shape_error"] for r in square if r["t"] == t_last}
    schemes = scheme_order(set(L) | {s for s, _ in B} | set(S))
    f = lambda v, spec: "-" if v is None else format(v, spec)   # noqa: E731
    body = [[s, f(L.get(s), ".2e"), f(O.get(s), ".2f"), f(B.get((s, 4.0)), ".3f"),
             f(B.get((s, 10.0)), ".3f"), f(S.get(s), ".3f")] for s in schemes]
    return ("**Quiet and honest at a contact?** 1D Sod (L1 of rho at n = 800, order over "
            "200..1600), pressure blip max|p - p0|/p0 of a 1D contact moving through the box "
            f"(contrast 4 and 10), and the 2D square test's shape error at t = {t_last:g} "
            "(`shocks/`, `contact/`):\n\n"
            + markdown_table(["scheme", "Sod L1(rho), n = 800", "Sod order", "blip, contrast 4",
                              "blip, contrast 10", f"square shape error, t = {t_last:g}"], body))


#: this study's sections of the README results block (meshless.report gathers them)
README_SECTIONS = (("Quiet and honest at a contact?", readme_contact),)
