"""Fluids at rest under gravity: air on water (a density jump with a pressure-gradient kink) and a
liquid with a free surface, for every scheme.

The talk's "thought experiment: air on water": "DISPH assumes the pressure and pressure gradient
are continuous; SPSPH just smooths pressure; in both cases, large error appears at CD"; and SPH
"cannot handle discontinuities well (contact discontinuity and free surface)", DISPH breaking
down as p -> 0 (issue 8). Measured here as spurious motion of a state that must stay at rest:

* **air on water** (``meshless.problems.hydrostatic``, 2D, n = 32 rows per unit height, width
  0.5, fixed ghost rows as walls): density ratio 10 and 100 (quick) or 1, 10, 100, 1000 (full,
  n = 64; ratio 1 is the single-fluid control), v_rms / c_s (``mach_rms``: volume-weighted over
  the moving particles, c_s the exact sound speed of each particle's layer) every ``DT_SAMPLE``
  to t = 1, per layer, the interface rows' displacement (in spacings) and the pressure error
  of the 4 rows at the interface;
* **free surface** (``meshless.problems.free_surface``: stiffened gas, gamma 7, c0 = 10, p = 0
  at the surface; full mode adds the Tait equation): max and rms |v|/c0, the top row's
  displacement (in spacings) and the pressure error of the top 4 rows;
* **a standing wave on the free surface** (the same column with ``wave=0.3``: Lamb's linear
  standing gravity wave of amplitude 0.3 spacings, wavelength 0.5, period T = 1.77 at n = 32;
  docs/problems-2d.md): the mode-1 amplitude of the top row over the linear theory's every
  T/8 to ``WAVE_PERIODS`` periods, and what the mode leaves of the top row (in spacings), with
  the ``default`` settings and ``inviscid`` (efg only in quick mode, every scheme in full).

Settings: ``default`` (the library defaults, docs/defaults.md: the SPH family with the Morris &
Monaghan switch and the Balsara factor, quintic spline, 40 neighbours, the former ``flow``
settings; mfm and efg their own) and ``classic`` (the engine defaults before issue 20: constant
alpha = 1, cubic, 32 neighbours) at ratio 10 (quick; full: 10 and 100 and
the free surface). **Unsupported schemes are rows, not crashes** (choice): every case runs,
and a scheme that refuses the problem at set-up (mfm: "supports IdealGas, StiffenedGas only"
for the Tait equation of the full mode) is recorded with
status "unsupported: <its message>"; one that breaks down while running as "failed at t = ...".

Tables: ``air_water.md`` (one scheme per row: v_rms/c_s at t = 1 at every ratio, ``default``
settings, with the status), ``air_water_all.md`` (every case: per-layer v_rms/c_s, max over t,
interface displacement, interface pressure error), ``free_surface.md``, ``standing_wave.md``
(amplitude / theory at T/4, T/2, 3T/4, T, the rms deviation from the theory over the samples,
the largest rest of the top row), ``cost.md``.
Figures: ``air_water_vrms.png`` (v_rms/c_s(t) per ratio and settings), ``air_water_maps.png``
(particles near the interface at t = 1, ratio 10, coloured by |v|/c_s), ``free_surface.png``
(max |v|/c0 (t) and the top rows at t = 1), ``standing_wave.png`` (the amplitude against
t / T beside the theory, and the rest of the top row). Headline ``air_water_vrms`` = v_rms/c_s at t = 1,
ratio 10, ``default`` settings (lower is better).
"""
from __future__ import annotations

import pathlib

import numpy as np

from meshless.study import load_helper

DESCRIPTION = ("air on water (ratio 10-1000) and a free surface at rest under gravity: spurious "
               "v_rms/c_s of every scheme; a standing wave on the free surface")
#: 2: efg runs the free surface (its cells cut by vacuum generators; it refused it in 1);
#: 3: efg's free-surface defaults (the evolved subzonal reference, relaxed), the standing wave;
#: 4: mfm runs the stiffened gas (it was "unsupported"); 5: efg's liquid edge viscosity (the
#: quadratic term only, the default for a stiffened gas in 1D/2D)
#: 6: efg's 2D default takes the geometric-volume coupling (air on water; a liquid keeps k = 0)
VERSION = 6
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("air_water_vrms",)


