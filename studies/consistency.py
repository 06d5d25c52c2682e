"""Consistency of particle gradient estimators: error of <f> and <grad f> as h -> 0.

The talk's "Inconsistency of SPH" question, measured. The field

    f = sin(2 pi x)  (1D),  sin(2 pi x) sin(2 pi y)  (2D),  sin(2 pi x) sin(2 pi y) sin(2 pi z)  (3D)

is sampled on particles in the periodic unit box, arranged as a square/cubic lattice, a
perturbed lattice (random displacements of at most 0.2 mean spacings, ``particles.perturbed``)
and a glass (``particles.glass``), with H_i from ``neighbors.adaptive_H`` (cubic spline) in two
regimes:

* ``fixed``: a fixed neighbour number (NGB_FIXED: 6, 32, 80 in 1, 2, 3D) while h -> 0;
* ``growing``: the support shrinking more slowly than the spacing, H ∝ h^(1/2), i.e.
  N_ngb = N0 (h0 / h)^(d/2) with N0 = NGB_FIXED at the coarsest resolution h0 (in 2D N_ngb ∝ 1/h);
  the joint limit H -> 0, N_ngb -> infinity in which SPH becomes consistent.

Estimators (``meshless.estimators``, ``meshless.mls``), errors at the particles:

=================  ==========================================  ==========================================
name               value <f>_i                                 gradient <grad f>_i
=================  ==========================================  ==========================================
``sph``            sum_j V_j f_j W_ij                          eq. 13: sum_j V_j f_j grad W_ij
``sph-diff``       (none)                                      sum_j V_j (f_j - f_i) grad W_ij
``sph-corrected``  Shepard: sum_j V_j f_j W_ij / sum V_j W_ij  L_i (difference form), Bonet & Lok 1999
``lanson-vila``    partition of unity, eq. 16                  Lanson & Vila 2008 / Hopkins 2015 matrix
``mls1``, ``mls2`` MLS of order 1, 2 (nodes = particles, H_i)  MLS derivatives
=================  ==========================================  ==========================================

with V_j = m_j / rho_j, equal masses m = 1/N and rho the SPH density. The error is the relative
RMS over all particles, sqrt(mean_i |q_i - q(x_i)|^2) / sqrt(mean_i |q(x_i)|^2), and h = N^(-1/d).

Grid reference: scikit-fem P1 and P2 Lagrange interpolants of f on ``init_tensor`` meshes of the
unit box (MeshLine / MeshTri / MeshTet) with about as many degrees of freedom as the particle set
(P1: n nodes per side; P2: n - 1 nodes per side rounded to an odd number), h = DOF^(-1/d); the
value and gradient errors are the relative continuous L2 norms computed with the mesh's Gauss
quadrature (the interpolant is exact at the nodes and its gradient is discontinuous there, so
nodal errors would say nothing).

Outputs: ``errors.csv`` (every error), ``orders.csv`` (columns estimator, arrangement, quantity,
neighbours, order, plus dim and ratio_finest = error ratio of the two finest resolutions; order is
the least-squares slope of log error against log h over all resolutions, positive = converging;
neighbours is the fixed number or ``growing``), figures ``gradient_<d>d.png`` and
``value_<d>d.png`` (log-log error vs h, one panel per arrangement and regime, the FEM lines in
every panel). Quick mode: 2D only, n = 32 ... 128 particles per side (about 1e3 to 1.6e4
particles); the full mode adds n = 181 ... 362 in 2D and the 1D and 3D series.
"""
from __future__ import annotations

import math
import time

import numpy as np

DESCRIPTION = "consistency of SPH / partition-of-unity / MLS gradients vs h, fixed and growing neighbours"
VERSION = 1
#: the headline questions this study answers (its headline.json; meshless.report)
ANSWERS = ("consistency_order",)

ARRANGEMENTS = ("lattice", "perturbed", "glass")
ESTIMATORS = ("sph", "sph-diff", "sph-corrected", "lanson-vila", "mls1", "mls2")
FEM = ("fem-p1", "fem-p2")
NGB_FIXED = {1: 6, 2: 32, 3: 80}
PERTURBATION = 0.2
KERNEL = "cubic"
#: particles per side
SIZES_QUICK = {2: (32, 45, 64, 90, 128)}
SIZES_FULL = {1: (64, 128, 256, 512, 1024, 2048, 4096), 2: (32, 45, 64, 90, 128, 181, 256, 362),
              3: (12, 16, 20, 26, 32, 40)}


