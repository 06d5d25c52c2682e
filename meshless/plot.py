"""Figures of one run's snapshot: a 1D profile (rho, v, p, u vs x) or a 2D density / pressure map.

``meshless plot SNAPSHOT [--reference] [--out PNG]`` reads a snapshot written by
``meshless run`` (``.npz`` or ``.h5``, :func:`meshless.io.load_snapshot`) and draws

* in 1D, four panels rho, v, p, u against x (particles as dots, sorted along x); with
  ``reference=True`` the exact solution at the snapshot's time is drawn as a line, the problem
  being rebuilt from the snapshot's meta (``problem`` and the arguments it was built with,
  ``problem_args``, or ``n`` and ``dim`` of ``problem_params``); for tubes with a mirror copy
  (``mirror_plane`` in the params) only the first copy is drawn;
* in 2D (and for 3D, the particles projected on the x-y plane), density and pressure maps side by
  side (each particle a dot coloured by its value; particles sorted by value so the extremes are
  on top).

The PNG is written atomically (:func:`meshless.io.atomic_path`); matplotlib's Agg backend is used,
no display is needed. Not an equation from a paper: the plotting convention of the project.
"""
from __future__ import annotations

import pathlib

import numpy as np

from meshless import io as _io

__all__ = ["plot_snapshot", "rebuild_problem"]


#: the largest PNG drawn, in pixels (``--dpi 100000`` asked matplotlib for 7.5e11)
MAX_PIXELS = 50_000_000

#: per-particle arrays a snapshot may hold (each must have one entry, or one row, per particle)
_PER_PARTICLE = ("x", "v", "m", "u", "rho", "p", "H", "Z", "y", "V", "alpha_visc", "c", "a",
                 "du", "fixed")


def check_arrays(arrays, where):
    """The snapshot's particle count and dimension, after checking every array against them.

    ``m`` fixes the count N (a 1-D array with N >= 1 entries); ``x`` must be (N,) or (N, dim)
    with dim 1-3; ``v`` N x dim entries; every other per-particle array N entries (or N rows).
    Each violation is one ValueError naming the file (``where``) and the field: a snapshot whose
    arrays disagree is refused, never drawn (issue 17: a 2D rho of 10 entries for 200 particles
    was drawn without a word).
    """
    def num(key):
        a = np.asarray(arrays[key])
        if a.dtype.kind not in "biuf":
            raise ValueError(f"{where}: field {key!r} holds {a.dtype} values, not numbers")
        return a

    m = num("m")
    if m.ndim != 1 or m.size == 0:
        raise ValueError(f"{where}: field 'm' has shape {m.shape}; the masses must be a 1-D array "
                         "with one entry per particle")
    n = m.size
    x = num("x")
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] != n or x.shape[1] not in (1, 2, 3):
        raise ValueError(f"{where}: field 'x' has shape {x.shape} for {n} particles (len(m)); "
                         f"positions must be ({n},) or ({n}, dim) with dim 1, 2 or 3")
    dim = x.shape[1]
    for key in _PER_PARTICLE:
        if key in ("x", "m") or key not in arrays:
            continue
        a = num(key)
        if key in ("v", "a"):
            ok = a.size == n * dim and (a.ndim == 1 and dim == 1 or a.shape == (n, dim))
            want = f"({n}, {dim})"
        else:
            ok = a.shape == (n,)
            want = f"({n},)"
        if not ok:
            raise ValueError(f"{where}: field {key!r} has shape {a.shape}, expected {want} for "
                             f"{n} particles in {dim}D: the snapshot's arrays disagree (a "
                             "truncated or hand-edited file); write it again")
    return n, dim


def rebuild_problem(meta):
    """The ``meshless.problems.Problem`` a snapshot was computed from (from its meta).

    Raises
    ------
    ValueError
        When the meta names no problem (a snapshot not written by ``meshless run``).
    """
    from meshless import problems
    name = meta.get("problem")
    if not name:
        raise ValueError("the snapshot's meta names no problem (it was not written by "
                         "meshless run); plot it without --reference")
    args = meta.get("problem_args")
    field = "problem_args"
    if not isinstance(args, dict):
        params = meta.get("problem_params") or {}
        field = "problem_params"
        args = {k: params[k] for k in ("n", "dim") if k in params} if isinstance(params, dict) else {}
    if not isinstance(name, str):
        raise ValueError(f"the snapshot's meta field 'problem' is {name!r}, not a problem name; "
                         "plot it without --reference")
    try:
        return problems.get(name, **args)
    except TypeError as exc:     # an argument the problem's builder does not take
        raise ValueError(f"the snapshot's meta field {field!r} = {args!r} does not build problem "
                         f"{name!r} ({exc}); plot it without --reference") from None
    except ValueError as exc:
        raise ValueError(f"the snapshot's meta field {field!r} = {args!r} does not build problem "
                         f"{name!r}: {exc}; plot it without --reference") from None


def _scalar(meta, key, default=None):
    v = meta.get(key, default)
    return float(v) if isinstance(v, (int, float)) else default


