"""Shock tubes: L1 error vs resolution for every registered scheme, with the exact solution.

Sod (1978) and Toro (2009) test 3 in 1D (the full mode adds the 2D Sod tube) for every scheme
of ``meshless.hydro.SCHEMES`` (in that order); the L1 errors of rho, v and p against the exact
Riemann solution (``meshless.reference.riemann``) over the particles away from the boundaries
(``docs/problems.md``), fitted orders with h = 1/n, and profile figures with the exact solution
drawn; also the strong-shock table (Toro 3 at n = 400 per neighbour number, ydisph's alpha
scan), a sound wave's convergence and the Noh implosion. Tables: ``l1.csv`` (scheme, problem,
n, quantity, l1), ``orders.csv`` (scheme, problem, quantity, order, config, n_min, n_max),
``strong.csv``, ``alpha.csv``, ``soundwave*.csv``, ``noh.csv`` and ``failed.csv`` (the cases a
scheme broke down on or refused: status, t_fail, particle, quantity, error). Shock-capturing
SPH is at best first order at discontinuities (REFERENCES.md): the orders measure how close
each scheme comes.
"""
from __future__ import annotations

import time

import numpy as np

from meshless.study import load_helper

DESCRIPTION = "Sod and Toro-3 shock tubes: L1 error vs N for every scheme, orders, profiles, strong-shock alpha table"
#: 3: efg's 2D default takes the geometric-volume coupling (stop 34)
VERSION = 3
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("strong_shock_l1",)

_flows = load_helper(__file__, "_flows")
#: every scheme of the engine, in table order (new schemes join by name; studies/_flows.py)
SCHEMES = _flows.schemes()
warm_up = _flows.warm_up
#: the strong-shock table: Toro test 3 at n = 400, every scheme at these neighbour numbers, and
#: ydisph's y = p^alpha for these alpha (talk: "somewhat better treatment for strong shocks")
STRONG_N = 400
STRONG_NEIGHBOURS = (4, 5, 8, 10)          # full mode
STRONG_NEIGHBOURS_QUICK = (5, 8)
ALPHAS = (1.0, 0.7, 0.5, 0.3, 0.2, 0.1, 0.05)
#: the smooth-flow convergence test (problems.soundwave, amplitude 1e-6, t = 1): every scheme,
#: resolutions per dimension (quick / full)
SOUND_QUICK = {1: (32, 64, 128), 2: (16, 32)}
SOUND_FULL = {1: (32, 64, 128, 256, 512), 2: (16, 32, 64, 128)}
#: Noh (1987) implosion (problems.noh, gamma 5/3, t = 0.6): particles per unit length
NOH_QUICK = {1: (100,)}
NOH_FULL = {1: (100, 200, 400), 2: (30, 60)}
#: the failure row: schemes with their own support run at SPH's 1D neighbour number
SPH_SUPPORT_FAILURES = {"efg": 8.0}
QUANTITIES = ("rho", "v", "p")
#: columns of ``failed.csv``: the case, then its record (meshless.study.failure_record)
FAILED_COLUMNS = ["test", "problem", "dim", "n", "scheme", "neighbours", "alpha", "status",
                  "t_fail", "particle", "quantity", "error"]
#: (problem, dim) -> resolutions n (particles per tube in 1D, layers along x in 2D)
SIZES_QUICK = {("sod", 1): (200, 400, 800, 1600), ("strong_shock", 1): (100, 200, 400)}
SIZES_FULL = {("sod", 1): (200, 400, 800, 1600, 3200, 6400),
              ("strong_shock", 1): (200, 400, 800, 1600, 3200),
              ("sod", 2): (100, 200, 400)}
#: the resolution whose profile is drawn
PROFILE_N = {("sod", 1): 800, ("strong_shock", 1): 400, ("sod", 2): 200}
#: (kernel, neighbours) configurations per (problem, dim); (None, None) = the library default
#: (``hydro.defaults``, what ``meshless run`` uses: the quintic at 6 neighbours, H = 3 dx, for
#: the SPH family in 1D; docs/defaults.md). The 1D cubic spline at 5 neighbours (H = 2.5 dx, the classic
#: eta = 1.25) has a lattice-sum density bias dx sum_j W(j dx) - 1 = +2.6e-3 that does not fall
#: with N (the fixed-neighbour-number inconsistency) and flattens the L1 curve; the cubic at
#: H = 4 dx and the quintic at H = 3.5 dx have (almost) none. See docs/problems.md.
DEFAULT = (None, None)
CONFIGS_QUICK = {("sod", 1): (DEFAULT,), ("strong_shock", 1): (DEFAULT,), ("sod", 2): (DEFAULT,)}
CONFIGS_FULL = {("sod", 1): (DEFAULT, ("cubic", 5.0), ("cubic", 8.0), ("quintic", 7.0)),
                ("strong_shock", 1): (DEFAULT, ("cubic", 5.0), ("cubic", 8.0), ("quintic", 7.0)),
                ("sod", 2): (DEFAULT,)}


