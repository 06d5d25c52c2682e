"""Element-Free Galerkin beside scikit-fem: convergence, work-precision, interfaces, air on water.

Issue 4, item 5. Every problem with an exact solution is solved by EFG of order 1 and 2
(``meshless.galerkin``: MLS shape functions, background-cell Gauss quadrature, Nitsche BCs) and by
scikit-fem P1 and P2 (``meshless.reference.fem``) over a sequence of refinements:

* ``poisson-sine`` (2D) and ``poisson-sine-3d``, the Timoshenko ``cantilever`` and the Kirsch
  ``plate-hole`` (problems of ``meshless.galerkin.problems``, EFG via ``meshless.galerkin.solve``);
* ``heat``: u_t = Laplace u, u = e^{-2 pi^2 t} sin(pi x) sin(pi y), theta scheme
  (``meshless.galerkin.timestep``): h-convergence at a small dt with consistent and lumped mass,
  and dt-convergence (Crank-Nicolson and backward Euler) at a fine h;
* ``interface-line`` / ``interface-circle``: -div(k grad u) = f with k jumping by 10 across
  x = 1/2 / a circle (``meshless.galerkin.interface``): plain, split (visibility + Nitsche) and
  ridge-enriched EFG against P1/P2 on interface-fitted meshes;
* the static air-on-water measurement (``meshless.galerkin.air_water``): error of grad p near
  the interface for SPH, DISPH, MLS and EFG at density ratios 10 and 1000.

Outputs (in ``OUT/galerkin/``): ``orders.csv`` (method, problem, norm, order: least-squares slope
of log error vs log h; for ``heat-dt-*`` vs log dt), ``errors.csv`` (method, problem, h, ndof,
norm, error, cpu_s, dt), ``interface.csv``, ``work_precision.csv`` (poisson-sine at equal numbers
of DOF), ``heat_dt.csv``, ``air_water.csv`` (each also as Markdown), and the figures
``convergence.png``, ``work_precision.png``, ``heat_dt.png``, ``air_water.png``.
CPU seconds are ``time.process_time()`` of the solve (shape functions / basis, assembly, BCs,
linear solve; for heat also the time loop), after a warm-up solve in the same process so numba
compilation/loading is not counted. Errors are relative (``||e|| / ||u||``).
"""
from __future__ import annotations

import math
import time

import numpy as np

DESCRIPTION = "EFG (order 1, 2) vs scikit-fem P1/P2: convergence, work-precision, interfaces, air on water"
VERSION = 1

STEADY = ("poisson-sine", "poisson-sine-3d", "cantilever", "plate-hole")
INTERFACES = ("interface-line", "interface-circle")
INTERFACE_METHODS = ("efg1-plain", "efg1-split", "efg1-ridge", "efg2-plain", "efg2-split",
                     "efg2-ridge", "fem-p1", "fem-p2")


def _sizes(quick):
    if quick:
        return {"poisson-sine": (8, 16, 32), "poisson-sine-3d": (3, 4, 6), "cantilever": (2, 4, 8),
                "plate-hole": (2, 4, 8), "heat": (8, 16, 32), "interface-line": (8, 16, 32),
                "interface-circle": (16, 24, 32)}
    return {"poisson-sine": (8, 16, 32, 64), "poisson-sine-3d": (3, 4, 6, 8),
            "cantilever": (2, 4, 8, 16), "plate-hole": (2, 4, 8, 16), "heat": (8, 16, 32, 64),
            "interface-line": (8, 16, 32, 64), "interface-circle": (16, 24, 32, 48, 64)}


