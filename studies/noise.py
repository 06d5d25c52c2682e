"""Particle noise in differentially rotating flow: Gresho-vortex convergence and the cold
Keplerian disc (shear-flow noise, break-up time), for every scheme.

The talk: SPH "does something strange to shear flow (most notably Keplerian disk - the Imaeda
problem)"; "if one applies shear or differential rotation, one eventually sees Poisson noise";
Hopkins (2014/2015) "reduced particle noise (not eliminated)" and did not solve "the Imaeda
problem". Measured here:

* **Gresho-Chan vortex** (``meshless.problems.gresho``: rho = 1, gamma 5/3, t = 1): L1(v_phi)
  in radial bins (and per particle) at n^2 = 16^2, 24^2, 32^2 (quick) or 32^2, 64^2, 128^2
  (full), the fitted order (least squares of log L1 against log n over the three sizes), the
  L1(t) curve every ``GRESHO_DT``, the binned v_phi(r) profile at t = 1, and the E0 noise of
  the particle arrangement at t = 1 (|E0_i| of Read, Hayfield & Agertz 2010,
  :func:`meshless.estimators.e0_error` with the cubic spline at 32 neighbours and V = 1/number
  density from the positions alone - the same definition for every scheme - over the rotating
  part r < 0.4).
* **Keplerian disc** (``meshless.problems.shear``: Hopkins 2015, Mach ~ 1000, pure
  differential rotation): velocity dispersion about the Kepler flow, L1 velocity and Sigma
  errors on the ring 0.9 < r < 1.1, the E0 noise over 0.75 < r < 1.75 and the fraction of
  particles thrown out, every ``SHEAR_DT`` orbits to ``orbits`` orbits (quick n = 32 to 2
  orbits; full n = 64 to 5 and n = 128 to 2); the break-up time
  (:func:`meshless.problems.shear.break_up_time`: l1_v_ring > 0.01 or l1_sigma_ring > 0.25; a
  run that breaks down before crossing a threshold counts as broken when it stops).

Settings: ``default`` (the library defaults, docs/defaults.md: the SPH family with the Morris &
Monaghan switch and the Balsara factor, quintic spline, 40 neighbours, the former ``flow``
settings; mfm and efg their own); the full mode adds ``classic`` (the engine defaults before
issue 20: constant alpha = 1, cubic, 32) for the Gresho vortex at
32^2 and 64^2 and the disc at n = 64 to 2 orbits; both modes add ``uncoupled`` for efg's Gresho
(``volume_coupling=0, shear_alpha=1``: efg without its 2D disorder control, its defaults until
stop 34, docs/methods/efg-hydro.md sec. 11.4-11.5). Schemes that refuse a problem or break down
are rows with their status (efg refused the disc until issue 19 cut its cells at the vacuum of
the box's corners and centre; it now runs and breaks down at 0.43 orbit at n = 32).

Tables: ``gresho.md`` (scheme, settings, n, L1 binned / per particle, E0 at t = 1, status),
``gresho_order.md`` (fitted orders), ``shear.md`` (break-up time in orbits, dispersion,
l1_v_ring, E0 at 0.25 / 0.5 / 1 orbit, status), ``e0.md`` (E0 mean and rms of both problems),
``cost.md``. Figures: ``gresho_l1.png`` (L1 vs n), ``gresho_profiles.png`` (v_phi(r) at t = 1,
largest n), ``gresho_l1_t.png``, ``shear_noise.png`` (dispersion, l1_v_ring, E0 vs orbits),
``shear_maps.png`` (the disc at 0.5 and 1 orbit). Headlines: ``gresho_order`` (order of the
binned L1, ``default`` settings; higher is better) and ``e0_noise`` (mean |E0| of the Gresho
particles, r < 0.4, at t = 1 and n = 32: in both modes; lower is better).
"""
from __future__ import annotations

import pathlib

import numpy as np

from meshless.study import load_helper

