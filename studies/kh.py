"""Kelvin-Helmholtz growth: the McNally, Lyra & Passy (2012) mode amplitude M(t) of every scheme
against the pyro grid reference.

The talk's claim "SPH suppresses the KHI" (Agertz et al. 2007), measured on the smooth,
well-posed test (``meshless.problems.kh``, density 1 | 2, shear layer L = 0.025), whose M(t)
converges on a grid: the shipped pyro runs at 128^2 and 192^2 cells agree within 1.83% up to
t = 1.5 (``meshless.reference.grid``). The study compares every scheme of
``meshless.hydro.SCHEMES`` with the 192^2 grid curve (``GRID_N``; 128^2 drawn too).

**Settings** (``SETTINGS``; docs/studies-2d.md, docs/defaults.md): ``default`` (the study's main
setting, the library defaults) gives the schemes with an artificial viscosity and an adaptive H
(the SPH family) the Morris & Monaghan (1997) switch with the Balsara (1995) factor, the quintic
spline and 40 neighbours (GIZMO's KH neighbour number, ../shared/REFERENCES.md; the former
``flow`` settings); mfm (Riemann solver, no viscosity) and efg (its own support; its edge
viscosity has no switch, and with the Balsara factor alone it breaks down at t = 1.2 at n = 48)
keep their own. ``classic`` is the engine's default before issue 20 (constant alpha = 1, cubic
spline, 32 neighbours), which damps the shear layer: full mode only.

Cases: every scheme at n = 48 to t = 1.5 (quick; ``SIZES_QUICK``) or n = 64 and 128 to t = 2
with the ``default`` settings at 64 too (full). M is measured every ``DT_SAMPLE`` (the run lands
on those times: a run to each sample time continued from a checkpoint, so a run that breaks
down keeps its curve up to the last sample before the failure and is reported as failed).
Tables: ``kh_M.md`` (M at t = 1, 1.5, 2 and the ratio to the grid, status), ``cost.md``.
Figures: ``kh_M.png`` (M(t) of every scheme with the grid's), ``kh_maps_n<N>.png`` (density
maps at t = 1, 1.5, 2 beside the grid's). Headline ``kh_growth`` = M(1) / M_grid(1) at the
largest n of the ``default`` settings (closer to 1 is better).
"""
from __future__ import annotations

import pathlib

import numpy as np

from meshless.study import load_helper

DESCRIPTION = "McNally KH: M(t) of every scheme vs the pyro grid, density maps, growth ratio"
#: 2: efg's 2D default takes the geometric-volume coupling (stop 34)
VERSION = 2
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("kh_growth",)


_flows = load_helper(__file__, "_flows")
run_options, run_series, status_text = _flows.run_options, _flows.run_series, _flows.status_text
SCHEMES = _flows.schemes()
SIZES_QUICK, T_QUICK = (48,), 1.5
SIZES_FULL, T_FULL = (64, 128), 2.0
#: settings run at every size / only at the smallest full size (studies/_flows.py)
SETTINGS_MAIN, SETTINGS_EXTRA = "default", "classic"
DT_SAMPLE = 0.05
MAP_TIMES = (1.0, 1.5, 2.0)
TABLE_TIMES = (1.0, 1.5, 2.0)
HEADLINE_T = 1.0      # the t = 1 (disph within 20% of the grid); M(1.5) is in kh_M.md
#: the grid reference (finest shipped) and the second one drawn
GRID_N, GRID_ALSO = 192, 128
#: relative cost per particle-step (scheduling only)
_COST = {"ydisph": 4.0, "efg": 2.5, "mfm": 1.5}


# ------------------------------------------------------------------ the study
def cases(quick: bool) -> list[dict]:
    """Every scheme at each size with the ``default`` settings; full mode adds ``classic`` at the
    smallest size."""
    sizes, t_end = (SIZES_QUICK, T_QUICK) if quick else (SIZES_FULL, T_FULL)
    out = [{"scheme": s, "n": int(n), "t_end": float(t_end), "settings": SETTINGS_MAIN}
           for n in sizes for s in SCHEMES]
    if not quick:
        out += [{"scheme": s, "n": int(sizes[0]), "t_end": float(t_end),
                 "settings": SETTINGS_EXTRA} for s in SCHEMES]
    return out


def cost(params):
    """Relative cost: particles x steps (~ n^3 t_end) x the scheme's cost per particle-step."""
    return params["n"] ** 3 * params["t_end"] * _COST.get(params["scheme"], 1.0)


def sample_times(t_end, dt=DT_SAMPLE):
    return _flows.sample_times(t_end, dt)


