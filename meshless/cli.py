"""The ``meshless`` command (also ``python -m meshless``).

::

    meshless study --list                      # the studies and what each measures
    meshless study consistency                 # quick sizes (default), results in ./results/
    meshless study consistency --full --workers 2 --out DIR
    meshless study all                         # every study in turn, then the report
    meshless study consistency --status        # done / failed / pending cases, runs nothing
    meshless study consistency --scheduler local:2      # on a dask LocalCluster (extra 'dist')
    meshless report [--readme]                 # results/report.md + report.html (+ README block)
    meshless run sod --scheme disph --n 700 --t-end 0.2 --out runs/sod [--format h5]
    meshless run sod --scheme ydisph --n 400 --set alpha=0.3 --set cfl=0.2
    meshless plot runs/sod/final.npz --reference --out sod.png

The ``--scheme`` choices and the problem list of ``meshless run`` come from the registries
(``meshless.hydro.SCHEMES``, ``meshless.problems.names()``), so a scheme registered before
:func:`main` is called runs by name; ``--set KEY=VALUE`` passes a scheme parameter (the
scheme's ``defaults``) or an engine parameter (:data:`ENGINE_SET`) of ``hydro.run``.

Exit status: 0 on success, 1 when a study case (or a study's report) failed, 2 for usage errors
(including an ``--out`` folder that cannot be written, reported in one line before anything runs,
a run whose estimated memory exceeds the available memory or ``--max-memory``, and a
MemoryError anywhere, each one line).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
import traceback
import warnings

__all__ = ["main", "build_parser", "parse_set", "ENGINE_SET"]

#: the engine keywords of ``hydro.run`` that ``meshless run --set KEY=VALUE`` passes, with the
#: kind of value each takes (the other keys are the scheme's parameters)
ENGINE_SET = {"cfl": "number", "skin": "number", "dt": "number", "step_budget": "number or none",
              "max_steps": "integer", "h_from": "'number' or 'mass'",
              "av": "false, or an object such as {\"switch\": \"mm97\", \"balsara\": true}"}


def _version():
    from meshless import __version__
    return __version__


def _positive_int(s):
    try:
        v = int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{s!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{s} must be >= 1")
    return v


def _float_list(s):
    try:
        vals = [float(t) for t in s.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{s!r} is not a comma-separated list of times, e.g. 0.05,0.1,0.2") from None
    if not vals:
        raise argparse.ArgumentTypeError("give at least one time, e.g. --snapshots 0.1,0.2")
    return vals


def _registries():
    """``(scheme names, problem names, kernel names)`` from ``meshless.hydro.SCHEMES``,
    ``meshless.problems.names()`` and ``meshless.kernels.NAMES``, or Nones when the hydro
    package cannot be imported (``meshless run`` then says so)."""
    try:
        from meshless import problems
        from meshless.hydro import SCHEMES
        from meshless.kernels import NAMES
        return list(SCHEMES), list(problems.names()), list(NAMES)
    except (ImportError, AttributeError):
        return None, None, None


def _set_item(s):
    if "=" not in s or not s.split("=", 1)[0].strip():
        raise argparse.ArgumentTypeError(f"{s!r} is not KEY=VALUE, e.g. --set alpha=0.3")
    key, value = s.split("=", 1)
    return key.strip(), value.strip()


def _value(text):
    """A ``--set`` value: JSON (numbers, true/false/null, "strings", objects, lists), the
    Python words True/False/None, else the text itself as a string."""
    try:
        return json.loads(text)
    except ValueError:
        return {"True": True, "False": False, "None": None, "none": None}.get(text, text)


def _kind_ok(value, default):
    """Whether a ``--set`` value has the kind of the parameter's default."""
    if default is None:
        return True
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, type(default))


def _kind_name(default):
    if isinstance(default, bool):
        return "true or false"
    if isinstance(default, int):
        return "an integer"
    if isinstance(default, float):
        return "a number"
    if isinstance(default, str):
        return "a string"
    return f"a {type(default).__name__}"