def sizes(quick: bool) -> dict:
    return SIZES_QUICK if quick else SIZES_FULL


def cases(quick: bool) -> list[dict]:
    """One case per (dim, arrangement, n) holding both neighbour regimes, plus one FEM case per
    (dim, n)."""
    out = []
    for dim, ns in sizes(quick).items():
        for n in ns:
            for arr in ARRANGEMENTS:
                out.append({"kind": "particles", "dim": dim, "arrangement": arr, "n": int(n),
                            "n_coarsest": int(ns[0]), "kernel": KERNEL,
                            "ngb": NGB_FIXED[dim], "seed": 1000 + int(n)})
            out.append({"kind": "fem", "dim": dim, "n": int(n)})
    return out


# ------------------------------------------------------------------ the field

def field(x):
    """f = prod_a sin(2 pi x_a) and its gradient, for (N, dim) positions."""
    s = np.sin(2 * np.pi * x)
    c = np.cos(2 * np.pi * x)
    dim = x.shape[1]
    f = np.prod(s, axis=1)
    g = np.empty_like(x)
    for a in range(dim):
        others = np.prod(np.delete(s, a, axis=1), axis=1) if dim > 1 else 1.0
        g[:, a] = 2 * np.pi * c[:, a] * others
    return f, g


def rel_rms(approx, exact):
    """Relative RMS error sqrt(mean |a - e|^2) / sqrt(mean |e|^2) over the first axis."""
    d = (approx - exact).reshape(len(exact), -1)
    e = exact.reshape(len(exact), -1)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1)) / np.mean(np.sum(e * e, axis=1))))


# ------------------------------------------------------------------ particle sets

def particle_set(arrangement, dim, n, seed):
    """Positions of the given arrangement in the periodic unit box with about n^dim particles."""
    from meshless import particles
    from meshless.geometry import Box
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    if arrangement == "lattice":
        x = particles.lattice(n, box)
    elif arrangement == "perturbed":
        x = particles.perturbed(particles.lattice(n, box), PERTURBATION, box, seed=seed)
    elif arrangement == "glass":
        x = particles.glass(n ** dim, box, seed=seed)
    else:
        raise ValueError(f"arrangement {arrangement!r}: choose one of {ARRANGEMENTS}")
    return x, box


def growing_ngb(ngb0, n, n0, dim):
    """N_ngb = N0 (h0/h)^(d/2) = N0 (n/n0)^(d/2): H ∝ h^(1/2)."""
    return float(ngb0 * (n / n0) ** (dim / 2.0))


def estimate_all(x, box, n_ngb, kernel=KERNEL, which=ESTIMATORS):
    """Relative RMS errors of the estimators' values and gradients of :func:`field` on ``x``.

    Parameters
    ----------
    x : (N, dim) positions in ``box``
    box : Box (periodic unit box)
    n_ngb : neighbour number for ``neighbors.adaptive_H``
    kernel : kernel name
    which : names from ESTIMATORS to compute (default all)

    Returns
    -------
    dict {estimator: {"value": err or None, "gradient": err}}, and the mean H.
    """
    unknown = set(which) - set(ESTIMATORS)
    if unknown:
        raise ValueError(f"unknown estimators {sorted(unknown)}; choose from {ESTIMATORS}")
    from meshless import estimators as E
    from meshless import mls, neighbors
    N, dim = x.shape
    f, g = field(x)
    H = neighbors.adaptive_H(x, n_ngb, box=box, kernel=kernel)
    pl = neighbors.pairs(x, H, box=box)
    m = np.full(N, box.volume / N)
    rho = E.density(pl, m, H, kernel)
    V = m / rho
    res = {}
    if "sph" in which:
        res["sph"] = {"value": rel_rms(E.sph_value(pl, f, V, H, kernel), f),
                      "gradient": rel_rms(E.sph_gradient(pl, f, V, H, kernel, "eq13"), g)}
    if "sph-diff" in which:
        res["sph-diff"] = {"value": None,
                           "gradient": rel_rms(E.sph_gradient(pl, f, V, H, kernel, "difference"), g)}
    if "sph-corrected" in which:
        res["sph-corrected"] = {"value": rel_rms(E.shepard_value(pl, f, V, H, kernel), f),
                                "gradient": rel_rms(E.sph_gradient(pl, f, V, H, kernel, "corrected"), g)}
    if "lanson-vila" in which:
        psi = E.partition_of_unity(pl, H, kernel)
        res["lanson-vila"] = {"value": rel_rms(E.pou_value(pl, f, psi), f),
                              "gradient": rel_rms(E.lanson_vila_gradient(pl, f, psi), g)}
    for order in (1, 2):
        if f"mls{order}" in which:
            sf = mls.shape_functions(x, x, H, order=order, kernel=kernel, derivatives=1, box=box)
            u, du = mls.approximate(sf, f)
            res[f"mls{order}"] = {"value": rel_rms(u, f), "gradient": rel_rms(du, g)}
    return res, float(H.mean())