def cases(quick=True):
    """The case grid (see the module docstring); ``quick`` sizes run in minutes on 2 cores."""
    S = _sizes(quick)
    out = []
    for prob in STEADY:
        for method in ("efg1", "efg2", "fem-p1", "fem-p2"):
            for n in S[prob]:
                out.append({"kind": "steady", "problem": prob, "method": method, "n": n})
    # heat: h-convergence at dt = 2e-4 (Crank-Nicolson; its error, ~3e-6 relative, stays below
    # the spatial errors), consistent and lumped mass
    for method, mass in (("efg1", "consistent"), ("efg2", "consistent"), ("fem-p1", "consistent"),
                         ("fem-p2", "consistent"), ("efg1", "lumped"), ("efg2", "lumped"),
                         ("fem-p1", "lumped")):
        for n in S["heat"]:
            out.append({"kind": "heat", "problem": "heat", "method": method, "mass": mass,
                        "n": n, "dt": 2e-4, "theta": 0.5})
    # heat: dt-convergence at fixed n
    n_dt = 24 if quick else 48
    dts = (0.02, 0.01, 0.005, 0.0025) if quick else (0.02, 0.01, 0.005, 0.0025, 0.00125)
    for theta in (0.5, 1.0):
        for method in ("efg1", "efg2", "fem-p1", "fem-p2"):
            for dt in dts:
                out.append({"kind": "heat", "problem": "heat-dt-cn" if theta == 0.5 else "heat-dt-be",
                            "method": method, "mass": "consistent", "n": n_dt, "dt": dt,
                            "theta": theta})
    for prob in INTERFACES:
        for method in INTERFACE_METHODS:
            for n in S[prob]:
                out.append({"kind": "interface", "problem": prob, "method": method, "n": n})
    for ratio in (10.0, 1000.0):
        for n in ((48,) if quick else (48, 96)):
            out.append({"kind": "air_water", "problem": "air-water", "ratio": ratio, "n": n})
    return out


# ------------------------------------------------------------------------------------ running

_WARM = set()


def _order_of(method):
    return int(method[3]) if method.startswith("efg") else int(method[-1])


def _warmup(key, fn):
    """Run ``fn`` once per process and key (numba compilation / cache loading is not timed)."""
    if key not in _WARM:
        fn()
        _WARM.add(key)


def _steady(params):
    from meshless.galerkin import make, solve
    from meshless.reference import fem
    prob, method, n = params["problem"], params["method"], int(params["n"])
    order = _order_of(method)
    pb = make(prob)
    if method.startswith("efg"):
        _warmup(("efg", prob, order), lambda: solve(make(prob), n=2, order=order))
        t0 = time.process_time()
        sol = solve(pb, n=n, order=order)
        cpu = time.process_time() - t0
        err = sol.errors()
        extra = {}
        if prob == "cantilever":
            u, _ = sol.evaluate([[pb.L, 0.0]])
            extra = {"tip_uy": float(u[0, 1]), "tip_exact": pb.tip_deflection()}
        return {"method": method, "problem": prob, "h": sol.h, "ndof": int(sol.ndof),
                "errors": {k: float(v) for k, v in err.items()}, "cpu_s": cpu, "extra": extra}
    _warmup(("fem", prob, order), lambda: fem.solve_problem(make(prob), 2, order))
    r = fem.solve_problem(pb, n, order)
    d = r.as_dict()
    from meshless.galerkin.quadrature import node_spacing
    d["h"] = float(node_spacing(pb.mesh(n)).max())     # the EFG node spacing on the same mesh
    d["extra"]["h_max_edge"] = r.h
    return d


def _heat(params):
    from meshless.galerkin.timestep import heat_efg
    from meshless.reference.fem import solve_heat
    method, n, dt = params["method"], int(params["n"]), float(params["dt"])
    order = _order_of(method)
    kw = dict(t_end=0.1, theta=float(params["theta"]), order=order, mass=params["mass"])
    if method.startswith("efg"):
        _warmup(("heat-efg", order), lambda: heat_efg(2, 0.05, **kw))
        r = heat_efg(n, dt, **kw)
    else:
        r = solve_heat(n, dt, **kw)
    d = r.as_dict()
    d["problem"] = params["problem"]
    d["h"] = 1.0 / n
    if params["mass"] == "lumped":
        d["method"] = method + "-lumped"
    return d


def _interface(params):
    from meshless.galerkin.interface import make_interface, solve_interface
    from meshless.reference import fem
    prob, method, n = params["problem"], params["method"], int(params["n"])
    pb = make_interface(prob)
    if method.startswith("fem"):
        order = _order_of(method)
        r = fem.solve_interface(pb, n, order)
        d = r.as_dict()
        d["extra"]["h_max_edge"] = r.h
        d["h"] = 1.0 / n
        return d
    order = int(method[3])
    variant = method.split("-", 1)[1]
    _warmup(("iface", prob, method), lambda: solve_interface(pb, 8 if prob.endswith("line") else 12,
                                                              variant, order))
    sol = solve_interface(pb, n, variant, order)
    return {"method": method, "problem": prob, "h": sol.h, "ndof": int(sol.ndof),
            "errors": {k: float(v) for k, v in sol.errors.items()}, "cpu_s": sol.cpu_s,
            "extra": dict(sol.timings)}