def config_label(kernel, neighbours):
    """``"default"`` or ``"KERNEL/NEIGHBOURS"``."""
    if kernel is None and neighbours is None:
        return "default"
    return f"{kernel or 'default'}/{'default' if neighbours is None else f'{neighbours:g}'}"


def cases(quick: bool) -> list[dict]:
    """One case per (problem, dim, configuration, n, scheme), plus the strong-shock table:
    Toro test 3 at n = 400 for every scheme at 4, 5, 8 and 10 neighbours (schemes with their
    own support, like efg, at their default only) and ydisph for every alpha of ``ALPHAS``."""
    from meshless.hydro import SCHEMES as registered
    sizes = SIZES_QUICK if quick else SIZES_FULL
    configs = CONFIGS_QUICK if quick else CONFIGS_FULL
    out = []
    for (problem, dim), ns in sizes.items():
        for kernel, neighbours in configs.get((problem, dim), (DEFAULT,)):
            for n in ns:
                for scheme in SCHEMES:
                    if neighbours is not None and not registered[scheme].adaptive_h:
                        continue          # a scheme with its own support runs its default only
                    out.append({"problem": problem, "dim": dim, "n": int(n), "scheme": scheme,
                                "kernel": kernel, "neighbours": neighbours})
    for dim, ns in (SOUND_QUICK if quick else SOUND_FULL).items():
        for n in ns:
            for scheme in SCHEMES:
                out.append({"test": "soundwave", "problem": "soundwave", "dim": dim, "n": int(n),
                            "scheme": scheme})
    for dim, ns in (NOH_QUICK if quick else NOH_FULL).items():
        for n in ns:
            for scheme in SCHEMES:
                out.append({"test": "noh", "problem": "noh", "dim": dim, "n": int(n),
                            "scheme": scheme})
    for scheme, nb in SPH_SUPPORT_FAILURES.items():
        if scheme in SCHEMES:
            out.append({"problem": "sod", "dim": 1, "n": 400, "scheme": scheme, "kernel": None,
                        "neighbours": nb, "test": "sph_support"})
    for scheme in SCHEMES:
        nbs = (STRONG_NEIGHBOURS_QUICK if quick else STRONG_NEIGHBOURS) \
            if registered[scheme].adaptive_h else (None,)
        if nbs != (None,) and default_neighbours_1d(scheme) not in nbs:
            # the headline quotes each scheme at its own default (mfm: 4)
            nbs = tuple(sorted(nbs + (int(default_neighbours_1d(scheme)),)))
        alphas = ALPHAS if scheme == "ydisph" else (None,)
        for alpha in alphas:
            for nb in nbs:
                out.append({"test": "strong", "problem": "strong_shock", "dim": 1,
                            "n": STRONG_N, "scheme": scheme, "neighbours": nb, "alpha": alpha})
    return out


def run_problem(problem, scheme, kernel=None, neighbours=None, t_end=None):
    """``meshless.hydro.run`` with only the options that are set (None: the engine default);
    a failure raises ``_flows.CaseFailed`` carrying the case's record."""
    kw = {}
    if kernel is not None:
        kw["kernel"] = kernel
    if neighbours is not None:
        kw["neighbours"] = neighbours
    if t_end is not None:
        kw["t_end"] = t_end
    return _flows.run(problem, scheme, **kw)