_flows = load_helper(__file__, "_flows")
SCHEMES = _flows.schemes()
SETTINGS_MAIN, SETTINGS_EXTRA = "default", "classic"
N_QUICK, N_FULL = 32, 64
RATIOS_QUICK, RATIOS_FULL = (10.0, 100.0), (1.0, 10.0, 100.0, 1000.0)
#: ratios also run with the engine defaults
EXTRA_QUICK, EXTRA_FULL = (10.0,), (10.0, 100.0)
EOS_QUICK, EOS_FULL = ("stiffened",), ("stiffened", "tait")
T_END, DT_SAMPLE = 1.0, 0.05
#: the standing wave: amplitude in spacings, periods run, samples per period; the settings run
#: (quick: ``inviscid`` for these schemes only)
WAVE_AMPLITUDE, WAVE_PERIODS, WAVE_SAMPLES = 0.3, 1.0, 8
WAVE_INVISCID_QUICK = ("efg",)
HEADLINE_RATIO = 10.0
#: relative cost per particle-step (scheduling only)
_COST = {"ydisph": 4.0, "efg": 2.5, "mfm": 1.5}


def cases(quick: bool) -> list[dict]:
    """Air on water per (settings, ratio, scheme) and the free surface per (settings, eos,
    scheme)."""
    n = N_QUICK if quick else N_FULL
    out = []
    runs = [(SETTINGS_MAIN, r) for r in (RATIOS_QUICK if quick else RATIOS_FULL)]
    runs += [(SETTINGS_EXTRA, r) for r in (EXTRA_QUICK if quick else EXTRA_FULL)]
    for settings, ratio in runs:
        for s in SCHEMES:
            out.append({"test": "air_water", "scheme": s, "n": n, "ratio": float(ratio),
                        "t_end": T_END, "settings": settings})
    runs = [(SETTINGS_MAIN, e) for e in (EOS_QUICK if quick else EOS_FULL)]
    if not quick:
        runs += [(SETTINGS_EXTRA, "stiffened")]
    for settings, eos in runs:
        for s in SCHEMES:
            out.append({"test": "free_surface", "scheme": s, "n": n, "eos": eos,
                        "t_end": T_END, "settings": settings})
    for settings in (SETTINGS_MAIN, "inviscid"):
        for s in SCHEMES:
            if quick and settings != SETTINGS_MAIN and s not in WAVE_INVISCID_QUICK:
                continue
            out.append({"test": "standing_wave", "scheme": s, "n": N_QUICK,
                        "wave": WAVE_AMPLITUDE, "periods": WAVE_PERIODS, "settings": settings})
    return out


def cost(params):
    """Relative cost: particles x steps (~ sound speed) x the scheme's cost per particle-step."""
    f = _COST.get(params["scheme"], 1.0)
    c = np.sqrt(params.get("ratio", 30.0))
    return params["n"] ** 3 * params.get("t_end", 1.77 * params.get("periods", 1.0)) * c * f


def _speed_map(prob, state, c):
    """x, y and |v|/c of the moving particles (float32) for the figures."""
    from meshless.problems import state_arrays
    s = state_arrays(state)
    mv = prob.mask()
    sp = np.sqrt(np.sum(s["v"] ** 2, axis=1)) / c
    return {"x": s["x"][mv, 0].astype(np.float32), "y": s["x"][mv, -1].astype(np.float32),
            "mach": sp[mv].astype(np.float32)}