def fem_errors(dim, n):
    """Relative L2 errors of the P1 and P2 interpolants of f and their gradients (Gauss quadrature)."""
    import skfem
    meshes = {1: skfem.MeshLine, 2: skfem.MeshTri, 3: skfem.MeshTet}
    elems = {1: (skfem.ElementLineP1, skfem.ElementLineP2), 2: (skfem.ElementTriP1, skfem.ElementTriP2),
             3: (skfem.ElementTetP1, skfem.ElementTetP2)}
    out = {}
    for name, elem, nodes in (("fem-p1", elems[dim][0], n), ("fem-p2", elems[dim][1], None)):
        if nodes is None:
            nodes = max(3, n - 1 if (n - 1) % 2 == 1 else n)   # odd: (nodes - 1) / 2 cells of P2
        cells = nodes - 1 if name == "fem-p1" else (nodes - 1) // 2
        t = np.linspace(0.0, 1.0, cells + 1)
        mesh = meshes[dim].init_tensor(*([t] * dim))
        basis = skfem.Basis(mesh, elem(), intorder=4 if name == "fem-p1" else 6)
        u = field(basis.doflocs.T)[0]
        uh = basis.interpolate(u)
        xq = np.asarray(basis.global_coordinates())       # (dim, cells, qp)
        pts = xq.reshape(dim, -1).T
        fq, gq = field(pts)
        w = basis.dx.reshape(-1)
        val = np.asarray(uh).reshape(-1)
        grad = np.asarray(uh.grad).reshape(dim, -1).T
        ev = math.sqrt(np.sum(w * (val - fq) ** 2) / np.sum(w * fq ** 2))
        eg = math.sqrt(np.sum(w * np.sum((grad - gq) ** 2, axis=1)) / np.sum(w * np.sum(gq ** 2, axis=1)))
        ndof = basis.N
        out[name] = {"value": ev, "gradient": eg, "ndof": int(ndof), "h": float(ndof) ** (-1.0 / dim)}
    return out


def run_case(params: dict) -> dict:
    """Errors of every estimator on one particle set, in both neighbour regimes (or the FEM case)."""
    t0 = time.perf_counter()
    dim, n = int(params["dim"]), int(params["n"])
    if params["kind"] == "fem":
        return {"fem": fem_errors(dim, n), "seconds": time.perf_counter() - t0}
    x, box = particle_set(params["arrangement"], dim, n, params["seed"])
    N = x.shape[0]
    out = {"N": N, "h": N ** (-1.0 / dim), "regimes": {}}
    ngb0 = params["ngb"]
    for regime, ngb in (("fixed", ngb0),
                        ("growing", growing_ngb(ngb0, n, params["n_coarsest"], dim))):
        errs, Hmean = estimate_all(x, box, ngb, params["kernel"])
        out["regimes"][regime] = {"n_ngb": ngb, "H": Hmean, "errors": errs}
    out["seconds"] = time.perf_counter() - t0
    return out


# ------------------------------------------------------------------ report

def error_rows(results) -> list[dict]:
    """Flatten the case results into one row per (dim, estimator, arrangement, regime, n, quantity)."""
    rows = []
    for p, r in results:
        dim, n = p["dim"], p["n"]
        if p["kind"] == "fem":
            for est, e in r["fem"].items():
                for q in ("value", "gradient"):
                    rows.append({"dim": dim, "estimator": est, "arrangement": "mesh",
                                 "neighbours": "-", "n": n, "N": e["ndof"], "h": e["h"],
                                 "n_ngb": None, "quantity": q, "error": e[q]})
            continue
        for regime, rr in r["regimes"].items():
            label = str(p["ngb"]) if regime == "fixed" else "growing"
            for est, e in rr["errors"].items():
                for q in ("value", "gradient"):
                    if e[q] is None:
                        continue
                    rows.append({"dim": dim, "estimator": est, "arrangement": p["arrangement"],
                                 "neighbours": label, "n": n, "N": r["N"], "h": r["h"],
                                 "n_ngb": rr["n_ngb"], "quantity": q, "error": e[q]})
    return rows