def tube_profile(problem, state, t, max_points=4000):
    """Positions, fields and exact values of the first tube copy, sorted along x (for plots)."""
    from meshless.problems import state_arrays
    s = state_arrays(state)
    x = problem.box.wrap(s["x"])
    mirror = problem.params.get("mirror_plane")
    keep = np.ones(x.shape[0], bool) if mirror is None else x[:, 0] <= mirror
    if problem.fixed is not None:
        keep &= ~problem.fixed
    idx = np.flatnonzero(keep)
    idx = idx[np.argsort(x[idx, 0], kind="stable")]
    if idx.size > max_points:
        idx = idx[np.linspace(0, idx.size - 1, max_points).astype(int)]
    xs = x[idx, 0]
    ref = problem.reference(x[idx], t)
    grid = np.linspace(xs.min(), xs.max(), 2000)
    gx = np.zeros((grid.size, problem.dim))
    gx[:, 0] = grid
    if problem.dim > 1:
        gx[:, 1:] = x[idx[0], 1:]
    gref = problem.reference(gx, t)
    g1 = problem.gamma - 1.0
    return {"x": xs, "rho": s["rho"][idx], "v": s["v"][idx, 0], "p": s["p"][idx],
            "u": s["u"][idx], "x_exact": grid, "rho_exact": gref["rho"],
            "v_exact": gref["v"][:, 0], "p_exact": gref["p"],
            "u_exact": gref["p"] / (g1 * np.maximum(gref["rho"], 1e-300)),
            "rho_ref_at_particles": ref["rho"]}


def run_strong(params: dict) -> dict:
    """Toro test 3: L1 errors, the maximum of the scheme's density m/V and of the SPH mass
    density sum_j m_j W_ij (the two differ for DISPH: docs/hydro.md, "Strong shocks")."""
    import warnings

    from meshless import neighbors, problems
    from meshless.kernels import get as kernel
    prob = problems.get("strong_shock", dim=1, n=params["n"])
    warm_up(params["scheme"], 1)
    kw = {}
    if params.get("neighbours") is not None:
        kw["neighbours"] = params["neighbours"]
    if params.get("alpha") is not None:
        kw["alpha"] = params["alpha"]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = _flows.run(prob, params["scheme"], **kw)
    cpu = time.perf_counter() - t0
    st = res.state
    pl = neighbors.pairs(st.x, st.H, box=prob.box, mode="gather")
    rows = pl.rows()
    rho_mass = np.bincount(rows, weights=st.m[pl.indices] * kernel(res.info["kernel"], 1).w(
        pl.r, st.H[rows]), minlength=st.n)
    err = prob.errors(st, prob.t_end)
    return {"l1": {q: err[q] for q in QUANTITIES}, "rho_max": float(st.rho.max()),
            "rho_mass_max": float(rho_mass.max()), "rho_exact_max": 6.0 if prob.gamma == 1.4 else
            None, "neighbours": float(res.info["neighbours"]), "steps": int(res.steps),
            "cpu_s": cpu}


def run_soundwave(params: dict) -> dict:
    """Sound wave (amplitude 1e-6, one period): L1(v)/A and L1(rho)/A at t = 1."""
    from meshless import problems
    prob = problems.get("soundwave", dim=params["dim"], n=params["n"])
    warm_up(params["scheme"], params["dim"])
    t0 = time.perf_counter()
    res = _flows.run(prob, params["scheme"])
    cpu = time.perf_counter() - t0
    m = prob.measure(res.state, prob.t_end)
    return {"l1_v_rel": m["l1_v_rel"], "l1_rho_rel": m["l1_rho_rel"], "steps": int(res.steps),
            "cpu_s": cpu, "n_particles": prob.n_particles}


def run_noh(params: dict) -> dict:
    """Noh implosion: L1 errors in Spheral's window, post-shock mean density (exact 4 planar,
    16 cylindrical) and the wall-heating density at the centre."""
    from meshless import problems
    prob = problems.get("noh", dim=params["dim"], n=params["n"])
    warm_up(params["scheme"], params["dim"])
    t0 = time.perf_counter()
    res = _flows.run(prob, params["scheme"])
    cpu = time.perf_counter() - t0
    m = prob.measure(res.state, prob.t_end)
    return {"l1_rho": m["l1_rho"], "post_shock_rho": m["post_shock_rho"],
            "center_rho": m["center_rho"], "steps": int(res.steps), "cpu_s": cpu,
            "n_particles": prob.n_particles}