def parse_set(items, scheme):
    """``(scheme_params, engine_params)`` from ``--set KEY=VALUE`` pairs for ``scheme``.

    A key is one of the scheme's parameters (its ``defaults``; the value must be of the kind
    of the default: a number, an integer, a string, true/false) or one of :data:`ENGINE_SET`
    (passed to ``hydro.run``); the scheme is then built with its parameters, so a value it
    refuses is an error here, before the problem is built.

    Raises
    ------
    ValueError
        An unknown scheme, an unknown key (the message lists the valid ones), a key given
        twice, or a value of the wrong kind (the message names the key, the value and the
        kind expected).

    Examples
    --------
    >>> parse_set([("alpha", "0.3"), ("cfl", "0.2")], "ydisph")
    ({'alpha': 0.3}, {'cfl': 0.2})
    >>> parse_set([("alpha", "0.3")], "ssph")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: --set alpha=0.3: scheme 'ssph' has no parameter 'alpha' (its parameters: none; ...)
    """
    from meshless.hydro import SCHEMES, make
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; choose one of {', '.join(SCHEMES)}")
    defaults = dict(SCHEMES[scheme].defaults)
    sp, ep = {}, {}
    for key, text in items:
        if key in sp or key in ep:
            raise ValueError(f"--set {key}=...: {key!r} is given twice")
        value = _value(text)
        if key in defaults:
            if not _kind_ok(value, defaults[key]):
                raise ValueError(f"--set {key}={text}: {scheme}'s {key!r} takes "
                                 f"{_kind_name(defaults[key])} (default "
                                 f"{json.dumps(defaults[key])}), not {json.dumps(value)}")
            sp[key] = value
        elif key in ENGINE_SET:
            ok = {"cfl": _kind_ok(value, 0.0), "skin": _kind_ok(value, 0.0),
                  "dt": _kind_ok(value, 0.0),
                  "step_budget": value is None or _kind_ok(value, 0.0),
                  "max_steps": _kind_ok(value, 0), "h_from": value in ("number", "mass"),
                  "av": value is False or isinstance(value, dict)}[key]
            if not ok:
                raise ValueError(f"--set {key}={text}: the engine's {key!r} takes "
                                 f"{ENGINE_SET[key]}, not {json.dumps(value)}")
            ep[key] = value
        else:
            raise ValueError(f"--set {key}={text}: scheme {scheme!r} has no parameter {key!r} "
                             f"(its parameters: {', '.join(sorted(defaults)) or 'none'}; "
                             f"engine parameters: {', '.join(sorted(ENGINE_SET))})")
    make(scheme, **sp)      # the scheme's own checks of its values, before anything runs
    return sp, ep