def _series(prob, params, metric, keys):
    """Run ``params["scheme"]`` on ``prob`` through the sample times, measuring
    ``prob.metrics[metric]``; returns the run and the case record's common fields."""
    times = _flows.sample_times(params["t_end"], DT_SAMPLE)

    def measure(state, t):
        return prob.metrics[metric](prob, state, t)

    opts = _flows.run_options(params["scheme"], params["settings"])
    r = _flows.run_series(prob, params["scheme"], times, measure, keep=[params["t_end"]], **opts)
    out = {"t": r["t"], **{k: [m.get(k) for m in r["metrics"]] for k in keys},
           "status": r["status"], "error": r["error"], "t_fail": r["t_fail"],
           "particle": r["particle"], "quantity": r["quantity"],
           "steps": r["steps"], "cpu_s": r["cpu_s"], "n_particles": prob.n_particles,
           "options": opts}
    return r, out


def perturb_ulp(prob, seed):
    """Move every coordinate of the moving particles by one ulp, up or down at random (``seed``).

    The start of an ensemble over round-off: a flow whose instability grows from round-off is
    measured over several such starts, never from one run (docs/studies-2d.md).
    """
    rng = np.random.default_rng(seed)
    mv = np.ones(len(prob.m), bool) if prob.fixed is None else ~prob.fixed
    x = np.array(prob.x, dtype=float)
    up = rng.random(x[mv].shape) < 0.5
    x[mv] = np.where(up, np.nextafter(x[mv], np.inf), np.nextafter(x[mv], -np.inf))
    prob.x = x
    return prob


def run_air_water(params):
    from meshless import problems
    prob = problems.get("hydrostatic", dim=2, n=params["n"], ratio=params["ratio"],
                        t_end=params["t_end"])
    if params.get("ulp_seed") is not None:
        prob = perturb_ulp(prob, params["ulp_seed"])
    r, out = _series(prob, params, "column",
                     ("mach_rms", "mach_rms_lower", "mach_rms_upper", "interface_displacement_dx",
                      "l1_p_rel", "p_err_interface"))
    out.update(c_lower=prob.params["c_lower"], c_upper=prob.params["c_upper"])
    st = r["states"].get(float(params["t_end"]))
    if st is not None:
        y0 = prob.x[:, -1]
        c = np.where(y0 > prob.params["interface"], prob.params["c_upper"],
                     prob.params["c_lower"])
        out["map"] = _speed_map(prob, st, c)
    return out


def run_free_surface(params):
    from meshless import problems
    prob = problems.get("free_surface", dim=2, n=params["n"], eos=params["eos"],
                        t_end=params["t_end"])
    if params.get("ulp_seed") is not None:      # an ensemble over round-off (the surface overturns)
        prob = perturb_ulp(prob, params["ulp_seed"])
    r, out = _series(prob, params, "surface",
                     ("mach_max", "mach_rms", "surface_displacement_dx", "surface_mean",
                      "l1_p_surface"))
    out.update(dx=prob.params["dx"], depth=prob.params["depth"])
    st = r["states"].get(float(params["t_end"]))
    if st is not None:
        out["map"] = _speed_map(prob, st, prob.params["c0"])
    return out


def run_standing_wave(params):
    """The wave's amplitude / theory and the rest of the top row every T / WAVE_SAMPLES."""
    from meshless import problems
    prob = problems.get("free_surface", dim=2, n=params["n"], wave=params["wave"])
    T = prob.params["wave_period"]
    times = [T * k / WAVE_SAMPLES for k in range(int(round(params["periods"] * WAVE_SAMPLES)) + 1)]

    def measure(state, t):
        return prob.metrics["wave"](prob, state, t)

    opts = _flows.run_options(params["scheme"], params["settings"])
    r = _flows.run_series(prob, params["scheme"], times, measure, **opts)
    return {"t": r["t"], "t_over_T": [t / T for t in r["t"]],
            **{k: [m.get(k) for m in r["metrics"]]
               for k in ("wave_amplitude", "wave_exact", "wave_noise_dx")},
            "period": T, "status": r["status"], "error": r["error"], "t_fail": r["t_fail"],
            "particle": r["particle"], "quantity": r["quantity"], "steps": r["steps"],
            "cpu_s": r["cpu_s"], "n_particles": prob.n_particles, "options": opts}