def soundwave_tables(results, out):
    """``soundwave.csv`` (scheme, dim, n, L1(v)/A) and ``soundwave_orders.csv``."""
    from meshless.metrics import convergence_order
    from meshless.study import write_table
    rows = [{"scheme": p["scheme"], "dim": p["dim"], "n": p["n"], "l1_v_rel": r["l1_v_rel"],
             "l1_rho_rel": r["l1_rho_rel"]} for p, r in results]
    write_table(rows, out / "soundwave", ["scheme", "dim", "n", "l1_v_rel", "l1_rho_rel"])
    orders = []
    for scheme in SCHEMES:
        row = {"scheme": scheme}
        for dim in (1, 2, 3):
            pts = sorted((r["n"], r["l1_v_rel"]) for r in rows
                         if r["scheme"] == scheme and r["dim"] == dim)
            if len(pts) >= 2:
                n, e = np.array(pts, float).T
                row[f"order {dim}D"] = convergence_order(1.0 / n, e)
                row[f"n {dim}D"] = f"{int(n.min())}-{int(n.max())}"
        if len(row) > 1:
            orders.append(row)
    cols = ["scheme"] + [c for d in (1, 2, 3) for c in (f"order {d}D", f"n {d}D")
                         if any(c in r for r in orders)]
    write_table(orders, out / "soundwave_orders", cols)


def run_case(params: dict) -> dict:
    """One case; a scheme that breaks down on it (the engine's Breakdown: negative energy or
    volume, time-step collapse, ...) or refuses it at set-up is a measured result, the record
    of :func:`meshless.study.failure_record` (``status`` "failed" or "unsupported", ``t_fail``,
    ``error``, ``particle``, ``quantity``), listed in ``failed.csv``, not a crashed case."""
    try:
        return _run_case(params)
    except _flows.CaseFailed as fail:
        return fail.record
    except _flows.FAILURES as exc:      # a measure refusing the final state
        return _flows.failure_record(exc, "failed", t=params.get("t_end"))


def _run_case(params: dict) -> dict:
    """Run one shock tube with one scheme; L1 errors at t_end (and the profile when drawn)."""
    from meshless import problems
    if params.get("test") == "strong":
        return run_strong(params)
    if params.get("test") == "soundwave":
        return run_soundwave(params)
    if params.get("test") == "noh":
        return run_noh(params)
    prob = problems.get(params["problem"], dim=params["dim"], n=params["n"])
    warm_up(params["scheme"], params["dim"])
    t0 = time.perf_counter()
    res = run_problem(prob, params["scheme"], params.get("kernel"), params.get("neighbours"),
                      prob.t_end)
    cpu = time.perf_counter() - t0
    err = prob.errors(res.state, prob.t_end)
    out = {"l1": {q: err[q] for q in QUANTITIES}, "steps": int(res.steps), "cpu_s": cpu,
           "n_particles": prob.n_particles, "t_end": prob.t_end}
    if PROFILE_N.get((params["problem"], params["dim"])) == params["n"]:
        out["profile"] = tube_profile(prob, res.state, prob.t_end)
    return out


def _config(p):
    return config_label(p.get("kernel"), p.get("neighbours"))


def orders(results) -> list[dict]:
    """Least-squares order of L1 vs h = 1/n per (scheme, problem, dim, config, quantity)."""
    from meshless.metrics import convergence_order
    groups = {}
    for p, r in results:
        key = (p["scheme"], p["problem"], p["dim"], _config(p))
        groups.setdefault(key, []).append((p["n"], r["l1"]))
    rows = []
    for (scheme, problem, dim, config), vals in groups.items():
        vals.sort(key=lambda v: v[0])
        if len(vals) < 2:
            continue
        n = np.array([v[0] for v in vals], float)
        for q in QUANTITIES:
            e = np.array([v[1][q] for v in vals], float)
            rows.append({"scheme": scheme, "problem": _label(problem, dim), "quantity": q,
                         "order": convergence_order(1.0 / n, e), "config": config,
                         "n_min": int(n.min()), "n_max": int(n.max())})
    return rows


def _label(problem, dim):
    return problem if dim == 1 else f"{problem}_{dim}d"


