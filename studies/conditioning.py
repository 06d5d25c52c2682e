"""Does the implicit volume element work? Conditioning of sum_j V_j W_ij = 1 (talk eqs. 9, 12).

The talk's answer is "NO": the system K V = 1, K_ij = W(r_ij, H), is ill-conditioned when the
kernel's Fourier transform has zeros (a plane wave at a zero is invisible to K), and on an
irregular set even kernels with positive transforms give a poor system. This study measures it:
for every kernel, arrangement (lattice, perturbed lattice, glass) and support H (in units of the
mean spacing dx), it solves K V = 1 with scipy.sparse (:func:`meshless.hydro.implicit_volume`)
and records

* ``cond``: the 2-norm condition number of K (dense SVD at these sizes);
* ``negative_fraction``: the fraction of particles with V_i <= 0 (unphysical volumes);
* ``volume_rms``: rms of V_i / (box volume / N) - 1, the error against the true volume;
* ``ft_min``: the smallest value of the kernel's transform W^(k) H^0 over k H < 60, i.e. whether
  W^ has zeros or goes negative (B-splines) or stays positive (Wendland in 3D).

Tables: ``conditioning.csv`` (dim, kernel, arrangement, H_over_dx, cond, negative_fraction,
volume_rms, ft_min). Figure: cond against H/dx per kernel, one panel per dim and arrangement.
"""
from __future__ import annotations

import numpy as np

DESCRIPTION = "implicit volume element sum_j V_j W_ij = 1: condition number, negative volumes"
VERSION = 1

KERNELS = ("cubic", "quintic", "wendland_c2", "wendland_c4")
ARRANGEMENTS = ("lattice", "perturbed", "glass")


def _ratios(dim, quick):
    if dim == 1:
        return (1.5, 2.0, 2.5, 3.0, 3.5, 4.0) if quick else tuple(np.round(np.arange(1.25, 6.01, 0.25), 2))
    return (1.5, 2.0, 2.5, 3.0) if quick else tuple(np.round(np.arange(1.25, 4.01, 0.25), 2))


def cases(quick=True):
    out = []
    for dim, n in ((1, 200), (2, 32)) if quick else ((1, 400), (2, 40), (3, 12)):
        for kernel in KERNELS:
            for arrangement in ARRANGEMENTS:
                for ratio in _ratios(dim, quick):
                    out.append({"dim": dim, "n": n, "kernel": kernel, "arrangement": arrangement,
                                "H_over_dx": float(ratio), "seed": 1})
    return out


def particle_set(dim, n, arrangement, seed):
    """(x, box, dx) for n particles per side in the periodic unit box."""
    from meshless import particles
    from meshless.geometry import Box

    box = Box(np.zeros(dim), np.ones(dim), periodic=True)
    if arrangement == "glass":
        x = particles.glass(n ** dim, box, seed=seed)
    else:
        x = particles.lattice(n, box)
        if arrangement == "perturbed":
            x = particles.perturbed(x, 0.1, box, seed=seed)
    return x, box, 1.0 / n


def run_case(params):
    from meshless import kernels
    from meshless.hydro import implicit_volume

    x, box, dx = particle_set(params["dim"], params["n"], params["arrangement"], params["seed"])
    H = params["H_over_dx"] * dx
    iv = implicit_volume(x, H, box=box, kernel=params["kernel"], method="dense")
    V_true = box.volume / x.shape[0]
    k = np.linspace(0, 60, 1201) / H
    ft = kernels.get(params["kernel"], params["dim"]).fourier(k, H)
    return {"cond": float(iv.cond), "negative_fraction": iv.negative / x.shape[0],
            "volume_rms": float(np.sqrt(np.mean((iv.V / V_true - 1.0) ** 2))),
            "residual": float(iv.residual), "ft_min": float(ft.min()), "N": int(x.shape[0])}