def build_parser(registries=True):
    """The argparse parser of ``meshless`` (subcommands ``study``, ``report``, ``run``, ``plot``).

    ``registries``: read the scheme and problem names of ``meshless run``'s help and choices
    from ``meshless.hydro.SCHEMES`` and ``meshless.problems.names()`` (importing the hydro
    engine, a few seconds); False for the other subcommands (the help then points at them)."""
    scheme_names, problem_names, kernel_names = _registries() if registries else (None,) * 3
    p = argparse.ArgumentParser(
        prog="meshless",
        description="Particle methods for fluid dynamics side by side: run studies "
                    "(case grids -> cached results -> figures and tables) or single runs.")
    p.add_argument("--version", action="version", version=f"meshless {_version()}")
    sub = p.add_subparsers(dest="command", metavar="{study,report,run,plot}")

    s = sub.add_parser("study", help="run a study (studies/NAME.py), 'all', or --list them",
                       description="Run a study: its cases on a process pool, each finished "
                                   "case cached under a hash of its parameters (a rerun "
                                   "resumes), then its figures (PNG) and tables (CSV + MD).")
    s.add_argument("name", nargs="?", metavar="NAME",
                   help="study name (see --list), or 'all' for every study")
    s.add_argument("--list", action="store_true", help="list the studies and exit")
    size = s.add_mutually_exclusive_group()
    size.add_argument("--quick", dest="quick", action="store_true", default=True,
                      help="quick sizes: minutes on 2 cores (default)")
    size.add_argument("--full", dest="quick", action="store_false",
                      help="the published sizes")
    s.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="worker processes (default min(2, cpu count); 1 = in this process)")
    s.add_argument("--out", default="results", metavar="DIR",
                   help="results folder; the study writes DIR/NAME/ (default ./results)")
    s.add_argument("--studies-dir", default=None, metavar="DIR",
                   help="folder of study files (default $MESHLESS_STUDIES, else the "
                        "repository's studies/)")
    s.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the cases on a dask.distributed cluster instead of local "
                        "processes: tcp://HOST:PORT of a running scheduler, or local:N to start "
                        "a LocalCluster of N workers (needs the optional extra 'dist')")
    s.add_argument("--status", action="store_true",
                   help="list the done / failed / pending cases (params, and the first line of "
                        "each error) and exit without running anything")
    s.add_argument("--quiet", "--no-progress", dest="progress", action="store_false",
                   help="no progress bar and no per-case lines on stderr")
    s.add_argument("--no-report", dest="write_report", action="store_false",
                   help="with 'all': do not write results/report.md and report.html at the end")

    rp = sub.add_parser("report", help="gather every study's results into report.md / .html",
                        description="Gather every study's tables and figures under --out into "
                                    "report.md and a self-contained report.html (figures "
                                    "embedded), opening with the headline table (a row per "
                                    "method, a column per question).")
    rp.add_argument("--out", default="results", metavar="DIR",
                    help="results folder (default ./results)")
    rp.add_argument("--studies-dir", default=None, metavar="DIR",
                    help="folder of study files (default $MESHLESS_STUDIES, else studies/)")
    rp.add_argument("--readme", nargs="?", const="README.md", default=None, metavar="FILE",
                    help="also rewrite the block between <!-- results:begin --> and "
                         "<!-- results:end --> of FILE (default README.md)")

    r = sub.add_parser("run", help="run one problem with one scheme (meshless.hydro)",
                       description="Run one hydrodynamics problem and write the final state "
                                   "(and snapshots) as .npz files.")
    r.add_argument("problem", metavar="PROBLEM", choices=problem_names,
                   help="problem name: " + (", ".join(problem_names) if problem_names else
                                            "see meshless.problems.names()"))
    r.add_argument("--scheme", required=True, metavar="NAME", choices=scheme_names,
                   help="scheme name (meshless.hydro.SCHEMES): "
                        + (", ".join(scheme_names) if scheme_names else
                           "see meshless.hydro.SCHEMES"))
    r.add_argument("--set", dest="set", action="append", type=_set_item, default=[],
                   metavar="KEY=VALUE",
                   help="a scheme parameter (e.g. --set alpha=0.3 for ydisph; the scheme's "
                        "'defaults') or an engine parameter of hydro.run ("
                        + ", ".join(sorted(ENGINE_SET)) + "); repeat for several; values are "
                        "JSON (0.3, true, \"text\", {\"switch\": \"mm97\"}) or plain text")
    r.add_argument("--n", type=_positive_int, required=True, metavar="N",
                   help="resolution (particles, or particles per unit length; see the problem)")
    r.add_argument("--dim", type=int, choices=(1, 2, 3), default=None, metavar="D",
                   help="dimension 1, 2 or 3 (default: the problem's)")
    r.add_argument("--kernel", default=None, metavar="K", choices=kernel_names,
                   help="kernel (default the scheme's, else cubic): "
                        + (", ".join(kernel_names) if kernel_names else "see meshless.kernels"))
    r.add_argument("--neighbours", type=float, default=None, metavar="NN",
                   help="target neighbour number")
    r.add_argument("--t-end", type=float, default=None, metavar="T",
                   help="end time (default: the problem's)")
    r.add_argument("--snapshots", type=_float_list, default=None, metavar="t1,t2,...",
                   help="also write snapshots at these times")
    r.add_argument("--out", default=None, metavar="DIR", help="output folder for the .npz files")
    r.add_argument("--checkpoint-every", type=float, default=None, metavar="S",
                   help="write OUT/checkpoint.npz every S seconds of wall-clock time (real "
                        "elapsed seconds, not simulated time)")
    r.add_argument("--restart", default=None, metavar="FILE",
                   help="continue from this checkpoint file")
    r.add_argument("--format", choices=("npz", "h5"), default="npz",
                   help="snapshot file format: npz (default) or h5 (HDF5; optional extra 'h5')")
    r.add_argument("--quiet", action="store_true",
                   help="no progress on stderr (a bar on a terminal, a line per tenth of the "
                        "run otherwise)")
    r.add_argument("--max-memory", default=None, metavar="SIZE",
                   help="refuse a run whose estimated memory exceeds SIZE (e.g. 4G, 512M; "
                        "default: the machine's available memory), before allocating anything")
    r.add_argument("--engine", choices=("auto", "compiled", "python"), default="auto",
                   help="who advances the step: the compiled driver where the scheme "
                        "supports it (auto, default), always the Python step, or compiled "
                        "(an error where it does not apply); the trajectory is the same")

    pl = sub.add_parser("plot", help="draw a snapshot of 'meshless run' to PNG",
                        description="Draw a snapshot (.npz or .h5 written by 'meshless run'): "
                                    "a 1D profile of rho, v, p, u against x, or 2D density and "
                                    "pressure maps, to a PNG file.")
    pl.add_argument("snapshot", metavar="SNAPSHOT", help="snapshot file (.npz or .h5)")
    pl.add_argument("--reference", action="store_true",
                    help="1D: draw the exact solution (the problem is rebuilt from the "
                         "snapshot's meta)")
    pl.add_argument("--out", default=None, metavar="PNG",
                    help="output file (default: the snapshot's name with .png)")
    pl.add_argument("--dpi", type=_positive_int, default=110, metavar="DPI",
                    help="resolution of the PNG (default 110)")
    return p


