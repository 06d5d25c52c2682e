"""``meshless run``: one hydro run from the command line, written to snapshot files.

The command's arguments are parsed (and its memory checked) by :mod:`meshless.cli`; this module
builds the problem, checks the output folder before any work, runs :func:`meshless.hydro.run`
and writes ``final`` and ``snapshot_XXX`` files with :func:`meshless.io.save_snapshot`.
"""
from __future__ import annotations

import pathlib
import sys

import numpy as np

from meshless import hydro, problems, study
from meshless import io as _io
from meshless.hydro.state import PUBLIC

__all__ = ["run_command"]


def run_command(args) -> int:
    """``meshless run PROBLEM --scheme NAME --n N ...`` (arguments parsed by meshless.cli).

    Writes ``final.npz`` and ``snapshot_XXX.npz`` (arrays x, v, m, u, rho, p, H, Z, y, V and a
    ``meta`` entry: problem name and parameters, scheme, kernel, t, steps ...) with
    :func:`meshless.io.save_snapshot` into ``--out`` (default ``runs/PROBLEM-SCHEME-nN``);
    ``--format h5`` writes ``.h5`` files instead (h5py, optional extra ``h5``);
    ``--checkpoint-every S`` writes ``checkpoint.npz`` there every S seconds of wall-clock time,
    ``--restart FILE`` continues from one. Progress goes to stderr (a bar on a terminal, a line
    per tenth of the run otherwise); ``--quiet`` silences it.
    """
    kw = {} if args.dim is None else {"dim": args.dim}
    try:
        prob = problems.get(args.problem, n=args.n, **kw)
    except ValueError as exc:
        print(f"meshless run: {exc}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out) if args.out else pathlib.Path("runs") / f"{prob.name}-{args.scheme}-n{args.n}"
    fmt = getattr(args, "format", None) or "npz"
    if fmt == "h5":
        try:
            _io._h5py()
        except ImportError as exc:
            print(f"meshless run: error: --format h5: {exc}", file=sys.stderr)
            return 2
    try:
        study.check_writable(out, "run folder (--out)")
    except ValueError as exc:
        print(f"meshless run: error: {exc}", file=sys.stderr)
        return 2
    ext = ".h5" if fmt == "h5" else ".npz"
    stale = sorted(p.name for p in out.glob("snapshot_*")
                   if p.suffix.lower() in (".npz", ".h5", ".hdf5"))   # of any format
    if stale:
        print(f"meshless run: warning: {out} holds {len(stale)} snapshot file(s) of an earlier run "
              f"({stale[0]} ...); this run overwrites those it writes, the others are not part "
              "of it: use a fresh --out to keep runs apart", file=sys.stderr)
    ckpt = out / "checkpoint.npz" if (args.checkpoint_every is not None or args.restart) else None
    try:
        res = hydro.run(prob, scheme=args.scheme, kernel=args.kernel,
                        neighbours=args.neighbours, t_end=args.t_end,
                        snapshots=args.snapshots or (), checkpoint=ckpt,
                        checkpoint_every=args.checkpoint_every, restart=args.restart,
                        progress=not getattr(args, "quiet", False),
                        engine=getattr(args, "engine", None) or "auto",
                        **getattr(args, "engine_params", {}), **getattr(args, "scheme_params", {}))
    except (ValueError, OSError) as exc:
        print(f"meshless run: error: {exc}", file=sys.stderr)
        return 1
    meta = {"problem": prob.name, "problem_params": prob.params,
            "problem_args": {"n": args.n, **kw}, **res.info, "t": res.t,
            "steps": res.steps}
    meta.pop("warnings", None)
    final = {k: np.array(getattr(res.state, k)) for k in PUBLIC + ("H", "Z", "y", "V", "alpha_visc")}
    paths = [_io.save_snapshot(out / f"final{ext}", final, meta, format=fmt)]
    for k, (t, arrays) in enumerate(res.snapshots):
        paths.append(_io.save_snapshot(out / f"snapshot_{k:03d}{ext}", arrays, {**meta, "t": t},
                                       format=fmt))
    print(f"{prob.name} / {args.scheme}: {res.steps} steps to t = {res.t:.6g} in "
          f"{res.info['wall_time']:.1f} s; wrote {len(paths)} file(s) to {out}")
    return 0
