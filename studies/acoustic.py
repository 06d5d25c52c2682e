"""A sound pulse through a contact discontinuity: reflected and transmitted amplitudes (1D) and
the L2 error of the pressure perturbation against a scikit-fem reference (2D), every scheme.

``meshless.problems.acoustic_contact``: a Ricker pulse of amplitude 1e-3 p0 in an ideal gas at
rest (p0 = 0.6, gamma 5/3, c1 = 1) meets a contact in pressure equilibrium.

* **1D** (contrast 4; full mode also 10): n = 400 particles per unit length in the light
  medium, t = ``T_1D`` = 0.75 (the reflected pulse is then centred at x = -0.25, the transmitted
  one at x = c2/4: both clear of the contact and of each other); least-squares amplitudes R, T
  of the reflected and transmitted pulses against the impedance formula R = (Z2 - Z1)/(Z2 + Z1),
  T = 2 Z2/(Z1 + Z2) (contrast 4: 1/3, 4/3; contrast 10: 0.5195, 1.5195), and the L2 error of
  p' against the exact solution.
* **2D** (contrast 4; full also 10): a circular pulse (w = 0.03) hits a disc of radius 0.1;
  n = 64 (quick) / 128 (full) particles per unit length in the light medium, t = 0.2; the
  reference is the P2 / Newmark solution of linear acoustics with piecewise density on a
  curved interface-fitted mesh (``meshless.reference.acoustic.solve_disc``) at ``FEM_QUICK`` =
  96 / ``FEM_FULL`` = 192 cells per unit length, solved once per contrast (its own case) and
  evaluated at every scheme's particles (P2 on the straight cells, as
  ``meshless.reference.acoustic.probes`` does, vectorised). The table ranks the schemes by
  l2_dp = sqrt(sum V_i (p'_i - p'_ref)^2 / sum V_i) / (1e-3 p0).

**The fair comparison** (docs/studies-2d.md):

* *viscosity off* (settings ``inviscid``: ``av=False`` for every scheme that uses the
  artificial viscosity; mfm has none, efg's edge viscosity is off too): the constant-alpha
  viscosity acts as a bulk viscosity alpha c h on a wave and halves the pulse by t = 1 at
  n = 400 (ssph R 0.14, T 0.76, docs/problems-2d.md); the pulse is linear (no shock to
  capture). The full mode adds the engine ``default`` (alpha = 1) at contrast 4 to show it.
* *background subtracted*: every scheme also runs the same particles without the pulse
  (``amp=0``) and p' = p - p_background particle by particle; a contact is not in equilibrium
  for most schemes at t = 0 (standard SPH's blip ~0.5 p0, 500 times the pulse) and radiates
  start-up waves that would swamp the pulse. The tables also give R, T and l2_dp against p0
  (no subtraction) to show the size of that effect.

Tables: ``amplitudes_1d.md`` (scheme, contrast, R, T, their errors, l2_dp, with and without the
background), ``ranking_2d.md`` (schemes sorted by l2_dp, rank, l2_dp_away, the relative L2
error), ``fem.md`` (the reference runs), ``cost.md``. Figures: ``pulse_1d.png`` (p'(x) of
every scheme with the exact pulse), ``pulse_2d.png`` (p' maps of the reference and every
scheme), ``ranking_2d.png``. No headline question of the results table belongs to this study.
"""
from __future__ import annotations

import pathlib
import time

import numpy as np

from meshless.study import load_helper

DESCRIPTION = ("sound pulse through a contact: 1D reflection/transmission vs the impedance "
               "formula, 2D L2 error vs a scikit-fem reference, every scheme")
#: 2: efg's 2D default takes the geometric-volume coupling (stop 34)
VERSION = 2


_flows = load_helper(__file__, "_flows")
SCHEMES = _flows.schemes()
SETTINGS_MAIN, SETTINGS_EXTRA = "inviscid", "default"
N_1D, T_1D = 400, 0.75
CONTRASTS_QUICK, CONTRASTS_FULL = (4.0,), (4.0, 10.0)
N2_QUICK, N2_FULL = 64, 128
FEM_QUICK, FEM_FULL = 128, 192
#: the 2D pulse: Ricker width and source distance from the disc centre (docs/studies-2d.md)
WIDTH_2D, DISTANCE_2D = 0.04, 0.2
T_2D = 0.2
#: relative cost per particle-step (scheduling only)
_COST = {"ydisph": 4.0, "efg": 5.0, "mfm": 1.5}
#: points of the 1D profile figure
PROFILE_POINTS = 3000