def _cmd_study(args):
    from meshless import study

    if args.list:
        d = study.studies_dir(args.studies_dir)
        found = study.list_studies(args.studies_dir)
        if not found:
            print(f"no studies in {d}")
            return 0
        width = max(len(n) for n, _ in found)
        print(f"studies in {d}:")
        for n, desc in found:
            print(f"  {n:<{width}}  {desc}")
        return 0
    if not args.name:
        print("meshless study: give a study NAME, 'all', or --list", file=sys.stderr)
        return 2
    if args.status:
        return _study_status(args)
    if args.scheduler is not None:
        try:
            study.parse_scheduler(args.scheduler)
        except ValueError as exc:
            print(f"meshless study: error: {exc}", file=sys.stderr)
            return 2

    if args.name == "all":
        names = [n for n, _ in study.list_studies(args.studies_dir)]
        if not names:
            print(f"no studies in {study.studies_dir(args.studies_dir)}", file=sys.stderr)
            return 2
        try:   # before anything is computed (a single study checks its folder in run_study)
            study.check_writable(args.out, "results folder (--out)")
        except ValueError as exc:
            print(f"meshless study: error: {exc}", file=sys.stderr)
            return 2
    else:
        names = [args.name]

    status = 0
    t_start = time.perf_counter()
    for name in names:
        try:
            run = study.run_study(name, quick=args.quick, workers=args.workers, out=args.out,
                                  progress=args.progress, directory=args.studies_dir,
                                  scheduler=args.scheduler)
        except (ValueError, ImportError) as exc:
            print(f"meshless study {name}: error: {exc}", file=sys.stderr)
            if len(names) == 1:
                return 2
            status = 1
            continue
        except OSError as exc:   # a write failed mid-study (disk full, folder removed ...)
            print(f"meshless study {name}: error: {exc}; finished cases are kept, rerun to "
                  "resume", file=sys.stderr)
            if len(names) == 1:
                return 2
            status = 1
            continue
        except Exception:  # a study's report (or cases) crashed: show it, go on with 'all'
            traceback.print_exc()
            print(f"meshless study {name}: FAILED (traceback above)", file=sys.stderr)
            status = 1
            continue
        if run.failed:
            status = 1
        print(f"{name}: {len(run.results)} cases ok ({run.cached} cached, {run.computed} "
              f"computed), {len(run.failed)} failed; results in {run.out}")
    if len(names) > 1:
        try:
            print(f"all tables: {study.write_index(args.out)}")
        except OSError as exc:
            print(f"meshless study: error: cannot write the index: {exc}", file=sys.stderr)
            return 2
        if args.write_report:
            from meshless import report
            wall = time.perf_counter() - t_start
            try:
                report.record_study_all(args.out, wall, names, args.quick)
                md, html = _with_report_warnings(report.write_report, args.out,
                                                 directory=args.studies_dir)
            except OSError as exc:
                print(f"meshless study: error: cannot write the report: {exc}", file=sys.stderr)
                return 2
            print(f"report: {md} and {html} (study all took {wall / 60:.1f} min)")
    return status


def _study_status(args):
    from meshless import study
    names = ([n for n, _ in study.list_studies(args.studies_dir)] if args.name == "all"
             else [args.name])
    for name in names:
        try:
            st = study.study_status(name, quick=args.quick, out=args.out,
                                    directory=args.studies_dir)
        except ValueError as exc:
            print(f"meshless study {name}: error: {exc}", file=sys.stderr)
            return 2
        print(study.format_status(name, st))
    return 0