DESCRIPTION = ("Gresho convergence and E0 noise, Keplerian-disc shear noise and break-up time, "
               "for every scheme")
#: 2: efg runs the disc (cells cut at the vacuum; it was "unsupported" in 1); 3: efg's
#: free-surface defaults (the evolved subzonal reference, relaxed)
#: 4: efg's 2D default takes the geometric-volume coupling, its ``shear`` rows become
#: ``uncoupled`` (stop 34)
VERSION = 4
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("e0_noise", "gresho_order")


_flows = load_helper(__file__, "_flows")
SCHEMES = _flows.schemes()
SETTINGS_MAIN, SETTINGS_EXTRA = "default", "classic"
#: efg without its 2D disorder control (studies/_flows.py), the comparison rows of the coupling
SETTINGS_UNCOUPLED = "uncoupled"
GRESHO_QUICK, GRESHO_FULL = (16, 24, 32), (32, 64, 128)
#: full-mode sizes of the ``default`` settings
GRESHO_EXTRA = (32, 64)
GRESHO_T, GRESHO_DT = 1.0, 0.25
#: resolution of the e0_noise headline (in both modes)
E0_N = 32
#: E0 of the Gresho particles over r < E0_R (the rotating part)
E0_R = 0.4
#: (n, orbits) of the disc runs
SHEAR_QUICK = ((32, 2.0),)
SHEAR_FULL = ((64, 5.0), (128, 2.0))
SHEAR_EXTRA = ((64, 2.0),)
SHEAR_DT = 0.05
SHEAR_MAP_ORBITS = (0.5, 1.0)
SHEAR_TABLE_ORBITS = (0.25, 0.5, 1.0)
#: relative cost per particle-step (scheduling only)
_COST = {"ydisph": 4.0, "efg": 2.5, "mfm": 1.5}


def cases(quick: bool) -> list[dict]:
    """Gresho at three sizes and the disc, every scheme (``default``; full: ``classic`` too)."""
    out = []
    sizes = GRESHO_QUICK if quick else GRESHO_FULL
    runs = [(SETTINGS_MAIN, n) for n in sizes]
    if not quick:
        runs += [(SETTINGS_EXTRA, n) for n in GRESHO_EXTRA]
    for settings, n in runs:
        for s in SCHEMES:
            out.append({"test": "gresho", "scheme": s, "n": int(n), "t_end": GRESHO_T,
                        "settings": settings})
    # efg without the geometric-volume coupling and with the full linear viscosity term
    if "efg" in SCHEMES:
        out += [{"test": "gresho", "scheme": "efg", "n": int(n), "t_end": GRESHO_T,
                 "settings": SETTINGS_UNCOUPLED} for n in sizes]
    runs = [(SETTINGS_MAIN, n, o) for n, o in (SHEAR_QUICK if quick else SHEAR_FULL)]
    if not quick:
        runs += [(SETTINGS_EXTRA, n, o) for n, o in SHEAR_EXTRA]
    for settings, n, orbits in runs:
        for s in SCHEMES:
            out.append({"test": "shear", "scheme": s, "n": int(n), "orbits": float(orbits),
                        "settings": settings})
    return out


def cost(params):
    """Relative cost (particles x steps x the scheme's cost per particle-step)."""
    f = _COST.get(params["scheme"], 1.0)
    if params["test"] == "gresho":
        return params["n"] ** 3 * params["t_end"] * f
    return 0.74 * params["n"] ** 3 * params["orbits"] * 0.5 * f


def e0_stats(x, box, select=None, n_ngb=32.0, kernel="cubic"):
    """Mean and rms of |E0_i| (cubic spline, ``n_ngb`` neighbours, V = 1/number density, from
    the positions only) over the particles ``select`` (default all)."""
    from meshless import estimators, neighbors
    x = np.asarray(x, dtype=float)
    H = neighbors.adaptive_H(x, n_ngb, box=box, kernel=kernel)
    pl = neighbors.pairs(x, H, box=box)
    V = estimators.volumes(pl, H, kernel)
    E0 = np.linalg.norm(estimators.e0_error(pl, V, H, kernel), axis=1)
    if select is not None:
        E0 = E0[select]
    return float(E0.mean()), float(np.sqrt(np.mean(E0 ** 2)))