def strong_tables(results, out):
    """``strong.csv``: Toro test 3 per scheme and neighbour number (max density of the scheme
    and of the mass sum against 1.5x the exact 6); ``alpha.csv``: ydisph's alpha scan."""
    from meshless.study import write_table
    rows = []
    for p, r in results:
        rows.append({"scheme": p["scheme"], "alpha": p.get("alpha"),
                     "neighbours": r["neighbours"], "l1_rho": r["l1"]["rho"],
                     "rho_max": r["rho_max"], "rho_mass_max": r["rho_mass_max"],
                     "spike": r["rho_max"] > 1.5 * 6.0})
    write_table([r for r in rows if r["alpha"] is None or r["scheme"] != "ydisph"
                 or r["alpha"] == 0.5], out / "strong",
                ["scheme", "neighbours", "l1_rho", "rho_max", "rho_mass_max", "spike"])
    alpha = [r for r in rows if r["scheme"] == "ydisph"]
    table = {}
    for r in alpha:
        row = table.setdefault(r["alpha"], {"alpha": r["alpha"]})
        nb = f"{r['neighbours']:g}"
        row[f"L1 @{nb}"] = r["l1_rho"]
        row[f"max rho @{nb}"] = r["rho_max"]
    nbs = sorted({r["neighbours"] for r in alpha})
    cols = ["alpha"] + [f"L1 @{n:g}" for n in nbs] + [f"max rho @{n:g}" for n in nbs]
    write_table(sorted(table.values(), key=lambda r: -r["alpha"]), out / "alpha", cols)
    return rows


def report(results, out, quick):
    """``l1.csv`` (engine-default configuration), ``l1_configs.csv`` (every configuration),
    ``orders.csv``, ``cost.csv``, ``strong.csv``, ``alpha.csv``, L1-vs-n figures and profile
    figures."""
    import matplotlib.pyplot as plt

    from meshless.study import case_outcome, write_headline, write_table
    out.mkdir(parents=True, exist_ok=True)
    failed = [(p, case_outcome(r)) for p, r in results if case_outcome(r)["status"] != "ok"]
    write_table([{"test": p.get("test", "tube"), "problem": p["problem"], "dim": p["dim"],
                  "n": p["n"], "scheme": p["scheme"], "neighbours": p.get("neighbours"),
                  "alpha": p.get("alpha"), **o} for p, o in failed],
                out / "failed", FAILED_COLUMNS)
    results = [(p, r) for p, r in results if case_outcome(r)["status"] == "ok"]
    strong = [(p, r) for p, r in results if p.get("test") == "strong"]
    sound = [(p, r) for p, r in results if p.get("test") == "soundwave"]
    noh = [(p, r) for p, r in results if p.get("test") == "noh"]
    write_table([{"scheme": p["scheme"], "dim": p["dim"], "n": p["n"], "l1_rho": r["l1_rho"],
                  "post_shock_rho": r["post_shock_rho"], "exact": 4.0 if p["dim"] == 1 else
                  (16.0 if p["dim"] == 2 else 64.0), "center_rho": r["center_rho"]}
                 for p, r in noh], out / "noh",
                ["scheme", "dim", "n", "l1_rho", "post_shock_rho", "exact", "center_rho"])
    results = [(p, r) for p, r in results if p.get("test") in (None, "tube")]
    if strong:
        strong_tables(strong, out)
    if sound:
        soundwave_tables(sound, out)
    write_headline(out, headline(strong))
    rows = [{"scheme": p["scheme"], "problem": _label(p["problem"], p["dim"]), "n": p["n"],
             "quantity": q, "l1": r["l1"][q], "config": _config(p)}
            for p, r in results for q in QUANTITIES]
    write_table([r for r in rows if r["config"] == "default"], out / "l1",
                ["scheme", "problem", "n", "quantity", "l1"])
    write_table(rows, out / "l1_configs", ["scheme", "problem", "n", "quantity", "l1", "config"])
    write_table(orders(results), out / "orders",
                ["scheme", "problem", "quantity", "order", "config", "n_min", "n_max"])
    write_table([{"scheme": p["scheme"], "problem": _label(p["problem"], p["dim"]),
                  "config": _config(p), "n": p["n"], "steps": r["steps"], "cpu_s": r["cpu_s"]}
                 for p, r in results],
                out / "cost", ["scheme", "problem", "config", "n", "steps", "cpu_s"])

    labels = sorted({(_label(p["problem"], p["dim"]), _config(p)) for p, _ in results})
    for lab, config in labels:
        sub = [(p, r) for p, r in results
               if _label(p["problem"], p["dim"]) == lab and _config(p) == config]
        if config != "default":
            lab = f"{lab}_{config.replace('/', '')}"
        fig, axes = plt.subplots(1, 3, figsize=(13, 4))
        for ax, q in zip(axes, QUANTITIES):
            for scheme in SCHEMES:
                pts = sorted((p["n"], r["l1"][q]) for p, r in sub if p["scheme"] == scheme)
                if pts:
                    ax.loglog(*zip(*pts), "o-", label=scheme)
            ns = np.array(sorted({p["n"] for p, _ in sub}), float)
            if ns.size:
                ref = min(r["l1"][q] for p, r in sub if p["n"] == ns[0])
                ax.loglog(ns, ref * ns[0] / ns, "k:", label="order 1")
            ax.set_xlabel("n (particles per tube)")
            ax.set_ylabel(f"L1({q})")
            ax.set_title(f"{lab}: {q}")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / f"l1_{lab}.png", dpi=110)
        plt.close(fig)

        prof = [(p, r) for p, r in sub if "profile" in r]
        if not prof:
            continue
        fig, axes = plt.subplots(2, 2, figsize=(11, 8))
        for ax, q in zip(axes.ravel(), ("rho", "v", "p", "u")):
            pr0 = prof[0][1]["profile"]
            ax.plot(pr0["x_exact"], pr0[f"{q}_exact"], "k-", lw=1.2, label="exact", zorder=5)
            for p, r in prof:
                pr = r["profile"]
                ax.plot(pr["x"], pr[q], ".", ms=2.5, label=f'{p["scheme"]} (n={p["n"]})')
            ax.set_xlabel("x")
            ax.set_ylabel(q)
        axes[0, 0].legend(fontsize=8, markerscale=4)
        fig.suptitle(f"{lab} at t = {prof[0][1]['t_end']:g}")
        fig.tight_layout()
        fig.savefig(out / f"profile_{lab}.png", dpi=110)
        plt.close(fig)