def _with_report_warnings(fn, *args, seen=None, **kw):
    """``fn(*args, **kw)`` printing each :class:`meshless.report.ReportWarning` once as
    ``meshless report: warning: ...`` on stderr (other warnings pass through)."""
    import warnings

    from meshless import report
    seen = [] if seen is None else seen
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", report.ReportWarning)
        try:
            return fn(*args, **kw)
        finally:
            for w in caught:
                msg = str(w.message)
                if not issubclass(w.category, report.ReportWarning):
                    warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
                elif msg not in seen:
                    seen.append(msg)
                    print(f"meshless report: warning: {msg}", file=sys.stderr)


def _cmd_report(args):
    from meshless import report
    seen = []
    try:
        md, html = _with_report_warnings(report.write_report, args.out,
                                         directory=args.studies_dir, seen=seen)
    except (ValueError, OSError) as exc:
        print(f"meshless report: error: {exc}", file=sys.stderr)
        return 2
    print(f"report: {md} and {html}")
    if args.readme:
        try:
            path = _with_report_warnings(report.update_readme, args.readme, args.out,
                                         directory=args.studies_dir, seen=seen)
        except (ValueError, OSError) as exc:
            print(f"meshless report: error: {exc}", file=sys.stderr)
            return 2
        print(f"README results block rewritten: {path}")
    return 0


def _cmd_plot(args):
    from meshless import plot
    try:
        path = plot.plot_snapshot(args.snapshot, out=args.out, reference=args.reference,
                                  dpi=args.dpi)
    except (ValueError, ImportError, OSError) as exc:
        print(f"meshless plot: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


def _cmd_run(args):
    try:
        from meshless.cli_run import run_command
        from meshless.hydro import memory as hydro_memory
    except ImportError as exc:
        print(f"meshless run: the hydro engine is not available ({exc}); the hydro "
              "module is missing or incomplete in this installation", file=sys.stderr)
        return 2
    from meshless import memory
    limit0 = memory.LIMIT
    try:
        return _run_checked(args, run_command, hydro_memory, memory)
    finally:
        memory.LIMIT = limit0           # --max-memory applies to this command only


def _run_checked(args, run_command, hydro_memory, memory):
    try:   # the memory of the whole run, from the particle count alone: nothing is allocated
        max_memory = getattr(args, "max_memory", None)
        if max_memory is not None:
            memory.LIMIT = memory.parse_size(max_memory)
        hydro_memory.check(args.problem, args.scheme, dim=args.dim, n=args.n,
                           neighbours=args.neighbours, max_memory=max_memory,
                           what=f"meshless run {args.problem} --n {args.n}"
                                + (f" --dim {args.dim}" if args.dim else "")
                                + f" --scheme {args.scheme}")
    except ValueError as exc:
        print(f"meshless run: error: {exc}", file=sys.stderr)
        return 2
    args.scheme_params, args.engine_params = {}, {}
    if args.set:
        try:
            args.scheme_params, args.engine_params = parse_set(args.set, args.scheme)
        except (ValueError, TypeError) as exc:
            print(f"meshless run: error: {exc}", file=sys.stderr)
            return 2
    with warnings.catch_warnings(record=True) as caught:
        # every solver and run warning (RuntimeWarning family: ConvergenceWarning ...), not the
        # interpreter's ResourceWarning / DeprecationWarning noise
        warnings.simplefilter("always", RuntimeWarning)
        warnings.simplefilter("always", UserWarning)
        try:
            rc = run_command(args)
        finally:
            _print_warnings("meshless run", caught)
    return int(rc or 0)


def _print_warnings(prefix, caught):
    """Each distinct warning of a run once, one line each (not Python's file:line form)."""
    seen = set()
    for w in caught:
        text = str(w.message)
        if text in seen:
            continue
        seen.add(text)
        kind = w.category.__name__
        print(f"{prefix}: warning ({kind}): {text}", file=sys.stderr)


def main(argv=None):
    """Entry point of the ``meshless`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(registries=command == "run")
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    commands = {"study": _cmd_study, "run": _cmd_run, "report": _cmd_report, "plot": _cmd_plot}
    if args.command not in commands:
        parser.print_help()
        return 2
    try:
        return commands[args.command](args)
    except MemoryError as exc:   # anywhere: one line, exit 2 (issue 17)
        detail = str(exc) or "the allocation failed"
        print(f"meshless {args.command}: error: out of memory ({detail}); lower the resolution "
              "(--n) or free memory", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