def _air_water(params):
    from meshless.galerkin.air_water import measure
    rows = measure(float(params["ratio"]), int(params["n"]))
    return {"rows": rows}


def run_case(params):
    """Run one case (dispatch on ``params["kind"]``); returns a JSON-able dict."""
    kind = params["kind"]
    if kind == "steady":
        return _steady(params)
    if kind == "heat":
        return _heat(params)
    if kind == "interface":
        return _interface(params)
    if kind == "air_water":
        return _air_water(params)
    raise ValueError(f"unknown case kind {kind!r}")


# ------------------------------------------------------------------------------------ report

def _error_rows(results):
    rows = []
    for p, r in results:
        if p["kind"] == "air_water":
            continue
        for norm in ("l2", "energy"):
            rows.append({"method": r["method"], "problem": r["problem"], "h": r["h"],
                         "ndof": r["ndof"], "norm": norm, "error": r["errors"][norm],
                         "cpu_s": r["cpu_s"], "dt": p.get("dt")})
    return rows


def _fit_orders(rows):
    """Least-squares order per (method, problem, norm) over h (or dt for heat-dt-*)."""
    from meshless.metrics import convergence_order
    groups = {}
    for r in rows:
        groups.setdefault((r["method"], r["problem"], r["norm"]), []).append(r)
    out = []
    for (method, problem, norm), rs in groups.items():
        x = np.array([r["dt"] if problem.startswith("heat-dt") else r["h"] for r in rs], float)
        e = np.array([r["error"] for r in rs], float)
        if len(np.unique(x)) < 2 or not np.all(e > 0):
            continue
        out.append({"method": method, "problem": problem, "norm": norm,
                    "order": convergence_order(x, e), "n_points": int(len(rs)),
                    "finest_error": float(e[np.argmin(x)])})
    out.sort(key=lambda r: (r["problem"], r["method"], r["norm"]))
    return out