def run_gresho(params):
    """L1(v_phi)(t), the binned profile and E0 at t_end."""
    from meshless import problems
    from meshless.problems import gresho, state_arrays
    prob = problems.get("gresho", n=params["n"], t_end=params["t_end"])
    times = _flows.sample_times(params["t_end"], GRESHO_DT)

    def measure(state, t):
        return prob.metrics["vphi"](prob, state, t)

    opts = _flows.run_options(params["scheme"], params["settings"])
    r = _flows.run_series(prob, params["scheme"], times, measure, keep=[params["t_end"]], **opts)
    out = {"t": r["t"], "l1_vphi": [m["l1_vphi"] for m in r["metrics"]],
           "l1_vphi_particles": [m["l1_vphi_particles"] for m in r["metrics"]],
           "status": r["status"], "error": r["error"], "t_fail": r["t_fail"],
           "particle": r["particle"], "quantity": r["quantity"],
           "steps": r["steps"], "cpu_s": r["cpu_s"], "n_particles": prob.n_particles,
           "options": opts}
    st = r["states"].get(float(params["t_end"]))
    if st is not None:
        s = state_arrays(st)
        prof = gresho.vphi_l1(s["x"], s["v"], prob.box)
        rr, _ = gresho.polar(s["x"], prob.box)
        out["e0_mean"], out["e0_rms"] = e0_stats(s["x"], prob.box, rr < E0_R)
        out["profile"] = {"r": 0.5 * (prof["bins"][1:] + prof["bins"][:-1]),
                          "vphi": prof["vphi_binned"], "exact": prof["vphi_exact_binned"]}
    return out


def run_shear(params):
    """Disc metrics every SHEAR_DT orbits, the break-up time, maps at SHEAR_MAP_ORBITS."""
    from meshless import problems
    from meshless.problems import shear, state_arrays
    prob = problems.get("shear", n=params["n"], orbits=params["orbits"])
    P = prob.params["orbit"]
    orbits = _flows.sample_times(params["orbits"], SHEAR_DT)
    times = [o * P for o in orbits]
    keep = [o * P for o in SHEAR_MAP_ORBITS if o <= params["orbits"] + 1e-12]

    def measure(state, t):
        return prob.metrics["disc"](prob, state, t)

    opts = _flows.run_options(params["scheme"], params["settings"])
    r = _flows.run_series(prob, params["scheme"], times, measure, keep=keep, **opts)
    keys = ("dispersion", "l1_v_ring", "l1_sigma_ring", "e0_mean", "e0_rms", "fraction_out",
            "broken")
    out = {"orbits": [t / P for t in r["t"]],
           **{k: [m.get(k) for m in r["metrics"]] for k in keys},
           "status": r["status"], "error": r["error"],
           "t_fail": r["t_fail"], "particle": r["particle"], "quantity": r["quantity"],
           "orbit_fail": None if r["t_fail"] is None else r["t_fail"] / P,
           "steps": r["steps"], "cpu_s": r["cpu_s"], "n_particles": prob.n_particles,
           "options": opts, "orbit": P}
    if r["status"] == "unsupported":
        out["t_break_orbits"] = None
    else:
        tb = shear.break_up_time(out["orbits"], out["l1_v_ring"], out["l1_sigma_ring"])
        if not np.isfinite(tb) and r["status"] == "failed":
            tb = out["orbit_fail"]          # broke down before crossing a threshold
        out["t_break_orbits"] = float(tb) if np.isfinite(tb) else None
        out["never_broke"] = bool(not np.isfinite(tb))
    out["maps"] = []
    for t, st in sorted(r["states"].items()):
        s = state_arrays(st)
        out["maps"].append({"orbits": t / P, "x": s["x"][:, 0].astype(np.float32),
                            "y": s["x"][:, 1].astype(np.float32),
                            "rho": s["rho"].astype(np.float32)})
    return out