def cases(quick: bool) -> list[dict]:
    """1D per (contrast, scheme), the 2D reference per contrast, 2D per (contrast, scheme)."""
    contrasts = CONTRASTS_QUICK if quick else CONTRASTS_FULL
    out = []
    runs = [(SETTINGS_MAIN, c) for c in contrasts]
    if not quick:
        runs += [(SETTINGS_EXTRA, contrasts[0])]
    for settings, c in runs:
        for s in SCHEMES:
            out.append({"test": "1d", "scheme": s, "n": N_1D, "contrast": c, "t_end": T_1D,
                        "settings": settings})
    n2, fem_n = (N2_QUICK, FEM_QUICK) if quick else (N2_FULL, FEM_FULL)
    for c in contrasts:
        geo = {"width": WIDTH_2D, "distance": DISTANCE_2D, "t_end": T_2D}
        out.append({"test": "fem", "contrast": c, "fem_n": fem_n, **geo})
        for s in SCHEMES:
            out.append({"test": "2d", "scheme": s, "n": n2, "contrast": c, **geo,
                        "settings": SETTINGS_MAIN})
    return out


def cost(params):
    """Relative cost: 2 runs x particles x steps x the scheme's cost; the FEM by its mesh."""
    if params["test"] == "fem":
        return 4.0 * params["fem_n"] ** 3 * params["t_end"]
    f = _COST.get(params["scheme"], 1.0)
    if params["test"] == "1d":
        nc = params["n"] * (1 + params["contrast"])
        return 2 * nc * nc * params["t_end"] * f * 0.3
    return 2 * params["n"] ** 3 * params["t_end"] * f


def _problems(params, dim):
    from meshless import problems
    kw = dict(dim=dim, n=params["n"], contrast=params["contrast"], t_end=params["t_end"])
    if dim == 2:
        kw.update(fem_n=16,       # the particles' own reference is not used (see report)
                  width=params["width"], distance=params["distance"])
    return (problems.get("acoustic_contact", **kw),
            problems.get("acoustic_contact", amp=0.0, **kw))


def _run_pair(prob, bg, scheme, opts):
    """(status dict, pulse state, background state): both runs, or the failure (the record of
    :func:`meshless.study.failure_record`, naming which run failed)."""
    c0 = time.process_time()
    info = {"status": "ok", "error": None, "t_fail": None, "particle": None, "quantity": None,
            "steps": 0}
    states = []
    for which, pr in (("pulse", prob), ("background", bg)):
        try:
            res = _flows.run(pr, scheme, **opts)
        except _flows.CaseFailed as fail:
            rec = dict(fail.record)
            if rec["status"] == "failed":
                rec["error"] = f"{which} run: {rec['error']}"
            info.update(rec)
            break
        info["steps"] += int(res.steps)
        states.append(res.state)
    info["cpu_s"] = time.process_time() - c0
    return info, states


def run_1d(params):
    """R, T, l2_dp with and without the background run; the p'(x) profile."""
    from meshless.problems import state_arrays
    prob, bg = _problems(params, 1)
    opts = _flows.run_options(params["scheme"], params["settings"])
    info, states = _run_pair(prob, bg, params["scheme"], opts)
    out = {**info, "n_particles": prob.n_particles, "options": opts,
           "R_exact": prob.params["R"], "T_exact": prob.params["T"]}
    if info["status"] != "ok":
        return out
    st, sb = states
    t = params["t_end"]
    m = prob.metrics["pulse"](prob, st, t, background=sb)
    m0 = prob.metrics["pulse"](prob, st, t)
    out.update({k: m[k] for k in ("R", "T", "R_err", "T_err", "l2_dp", "l2_dp_away")})
    out.update({f"{k}_raw": m0[k] for k in ("R", "T", "l2_dp")})
    s, b = state_arrays(st), state_arrays(sb)
    x = prob.box.wrap(s["x"])[:, 0]
    order = np.argsort(x)
    if order.size > PROFILE_POINTS:
        order = order[np.linspace(0, order.size - 1, PROFILE_POINTS).astype(int)]
    A = prob.params["amp"] * prob.params["p0"]
    ref = prob.reference(s["x"][order], t)
    out["profile"] = {"x": x[order], "dp": (s["p"] - b["p"])[order] / A,
                      "dp_raw": (s["p"][order] - prob.params["p0"]) / A,
                      "exact": (ref["p"] - prob.params["p0"]) / A}
    return out