def default_neighbours_1d(scheme):
    """The 1D neighbour number ``meshless.hydro.run`` uses for ``scheme`` when none is given."""
    from meshless.hydro import defaults
    return float(defaults(scheme, 1)["neighbours"])


def headline(strong) -> dict:
    """``strong_shock_l1``: L1(rho) of Toro test 3 at n = 400 (``strong.md``) at each scheme's
    default neighbour number (and ydisph at its default alpha); lower is better. A scheme whose
    default is not among the table's neighbour numbers gets null."""
    from meshless.hydro import SCHEMES as registered
    vals = {}
    for scheme in SCHEMES:
        want = default_neighbours_1d(scheme)
        alpha = registered[scheme].defaults.get("alpha") if scheme == "ydisph" else None
        for p, r in strong:
            if p["scheme"] != scheme or p.get("alpha") != alpha or p["n"] != STRONG_N:
                continue
            if abs(float(r["neighbours"]) - want) <= 1e-9 * want:
                vals[scheme] = r["l1"]["rho"]
    return {"strong_shock_l1": {"label": f"strong-shock L1(rho), Toro 3, n = {STRONG_N}",
                                "table": "strong.md", "better": "lower",
                                "values": {s: vals.get(s) for s in SCHEMES}}}


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    figs = [("figure", f.name, None) for f in sorted(out.glob("l1_*.png"))] \
        + [("figure", f.name, None) for f in sorted(out.glob("profile_*.png"))]
    return section(out, [
        "Shock tubes against the exact Riemann solution: L1 errors away from the boundaries, "
        "fitted orders with h = 1/n, the strong shock (Toro test 3) per neighbour number, a "
        "sound wave's convergence and the Noh implosion.",
        ("table", "orders", "Order of L1 against h per scheme, problem, quantity and "
                            "configuration."),
        ("table", "l1", "L1 errors at the engine's default configuration."), *figs,
        ("table", "strong", "Toro test 3 at n = 400: the scheme's density maximum and the "
                            "mass sum's, against 1.5x the exact 6 (a spike)."),
        ("table", "alpha", "ydisph's y = p^alpha scan."),
        ("table", "soundwave_orders", "Sound wave: the order of L1(v)/A."),
        ("table", "soundwave", None),
        ("table", "noh", "Noh implosion: L1, post-shock density against the exact one, the "
                         "wall-heating density at the centre."),
        ("table", "failed", "Cases a scheme broke down on (time, particle, quantity) or "
                            "refused."),
        ("table", "l1_configs", "L1 at every configuration."),
        ("table", "cost", None)])