def run_case(params: dict) -> dict:
    """Dispatch on ``params["test"]``: ``gresho`` or ``shear``."""
    if params["test"] == "gresho":
        return run_gresho(params)
    if params["test"] == "shear":
        return run_shear(params)
    raise ValueError(f"unknown test {params['test']!r}: 'gresho' or 'shear'")


# ------------------------------------------------------------------ tables
def fit_order(ns, errors):
    """Least-squares slope of -log(error) against log(n); None with fewer than two finite
    points."""
    pts = [(n, e) for n, e in zip(ns, errors) if e is not None and np.isfinite(e) and e > 0]
    if len(pts) < 2:
        return None
    n, e = np.array(pts).T
    return float(-np.polyfit(np.log(n), np.log(e), 1)[0])


def _final(r, key):
    v = r.get(key) or []
    return v[-1] if (v and r["status"] == "ok") else None


def gresho_rows(results):
    return [{"scheme": p["scheme"], "settings": p["settings"], "n": p["n"],
             "l1_vphi": _final(r, "l1_vphi"), "l1_vphi_particles": _final(r, "l1_vphi_particles"),
             "e0_mean": r.get("e0_mean"), "status": _flows.status_text(r)} for p, r in results]


def order_rows(results):
    """One row per (scheme, settings): the orders over every size run."""
    groups = {}
    for p, r in results:
        groups.setdefault((p["settings"], p["scheme"]), []).append((p["n"], r))
    rows = []
    for (settings, scheme), items in groups.items():
        items.sort(key=lambda it: it[0])
        ns = [n for n, _ in items]
        l1 = [_final(r, "l1_vphi") for _, r in items]
        l1p = [_final(r, "l1_vphi_particles") for _, r in items]
        ratio = (l1[-2] / l1[-1]) if len(l1) > 1 and l1[-1] and l1[-2] else None
        rows.append({"scheme": scheme, "settings": settings, "sizes": "/".join(map(str, ns)),
                     "order": fit_order(ns, l1), "order_particles": fit_order(ns, l1p),
                     "l1_finest": l1[-1], "ratio_finest": ratio,
                     "status": "; ".join(sorted({_flows.status_text(r) for _, r in items}))})
    rows.sort(key=lambda row: (row["settings"] != SETTINGS_MAIN, SCHEMES.index(row["scheme"])
                               if row["scheme"] in SCHEMES else 99))
    return rows


def _at_orbit(r, key, orbit):
    o = np.asarray(r.get("orbits") or [], float)
    if o.size == 0 or orbit > o[-1] + 1e-9:
        return None
    k = int(np.argmin(np.abs(o - orbit)))
    return r[key][k] if abs(o[k] - orbit) < 1e-6 else None


def shear_rows(results):
    rows = []
    for p, r in results:
        row = {"scheme": p["scheme"], "settings": p["settings"], "n": p["n"],
               "n_particles": r["n_particles"], "orbits_run": p["orbits"],
               "t_break_orbits": r.get("t_break_orbits")}
        if r.get("never_broke"):
            row["t_break_orbits"] = None
            row["note"] = f"not broken by {p['orbits']:g} orbits"
        for o in SHEAR_TABLE_ORBITS:
            row[f"dispersion({o:g})"] = _at_orbit(r, "dispersion", o)
            row[f"l1_v_ring({o:g})"] = _at_orbit(r, "l1_v_ring", o)
            row[f"e0_mean({o:g})"] = _at_orbit(r, "e0_mean", o)
        row["status"] = _flows.status_text(r)
        rows.append(row)
    return rows


def shear_columns():
    return (["scheme", "settings", "n", "n_particles", "orbits_run", "t_break_orbits"]
            + [f"{k}({o:g})" for k in ("dispersion", "l1_v_ring", "e0_mean")
               for o in SHEAR_TABLE_ORBITS] + ["note", "status"])