def run_case(params: dict) -> dict:
    """One scheme: M(t) every DT_SAMPLE, density maps at MAP_TIMES."""
    from meshless import problems
    from meshless.problems import state_arrays
    prob = problems.get("kh", n=params["n"])
    times = sample_times(params["t_end"])
    maps_at = [t for t in MAP_TIMES if t <= params["t_end"] + 1e-12]

    def measure(state, t):
        return prob.metrics["mode"](prob, state, t)

    opts = run_options(params["scheme"], params["settings"])
    r = run_series(prob, params["scheme"], times, measure, keep=maps_at, **opts)
    maps = []
    for t, st in sorted(r["states"].items()):
        s = state_arrays(st)
        maps.append({"t": t, "x": s["x"][:, 0].astype(np.float32),
                     "y": s["x"][:, 1].astype(np.float32),
                     "rho": s["rho"].astype(np.float32)})
    return {"t": r["t"], "M": [m["M"] for m in r["metrics"]], "status": r["status"],
            "error": r["error"], "t_fail": r["t_fail"], "particle": r["particle"],
            "quantity": r["quantity"], "steps": r["steps"],
            "cpu_s": r["cpu_s"], "n_particles": prob.n_particles, "maps": maps,
            "options": opts}


def value_at(r, t):
    """M of a result at time t (exact at a sample time, linear in between); None past its end."""
    ts = np.asarray(r["t"], float)
    if ts.size == 0 or t > ts[-1] + 1e-9:
        return None
    return float(np.interp(t, ts, np.asarray(r["M"], float)))


def grid_curves():
    """{resolution: reference dict} of the shipped / cached pyro references (missing ones left
    out; docs/problems-2d.md says how to make them)."""
    from meshless.problems import kh as kh_problem
    out = {}
    for n in (GRID_N, GRID_ALSO):
        try:
            out[n] = kh_problem.grid_reference(n, compute=False)
        except ValueError:
            pass
    return out


def table_rows(results, grids):
    """Rows of ``kh_M``: the grid(s), then every (settings, n, scheme)."""
    rows = []
    g = grids.get(GRID_N)
    for n, ref in sorted(grids.items(), reverse=True):
        row = {"settings": "grid", "n": n, "scheme": f"pyro {n}^2"}
        for t in TABLE_TIMES:
            m = float(np.interp(t, ref["t"], ref["M"]))
            row[f"M({t:g})"] = m
            row[f"M/grid({t:g})"] = m / float(np.interp(t, g["t"], g["M"])) if g else None
        row["status"] = "reference"
        rows.append(row)
    for p, r in results:
        row = {"settings": p["settings"], "n": p["n"], "scheme": p["scheme"]}
        for t in TABLE_TIMES:
            m = value_at(r, t) if t <= p["t_end"] + 1e-12 else None
            row[f"M({t:g})"] = m
            row[f"M/grid({t:g})"] = (m / float(np.interp(t, g["t"], g["M"]))
                                     if (m is not None and g) else None)
        row["status"] = status_text(r)
        rows.append(row)
    return rows


def headline(results, grids):
    """``kh_growth``: M(HEADLINE_T) / M_grid(HEADLINE_T), t = 1, at the largest n of the default settings."""
    g = grids.get(GRID_N)
    main = [(p, r) for p, r in results if p["settings"] == SETTINGS_MAIN]
    n_max = max((p["n"] for p, _ in main), default=None)
    vals = {}
    for p, r in main:
        if p["n"] == n_max and g is not None:
            m = value_at(r, HEADLINE_T)
            mg = float(np.interp(HEADLINE_T, g["t"], g["M"]))
            vals[p["scheme"]] = None if m is None else m / mg
    return {"kh_growth": {"label": f"KH M({HEADLINE_T:g}) / grid ({n_max}^2)",
                          "table": "kh_M.md", "better": "closer to 1",
                          "values": {s: vals.get(s) for s in SCHEMES}}}


def report(results, out, quick):
    """kh_M.md, cost.md, headline.json, kh_M.png, kh_maps_n<N>.png."""
    from meshless.study import write_headline, write_table
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    grids = grid_curves()
    cols = ["settings", "n", "scheme"] + [c for t in TABLE_TIMES
                                          for c in (f"M({t:g})", f"M/grid({t:g})")] + ["status"]
    write_table(table_rows(results, grids), out / "kh_M", cols)
    write_table([{"settings": p["settings"], "n": p["n"], "scheme": p["scheme"],
                  "n_particles": r["n_particles"], "steps": r["steps"], "cpu_s": r["cpu_s"],
                  "us_per_particle_step": (1e6 * r["cpu_s"] / (r["n_particles"] * r["steps"])
                                           if r["steps"] else None)}
                 for p, r in results], out / "cost",
                ["settings", "n", "scheme", "n_particles", "steps", "cpu_s",
                 "us_per_particle_step"])
    write_headline(out, headline(results, grids))
    if not grids:
        (out / "GRID_MISSING.txt").write_text(
            "No pyro KH reference found: install the extra (pip install -e \".[grid]\") and run "
            "python -m meshless.problems.kh --resolution 128 192\n")
    _figure_curves(results, grids, out)
    _figure_maps(results, grids, out)