def run_case(params: dict) -> dict:
    """Dispatch on ``params["test"]``: ``air_water``, ``free_surface`` or ``standing_wave``."""
    if params["test"] == "air_water":
        return run_air_water(params)
    if params["test"] == "free_surface":
        return run_free_surface(params)
    if params["test"] == "standing_wave":
        return run_standing_wave(params)
    raise ValueError(f"unknown test {params['test']!r}: 'air_water', 'free_surface' or "
                     "'standing_wave'")


# ------------------------------------------------------------------ tables
def final(r, key):
    """Value at t_end (None when the run did not get there)."""
    v = r.get(key) or []
    return v[-1] if (v and r["status"] == "ok") else None


def _max(r, key):
    """Largest value over the samples after t = 0 (None if the run took no sample after it)."""
    v = [x for t, x in zip(r.get("t") or [], r.get(key) or []) if x is not None and t > 0]
    return max(v) if v else None


def _ratio_label(ratio):
    return f"{ratio:g}"


def air_water_rows(results, settings=SETTINGS_MAIN):
    """One row per scheme: v_rms/c_s at t = 1 per ratio (``settings``), statuses."""
    ratios = sorted({p["ratio"] for p, _ in results if p["settings"] == settings})
    rows = []
    for s in SCHEMES:
        row = {"scheme": s, "settings": settings}
        notes = []
        for ratio in ratios:
            hit = [(p, r) for p, r in results if p["settings"] == settings and p["scheme"] == s
                   and p["ratio"] == ratio]
            if not hit:
                continue
            p, r = hit[0]
            row[f"v_rms/c_s ratio {_ratio_label(ratio)}"] = final(r, "mach_rms")
            if r["status"] != "ok":
                notes.append(f"ratio {ratio:g}: {_flows.status_text(r, 80)}")
        row["status"] = "; ".join(notes) if notes else "ok"
        rows.append(row)
    cols = ["scheme", "settings"] + [f"v_rms/c_s ratio {_ratio_label(x)}" for x in ratios] \
        + ["status"]
    return rows, cols


def air_water_all_rows(results):
    return [{"scheme": p["scheme"], "settings": p["settings"], "ratio": p["ratio"], "n": p["n"],
             "v_rms/c_s": final(r, "mach_rms"), "lower": final(r, "mach_rms_lower"),
             "upper": final(r, "mach_rms_upper"), "max_t v_rms/c_s": _max(r, "mach_rms"),
             "interface_disp_dx": final(r, "interface_displacement_dx"),
             "p_err_interface": final(r, "p_err_interface"), "l1_p_rel": final(r, "l1_p_rel"),
             "status": _flows.status_text(r)} for p, r in results]


def free_surface_rows(results):
    return [{"scheme": p["scheme"], "settings": p["settings"], "eos": p["eos"], "n": p["n"],
             "mach_max": final(r, "mach_max"), "mach_rms": final(r, "mach_rms"),
             "max_t mach_max": _max(r, "mach_max"),
             "surface_disp_dx": final(r, "surface_displacement_dx"),
             "surface_mean_dx": (final(r, "surface_mean") / r["dx"]
                                 if final(r, "surface_mean") is not None else None),
             "l1_p_surface": final(r, "l1_p_surface"), "status": _flows.status_text(r)}
            for p, r in results]


def _wave_at(r, frac):
    """The amplitude / theory at t = frac T (None if the run did not get there)."""
    for q, a in zip(r.get("t_over_T") or [], r.get("wave_amplitude") or []):
        if abs(q - frac) < 1e-9:
            return a
    return None


def standing_wave_rows(results):
    rows = []
    for p, r in results:
        amp = np.asarray([np.nan if a is None else a for a in r.get("wave_amplitude") or []])
        ex = np.asarray(r.get("wave_exact") or [], float)
        later = np.asarray(r.get("t_over_T") or [], float) > 0
        dev = float(np.sqrt(np.nanmean((amp - ex)[later] ** 2))) if later.any() else None
        noise = [v for q, v in zip(r.get("t_over_T") or [], r.get("wave_noise_dx") or [])
                 if v is not None and q > 0]
        rows.append({"scheme": p["scheme"], "settings": p["settings"], "n": p["n"],
                     **{f"amplitude {lab}": _wave_at(r, f)
                        for lab, f in (("T/4", 0.25), ("T/2", 0.5), ("3T/4", 0.75), ("T", 1.0))},
                     "rms deviation": dev if r["status"] == "ok" else None,
                     "max rest of top row dx": max(noise) if noise else None,
                     "status": _flows.status_text(r)})
    return rows