def _profile(fig, arrays, meta, prob):
    x = np.asarray(arrays["x"], dtype=float).reshape(len(arrays["m"]), -1)
    t = _scalar(meta, "t", 0.0)
    params = meta.get("problem_params") or {}
    xs = x[:, 0]
    if prob is not None:
        xs = prob.box.wrap(x)[:, 0]
    keep = np.ones(xs.size, bool)
    mirror = params.get("mirror_plane")
    if isinstance(mirror, (int, float)):
        keep &= xs <= mirror
    order = np.flatnonzero(keep)[np.argsort(xs[keep], kind="stable")]
    v = np.asarray(arrays["v"], dtype=float).reshape(x.shape)[:, 0]
    fields = {"rho": arrays.get("rho"), "v": v, "p": arrays.get("p"), "u": arrays.get("u")}
    axes = fig.subplots(2, 2).ravel()
    exact = None
    if prob is not None and prob.reference is not None and order.size:
        grid = np.linspace(xs[order].min(), xs[order].max(), 2000)
        gx = np.zeros((grid.size, prob.dim))
        gx[:, 0] = grid
        if prob.dim > 1:
            gx[:, 1:] = x[order[0], 1:]
        ref = prob.reference(gx, t)
        g1 = prob.gamma - 1.0
        exact = {"rho": ref["rho"], "v": np.asarray(ref["v"]).reshape(grid.size, -1)[:, 0],
                 "p": ref["p"], "u": ref["p"] / (g1 * np.maximum(ref["rho"], 1e-300))}
    for ax, (q, val) in zip(axes, fields.items()):
        if exact is not None:
            ax.plot(grid, exact[q], "k-", lw=1.2, label="exact", zorder=5)
        if val is not None:
            ax.plot(xs[order], np.asarray(val, dtype=float)[order], ".", ms=2.5,
                    label=meta.get("scheme", {}).get("name", "particles")
                    if isinstance(meta.get("scheme"), dict) else str(meta.get("scheme", "particles")))
        ax.set_xlabel("x")
        ax.set_ylabel(q)
    axes[0].legend(fontsize=8, markerscale=3)


def _maps(fig, arrays, meta):
    m = np.asarray(arrays["m"])
    x = np.asarray(arrays["x"], dtype=float).reshape(len(m), -1)
    axes = fig.subplots(1, 2)
    size = max(0.5, min(20.0, 4e4 / max(len(m), 1)))
    for ax, q in zip(axes, ("rho", "p")):
        val = np.asarray(arrays[q], dtype=float)
        order = np.argsort(val, kind="stable")
        sc = ax.scatter(x[order, 0], x[order, 1], c=val[order], s=size, cmap="viridis",
                        linewidths=0)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_title(q)
        fig.colorbar(sc, ax=ax, shrink=0.8)


def plot_snapshot(snapshot, out=None, reference=False, dpi=110):
    """Draw a snapshot to a PNG; returns the path written.

    Parameters
    ----------
    snapshot : str or pathlib.Path
        A ``.npz`` / ``.h5`` snapshot written by ``meshless run`` (arrays x, v, m, u, rho, p ...).
    out : str or pathlib.Path, optional
        PNG path; default the snapshot's path with ``.png``.
    reference : bool
        1D only: draw the exact solution of the problem named in the meta at the snapshot time.
    dpi : int

    Raises
    ------
    ValueError
        An unreadable snapshot (one line naming the file), one without positions or densities,
        one whose arrays disagree in length or shape (:func:`check_arrays`, naming the field),
        meta ``problem_args`` that do not build the problem with ``reference``, ``reference``
        for a problem without a reference solution, a ``dpi`` whose image exceeds
        :data:`MAX_PIXELS`.
    """
    snapshot = pathlib.Path(snapshot)
    arrays, meta = _io.load_snapshot(snapshot)
    missing = [k for k in ("x", "v", "m", "rho", "p") if k not in arrays]
    if missing:
        raise ValueError(f"{snapshot} holds no {', '.join(missing)} arrays: not a snapshot of a "
                         "meshless run (arrays x, v, m, u, rho, p)")
    if isinstance(dpi, bool) or not isinstance(dpi, (int, float)) or not dpi > 0:
        raise ValueError(f"dpi={dpi!r} must be a positive number (default 110)")
    n, dim = check_arrays(arrays, snapshot)
    m = np.asarray(arrays["m"])
    size = (10.0, 7.5) if dim == 1 else (11.0, 4.8)
    pixels = size[0] * size[1] * float(dpi) ** 2
    if pixels > MAX_PIXELS:
        best = int((MAX_PIXELS / (size[0] * size[1])) ** 0.5)
        raise ValueError(f"{snapshot}: dpi={dpi} gives a {size[0] * dpi:.0f} x {size[1] * dpi:.0f} "
                         f"pixel image ({pixels:.3g} pixels), above the cap of {MAX_PIXELS:.3g}: "
                         f"use dpi <= {best}")
    if reference:
        try:
            prob = rebuild_problem(meta)
        except ValueError as exc:
            raise ValueError(f"{snapshot}: {exc}") from None
        if prob.dim != dim:
            raise ValueError(f"{snapshot}: the snapshot is {dim}D but its meta rebuilds a "
                             f"{prob.dim}D {prob.name!r}; plot it without --reference")
    if out is None:
        out = snapshot.with_suffix(".png")
    out = pathlib.Path(out)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t = _scalar(meta, "t")
    scheme = meta.get("scheme")
    scheme = scheme.get("name") if isinstance(scheme, dict) else scheme
    title = " / ".join(str(s) for s in (meta.get("problem"), scheme) if s)
    title += (f" at t = {t:.4g}" if t is not None else "") + f"  ({len(m)} particles)"
    if dim == 1:
        fig = plt.figure(figsize=size)
        if reference:
            if prob.reference is None:
                plt.close(fig)
                raise ValueError(f"problem {prob.name!r} has no reference solution; plot it "
                                 "without --reference")
        _profile(fig, arrays, meta, prob if reference else None)
    else:
        fig = plt.figure(figsize=size)
        _maps(fig, arrays, meta)
    fig.suptitle(title.strip())
    fig.tight_layout()
    try:
        with _io.atomic_path(out) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        plt.close(fig)
    return out