def _plot_convergence(rows, path):
    import matplotlib.pyplot as plt
    problems = [p for p in STEADY + ("heat",) + INTERFACES if any(r["problem"] == p for r in rows)]
    if not problems:
        return
    ncol = min(4, len(problems))
    nrow = math.ceil(len(problems) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.6 * nrow), squeeze=False)
    for ax, prob in zip(axes.ravel(), problems):
        rs = [r for r in rows if r["problem"] == prob]
        methods = sorted({r["method"] for r in rs})
        for k, m in enumerate(methods):
            col = f"C{k % 10}"
            for norm, ls, mk in (("l2", "-", "o"), ("energy", "--", "s")):
                sel = sorted((r["h"], r["error"]) for r in rs if r["method"] == m and r["norm"] == norm)
                if sel:
                    h, e = zip(*sel)
                    ax.loglog(h, e, ls, marker=mk, color=col, ms=3,
                              label=m if norm == "l2" else None)
        ax.set_title(prob, fontsize=9)
        ax.set_xlabel("h")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=6)
    for ax in axes.ravel()[len(problems):]:
        ax.set_visible(False)
    axes[0, 0].set_ylabel("relative error (L2 solid, energy dashed)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _work_precision(rows):
    """poisson-sine rows at equal numbers of DOF (the ndof values every method reached)."""
    rs = [r for r in rows if r["problem"] == "poisson-sine" and r["norm"] == "l2"]
    by = {}
    for r in rs:
        by.setdefault(r["ndof"], {})[r["method"]] = r
    en = {(r["method"], r["ndof"]): r["error"] for r in rows
          if r["problem"] == "poisson-sine" and r["norm"] == "energy"}
    out = []
    for ndof, ms in sorted(by.items()):
        if len(ms) < 2:
            continue
        for m, r in sorted(ms.items()):
            out.append({"ndof": ndof, "method": m, "l2": r["error"], "energy": en.get((m, ndof)),
                        "cpu_s": r["cpu_s"]})
    return out


def _plot_work_precision(rows, path):
    import matplotlib.pyplot as plt
    rs = [r for r in rows if r["problem"] == "poisson-sine"]
    if not rs:
        return
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, norm in zip(axes, ("l2", "energy")):
        for k, m in enumerate(sorted({r["method"] for r in rs})):
            sel = sorted((r["cpu_s"], r["error"], r["ndof"]) for r in rs
                         if r["method"] == m and r["norm"] == norm)
            c, e, nd = zip(*sel)
            ax.loglog(c, e, "-o", color=f"C{k}", ms=4, label=m)
            for ci, ei, ni in sel:
                ax.annotate(str(ni), (ci, ei), fontsize=5, alpha=0.7)
        ax.set_xlabel("CPU seconds (shape functions/basis + assembly + solve)")
        ax.set_ylabel(f"relative {norm} error")
        ax.set_title(f"poisson-sine, {norm} (labels: ndof)", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_heat_dt(rows, path):
    import matplotlib.pyplot as plt
    rs = [r for r in rows if r["problem"].startswith("heat-dt") and r["norm"] == "l2"]
    if not rs:
        return
    fig, ax = plt.subplots(figsize=(5, 4))
    keys = sorted({(r["problem"], r["method"]) for r in rs})
    for k, (prob, m) in enumerate(keys):
        sel = sorted((r["dt"], r["error"]) for r in rs if r["problem"] == prob and r["method"] == m)
        dt, e = zip(*sel)
        ax.loglog(dt, e, "-o" if prob.endswith("cn") else "--s", color=f"C{k}", ms=4,
                  label=f"{m} {'CN' if prob.endswith('cn') else 'BE'}")
    ax.set_xlabel("dt")
    ax.set_ylabel("relative L2 error at t = 0.1")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_air_water(aw, path):
    import matplotlib.pyplot as plt
    if not aw:
        return
    ratios = sorted({r["density_ratio"] for r in aw})
    methods = list(dict.fromkeys(r["method"] for r in aw))
    fig, ax = plt.subplots(figsize=(8, 3.8))
    w = 0.8 / (2 * len(ratios))
    for k, ratio in enumerate(ratios):
        for j, key in enumerate(("err_near", "err_far")):
            vals = [next((r[key] for r in aw if r["method"] == m and r["density_ratio"] == ratio),
                         np.nan) for m in methods]
            pos = np.arange(len(methods)) + (2 * k + j - len(ratios) + 0.5) * w
            ax.bar(pos, np.maximum(vals, 1e-16), w, label=f"{key}, ratio {ratio:g}",
                   color=f"C{2 * k + j}")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(methods)))
    ax.set_xticklabels(methods, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("max relative error of grad p")
    ax.legend(fontsize=7)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(results, out, quick):
    """Tables (CSV + Markdown) and figures; see the module docstring."""
    from meshless.study import write_table
    out.mkdir(parents=True, exist_ok=True)
    rows = _error_rows(results)
    write_table(rows, out / "errors", ["method", "problem", "h", "ndof", "norm", "error", "cpu_s",
                                       "dt"])
    orders = _fit_orders(rows)
    write_table(orders, out / "orders", ["method", "problem", "norm", "order", "n_points",
                                         "finest_error"])
    iface = []
    for prob in INTERFACES:
        for m in INTERFACE_METHODS:
            o = {r["norm"]: r for r in orders if r["problem"] == prob and r["method"] == m}
            if not o:
                continue
            fin = [r for r in rows if r["problem"] == prob and r["method"] == m and r["norm"] == "l2"]
            fin = min(fin, key=lambda r: r["h"])
            iface.append({"problem": prob, "method": m,
                          "order_l2": o.get("l2", {}).get("order"),
                          "order_energy": o.get("energy", {}).get("order"),
                          "l2_finest": o.get("l2", {}).get("finest_error"),
                          "energy_finest": o.get("energy", {}).get("finest_error"),
                          "ndof_finest": fin["ndof"], "cpu_s_finest": fin["cpu_s"]})
    write_table(iface, out / "interface", ["problem", "method", "order_l2", "order_energy",
                                           "l2_finest", "energy_finest", "ndof_finest",
                                           "cpu_s_finest"])
    write_table(_work_precision(rows), out / "work_precision",
                ["ndof", "method", "l2", "energy", "cpu_s"])
    hdt = [r for r in rows if r["problem"].startswith("heat-dt")]
    write_table(hdt, out / "heat_dt", ["method", "problem", "dt", "h", "norm", "error", "cpu_s"])
    aw = [row for p, r in results if p["kind"] == "air_water" for row in r["rows"]]
    write_table(aw, out / "air_water", ["method", "density_ratio", "n", "H", "err_near",
                                        "err_near_l1", "err_far", "err_far_l1", "err_near_heavy",
                                        "err_near_light"])
    _plot_convergence(rows, out / "convergence.png")
    _plot_work_precision(rows, out / "work_precision.png")
    _plot_heat_dt(rows, out / "heat_dt.png")
    _plot_air_water(aw, out / "air_water.png")


# ------------------------------------------------------------------ report and README sections

def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "EFG of order 1 and 2 against scikit-fem P1/P2 on the same problems: convergence "
        "orders, work against precision, interfaces (plain, split and ridge enrichment) and "
        "the static air-on-water column.",
        ("table", "orders", "Fitted orders per method, problem and norm."),
        ("figure", "convergence.png", "Error against h."),
        ("table", "interface", "The interface problems: orders and the finest errors."),
        ("table", "work_precision", "Error against CPU time."),
        ("figure", "work_precision.png", None),
        ("table", "air_water", "Static two-layer column: max relative error of grad p near "
                               "the interface and far from it."),
        ("figure", "air_water.png", None),
        ("table", "heat_dt", "The heat equation's time-step refinement."),
        ("figure", "heat_dt.png", None),
        ("table", "errors", "Every measured error.")])