WAVE_COLS = ["scheme", "settings", "n", "amplitude T/4", "amplitude T/2", "amplitude 3T/4",
             "amplitude T", "rms deviation", "max rest of top row dx", "status"]


def headline(air):
    """``air_water_vrms``: v_rms/c_s at t_end, ratio HEADLINE_RATIO, default settings."""
    vals = {p["scheme"]: final(r, "mach_rms") for p, r in air
            if p["settings"] == SETTINGS_MAIN and p["ratio"] == HEADLINE_RATIO}
    return {"air_water_vrms": {"label": f"air/water v_rms/c_s (ratio {HEADLINE_RATIO:g})",
                               "table": "air_water.md", "better": "lower",
                               "values": {s: vals.get(s) for s in SCHEMES}}}


def report(results, out, quick):
    """air_water.md, air_water_all.md, free_surface.md, cost.md, headline.json, figures."""
    from meshless.study import write_headline, write_table
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    air = [(p, r) for p, r in results if p["test"] == "air_water"]
    fs = [(p, r) for p, r in results if p["test"] == "free_surface"]
    wave = [(p, r) for p, r in results if p["test"] == "standing_wave"]
    rows, cols = air_water_rows(air)
    write_table(rows, out / "air_water", cols)
    write_table(air_water_all_rows(air), out / "air_water_all",
                ["scheme", "settings", "ratio", "n", "v_rms/c_s", "lower", "upper",
                 "max_t v_rms/c_s", "interface_disp_dx", "p_err_interface", "l1_p_rel",
                 "status"])
    write_table(free_surface_rows(fs), out / "free_surface",
                ["scheme", "settings", "eos", "n", "mach_max", "mach_rms", "max_t mach_max",
                 "surface_disp_dx", "surface_mean_dx", "l1_p_surface", "status"])
    write_table(standing_wave_rows(wave), out / "standing_wave", WAVE_COLS)
    write_table([{"test": p["test"], "scheme": p["scheme"], "settings": p["settings"],
                  "case": (f"ratio {p['ratio']:g}" if p["test"] == "air_water" else
                           p.get("eos", f"wave {p.get('wave', 0):g}")),
                  "n_particles": r["n_particles"], "steps": r["steps"], "cpu_s": r["cpu_s"],
                  "us_per_particle_step": (1e6 * r["cpu_s"] / (r["n_particles"] * r["steps"])
                                           if r["steps"] else None)} for p, r in results],
                out / "cost", ["test", "scheme", "settings", "case", "n_particles", "steps",
                               "cpu_s", "us_per_particle_step"])
    write_headline(out, headline(air))
    _figure_vrms(air, out)
    _figure_maps(air, out)
    _figure_free_surface(fs, out)
    _figure_standing_wave(wave, out)


# ------------------------------------------------------------------ figures
def _curve(r, key):
    t = np.asarray(r["t"], float)
    y = np.asarray([np.nan if v is None else v for v in r[key]], float)
    sel = t > 0                     # the state is exact at t = 0
    return t[sel], y[sel]


def _figure_vrms(air, out):
    import matplotlib.pyplot as plt
    groups = sorted({(p["settings"], p["ratio"]) for p, _ in air},
                    key=lambda k: (k[0] != SETTINGS_MAIN, k[1]))
    if not groups:
        return
    ncol = min(3, len(groups))
    nrow = int(np.ceil(len(groups) / ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.6 * ncol, 4.2 * nrow), squeeze=False)
    for ax, (settings, ratio) in zip(axes.ravel(), groups):
        for p, r in air:
            if (p["settings"], p["ratio"]) != (settings, ratio) or len(r["t"]) < 2:
                continue
            t, y = _curve(r, "mach_rms")
            lab = p["scheme"] + ("" if r["status"] == "ok" else " (failed)")
            ax.semilogy(t, np.maximum(y, 1e-12), "-", lw=1.2, label=lab)
        ax.set_xlabel("t")
        ax.set_ylabel("v_rms / c_s")
        ax.set_title(f"air on water, ratio {ratio:g}, {settings} settings", fontsize=9)
        ax.set_xlim(0, T_END)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=2)
    for ax in axes.ravel()[len(groups):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "air_water_vrms.png", dpi=100)
    plt.close(fig)