def run_2d(params):
    """Particle positions, volumes and p' (background subtracted, and against p0) at t_end;
    the errors against the FEM reference are computed in :func:`report`."""
    from meshless.problems import state_arrays
    prob, bg = _problems(params, 2)
    opts = _flows.run_options(params["scheme"], params["settings"])
    info, states = _run_pair(prob, bg, params["scheme"], opts)
    out = {**info, "n_particles": prob.n_particles, "options": opts,
           "A": prob.params["amp"] * prob.params["p0"], "dx": 1.0 / params["n"],
           "radius": prob.params["radius"]}
    if info["status"] != "ok":
        return out
    s, b = (state_arrays(x) for x in states)
    out.update({"x": prob.box.wrap(s["x"]), "V": s["m"] / s["rho"], "dp": s["p"] - b["p"],
                "dp_raw": s["p"] - prob.params["p0"]})
    return out


def run_fem(params):
    """The 2D reference at t_end: the P2 coefficients and the straight triangulation (for
    :func:`fem_pressure`)."""
    from meshless import problems
    from meshless.problems.acoustic_contact import DiscReference
    pr = problems.get("acoustic_contact", dim=2, n=32, contrast=params["contrast"],
                      t_end=params["t_end"], fem_n=params["fem_n"], width=params["width"],
                      distance=params["distance"]).params
    ref = DiscReference(pr["rho_in"], pr["rho_out"], pr["p0"], pr["gamma"], pr["amp"],
                        pr["source"], pr["width"], pr["radius"], fem_n=params["fem_n"])
    c0 = time.process_time()
    sol = ref.solution(params["t_end"])
    basis = sol.basis
    return {"p": sol.p[-1], "vertices": np.asarray(basis.mesh.p), "cells": np.asarray(basis.mesh.t),
            "dofs": np.asarray(basis.element_dofs), "element": type(basis.elem).__name__,
            "ndof": sol.ndof, "h": sol.h, "dt": sol.dt, "steps": sol.steps,
            "cpu_s": time.process_time() - c0}


def run_case(params: dict) -> dict:
    """Dispatch on ``params["test"]``: ``1d``, ``2d`` or ``fem``."""
    if params["test"] == "1d":
        return run_1d(params)
    if params["test"] == "2d":
        return run_2d(params)
    if params["test"] == "fem":
        return run_fem(params)
    raise ValueError(f"unknown test {params['test']!r}: '1d', '2d' or 'fem'")


# ------------------------------------------------------------------ the 2D reference at points
def fem_pressure(fem, points):
    """p' of a :func:`run_fem` result at ``points`` (N, 2).

    The Lagrange P2 basis (scikit-fem's ``ElementTriP2`` local numbering: vertices, then edges
    0-1, 1-2, 0-2) evaluated at the reference coordinates of the point in the straight triangle
    of the same vertices that contains it (``matplotlib.tri`` trapezoid map; a point the finder
    misses, e.g. on the box edge by round-off, takes the nearest cell). This is what
    ``meshless.reference.acoustic.probes`` does for the curved mesh, without its dense
    point-cell work arrays (4 GB for 4000 points at 96 cells per unit length).
    """
    import matplotlib.tri as mtri
    if fem["element"] != "ElementTriP2":
        raise ValueError(f"fem_pressure evaluates ElementTriP2 only, not {fem['element']}")
    P = np.asarray(fem["vertices"], float)
    T = np.asarray(fem["cells"], dtype=np.int64)
    D = np.asarray(fem["dofs"], dtype=np.int64)
    c = np.asarray(fem["p"], float)
    x = np.asarray(points, float).reshape(-1, 2)
    tri = mtri.Triangulation(P[0], P[1], T.T)
    k = np.asarray(tri.get_trifinder()(x[:, 0], x[:, 1]), dtype=np.int64)
    miss = k < 0
    if miss.any():
        cen = P[:, T].mean(axis=1)                      # (2, ncells)
        d2 = ((x[miss, None, :] - cen.T[None, :, :]) ** 2).sum(-1)
        k[miss] = np.argmin(d2, axis=1)
    a, b, cc = P[:, T[0, k]].T, P[:, T[1, k]].T, P[:, T[2, k]].T
    J = np.stack([b - a, cc - a], axis=2)               # (N, 2, 2): x = a + J [xi, eta]
    xi, eta = np.linalg.solve(J, (x - a)[:, :, None])[:, :, 0].T
    l0 = 1.0 - xi - eta
    phi = np.stack([l0 * (2 * l0 - 1), xi * (2 * xi - 1), eta * (2 * eta - 1),
                    4 * xi * l0, 4 * xi * eta, 4 * eta * l0])   # (6, N)
    return np.einsum("in,in->n", phi, c[D[:, k]])