def e0_rows(gres, shears):
    rows = []
    for p, r in gres:
        rows.append({"problem": "gresho", "scheme": p["scheme"], "settings": p["settings"],
                     "n": p["n"], "when": f"t = {p['t_end']:g}", "e0_mean": r.get("e0_mean"),
                     "e0_rms": r.get("e0_rms"), "status": _flows.status_text(r)})
    for p, r in shears:
        for o in SHEAR_TABLE_ORBITS:
            rows.append({"problem": "shear", "scheme": p["scheme"], "settings": p["settings"],
                         "n": p["n"], "when": f"{o:g} orbit", "e0_mean": _at_orbit(r, "e0_mean", o),
                         "e0_rms": _at_orbit(r, "e0_rms", o), "status": _flows.status_text(r)})
    return rows


def headline(gres):
    """``gresho_order`` (default settings) and ``e0_noise`` (Gresho, n = E0_N, t = 1)."""
    orders = {row["scheme"]: row["order"] for row in order_rows(
        [(p, r) for p, r in gres if p["settings"] == SETTINGS_MAIN])}
    sizes = sorted({p["n"] for p, _ in gres if p["settings"] == SETTINGS_MAIN})
    e0 = {p["scheme"]: (r.get("e0_mean") if r["status"] == "ok" else None) for p, r in gres
          if p["settings"] == SETTINGS_MAIN and p["n"] == E0_N}
    return {"gresho_order": {"label": "Gresho order (n = " + "/".join(map(str, sizes)) + ")",
                             "table": "gresho_order.md", "better": "higher",
                             "values": {s: orders.get(s) for s in SCHEMES}},
            "e0_noise": {"label": f"E0 noise (Gresho, n = {E0_N})",
                         "table": "e0.md", "better": "lower",
                         "values": {s: e0.get(s) for s in SCHEMES}}}


def report(results, out, quick):
    """gresho.md, gresho_order.md, shear.md, e0.md, cost.md, headline.json and the figures."""
    from meshless.study import write_headline, write_table
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    gres = [(p, r) for p, r in results if p["test"] == "gresho"]
    shears = [(p, r) for p, r in results if p["test"] == "shear"]
    write_table(gresho_rows(gres), out / "gresho",
                ["scheme", "settings", "n", "l1_vphi", "l1_vphi_particles", "e0_mean", "status"])
    write_table(order_rows(gres), out / "gresho_order",
                ["scheme", "settings", "sizes", "order", "order_particles", "l1_finest",
                 "ratio_finest", "status"])
    write_table(shear_rows(shears), out / "shear", shear_columns())
    write_table(e0_rows(gres, shears), out / "e0",
                ["problem", "scheme", "settings", "n", "when", "e0_mean", "e0_rms", "status"])
    write_table([{"test": p["test"], "scheme": p["scheme"], "settings": p["settings"],
                  "n": p["n"], "n_particles": r["n_particles"], "steps": r["steps"],
                  "cpu_s": r["cpu_s"],
                  "us_per_particle_step": (1e6 * r["cpu_s"] / (r["n_particles"] * r["steps"])
                                           if r["steps"] else None)} for p, r in results],
                out / "cost", ["test", "scheme", "settings", "n", "n_particles", "steps",
                               "cpu_s", "us_per_particle_step"])
    write_headline(out, headline(gres))
    _figure_gresho(gres, out)
    _figure_shear(shears, out)