def _figure_maps(air, out):
    import matplotlib.pyplot as plt
    sub = [(p, r) for p, r in air if p["settings"] == SETTINGS_MAIN
           and p["ratio"] == HEADLINE_RATIO]
    if not sub:
        return
    fig, axes = plt.subplots(1, len(sub), figsize=(2.0 * len(sub) + 1.0, 3.3), squeeze=False)
    sc = None
    for ax, (p, r) in zip(axes[0], sub):
        m = r.get("map")
        if m is not None:
            m = {k: np.asarray(v, float) for k, v in m.items()}
        if m is None:
            ax.text(0.5, 0.5, r["status"], ha="center", va="center", transform=ax.transAxes,
                    fontsize=8)
        else:
            sc = ax.scatter(m["x"], m["y"], c=np.log10(np.maximum(m["mach"], 1e-8)), s=6,
                            cmap="magma", vmin=-6, vmax=-1, linewidths=0)
        ax.axhline(0.5, color="c", lw=0.6)
        ax.set_xlim(0, 0.5)
        ax.set_ylim(0.25, 0.75)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_title(p["scheme"], fontsize=8)
    axes[0, 0].set_ylabel("y (interface at 0.5)")
    fig.suptitle(f"air on water, ratio {HEADLINE_RATIO:g}, t = {T_END:g}: particles near the "
                 "interface", fontsize=9)
    fig.tight_layout(rect=(0, 0, 0.93, 0.95))
    if sc is not None:
        fig.colorbar(sc, cax=fig.add_axes((0.94, 0.2, 0.012, 0.6)), label="log10 |v| / c_s")
    fig.savefig(out / "air_water_maps.png", dpi=100)
    plt.close(fig)


def _figure_free_surface(fs, out):
    import matplotlib.pyplot as plt
    if not fs:
        return
    groups = sorted({(p["settings"], p["eos"]) for p, _ in fs},
                    key=lambda k: (k[0] != SETTINGS_MAIN, k[1] != "stiffened"))
    fig, axes = plt.subplots(2, len(groups), figsize=(5.8 * len(groups), 8.4), squeeze=False)
    for j, (settings, eos) in enumerate(groups):
        for p, r in fs:
            if (p["settings"], p["eos"]) != (settings, eos) or len(r["t"]) < 2:
                continue
            t, y = _curve(r, "mach_max")
            when = "" if r["t_fail"] is None else f" at t = {r['t_fail']:.2g}"
            lab = p["scheme"] + ("" if r["status"] == "ok" else f" ({r['status']}{when})")
            axes[0, j].semilogy(t, np.maximum(y, 1e-12), "-", lw=1.2, label=lab)
            m = r.get("map")
            if m is not None:
                m = {k: np.asarray(v, float) for k, v in m.items()}
                top = m["y"] > r["depth"] - 6 * r["dx"]
                axes[1, j].plot(m["x"][top], (m["y"][top] - r["depth"]) / r["dx"], ".", ms=3,
                                label=p["scheme"])
        failed = [p["scheme"] for p, r in fs if (p["settings"], p["eos"]) == (settings, eos)
                  and r["status"] != "ok"]
        axes[0, j].set_xlabel("t")
        axes[0, j].set_ylabel("max |v| / c0")
        axes[0, j].set_title(f"free surface, {eos}, {settings} settings", fontsize=9)
        axes[0, j].grid(alpha=0.3, which="both")
        axes[0, j].legend(fontsize=7)
        axes[1, j].set_xlabel("x")
        axes[1, j].set_ylabel("(y - D) / dx  (surface row at -0.5)")
        axes[1, j].set_title(f"top rows at t = {T_END:g}" + (f" (not shown: {', '.join(failed)})"
                                                    if failed else ""), fontsize=8)
        axes[1, j].grid(alpha=0.3)
        axes[1, j].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "free_surface.png", dpi=100)
    plt.close(fig)