def errors_2d(r, fem):
    """l2_dp, l2_dp_away (particles farther than 3 spacings from the disc's edge), l2_rel
    (relative to the reference's own L2 norm) and l2_dp_raw (p' against p0) of a 2D result."""
    x = np.asarray(r["x"], float)
    V = np.asarray(r["V"], float)
    ref = fem_pressure(fem, x)
    A = r["A"]
    out = {}
    for key, dp in (("l2_dp", np.asarray(r["dp"], float)),
                    ("l2_dp_raw", np.asarray(r["dp_raw"], float))):
        out[key] = float(np.sqrt(np.sum(V * (dp - ref) ** 2) / V.sum()) / A)
    away = np.abs(np.hypot(x[:, 0], x[:, 1]) - r["radius"]) > 3.0 * r["dx"]
    dp = np.asarray(r["dp"], float)
    out["l2_dp_away"] = float(np.sqrt(np.sum((V * (dp - ref) ** 2)[away]) / V[away].sum()) / A)
    out["l2_rel"] = float(np.sqrt(np.sum(V * (dp - ref) ** 2) / np.sum(V * ref ** 2)))
    out["ref"] = ref
    return out


# ------------------------------------------------------------------ tables
def rows_1d(results):
    rows = []
    for p, r in results:
        row = {"scheme": p["scheme"], "settings": p["settings"], "contrast": p["contrast"],
               "n": p["n"], "R_exact": r["R_exact"], "T_exact": r["T_exact"]}
        for k in ("R", "R_err", "T", "T_err", "l2_dp", "l2_dp_away", "R_raw", "T_raw",
                  "l2_dp_raw"):
            row[k] = r.get(k)
        row["status"] = _flows.status_text(r)
        rows.append(row)
    return rows


COLUMNS_1D = ["scheme", "settings", "contrast", "n", "R", "R_exact", "R_err", "T", "T_exact",
              "T_err", "l2_dp", "l2_dp_away", "R_raw", "T_raw", "l2_dp_raw", "status"]


def ranking_2d(results, fems):
    """Rows sorted by l2_dp per contrast (rank 1 = smallest error); failed runs last."""
    rows = []
    for c in sorted({p["contrast"] for p, _ in results}):
        fem = fems.get(c)
        sub = []
        for p, r in results:
            if p["contrast"] != c:
                continue
            row = {"contrast": c, "scheme": p["scheme"], "settings": p["settings"], "n": p["n"],
                   "fem_n": fem[0]["fem_n"] if fem else None}
            if r["status"] == "ok" and fem is not None:
                e = errors_2d(r, fem[1])
                row.update({k: e[k] for k in ("l2_dp", "l2_dp_away", "l2_rel", "l2_dp_raw")})
            row["status"] = _flows.status_text(r) if fem is not None else \
                "no reference (its case failed)"
            sub.append(row)
        ok = sorted([x for x in sub if x.get("l2_dp") is not None], key=lambda x: x["l2_dp"])
        for i, x in enumerate(ok):
            x["rank"] = i + 1
        rows += ok + [x for x in sub if x.get("l2_dp") is None]
    return rows


COLUMNS_2D = ["contrast", "rank", "scheme", "settings", "n", "fem_n", "l2_dp", "l2_dp_away",
              "l2_rel", "l2_dp_raw", "status"]