# ------------------------------------------------------------------ figures
def _figure_gresho(gres, out):
    import matplotlib.pyplot as plt
    if not gres:
        return
    # the ``uncoupled`` rows (efg only) are drawn dashed in the default panel, beside efg's own
    settings_list = sorted({p["settings"] for p, _ in gres} - {SETTINGS_UNCOUPLED},
                           key=lambda s: s != SETTINGS_MAIN)
    fig, axes = plt.subplots(1, len(settings_list), figsize=(6 * len(settings_list), 4.5),
                             squeeze=False)
    for ax, settings in zip(axes[0], settings_list):
        for s in SCHEMES:
            pts = sorted((p["n"], _final(r, "l1_vphi")) for p, r in gres
                         if p["settings"] == settings and p["scheme"] == s)
            pts = [(n, e) for n, e in pts if e is not None]
            if pts:
                line, = ax.loglog(*zip(*pts), "o-", ms=4, label=s)
                extra = sorted((p["n"], _final(r, "l1_vphi")) for p, r in gres
                               if settings == SETTINGS_MAIN and p["settings"] == SETTINGS_UNCOUPLED
                               and p["scheme"] == s)
                extra = [(n, e) for n, e in extra if e is not None]
                if extra:
                    ax.loglog(*zip(*extra), "s--", ms=4, color=line.get_color(),
                              label=f"{s}, uncoupled")
        ns = sorted({p["n"] for p, _ in gres if p["settings"] == settings})
        if len(ns) > 1:
            ref = np.array(ns, float)
            top = max((_final(r, "l1_vphi") or 0) for p, r in gres if p["settings"] == settings)
            ax.loglog(ref, 1.2 * top * (ref[0] / ref), "k:", lw=1, label="order 1")
            ax.loglog(ref, 1.2 * top * (ref[0] / ref) ** 2, "k--", lw=1, label="order 2")
        ax.set_xlabel("n (particles per side)")
        ax.set_ylabel("L1(v_phi), radial bins")
        ax.set_title(f"Gresho vortex, t = 1, {settings} settings")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "gresho_l1.png", dpi=110)
    plt.close(fig)

    main = [(p, r) for p, r in gres if p["settings"] == SETTINGS_MAIN]
    if main:
        n_max = max(p["n"] for p, _ in main)
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
        drawn = False
        for p, r in main:
            if p["n"] != n_max:
                continue
            if "profile" in r:
                pr = r["profile"]
                rr = np.asarray(pr["r"], float)
                vp = np.asarray([np.nan if v is None else v for v in pr["vphi"]], float)
                if not drawn:
                    from meshless.problems.gresho import vphi_exact
                    rf = np.linspace(0.0, 0.5, 501)
                    axes[0].plot(rf, vphi_exact(rf), "k-", lw=2, label="exact")
                    drawn = True
                axes[0].plot(rr, vp, ".-", ms=3, lw=0.8, label=p["scheme"])
            tt = np.asarray(r["t"], float)
            if (tt > 0).any():      # L1 = 0 at t = 0 (the exact state)
                axes[1].semilogy(tt[tt > 0], np.asarray(r["l1_vphi"], float)[tt > 0], "o-",
                                 ms=3, label=p["scheme"])
        axes[0].set_xlabel("r")
        axes[0].set_ylabel("v_phi (bin mean)")
        axes[0].set_title(f"Gresho v_phi(r) at t = 1, {n_max}^2 particles")
        axes[0].legend(fontsize=7, ncol=2)
        axes[1].set_xlabel("t")
        axes[1].set_ylabel("L1(v_phi), radial bins")
        axes[1].set_title(f"L1(v_phi)(t), {n_max}^2 particles")
        axes[1].legend(fontsize=7, ncol=2)
        for ax in axes:
            ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(out / "gresho_profiles.png", dpi=110)
        plt.close(fig)