def _figure_curves(results, grids, out):
    import matplotlib.pyplot as plt
    groups = sorted({(p["settings"], p["n"]) for p, _ in results},
                    key=lambda k: (k[0] != SETTINGS_MAIN, k[1]))
    if not groups:
        return
    fig, axes = plt.subplots(1, len(groups), figsize=(6.2 * len(groups), 4.6), squeeze=False)
    for ax, (settings, n) in zip(axes[0], groups):
        for gn, ref in sorted(grids.items(), reverse=True):
            ax.plot(ref["t"], ref["M"], "k-" if gn == GRID_N else "k--", lw=2 if gn == GRID_N
                    else 1, label=f"grid (pyro {gn}^2)")
        for p, r in results:
            if (p["settings"], p["n"]) != (settings, n) or not r["t"]:
                continue
            lab = p["scheme"] + ("" if r["status"] == "ok" else f" ({r['status']})")
            ax.plot(r["t"], r["M"], "-", lw=1.2, label=lab)
        ax.set_yscale("log")
        ax.set_ylim(bottom=max(ax.get_ylim()[0], 1e-3))
        ax.set_xlabel("t")
        ax.set_ylabel("mode amplitude M")
        ax.set_title(f"McNally KH, {n}^2 particles, {settings} settings")
        ax.set_xlim(0, max(p["t_end"] for p, _ in results))
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "kh_M.png", dpi=110)
    plt.close(fig)


def _figure_maps(results, grids, out):
    """One figure per size: a row per map time, the grid's map then one panel per scheme."""
    import matplotlib.pyplot as plt
    main = [(p, r) for p, r in results if p["settings"] == SETTINGS_MAIN]
    g = grids.get(GRID_N) or (next(iter(grids.values())) if grids else None)
    for n in sorted({p["n"] for p, _ in main}):
        sub = [(p, r) for p, r in main if p["n"] == n]
        times = [t for t in MAP_TIMES if t <= max(p["t_end"] for p, _ in sub) + 1e-12]
        cols = (1 if g is not None else 0) + len(sub)
        fig, axes = plt.subplots(len(times), cols, figsize=(2.1 * cols + 0.9, 2.25 * len(times)),
                                 squeeze=False)
        kw = dict(cmap="viridis", vmin=0.9, vmax=2.1)
        im = None
        for i, t in enumerate(times):
            j = 0
            if g is not None:
                k = int(np.argmin(np.abs(np.asarray(g["map_times"]) - t)))
                im = axes[i, 0].imshow(np.asarray(g["maps"][k]).T, origin="lower",
                                       extent=(0, 1, 0, 1), **kw)
                axes[i, 0].set_title(f"grid {g['resolution']}^2, t = {t:g}", fontsize=8)
                j = 1
            for p, r in sub:
                ax = axes[i, j]
                im = _flows.map_panel(ax, r, t, lambda ax, m: ax.scatter(
                    m["x"], m["y"], c=m["rho"], s=0.8 * (150.0 / n) ** 2, linewidths=0,
                    **kw)) or im
                ax.set_title(f"{p['scheme']}, t = {t:g}", fontsize=8)
                j += 1
        for ax in axes.ravel():
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
        _flows.finish_maps(fig, axes, im, f"McNally KH density: the grid and {n}^2 particles "
                           f"per scheme ({SETTINGS_MAIN} settings)", "rho",
                           out / f"kh_maps_n{n}.png")


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    maps = [("figure", f.name, None) for f in sorted(out.glob("kh_maps_n*.png"))]
    return section(out, [
        "Kelvin-Helmholtz growth: the mode amplitude M(t) of every scheme against the pyro "
        "grid reference; a scheme that breaks down keeps its curve to the last sample before "
        "the failure, and its status says when and where it failed.",
        ("table", "kh_M", "M at t = 1, 1.5, 2 and its ratio to the grid's, with each case's "
                          "status."),
        ("figure", "kh_M.png", "M(t) of every scheme and of the grid."), *maps,
        ("table", "cost", None)])