#: the rows and columns of the README's "Weak form." table
README_WEAK_METHODS = ("efg1", "efg2", "efg1-plain", "efg1-split", "efg2-split", "fem-p1",
                       "fem-p2")
README_WEAK_PROBLEMS = ("poisson-sine", "cantilever", "plate-hole", "heat", "interface-line",
                        "interface-circle")


def readme_weak(root):
    """The README's "Weak form." section from ``root/galerkin/orders.csv``."""
    from meshless.study import markdown_table, read_table
    rows = read_table(root / "galerkin" / "orders.csv", ["method", "problem", "norm"], ["order"])
    if not rows:
        return None
    O = {(r["method"], r["problem"]): r["order"] for r in rows if r["norm"] == "l2"}
    body = []
    for m in README_WEAK_METHODS:
        cells = [("-" if O.get((m, p)) is None else f"{O[(m, p)]:.2f}")
                 for p in README_WEAK_PROBLEMS]
        if any(c != "-" for c in cells):
            body.append([m] + cells)
    if not body:
        return None
    return ("**Weak form.** L2 convergence orders over three refinements "
            "(`galerkin/orders.csv`):\n\n"
            + markdown_table(["method", *README_WEAK_PROBLEMS], body))


def readme_air(root):
    """The README's "Air on water" section from ``root/galerkin/air_water.csv``."""
    from meshless.study import markdown_table, read_table
    rows = read_table(root / "galerkin" / "air_water.csv", ["method", "n"],
                      ["density_ratio", "err_near", "err_far"])
    if not rows:
        return None
    near = {(r["method"], r["density_ratio"]): r for r in rows}
    names = list(dict.fromkeys(r["method"] for r in rows))
    n = rows[0]["n"] or "48"
    g = lambda r, k: "-" if r is None or r[k] is None else f"{r[k]:.3g}"  # noqa: E731
    body = []
    for m in names:
        a, b = near.get((m, 10.0)), near.get((m, 1000.0))
        body.append([m, g(a, "err_near"), g(a, "err_far"), g(b, "err_near")])
    return (f"**Air on water** (static two-layer hydrostatic pressure, lattice, n = {n}; max "
            "relative error of grad p within 2H of the interface / far from it, "
            "`galerkin/air_water.csv`):\n\n"
            + markdown_table(["method", "ratio 10, near", "ratio 10, far", "ratio 1000, near"],
                             body))


#: this study's sections of the README results block (meshless.report gathers them)
README_SECTIONS = (("Weak form.", readme_weak), ("Air on water", readme_air))
