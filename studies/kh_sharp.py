"""Sharp-contact Kelvin-Helmholtz: the linear growth rate of every scheme against the analytic
vortex-sheet rate, and the talk's "gap of particles" at the interface as a number.

The talk's first claim, "SPH suppresses the KHI; strange-looking gap of particles at the
two-fluid boundary", is about a *sharp* density contrast (Agertz et al. 2007-type set-ups); the
kh study runs McNally's smooth profile. Here: ``problems.get("kh", variant="sharp",
contrast=2 or 10, seed="eigenmode")``, a dense layer (rho = contrast, v_x = -0.5) between two
light ones (rho = 1, v_x = +0.5), p = 2.5, gamma = 5/3, equal-mass square lattices, seeded with
the growing eigenmode of the incompressible vortex sheet (interface displacement eta = 0.002,
k eta = 0.025; :func:`meshless.problems.kh.sheet_eigenmode`), so the mode amplitude grows at
the sheet's rate from t = 0 (docs/kh-sharp.md: the v_y bump of the pictures projects weakly
onto the growing mode, and the grid itself shows no clean exponential with it).

**(a) Growth rate.** M(t) (McNally's mode amplitude, :func:`meshless.problems.kh.mode_amplitude`)
every ``DT_SAMPLE``; the rate is the least-squares slope of ln M over FIT_T0 <= t <= 2.5 /
sigma (the linear phase: M grows 12x, k eta stays below 0.3), reported as a fraction of the
incompressible vortex-sheet rate sigma = k |dv| sqrt(rho1 rho2) / (rho1 + rho2) (Chandrasekhar
1961, sec. 101; 5.92 at contrast 2, 3.61 at contrast 10) and of the compressible one (Miles
1958; 5.57 and 3.69 for these sound speeds).

**(b) The gap.** :func:`meshless.problems.kh.interface_gap`: the particle deficit within H of
the two interfaces (a smooth window of half-width H, the median support radius), 0 on the
initial lattices; measured at every sample; the table gives it at ``T_GAP`` (the interface is
still flat: eta/H < 0.1) and at the end.

**Settings**: the library defaults for everyone (``hydro.defaults``, docs/defaults.md; the SPH
family: quintic spline, 40 neighbours, Morris & Monaghan switch x Balsara); the table's
``settings`` column says so per row.

Cases: every scheme at contrast 2 (n = 32 and 48 light-layer particles per row, quick; 64 and
128, full) and contrast 10 (n = 24 and 32, quick; 48 and 64, full: the dense layer has
sqrt(10) times more particles per row, so n = 32 is 101 per row there). Tables: ``growth.md`` (rate / sigma, rate / sigma_compressible, gap at T_GAP
and at the end, status), ``cost.md``. Figures: ``growth.png`` (M(t) of every scheme beside
e^{sigma t}), ``maps.png`` (rho / contrast at the end, per scheme and contrast, the finest n) and
``gap.png`` (the particles near an interface at T_GAP, coloured by density). Headline
``kh_sharp_growth``: rate / sigma at contrast 10, the largest n (closer to 1 is better).
"""
from __future__ import annotations

import pathlib

import numpy as np

from meshless.study import load_helper

DESCRIPTION = "sharp-contact KH: linear growth rate vs the vortex sheet, the particle gap, maps"
#: 2: efg's 2D default takes the geometric-volume coupling (stop 34)
VERSION = 2
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("kh_sharp_growth",)