def report(results, out, quick):
    """amplitudes_1d.md, ranking_2d.md, fem.md, cost.md, headline.json (empty) and figures."""
    from meshless.study import write_headline, write_table
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    one = [(p, r) for p, r in results if p["test"] == "1d"]
    two = [(p, r) for p, r in results if p["test"] == "2d"]
    fems = {p["contrast"]: (p, r) for p, r in results if p["test"] == "fem"}
    write_table(rows_1d(one), out / "amplitudes_1d", COLUMNS_1D)
    rank = ranking_2d(two, fems)
    write_table(rank, out / "ranking_2d", COLUMNS_2D)
    write_table([{"contrast": p["contrast"], "fem_n": p["fem_n"], "t": p["t_end"],
                  "ndof": r["ndof"], "h": r["h"], "dt": r["dt"], "steps": r["steps"],
                  "cpu_s": r["cpu_s"]} for p, r in fems.values()], out / "fem",
                ["contrast", "fem_n", "t", "ndof", "h", "dt", "steps", "cpu_s"])
    write_table([{"test": p["test"], "scheme": p.get("scheme", "fem"),
                  "settings": p.get("settings"), "contrast": p["contrast"],
                  "n_particles": r.get("n_particles"), "steps": r["steps"], "cpu_s": r["cpu_s"]}
                 for p, r in results], out / "cost",
                ["test", "scheme", "settings", "contrast", "n_particles", "steps", "cpu_s"])
    write_headline(out, {})
    _figure_1d(one, out)
    _figure_2d(two, fems, rank, out)


# ------------------------------------------------------------------ figures
def _figure_1d(one, out):
    import matplotlib.pyplot as plt
    groups = sorted({(p["settings"], p["contrast"]) for p, _ in one},
                    key=lambda k: (k[0] != SETTINGS_MAIN, k[1]))
    if not groups:
        return
    fig, axes = plt.subplots(len(groups), 2, figsize=(13, 3.8 * len(groups)), squeeze=False)
    for i, (settings, c) in enumerate(groups):
        drawn = False
        for p, r in one:
            if (p["settings"], p["contrast"]) != (settings, c) or "profile" not in r:
                continue
            pr = {k: np.asarray(v, float) for k, v in r["profile"].items()}
            if not drawn:
                for ax in axes[i]:
                    ax.plot(pr["x"], pr["exact"], "k-", lw=2.2, label="exact")
                drawn = True
            for ax in axes[i]:
                ax.plot(pr["x"], pr["dp"], "-", lw=0.9,
                        label=f"{p['scheme']} (R {r['R']:.3f}, T {r['T']:.3f})")
        # the y ranges show the pulses; the contact's own noise (up to ~15 for the SPH family,
        # within a few spacings of x = 0) is clipped
        axes[i, 0].set_xlim(-0.6, 0.1)
        axes[i, 0].set_ylim(-0.6, 0.8)
        axes[i, 1].set_xlim(-0.05, 0.6 / np.sqrt(c) + 0.05)
        axes[i, 1].set_ylim(-1.5, 2.5)
        r_ex = next((r["R_exact"] for p, r in one if p["contrast"] == c), float("nan"))
        t_ex = next((r["T_exact"] for p, r in one if p["contrast"] == c), float("nan"))
        axes[i, 0].set_title(f"reflected pulse: contrast {c:g}, {settings} settings "
                             f"(R exact {r_ex:.4f}, T exact {t_ex:.4f})", fontsize=9)
        axes[i, 1].set_title(f"transmitted pulse: contrast {c:g}, {settings} settings", fontsize=9)
        for ax in axes[i]:
            ax.set_xlabel("x (contact at 0)")
            ax.set_ylabel("p' / (1e-3 p0), background run subtracted")
            ax.grid(alpha=0.3)
        axes[i, 1].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "pulse_1d.png", dpi=100)
    plt.close(fig)