def _figure_standing_wave(wave, out):
    import matplotlib.pyplot as plt
    if not wave:
        return
    groups = [g for g in (SETTINGS_MAIN, "inviscid") if any(p["settings"] == g for p, _ in wave)]
    fig, axes = plt.subplots(2, len(groups), figsize=(5.8 * len(groups), 7.0), squeeze=False)
    # one colour per scheme in every panel (a scheme missing from one panel shifts no colour)
    colour = {s: f"C{k % 10}" for k, s in enumerate(dict.fromkeys(p["scheme"] for p, _ in wave))}
    for j, settings in enumerate(groups):
        ax, ax2 = axes[0, j], axes[1, j]
        q = np.linspace(0.0, max(WAVE_PERIODS, 1e-9), 200)
        ax.plot(q, np.sin(2 * np.pi * q), "k--", lw=1.0, label="linear theory")
        for p, r in wave:
            if p["settings"] != settings or len(r["t"]) < 2:
                continue
            when = "" if r["t_fail"] is None else f" at {r['t_fail'] / r['period']:.2f} T"
            lab = p["scheme"] + ("" if r["status"] == "ok" else f" ({r['status']}{when})")
            tq = np.asarray(r["t_over_T"], float)
            amp = np.asarray([np.nan if a is None else a for a in r["wave_amplitude"]], float)
            big = np.nanmax(np.abs(amp)) if np.isfinite(amp).any() else 0.0
            ln, = ax.plot(tq, amp, ".-", lw=1.1, ms=4, color=colour[p["scheme"]],
                          label=lab + (f" (off scale: max |a| = {big:.2g})" if big > 1.5 else ""))
            nz = np.asarray([np.nan if a is None else a for a in r["wave_noise_dx"]], float)
            ax2.semilogy(tq[tq > 0], np.maximum(nz[tq > 0], 1e-6), ".-", lw=1.1, ms=4,
                         color=ln.get_color(), label=lab)
        missing = [p["scheme"] for p, r in wave if p["settings"] == settings and len(r["t"]) < 2]
        ax.set_xlabel("t / T")
        ax.set_ylabel("top-row mode amplitude / linear amplitude")
        ax.set_ylim(-1.5, 1.5)
        ax.set_title(f"standing wave, n = {N_QUICK}, {settings} settings"
                     + (f"\n(not shown: {', '.join(missing)}: failed or unsupported, see the table)"
                        if missing else ""), fontsize=9)
        ax.set_xlim(0, WAVE_PERIODS)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
        ax2.set_xlabel("t / T")
        ax2.set_ylabel("rest of the top row (spacings)")
        ax2.set_xlim(0, WAVE_PERIODS)
        ax2.grid(alpha=0.3, which="both")
        ax2.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "standing_wave.png", dpi=100)
    plt.close(fig)


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "Air on water (density ratio 10 to 1000) and a free surface at rest under gravity: "
        "the spurious velocities each scheme makes of a state that should stay at rest.",
        ("table", "air_water", "v_rms/c_s at the end per density ratio, with each case's "
                               "status."),
        ("figure", "air_water_vrms.png", "v_rms/c_s against time."),
        ("figure", "air_water_maps.png", "Speed maps at the end."),
        ("table", "air_water_all", "Every case: per-layer v_rms/c_s, max over t, settings."),
        ("table", "free_surface", "The free surface: velocities and surface displacement."),
        ("figure", "free_surface.png", None),
        ("table", "standing_wave", "A standing wave on the free surface: the mode amplitude "
                                   "over the linear theory's."),
        ("figure", "standing_wave.png", None),
        ("table", "cost", None)])