_flows = load_helper(__file__, "_flows")
run_options, run_series, status_text = _flows.run_options, _flows.run_series, _flows.status_text
SCHEMES = _flows.schemes()
CONTRASTS = (2.0, 10.0)
#: light-layer particles per row, per contrast (the dense layer has sqrt(contrast) times more
#: per row and per column: contrast 10 at n = 32 is 101 x 51 dense particles per row / column)
SIZES_QUICK = {2.0: (32, 48), 10.0: (24, 32)}
SIZES_FULL = {2.0: (64, 128), 10.0: (48, 64)}
SETTINGS = "default"
DT_SAMPLE = 0.025
#: start of the fit window (the seed is the eigenmode: no transient to wait for)
FIT_T0 = 0.05
#: the fit window ends at FIT_EFOLDS / sigma (M grows e^2.5 = 12x)
FIT_EFOLDS = 2.5
#: time of the gap column (the interface still flat)
T_GAP = 0.25
#: the headline's contrast
HEADLINE_CONTRAST = 10.0
K = 4.0 * np.pi
_COST = {"ydisph": 4.0, "efg": 8.0, "mfm": 2.5}


def sigma(contrast, compressible=False, p0=2.5, gamma=5.0 / 3.0):
    """The vortex-sheet rate of the set-up (light layer rho = 1, dv = 1, k = 4 pi)."""
    from meshless.problems.kh import vortex_sheet_rate
    if not compressible:
        return vortex_sheet_rate(K, 1.0, 1.0, contrast)
    return vortex_sheet_rate(K, 1.0, 1.0, contrast, np.sqrt(gamma * p0), np.sqrt(gamma * p0 / contrast))


def t_end(contrast):
    """End of the run: the fit window's end, rounded up to a sample time."""
    return float(np.ceil(FIT_EFOLDS / sigma(contrast) / DT_SAMPLE - 1e-9) * DT_SAMPLE)


# ------------------------------------------------------------------ the study
def cases(quick: bool) -> list[dict]:
    sizes = SIZES_QUICK if quick else SIZES_FULL
    return [{"scheme": s, "n": int(n), "contrast": float(c), "settings": SETTINGS}
            for c in CONTRASTS for n in sizes[c] for s in SCHEMES]


def cost(params):
    """Relative cost: particles (~ n^2 (1 + contrast)) x steps (~ n sqrt(contrast) t_end)."""
    c = params["contrast"]
    return (params["n"] ** 3 * (1 + c) * np.sqrt(c) * t_end(c)
            * _COST.get(params["scheme"], 1.0))


def _problem(params):
    from meshless import problems
    return problems.get("kh", variant="sharp", n=params["n"], contrast=params["contrast"],
                        seed="eigenmode")


def run_case(params: dict) -> dict:
    """One scheme at one contrast and size: M(t) and the gap every DT_SAMPLE, maps."""
    from meshless.problems import kh, state_arrays
    prob = _problem(params)
    te = t_end(params["contrast"])
    times = _flows.sample_times(te, DT_SAMPLE)
    nd = prob.params["number_density"]

    def measure(state, t):
        s = state_arrays(state)
        return {"M": prob.metrics["mode"](prob, state, t)["M"],
                "gap": kh.interface_gap(s["x"][:, 1], state.H, n_below=nd[0], n_above=nd[1])}

    opts = run_options(params["scheme"], params["settings"])
    r = run_series(prob, params["scheme"], times, measure, keep=(T_GAP, te), **opts)
    maps = []
    for t, st in sorted(r["states"].items()):
        s = state_arrays(st)
        maps.append({"t": t, "x": s["x"][:, 0].astype(np.float32),
                     "y": s["x"][:, 1].astype(np.float32), "rho": s["rho"].astype(np.float32)})
    return {"t": r["t"], "M": [m["M"] for m in r["metrics"]],
            "gap": [m["gap"] for m in r["metrics"]], "status": r["status"], "error": r["error"],
            "t_fail": r["t_fail"], "steps": r["steps"], "cpu_s": r["cpu_s"],
            "n_particles": prob.n_particles, "contrast": prob.params["contrast"],
            "maps": maps, "options": opts}