def _figure_2d(two, fems, rank, out):
    import matplotlib.pyplot as plt
    for c in sorted({p["contrast"] for p, _ in two}):
        sub = [(p, r) for p, r in two if p["contrast"] == c]
        fem = fems.get(c)
        panels = len(sub) + (1 if fem else 0)
        ncol = min(5, panels)
        nrow = int(np.ceil(panels / ncol))
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.0 * ncol + 0.8, 3.0 * nrow),
                                 squeeze=False)
        kw = dict(cmap="RdBu_r", vmin=-0.6, vmax=0.6)
        sc = None
        k = 0
        if fem:
            g = np.linspace(-0.5, 0.5, 241)
            X, Y = np.meshgrid(g, g, indexing="ij")
            ref = fem_pressure(fem[1], np.column_stack([X.ravel(), Y.ravel()])).reshape(X.shape)
            A = next((r["A"] for _, r in sub if "A" in r), 6e-4)
            sc = axes[0, 0].imshow((ref / A).T, origin="lower", extent=(-0.5, 0.5, -0.5, 0.5),
                                   **kw)
            axes[0, 0].set_title(f"scikit-fem P2, {fem[0]['fem_n']}/unit", fontsize=8)
            k = 1
        for p, r in sub:
            ax = axes.ravel()[k]
            k += 1
            if r["status"] != "ok":
                ax.text(0.5, 0.5, r["status"], ha="center", va="center", transform=ax.transAxes)
            else:
                x = np.asarray(r["x"], float)
                sc = ax.scatter(x[:, 0], x[:, 1], c=np.asarray(r["dp"], float) / r["A"],
                                s=(180.0 / p["n"]) ** 2, marker="s", linewidths=0, **kw)
            rk = next((row for row in rank if row["contrast"] == c
                       and row["scheme"] == p["scheme"]), {})
            ax.set_title(f"{p['scheme']}" + (f": rank {rk['rank']}, l2 {rk['l2_dp']:.3g}"
                                             if rk.get("rank") else ""), fontsize=8)
        for ax in axes.ravel()[:k]:
            ax.set_xlim(-0.5, 0.5)
            ax.set_ylim(-0.5, 0.5)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.add_patch(plt.Circle((0, 0), 0.1, fill=False, color="k", lw=0.6))
        for ax in axes.ravel()[k:]:
            ax.axis("off")
        fig.suptitle(f"2D pulse on a disc of contrast {c:g} at t = {T_2D:g}: p' / (1e-3 p0) "
                     "(background run subtracted)", fontsize=10)
        fig.tight_layout(rect=(0, 0, 0.93, 0.95))
        if sc is not None:
            fig.colorbar(sc, cax=fig.add_axes((0.94, 0.25, 0.012, 0.5)), label="p' / (1e-3 p0)")
        fig.savefig(out / f"pulse_2d_contrast{c:g}.png", dpi=95)
        plt.close(fig)
    ok = [row for row in rank if row.get("rank")]
    if ok:
        fig, ax = plt.subplots(figsize=(7, 4))
        cs = sorted({row["contrast"] for row in ok})
        width = 0.8 / len(cs)
        names = [s for s in SCHEMES if any(row["scheme"] == s for row in ok)]
        for j, c in enumerate(cs):
            vals = [next((row["l2_dp"] for row in ok if row["scheme"] == s and
                          row["contrast"] == c), np.nan) for s in names]
            ax.bar(np.arange(len(names)) + j * width, vals, width, label=f"contrast {c:g}")
        ax.set_xticks(np.arange(len(names)) + 0.4 - width / 2)
        ax.set_xticklabels(names, rotation=30)
        ax.set_ylabel("l2_dp vs scikit-fem (units of 1e-3 p0)")
        ax.set_title(f"2D acoustic contact, t = {T_2D:g}")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, axis="y")
        fig.tight_layout()
        fig.savefig(out / "ranking_2d.png", dpi=110)
        plt.close(fig)


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    pulses = [("figure", f.name, None) for f in sorted(out.glob("pulse_2d_contrast*.png"))]
    return section(out, [
        "A Ricker pulse through a contact in pressure equilibrium, viscosity off; p' is the "
        "pressure minus that of the same particles run without the pulse.",
        ("table", "amplitudes_1d", "1D: reflected and transmitted amplitudes R, T against the "
                                   "impedance formula, and the L2 error of p' (with and "
                                   "without the background subtracted)."),
        ("figure", "pulse_1d.png", "p'(x) of every scheme with the exact pulse."),
        ("table", "ranking_2d", "2D: the schemes ranked by the L2 error of p' against the "
                                "scikit-fem reference."),
        ("figure", "ranking_2d.png", None), *pulses,
        ("table", "fem", "The reference runs."),
        ("table", "cost", None)])