def order_rows(rows) -> list[dict]:
    """Least-squares orders (slope of log error vs log h) and the finest-pair error ratio."""
    from meshless.metrics import convergence_order
    groups = {}
    for r in rows:
        key = (r["dim"], r["estimator"], r["arrangement"], r["quantity"], r["neighbours"])
        groups.setdefault(key, []).append((r["h"], r["error"]))
    out = []
    for (dim, est, arr, q, ngb), pts in groups.items():
        pts.sort(reverse=True)                      # coarse -> fine
        h = np.array([a for a, _ in pts])
        e = np.array([b for _, b in pts])
        if len(pts) < 2 or np.any(e <= 0):
            continue
        out.append({"estimator": est, "arrangement": arr, "quantity": q, "neighbours": ngb,
                    "order": float(convergence_order(h, e)), "dim": dim,
                    "ratio_finest": float(e[-1] / e[-2])})
    order = {name: k for k, name in enumerate(ESTIMATORS + FEM)}
    out.sort(key=lambda r: (r["dim"], r["quantity"], r["arrangement"], r["neighbours"] == "growing",
                            order.get(r["estimator"], 99)))
    return out


def _figures(rows, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    styles = {"sph": ("C3", "o"), "sph-diff": ("C1", "v"), "sph-corrected": ("C4", "^"),
              "lanson-vila": ("C0", "s"), "mls1": ("C2", "D"), "mls2": ("C5", "P"),
              "fem-p1": ("0.4", None), "fem-p2": ("0.0", None)}
    for dim in sorted({r["dim"] for r in rows}):
        for q in ("gradient", "value"):
            sel = [r for r in rows if r["dim"] == dim and r["quantity"] == q]
            regimes = [lab for lab in dict.fromkeys(r["neighbours"] for r in sel) if lab != "-"]
            regimes.sort(key=lambda s: s == "growing")
            fig, axes = plt.subplots(len(regimes), len(ARRANGEMENTS), figsize=(4.2 * len(ARRANGEMENTS),
                                     3.6 * len(regimes)), squeeze=False, sharex=True, sharey=True)
            for i, reg in enumerate(regimes):
                for j, arr in enumerate(ARRANGEMENTS):
                    ax = axes[i, j]
                    for est in ESTIMATORS + FEM:
                        pts = sorted((r["h"], r["error"]) for r in sel if r["estimator"] == est and
                                     ((r["arrangement"] == arr and r["neighbours"] == reg) or
                                      r["arrangement"] == "mesh"))
                        if not pts:
                            continue
                        c, mk = styles[est]
                        ax.loglog(*zip(*pts), color=c, marker=mk, ms=4,
                                  ls="--" if est.startswith("fem") else "-", label=est)
                    title = f"{arr}, " + (f"{reg} neighbours" if reg != "growing" else "growing N_ngb (H ∝ h^1/2)")
                    ax.set_title(title, fontsize=9)
                    ax.grid(True, which="both", alpha=0.3)
                    if i == len(regimes) - 1:
                        ax.set_xlabel("h = N^(-1/d)")
                    if j == 0:
                        ax.set_ylabel(f"relative L2 error of <{'grad f' if q == 'gradient' else 'f'}>")
            axes[0, 0].legend(fontsize=7, loc="best")
            fig.suptitle(f"{dim}D: error of the {q} of f = prod sin(2 pi x_a)")
            fig.tight_layout()
            fig.savefig(out / f"{q}_{dim}d.png", dpi=110)
            plt.close(fig)


def report(results, out, quick):
    """errors.csv, orders.csv and the log-log figures."""
    from meshless.study import write_headline, write_table
    out.mkdir(parents=True, exist_ok=True)
    rows = error_rows(results)
    write_table(rows, out / "errors", ["dim", "estimator", "arrangement", "neighbours", "n", "N",
                                       "h", "n_ngb", "quantity", "error"])
    orders = order_rows(rows)
    write_table(orders, out / "orders", ["estimator", "arrangement", "quantity", "neighbours",
                                         "order", "dim", "ratio_finest"])
    write_headline(out, headline(orders))
    _figures(rows, out)


#: the estimator behind each scheme's gradients (the headline contract): the SPH family uses
#: the kernel-gradient sum of eq. 13, mfm the Lanson-Vila matrix, efg MLS order 1
SCHEME_ESTIMATOR = {"ssph": "sph", "ssph-ac": "sph", "disph": "sph", "ydisph": "sph", "ve": "sph",
                    "spsph": "sph", "mfm": "lanson-vila", "efg": "mls1"}


def estimator_of(scheme):
    """The estimator behind a scheme's gradients: :data:`SCHEME_ESTIMATOR`, else ``"sph"`` for
    any other member of the (Z, y) family (a scheme a user registered), else None."""
    if scheme in SCHEME_ESTIMATOR:
        return SCHEME_ESTIMATOR[scheme]
    from meshless.hydro import SCHEMES
    from meshless.hydro.sph.schemes import ZYScheme
    cls = SCHEMES.get(scheme)
    return "sph" if isinstance(cls, type) and issubclass(cls, ZYScheme) else None


def headline(orders) -> dict:
    """``consistency_order``: per scheme, the least-squares order of its estimator's gradient
    error on the 2D glass at the fixed neighbour number (``orders.md``; higher is better)."""
    dim = 2 if any(r["dim"] == 2 for r in orders) else min((r["dim"] for r in orders), default=2)
    got = {r["estimator"]: r["order"] for r in orders
           if r["dim"] == dim and r["quantity"] == "gradient" and r["arrangement"] == "glass"
           and r["neighbours"] == str(NGB_FIXED[dim])}
    return {"consistency_order": {
        "label": "gradient consistency order", "table": "orders.md", "better": "higher",
        "values": {s: got.get(estimator_of(s)) for s in _schemes()}}}


def _schemes():
    from meshless.hydro import SCHEMES
    return list(SCHEMES)


# ------------------------------------------------------------------ report and README sections

def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "Relative L2 error of each estimator of f = prod sin(2 pi x_a) and of its gradient "
        "against h, at a fixed neighbour number and with a growing one (H ∝ h^1/2).",
        ("table", "orders", "Least-squares order of the error against h per estimator, "
                            "arrangement and neighbour regime; ratio_finest: error at the "
                            "finest over the next-finest resolution."),
        ("figure", "gradient_2d.png", "Gradient error against h in 2D."),
        ("table", "errors", "Every measured error.")])