def growth_rate(r, contrast):
    """Least-squares slope of ln M over FIT_T0 <= t <= FIT_EFOLDS / sigma (None when the run did
    not reach the end of the window)."""
    t = np.asarray(r["t"], float)
    M = np.asarray(r["M"], float)
    t1 = FIT_EFOLDS / sigma(contrast)
    if t.size == 0 or t[-1] < t1 - 1e-9 or not np.all(M > 0):
        return None
    sel = (t >= FIT_T0 - 1e-9) & (t <= t1 + 1e-9)
    return float(np.polyfit(t[sel], np.log(M[sel]), 1)[0])


def _at(r, key, t):
    ts = np.asarray(r["t"], float)
    if ts.size == 0 or t > ts[-1] + 1e-9:
        return None
    return float(np.interp(t, ts, np.asarray(r[key], float)))


def table_rows(results):
    rows = []
    for p, r in sorted(results, key=lambda pr: (pr[0]["contrast"], pr[0]["n"],
                                                  SCHEMES.index(pr[0]["scheme"])
                                                  if pr[0]["scheme"] in SCHEMES else 99)):
        c = p["contrast"]
        rate = growth_rate(r, c)
        rows.append({"contrast": c, "n": p["n"], "scheme": p["scheme"], "settings": p["settings"],
                     "rate": rate, "rate/sigma": None if rate is None else rate / sigma(c),
                     "rate/sigma_c": None if rate is None else rate / sigma(c, True),
                     "gap(0)": _at(r, "gap", 0.0), f"gap({T_GAP:g})": _at(r, "gap", T_GAP),
                     "gap(end)": (r["gap"][-1] if r["gap"] else None),
                     "status": status_text(r)})
    return rows


def headline(results):
    """``kh_sharp_growth``: rate / sigma at HEADLINE_CONTRAST, the largest n."""
    main = [(p, r) for p, r in results if p["contrast"] == HEADLINE_CONTRAST]
    n_max = max((p["n"] for p, _ in main), default=None)
    vals = {}
    for p, r in main:
        if p["n"] == n_max:
            rate = growth_rate(r, HEADLINE_CONTRAST)
            vals[p["scheme"]] = None if rate is None else rate / sigma(HEADLINE_CONTRAST)
    return {"kh_sharp_growth": {
        "label": f"sharp KH growth rate / vortex sheet (contrast {HEADLINE_CONTRAST:g}, n = {n_max})",
        "table": "growth.md", "better": "closer to 1",
        "values": {s: vals.get(s) for s in SCHEMES}}}


def report(results, out, quick):
    """growth.md, cost.md, headline.json, growth.png, maps.png, gap.png."""
    from meshless.study import write_headline, write_table
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_table(table_rows(results), out / "growth",
                ["contrast", "n", "scheme", "settings", "rate", "rate/sigma", "rate/sigma_c",
                 "gap(0)", f"gap({T_GAP:g})", "gap(end)", "status"])
    write_table([{"contrast": p["contrast"], "n": p["n"], "scheme": p["scheme"],
                  "n_particles": r["n_particles"], "steps": r["steps"], "cpu_s": r["cpu_s"]}
                 for p, r in results], out / "cost",
                ["contrast", "n", "scheme", "n_particles", "steps", "cpu_s"])
    write_headline(out, headline(results))
    _figure_growth(results, out)
    _figure_maps(results, out)


def _finest(results, c):
    return max((p["n"] for p, _ in results if p["contrast"] == c), default=None)