def report(results, out, quick):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from meshless.study import write_table

    rows = [{**{k: p[k] for k in ("dim", "kernel", "arrangement", "H_over_dx")},
             **{k: r[k] for k in ("cond", "negative_fraction", "volume_rms", "ft_min")}}
            for p, r in results]
    write_table(rows, out / "conditioning",
                ["dim", "kernel", "arrangement", "H_over_dx", "cond", "negative_fraction",
                 "volume_rms", "ft_min"])
    dims = sorted({r["dim"] for r in rows})
    fig, axes = plt.subplots(len(dims), len(ARRANGEMENTS), figsize=(4.2 * len(ARRANGEMENTS), 3.4 * len(dims)),
                             squeeze=False, sharey=True)
    for a, dim in enumerate(dims):
        for b, arr in enumerate(ARRANGEMENTS):
            ax = axes[a, b]
            for kernel in KERNELS:
                sel = sorted((r["H_over_dx"], r["cond"]) for r in rows
                             if r["dim"] == dim and r["arrangement"] == arr and r["kernel"] == kernel)
                if sel:
                    h, c = zip(*sel)
                    ax.semilogy(h, np.minimum(c, 1e17), "o-", ms=3, label=kernel)
            ax.set_title(f"{dim}D {arr}")
            ax.set_xlabel("H / dx")
            ax.grid(True, which="both", alpha=0.3)
        axes[a, 0].set_ylabel("cond(K), K_ij = W(r_ij, H)")
    next(ax for ax in axes.flat if ax.lines or ax is axes.flat[-1]).legend(fontsize=8)
    fig.suptitle("Implicit volume element sum_j V_j W_ij = 1: condition number")
    fig.tight_layout()
    fig.savefig(out / "conditioning.png", dpi=110)
    plt.close(fig)


def report_section(out) -> str:
    """This study's section of ``meshless report`` (the study protocol's hook)."""
    from meshless.study import report_section as section
    return section(out, [
        "The implicit volume element sum_j V_j W_ij = 1 solved directly on lattices, perturbed "
        "lattices and glasses: the condition number of K_ij = W(r_ij, H), the fraction of "
        "negative volumes, the rms volume error and the minimum of the kernel's Fourier "
        "transform.",
        ("table", "conditioning", None),
        ("figure", "conditioning.png", "cond(K) against H/dx per kernel and arrangement.")])


def _cond(v):
    if v >= 1e3:
        m, e = f"{v:.1e}".split("e")
        return f"{m}e{int(e)}"
    return f"{v:.0f}"


#: the README's rows: (label, dim, arrangement, H/dx)
README_SETS = (("1D lattice, H = 4 dx", "1", "lattice", 4.0),
               ("2D lattice, H = 3 dx", "2", "lattice", 3.0),
               ("2D glass, H = 3 dx", "2", "glass", 3.0))


def readme_conditioning(root):
    """The README's "Does the implicit volume element work?" section from
    ``root/conditioning/conditioning.csv`` (None when absent or incomplete)."""
    from meshless.study import markdown_table, read_table
    rows = read_table(root / "conditioning" / "conditioning.csv",
                      ["dim", "arrangement", "kernel"],
                      ["H_over_dx", "cond", "negative_fraction"])
    if not rows:
        return None
    get = {(r["dim"], r["arrangement"], r["H_over_dx"], r["kernel"]): r for r in rows}
    body = []
    for label, dim, arr, ratio in README_SETS:
        cells = []
        for j, k in enumerate(KERNELS):
            r = get.get((dim, arr, ratio, k))
            if r is None:
                return None
            c = ("cond " if j == 0 else "") + ("-" if r["cond"] is None else _cond(r["cond"]))
            if arr == "glass":
                neg = r["negative_fraction"] or 0.0
                c += f", {100 * neg:.0f}% negative" if neg > 0 else ", none"
            cells.append(c)
        body.append([label] + cells)
    return ("**Does the implicit volume element work?** sum_j V_j W_ij = 1 solved directly "
            "(`conditioning/`,\n`meshless study conditioning`): cond(K) and the fraction of "
            "negative volumes V_i <= 0.\n\n" + markdown_table(["set, H/dx", *KERNELS], body))


#: this study's sections of the README results block (meshless.report gathers them)
README_SECTIONS = (("Does the implicit volume element work?", readme_conditioning),)