def _figure_shear(shears, out):
    import matplotlib.pyplot as plt
    from meshless.problems import shear as _shear
    if not shears:
        return
    groups = sorted({(p["settings"], p["n"]) for p, _ in shears},
                    key=lambda k: (k[0] != SETTINGS_MAIN, k[1]))
    fig, axes = plt.subplots(len(groups), 3, figsize=(16, 4.2 * len(groups)), squeeze=False)
    for i, (settings, n) in enumerate(groups):
        for p, r in shears:
            if (p["settings"], p["n"]) != (settings, n) or not r["orbits"]:
                continue
            lab = p["scheme"] + ("" if r["status"] == "ok" else " (failed)")
            o = np.asarray(r["orbits"], float)
            for j, key in enumerate(("dispersion", "l1_v_ring", "e0_mean")):
                y = np.asarray([np.nan if v is None else v for v in r[key]], float)
                sel = o > 0 if key != "e0_mean" else o >= 0     # the errors are 0 at t = 0
                axes[i, j].semilogy(o[sel], y[sel], "-", lw=1.2, label=lab)
        axes[i, 1].axhline(_shear.V_BREAK, color="k", ls=":", lw=1, label="break-up threshold")
        for j, (key, lab) in enumerate((("dispersion", "velocity dispersion / v_K"),
                                        ("l1_v_ring", "L1 |v - v_K| / v_K on 0.9 < r < 1.1"),
                                        ("e0_mean", "mean |E0|, 0.75 < r < 1.75"))):
            ax = axes[i, j]
            ax.set_xlabel("orbits at r = 1")
            ax.set_ylabel(lab)
            ax.set_title(f"Keplerian disc n = {n}, {settings} settings", fontsize=9)
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "shear_noise.png", dpi=100)
    plt.close(fig)

    main = [(p, r) for p, r in shears if p["settings"] == SETTINGS_MAIN]
    if not main:
        return
    n_max = max(p["n"] for p, _ in main)
    sub = [(p, r) for p, r in main if p["n"] == n_max]
    fig, axes = plt.subplots(len(SHEAR_MAP_ORBITS), len(sub),
                             figsize=(2.4 * len(sub) + 0.8, 2.5 * len(SHEAR_MAP_ORBITS)),
                             squeeze=False)
    sc = None
    for j, (p, r) in enumerate(sub):
        by = {round(m["orbits"], 6): m for m in r["maps"]}
        for i, o in enumerate(SHEAR_MAP_ORBITS):
            ax = axes[i, j]
            m = by.get(round(o, 6))
            if m is None:
                txt = {"ok": "not run this far", "failed": f"failed at {r['orbit_fail']:.2g} orbits"
                       if r.get("orbit_fail") is not None else "failed"}.get(r["status"],
                                                                             r["status"])
                ax.text(0.5, 0.5, txt, ha="center", va="center", transform=ax.transAxes,
                        fontsize=8)
            else:
                sc = ax.scatter(m["x"], m["y"], c=m["rho"], s=0.6 * (110.0 / n_max) ** 2,
                                cmap="viridis", vmin=0.5, vmax=1.5, linewidths=0)
            ax.set_xlim(-2.2, 2.2)
            ax.set_ylim(-2.2, 2.2)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{p['scheme']}, {o:g} orbit", fontsize=8)
    fig.suptitle(f"Keplerian disc, n = {n_max}: Sigma", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.95, 0.95))
    if sc is not None:
        fig.colorbar(sc, cax=fig.add_axes((0.955, 0.25, 0.01, 0.5)), label="Sigma")
    fig.savefig(out / "shear_maps.png", dpi=90)
    plt.close(fig)


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "Particle noise: the Gresho vortex and the Keplerian shear disc, with the E0 "
        "error of the kernel-gradient sum.",
        ("table", "e0", "E0 mean and rms of both problems."),
        ("table", "gresho", "Gresho: L1 of v_phi (binned and per particle) and E0, with each "
                            "case's status."),
        ("table", "gresho_order", "Gresho: the convergence order of L1(v_phi)."),
        ("figure", "gresho_l1.png", None),
        ("figure", "gresho_profiles.png", "v_phi(r) at the end."),
        ("table", "shear", "Shear disc: break-up time, ring errors, E0 by orbit, status."),
        ("figure", "shear_noise.png", None),
        ("figure", "shear_maps.png", "Density maps by orbit."),
        ("table", "cost", None)])