def _figure_growth(results, out):
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(CONTRASTS), figsize=(6.2 * len(CONTRASTS), 4.6), squeeze=False)
    for ax, c in zip(axes[0], CONTRASTS):
        n = _finest(results, c)
        sub = [(p, r) for p, r in results if p["contrast"] == c and p["n"] == n and r["t"]]
        m0 = np.median([r["M"][0] for _, r in sub]) if sub else 1.0
        tt = np.linspace(0.0, t_end(c), 50)
        ax.plot(tt, m0 * np.exp(sigma(c) * tt), "k-", lw=2, label="vortex sheet e^(sigma t)")
        ax.plot(tt, m0 * np.exp(sigma(c, True) * tt), "k--", lw=1, label="compressible sheet")
        for p, r in sub:
            rate = growth_rate(r, c)
            lab = p["scheme"] + (f" ({rate / sigma(c):.2f})" if rate is not None else
                                 f" ({r['status']})")
            ax.plot(r["t"], r["M"], "-", lw=1.2, label=lab)
        ax.axvspan(FIT_T0, FIT_EFOLDS / sigma(c), color="0.9", zorder=0)
        ax.set_yscale("log")
        ax.set_xlabel("t")
        ax.set_ylabel("mode amplitude M")
        ax.set_title(f"sharp KH, contrast {c:g}, n = {n} (shaded: fit window; rate / sigma)",
                     fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "growth.png", dpi=110)
    plt.close(fig)


def _figure_maps(results, out):
    """``maps.png``: rho / contrast at the end of the run; ``gap.png``: the particles near the
    interface y = 1/4 at T_GAP; a row per contrast (its finest n), a column per scheme."""
    import matplotlib.pyplot as plt
    for kind in ("maps", "gap"):
        fig, axes = plt.subplots(len(CONTRASTS), len(SCHEMES),
                                 figsize=(2.1 * len(SCHEMES) + 0.9, 2.3 * len(CONTRASTS)),
                                 squeeze=False)
        im = None
        kw = dict(cmap="viridis", vmin=0.0, vmax=1.05)
        for i, c in enumerate(CONTRASTS):
            n = _finest(results, c)
            for j, s in enumerate(SCHEMES):
                ax = axes[i, j]
                r = next((r for p, r in results if (p["scheme"], p["n"], p["contrast"])
                          == (s, n, c)), None)
                want = T_GAP if kind == "gap" else t_end(c)
                im = _flows.map_panel(ax, r, want, lambda ax, m: _draw(ax, m, kind, n, c, kw)) or im
                ax.set_title(f"{s}, contrast {c:g}, n = {n}, t = {want:g}", fontsize=6.5)
        what = ("density at the end of the fit window" if kind == "maps" else
                f"particles within 0.1 of the interface y = 1/4 at t = {T_GAP:g}")
        _flows.finish_maps(fig, axes, im, f"sharp KH: {what} (default settings)",
                           "rho / contrast", out / f"{kind}.png", top=0.95)


def _draw(ax, m, kind, n, c, kw):
    """A panel of :func:`_figure_maps`: the whole box, or the particles near the interface."""
    if kind == "maps":
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        return ax.scatter(m["x"], m["y"], c=m["rho"] / c, s=0.5 * (150.0 / n) ** 2 / np.sqrt(c),
                          linewidths=0, **kw)
    sel = (m["x"] < 0.25) & (np.abs(m["y"] - 0.25) < 0.1)
    ax.set_xlim(0, 0.25)
    ax.set_ylim(0.15, 0.35)
    return ax.scatter(m["x"][sel], m["y"][sel], c=m["rho"][sel] / c,
                      s=6.0 * (48.0 / n) ** 2 / np.sqrt(c), linewidths=0, **kw)


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "Sharp-contact Kelvin-Helmholtz: the measured linear growth rate of the interface mode "
        "against the vortex sheet's closed form (incompressible sigma and its compressible "
        "correction), and the particle gap that opens at the contact.",
        ("table", "growth", "Rate and rate/sigma of every scheme and size, the gap at t = 0, "
                            f"{T_GAP:g} and at the end, with each case's status."),
        ("figure", "growth.png", "Mode amplitude against time, with the vortex-sheet rate."),
        ("figure", "maps.png", "Density maps at the end of the finest runs."),
        ("figure", "gap.png", f"The particles within 0.1 of an interface at t = {T_GAP:g}, "
                              "coloured by density: the gap at the contact."),
        ("table", "cost", None)])