#: the estimators of the README's "Consistent?" table, in its row order
README_ESTIMATORS = ("sph", "sph-diff", "sph-corrected", "lanson-vila", "mls1", "mls2")


def readme_consistency(root):
    """The README's "Consistent?" section from ``root/consistency/orders.csv`` (None when
    absent or when an estimator's fixed-neighbour row is missing)."""
    from meshless.study import markdown_table, read_table
    rows = read_table(root / "consistency" / "orders.csv",
                      ["estimator", "arrangement", "neighbours", "quantity", "dim"],
                      ["order", "ratio_finest"])
    if not rows:
        return None
    sel = [r for r in rows if r["dim"] == "2" and r["quantity"] == "gradient"]
    get = {(r["estimator"], r["arrangement"], r["neighbours"]): r for r in sel}
    f2 = lambda v: "-" if v is None else f"{v:.2f}"   # noqa: E731
    body = []
    for e in README_ESTIMATORS:
        fx, gr = get.get((e, "glass", "32")), get.get((e, "glass", "growing"))
        if fx is None:
            return None
        body.append([e, f2(fx["order"]), f2(fx["ratio_finest"]),
                     f2(gr["order"]) if gr else "-"])
    for e in FEM:
        r = get.get((e, "mesh", "-"))
        if r is not None:
            body.append([f"{e} (mesh, same DOF)", f2(r["order"]), f2(r["ratio_finest"]), "-"])
    return ("**Consistent?** Gradient of sin(2 pi x) sin(2 pi y) on a 2D glass, n = 32..128 per "
            "side (`consistency/orders.csv`; order = least-squares slope of the error against h, "
            "ratio = error at the finest over the next-finest resolution):\n\n"
            + markdown_table(["estimator", "order, 32 neighbours", "finest ratio",
                              "order, growing neighbours"], body))


#: this study's sections of the README results block (meshless.report gathers them)
README_SECTIONS = (("Consistent?", readme_consistency),)
