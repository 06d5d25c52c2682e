"""The study runner: a grid of cases -> executor -> cached results -> figures and tables.

A study is a Python file ``studies/NAME.py`` defining

``cases(quick: bool) -> list[dict]``
    the grid; each case is a JSON-able dict of parameters;
``run_case(params: dict) -> dict``
    a top-level function running one case and returning a JSON-able dict (numpy arrays and
    scalars are allowed; they are stored as lists / Python numbers);
``report(results: list[tuple[dict, dict]], out: pathlib.Path, quick: bool) -> None``
    figures (PNG, matplotlib's Agg backend is selected before it is called) and tables
    (:func:`write_table`: CSV + Markdown) from the ``(params, result)`` pairs;
``DESCRIPTION = "..."`` (optional)
    one line shown by ``meshless study --list``;
``VERSION = ...`` (optional)
    part of every case hash: bump it when ``run_case`` changes meaning, and old cached
    results are no longer used.
``cost(params) -> float`` (optional)
    a relative cost estimate of one case: a pool or a cluster runs the cases in decreasing
    cost (the largest first, so no big case starts last and leaves the other workers idle),
    and the progress bar's ETA weighs finished cases by it. Default :func:`default_cost`.
``report_section(out: pathlib.Path) -> str`` (optional)
    the Markdown of the study's section of ``meshless report`` from its result folder (what
    its tables and figures show, in its order; :func:`report_section` builds one from a list
    of paragraphs, tables and figures); default ``report_section(out)``: every table, then
    every figure. The report only gathers these (:mod:`meshless.report`).
``README_SECTIONS = ((key, build), ...)`` (optional)
    the study's sections of the README's results block: ``build(root) -> str | None`` makes
    the section whose bold lead is ``key`` from the results folder ``root`` (it may read other
    studies' folders), None when its inputs are not there; it reads CSVs with
    :func:`read_table`, whose :class:`TableError` names the file and the field (the report
    then keeps the section's current text, with a warning).

**Failures are data.** A case whose run breaks down or is refused returns the record of
:func:`failure_record` (``status`` "failed" or "unsupported", ``t_fail``, ``error``,
``particle``, ``quantity``, from the attributes of :class:`meshless.errors.Breakdown`) beside
its partial measurements, instead of raising; :func:`case_outcome` reads it back (and the
older encodings of cached cases), :func:`status_text` is its one-line form for a table.

:func:`run_study` hashes each case (sha1 of the canonical JSON of the study name, ``VERSION``
and the params), skips cases whose ``out/NAME/cases/<hash>.json`` exists and matches the case
(same study, version and params, a non-empty result dict; any other file is recomputed with a
warning), runs the others on a
``concurrent.futures.ProcessPoolExecutor`` (``workers=1``: in this process, no pool; with
``scheduler=ADDRESS`` on a ``dask.distributed`` cluster), writes each result atomically as soon
as it arrives (so a killed study keeps every finished case and a rerun resumes), records a
failing case's traceback in ``cases/<hash>.error.txt`` and goes on, then calls ``report`` with
the successful cases in the order ``cases`` gave them. Results handed to ``report`` have been
through JSON, so a freshly computed case and a cached one look the same.

Executors: ``workers=1`` runs in this process in case order; otherwise the cases go, largest
first, to a ``concurrent.futures`` executor: a local ``ProcessPoolExecutor`` (default), a
``dask.distributed`` cluster at ``scheduler="tcp://HOST:PORT"`` (its workers must import
``meshless`` and read the study file at the same path), or ``scheduler="local:N"``, a
``LocalCluster`` of N single-threaded worker processes started for the study and closed after
it. Local workers (the pool's and ``local:N``'s) share the cores: each runs
:func:`worker_threads` numba threads (one each for two workers on two cores). On dask a
worker that dies loses only its running case, which the scheduler resubmits to another worker
(distributed's ``allowed-failures``, default 3, bounds the resubmissions; a case that kills
every worker it meets is recorded as failed); on the local pool a dying worker breaks
the pool, and the cases it held are recorded as failed (a rerun retries them).
:func:`study_status` (``meshless study NAME --status``) says which cases are done, failed or
pending without running anything.

Examples
--------
A study file ``studies/demo.py``::

    DESCRIPTION = "squares"
    def cases(quick):
        return [{"n": n} for n in (range(3) if quick else range(30))]
    def run_case(params):
        return {"sq": params["n"] ** 2}
    def report(results, out, quick):
        from meshless.study import write_table
        write_table([{**p, **r} for p, r in results], out / "squares", ["n", "sq"])

and ``meshless study demo`` (or ``run_study("demo")``) writes ``results/demo/squares.csv`` and
``results/demo/squares.md``.
"""
from __future__ import annotations

import concurrent.futures as cf
import csv
import dataclasses
import hashlib
import importlib.util
import io as _stdio
import json
import os
import pathlib
import signal
import sys
import threading
import time
import traceback
import types

from meshless.io import atomic_write_text, to_jsonable

__all__ = [
    "studies_dir", "list_studies", "load_study", "study_name", "case_hash", "run_study",
    "write_table", "write_index", "StudyRun", "check_writable", "default_cost", "study_status",
    "CaseStatus", "format_status", "write_headline", "FAILURES", "failure_record",
    "case_outcome", "status_text", "read_table", "TableError", "markdown_table", "scheme_order",
    "report_section", "ReportWarning",
]

ENV_STUDIES = "MESHLESS_STUDIES"
DEFAULT_OUT = "results"


# ------------------------------------------------------------------ finding studies

def studies_dir(directory=None):
    """The folder holding the study files.

    Order: the ``directory`` argument (``--studies-dir``), the ``MESHLESS_STUDIES`` environment
    variable, else the repository's top-level ``studies/`` next to the ``meshless`` package.
    """
    if directory is not None:
        return pathlib.Path(directory)
    if os.environ.get(ENV_STUDIES):
        return pathlib.Path(os.environ[ENV_STUDIES])
    import meshless
    return pathlib.Path(meshless.__file__).resolve().parents[1] / "studies"


_DESCRIPTIONS = {}   # (path, mtime_ns, size) -> description: parsing a study file costs ~25 ms


def _description(path):
    """DESCRIPTION of a study file read without importing it (else its docstring's first line)."""
    try:
        st = path.stat()
        key = (str(path), st.st_mtime_ns, st.st_size)
    except OSError:
        key = None
    if key is not None and key in _DESCRIPTIONS:
        return _DESCRIPTIONS[key]
    text = _parse_description(path)
    if key is not None:
        _DESCRIPTIONS[key] = text
    return text


def _parse_description(path):
    import ast
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError) as exc:
        return f"(unreadable: {exc.__class__.__name__})"
    for node in tree.body:
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant)
                and isinstance(node.value.value, str)
                and any(isinstance(t, ast.Name) and t.id == "DESCRIPTION" for t in node.targets)):
            return node.value.value.strip()
    doc = ast.get_docstring(tree)
    return doc.strip().splitlines()[0] if doc else ""


def list_studies(directory=None):
    """``[(name, description), ...]`` for every ``*.py`` in the studies folder not starting with ``_``."""
    d = studies_dir(directory)
    if not d.is_dir():
        return []
    return [(p.stem, _description(p)) for p in sorted(d.glob("*.py"))
            if not p.name.startswith("_")]


_LOADED = {}  # resolved path -> module, per process (pool workers reuse it)


def _load_file(path):
    path = pathlib.Path(path).resolve()
    key = str(path)
    if key not in _LOADED:
        modname = f"meshless_study_{path.stem}"
        spec = importlib.util.spec_from_file_location(modname, path)
        mod = importlib.util.module_from_spec(spec)
        sys.modules[modname] = mod  # dataclasses and pickle look the module up by name
        try:
            spec.loader.exec_module(mod)
        except BaseException:
            sys.modules.pop(modname, None)
            raise
        _LOADED[key] = mod
    return _LOADED[key]


def load_helper(study_file, name):
    """Import the helper module ``name`` (e.g. ``"_flows"``) that sits beside ``study_file``.

    The studies are imported by path, so their shared helpers are too; a helper is loaded once
    per process (as ``meshless_study_<name>``)."""
    return _load_file(pathlib.Path(study_file).resolve().with_name(f"{name}.py"))


def load_study(name_or_path, directory=None):
    """Import a study given its name (``"consistency"``), a path to its file, or a module.

    Raises
    ------
    ValueError
        If no such study exists (the message lists the available ones) or the module lacks
        ``cases``, ``run_case`` or ``report``.
    """
    if isinstance(name_or_path, types.ModuleType):
        mod = name_or_path
    else:
        s = str(name_or_path)
        p = pathlib.Path(s)
        if s.endswith(".py") or os.sep in s or "/" in s:
            if not p.is_file():
                raise ValueError(f"study file {s!r} does not exist")
        else:
            p = studies_dir(directory) / f"{s}.py"
            if not p.is_file():
                names = [n for n, _ in list_studies(directory)]
                raise ValueError(f"no study named {s!r} in {p.parent}; available: "
                                 f"{', '.join(names) or '(none)'}; use --studies-dir DIR or "
                                 f"${ENV_STUDIES} for another folder")
        mod = _load_file(p)
    missing = [f for f in ("cases", "run_case", "report") if not callable(getattr(mod, f, None))]
    if missing:
        raise ValueError(f"study {study_name(mod)!r} does not define {', '.join(missing)}; "
                         "a study needs cases(quick), run_case(params) and "
                         "report(results, out, quick)")
    return mod


def study_name(mod):
    """The study's name: its file's stem (``studies/contact.py`` -> ``"contact"``)."""
    f = getattr(mod, "__file__", None)
    return pathlib.Path(f).stem if f else mod.__name__.rsplit(".", 1)[-1]


# ------------------------------------------------------------------ hashing, running

def _canonical(obj):
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)


def case_hash(name, params, version=None):
    """sha1 hex digest of the canonical JSON of ``{"study": name, "version": version, "params": params}``.

    ``version`` is left out of the hashed object when it is ``None`` (a study without
    ``VERSION``). Key order in ``params`` does not matter; tuples hash like lists and numpy
    scalars like Python numbers.
    """
    obj = {"study": name, "params": to_jsonable(params, "params")}
    if version is not None:
        obj["version"] = to_jsonable(version, "VERSION")
    return hashlib.sha1(_canonical(obj).encode()).hexdigest()


def _read_cached(path, name, version, params):
    """``(result, None)`` for a cache file that belongs to this case, else ``(None, reason)``.

    A file is used only if it is a JSON object whose ``study``, ``version`` and ``params`` equal
    this case's (canonical JSON) and whose ``result`` is a non-empty dict; anything else (a list,
    ``null``, another case's file copied under this hash, an empty result, bad JSON) is treated
    as missing, so the case is recomputed and the file overwritten.
    """
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return None, f"unreadable: {type(exc).__name__}: {str(exc)[:80]}"
    if not isinstance(doc, dict):
        return None, f"it holds a JSON {type(doc).__name__}, not an object"
    want = {"study": name, "version": to_jsonable(version, "VERSION"),
            "params": to_jsonable(params, "params")}
    for key, value in want.items():
        if key not in doc:
            return None, f"no {key!r} entry"
        if _canonical(doc[key]) != _canonical(value):
            return None, (f"its {key} {_canonical(doc[key])[:60]} is not this case's "
                          f"{_canonical(value)[:60]}")
    result = doc.get("result")
    if not isinstance(result, dict) or not result:
        return None, f"its result is {_canonical(result)[:40]}, not a non-empty dict"
    return result, None


def check_writable(folder, what="folder"):
    """Create ``folder`` (with parents) and check that a file can be written in it.

    Raises
    ------
    ValueError
        One line naming the folder and the reason (a path under a regular file, /proc,
        a read-only file system, no permission ...), so nothing is computed that cannot be
        stored.
    """
    folder = pathlib.Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".write-test.tmp{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ValueError(f"cannot write the {what} {folder}: {reason}"
                         + (f" ({exc.filename})" if exc.filename and str(exc.filename) != str(folder)
                            else "")
                         + "; choose a writable folder, e.g. --out results") from None
    return folder


def _short(params, width=70):
    s = " ".join(f"{k}={v}" for k, v in params.items())
    return s if len(s) <= width else s[:width - 3] + "..."


def _execute(target, params, threads=None):
    """Run one case (in a worker or in-process); never raises for a failing case.

    ``target`` is a study file path (workers import it once) or the ``run_case`` callable;
    ``threads``: the numba threads of the case (:func:`worker_threads`; numba's count belongs
    to the calling thread, so it is set where the case runs). Returns ``("ok",
    jsonable_result, seconds)`` or ``("error", traceback_text, seconds)``.
    """
    t0 = time.perf_counter()
    if threads is not None:
        _set_threads(threads)
    try:
        run_case = _load_file(target).run_case if isinstance(target, str) else target
        result = run_case(dict(params))
        if not isinstance(result, dict) or not result:
            raise TypeError("run_case must return a non-empty dict, got "
                            + (repr(result) if isinstance(result, dict) else type(result).__name__))
        return "ok", to_jsonable(result, "result"), time.perf_counter() - t0
    except (Exception, SystemExit):  # KeyboardInterrupt still stops the study
        return "error", traceback.format_exc(), time.perf_counter() - t0


@dataclasses.dataclass
class StudyRun:
    """What :func:`run_study` did: successful ``(params, result)`` pairs in case order,
    failed ``(params, error_file)`` pairs, and how many cases were computed / taken from cache."""
    name: str
    out: pathlib.Path
    results: list
    failed: list
    computed: int
    cached: int

    @property
    def ok(self):
        return not self.failed


_PR_SET_PDEATHSIG = 1


def _gone(pid):
    """True if process ``pid`` certainly no longer exists (POSIX signal 0; on Windows, where
    os.kill would terminate the process, this probe is not used and only the ppid is watched)."""
    if os.name == "nt":
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:
        return False
    return False


def _watch_parent(parent_pid, ppid0, period):
    """Exit this worker as soon as the study process is gone (portable fallback of PDEATHSIG)."""
    while True:
        time.sleep(period)
        if os.getppid() != ppid0 or _gone(parent_pid):
            os._exit(1)


def user_scheme_modules():
    """The modules (outside the package) that define the schemes registered in this process,
    when the hydro engine is loaded: a pool worker imports them (:func:`_worker_init`), so a
    scheme a user registered runs by name in the worker too. Schemes defined in ``__main__``
    or inside a function cannot be re-imported and are left out."""
    hydro = sys.modules.get("meshless.hydro")
    if hydro is None or not hasattr(hydro, "SCHEMES"):
        return ()
    mods = {getattr(cls, "__module__", "") for cls in hydro.SCHEMES.values()}
    return tuple(sorted(m for m in mods if m and m != "__main__"
                        and m.split(".")[0] != "meshless"))


def _import_plugins(modules):
    import importlib
    for m in modules:
        try:
            importlib.import_module(m)
        except Exception:   # noqa: BLE001 - the case then fails naming the unknown scheme
            pass


def worker_threads(workers, cpus=None):
    """numba threads for each of ``workers`` worker processes sharing ``cpus`` cores (default:
    the cores this process may run on): ``max(1, cpus // workers)``.

    Two workers on two cores that each start numba's two threads put four threads on two
    cores; the parallel regions then wait for descheduled threads at their barriers. Measured
    on the 2-core machine: an efg Sod (n = 800) and a ydisph sharp KH (24^2) run side by side
    took 23.5 / 24.7 s with two threads each and 15.0 / 16.5 s with one (one thread also takes
    the each-pair-once loops of :mod:`meshless.hydro.pairlist`).
    """
    if cpus is None:
        try:
            cpus = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):
            cpus = os.cpu_count() or 1
    return max(1, int(cpus) // max(1, int(workers)))


def _set_threads(n):
    """Cap this process's numba threads at ``n`` (a dask worker's set-up; returns the count)."""
    import numba
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    return numba.get_num_threads()


def _worker_init(parent_pid, period=0.5, plugins=()):
    """Pool initializer: a worker must not outlive the study process that started it, and it
    knows the schemes registered there.

    A SIGKILLed study cannot shut its pool down, and its workers would otherwise wait forever
    on their call queue. On Linux ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` has the kernel send
    SIGTERM to the worker when its parent dies; everywhere, a daemon thread polls
    ``os.getppid()`` (re-parenting) and whether ``parent_pid`` still exists every ``period``
    seconds and ends the worker with ``os._exit`` when the study is gone. ``plugins``: the
    modules of :func:`user_scheme_modules`, imported so that their schemes register here too.
    """
    ppid0 = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if _gone(parent_pid):        # the study died before prctl took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid, ppid0, period), daemon=True,
                     name="meshless-parent-watch").start()
    _import_plugins(plugins)


def default_cost(params) -> float:
    """Generic relative cost of a case from its parameters (used when a study has no ``cost``).

    ``N`` = ``params["N"]`` (or ``"n_particles"``) when given, else ``params["n"] ** dim``
    (``dim`` default 1); a particle method's run costs about ``N`` particles times
    ``N^(1/dim) * t_end`` steps (a CFL step ~ the spacing), so the estimate is
    ``N^(1 + 1/dim) * t_end`` (``t_end`` default 1). Parameters without a size give 1 (then
    the order of ``cases`` is kept: the sort is stable). Booleans and strings are ignored.
    """
    def num(key):
        v = params.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            return None
        return float(v)
    dim = num("dim") or 1.0
    N = num("N") or num("n_particles")
    if N is None:
        n = num("n")
        N = n ** dim if n is not None else None
    if N is None:
        return 1.0
    return N ** (1.0 + 1.0 / dim) * (num("t_end") or 1.0)


def _case_cost(mod, params):
    fn = getattr(mod, "cost", None)
    try:
        c = float(fn(dict(params))) if callable(fn) else default_cost(params)
    except Exception as exc:   # a broken estimate must not stop the study
        raise ValueError(f"study {study_name(mod)!r}: cost({params!r:.80}) raised "
                         f"{type(exc).__name__}: {exc}; return a float") from None
    if not c == c or c < 0:
        raise ValueError(f"study {study_name(mod)!r}: cost({params!r:.80}) = {c!r}; return a "
                         "finite number >= 0")
    return c


_DASK_HINT = ("pip install 'dask[distributed]' (the optional extra 'dist': pip install "
              "'meshless[dist]'), or run without --scheduler to use local processes")


def _dask():
    try:
        import dask.distributed as dd
    except ImportError as exc:
        raise ImportError("--scheduler needs dask.distributed, which is not installed: "
                          + _DASK_HINT) from exc
    return dd


def parse_scheduler(scheduler):
    """``("local", N)`` for ``"local:N"``, else ``("address", scheduler)``; ValueError for a
    malformed ``local:`` form."""
    s = str(scheduler)
    if s == "local" or s.startswith("local:"):
        tail = s[6:] if s.startswith("local:") else ""
        if not tail.isdigit() or int(tail) < 1:
            raise ValueError(f"--scheduler {s!r}: write local:N with N >= 1 worker processes, "
                             "e.g. local:2")
        return "local", int(tail)
    return "address", s


class _Dask:
    """A dask client (and, for ``local:N``, its LocalCluster) behind the executor interface."""

    def __init__(self, scheduler):
        import logging
        kind, where = parse_scheduler(scheduler)
        dd = _dask()
        self.cluster = None
        if kind == "local":
            self.cluster = dd.LocalCluster(n_workers=where, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=logging.ERROR)
            self.client = dd.Client(self.cluster)
        else:
            try:
                self.client = dd.Client(where, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise ValueError(f"--scheduler {where}: cannot connect ({type(exc).__name__}: "
                                 f"{exc}); start one with 'dask scheduler' (and 'dask worker "
                                 "ADDRESS'), or use --scheduler local:N") from None
        self.executor = self.client.get_executor(pure=False)

    def close(self):
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:   # noqa: BLE001 - closing must not hide the study's outcome
                    pass


def _make_executor(workers, scheduler):
    """``(executor, closer)``: a concurrent.futures executor and the object to close after it
    (the dask client / cluster, or None for the local process pool)."""
    if scheduler is not None:
        d = _Dask(scheduler)
        return d.executor, d
    # spawn, not fork: a study process that already ran numba's OpenMP threads (an in-process
    # case, a report) cannot fork safely (GNU OpenMP aborts the child: "fork() called from a
    # process already using GNU OpenMP"); spawned workers are still children of this process
    import multiprocessing
    return cf.ProcessPoolExecutor(max_workers=workers, initializer=_worker_init,
                                  initargs=(os.getpid(), 0.5, user_scheme_modules()),
                                  mp_context=multiprocessing.get_context("spawn")), None


def _study_cases(mod, quick):
    """``(name, version, cases, hashes)`` of a study; ValueError for a malformed grid."""
    name = study_name(mod)
    version = getattr(mod, "VERSION", None)
    cases = mod.cases(quick)
    if not isinstance(cases, (list, tuple)) or not all(isinstance(c, dict) for c in cases):
        raise ValueError(f"study {name!r}: cases(quick) must return a list of dicts")
    hashes = []
    for c in cases:
        try:
            hashes.append(case_hash(name, c, version))
        except TypeError as exc:
            raise ValueError(f"study {name!r}: case {c!r:.100} is not JSON-able ({exc})") from None
    seen = {}
    for c, h in zip(cases, hashes):
        if h in seen:
            raise ValueError(f"study {name!r}: case {c!r:.100} appears twice in cases(); "
                             "make every case's params distinct")
        seen[h] = c
    return name, version, list(cases), hashes


def _error_summary(payload):
    """The first line of a case's error: ``Type: message`` of the exception (its first line)."""
    lines = payload.strip().splitlines()
    if not lines:
        return "error"
    # the exception line follows the last frame of the traceback (frames are indented)
    for k in range(len(lines) - 1, -1, -1):
        if lines[k].startswith(" ") or lines[k].startswith("Traceback"):
            if k + 1 < len(lines):
                return lines[k + 1].strip()
            break
    return lines[-1].strip()


def _read_error(path):
    """The ``error`` header line of an ``.error.txt`` (older files: the traceback's last line)."""
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        return f"(error file unreadable: {exc.strerror or exc})"
    head, _, body = text.partition("\n\n")
    for line in head.splitlines():
        if line.startswith("error "):
            return line[6:].strip()
    return _error_summary(body or text)


@dataclasses.dataclass
class CaseStatus:
    """One case of :func:`study_status`: its params, hash, state (``"done"``, ``"failed"`` or
    ``"pending"``), the cache or error file, and for a failed case the first line of its error."""
    params: dict
    hash: str
    state: str
    file: pathlib.Path | None = None
    error: str | None = None


def study_status(name_or_module, quick=True, out=None, directory=None):
    """Which cases of a study are done, failed or pending, without running anything.

    A case is ``done`` when its cache file is valid (the same check :func:`run_study` makes),
    ``failed`` when its last run left ``cases/<hash>.error.txt`` (``error`` holds the first line
    of the exception), else ``pending`` (never run, interrupted, or an invalid cache file).

    Returns
    -------
    list of CaseStatus, in the order of ``cases(quick)``.
    """
    mod = load_study(name_or_module, directory)
    name, version, cases, hashes = _study_cases(mod, quick)
    case_dir = pathlib.Path(DEFAULT_OUT if out is None else out) / name / "cases"
    out_list = []
    for c, h in zip(cases, hashes):
        f = case_dir / f"{h}.json"
        if f.exists() and _read_cached(f, name, version, c)[1] is None:
            out_list.append(CaseStatus(c, h, "done", f))
            continue
        e = case_dir / f"{h}.error.txt"
        if e.exists():
            out_list.append(CaseStatus(c, h, "failed", e, _read_error(e)))
        else:
            out_list.append(CaseStatus(c, h, "pending", None))
    return out_list


def format_status(name, statuses, width=None):
    """The text of ``meshless study NAME --status``: one counts line, then one line per case
    (state, params; a failed case's error on the next line), failed cases first, then pending,
    then done."""
    counts = {s: sum(1 for x in statuses if x.state == s) for s in ("done", "failed", "pending")}
    lines = [f"study {name}: {len(statuses)} cases: {counts['done']} done, "
             f"{counts['failed']} failed, {counts['pending']} pending"]
    w = width or 200
    for state in ("failed", "pending", "done"):
        for x in statuses:
            if x.state != state:
                continue
            lines.append(f"  {state:<7}  {_short(x.params, w)}")
            if x.error:
                lines.append(f"           error: {x.error[:w]}")
    return "\n".join(lines)


def run_study(name_or_module, quick=True, workers=None, out=None, progress=True,
              directory=None, scheduler=None):
    """Run a study's cases (skipping cached ones), store each result, then make its report.

    Parameters
    ----------
    name_or_module : str, pathlib.Path or module
        Study name in the studies folder, path of a study file, or an imported study module.
    quick : bool
        Passed to ``cases`` and ``report``: minutes on 2 cores (default) vs the published sizes.
    workers : int, optional
        Worker processes; default ``min(2, os.cpu_count())``. ``1`` runs in this process.
        Ignored with ``scheduler`` (the cluster has its own workers).
    out : str or pathlib.Path, optional
        Results root, default ``./results``; the study writes into ``out/NAME/`` and caches
        cases in ``out/NAME/cases/``.
    progress : bool
        Report progress on stderr: on a terminal one bar (cases done, elapsed, ETA) under one
        line per finished case; redirected, only the lines
        (``[3/12] case n=64 kernel=cubic done in 1.2 s``). False (``--quiet``): neither.
    directory : str or pathlib.Path, optional
        Studies folder (see :func:`studies_dir`).
    scheduler : str, optional
        ``"local:N"`` (a LocalCluster of N workers started for this study) or the address of a
        ``dask.distributed`` scheduler; its workers must be able to import ``meshless`` and
        read the study file at the same path.

    Returns
    -------
    StudyRun

    Raises
    ------
    ValueError
        Unknown study, ``cases`` returning something other than a list of dicts, duplicate
        cases, ``workers < 1``, a bad ``cost``, a malformed or unreachable ``scheduler``, or an
        ``out`` folder that cannot be created or written (checked before any case runs).
    ImportError
        ``scheduler`` without dask.distributed installed (the message names the extra).

    Notes
    -----
    Pool workers exit when the study process dies (even by SIGKILL): see
    :func:`_worker_init`; the worker processes of a ``local:N`` cluster are children of this
    process watched by dask's own parent check. A cached case file is used only when its
    study, version and params match the case and its result is a non-empty dict; otherwise one
    warning line is printed and the case is recomputed.
    """
    from meshless.progress import Bar

    os.environ.setdefault("MPLBACKEND", "Agg")  # before the study imports pyplot; workers inherit
    mod = load_study(name_or_module, directory)
    name = study_name(mod)
    version = getattr(mod, "VERSION", None)
    if workers is None:
        workers = min(2, os.cpu_count() or 1)
    if int(workers) < 1:
        raise ValueError(f"workers={workers}: give at least 1 worker process")
    # a malformed local:N fails before anything else
    sched = parse_scheduler(scheduler) if scheduler is not None else None
    root = pathlib.Path(DEFAULT_OUT if out is None else out) / name
    case_dir = root / "cases"
    check_writable(case_dir, "results folder (--out)")

    name, version, cases, hashes = _study_cases(mod, quick)
    costs = {h: _case_cost(mod, c) for c, h in zip(cases, hashes)}

    results, errors = {}, {}
    for c, h in zip(cases, hashes):
        f = case_dir / f"{h}.json"
        if f.exists():
            result, why = _read_cached(f, name, version, c)
            if why is None:
                results[h] = result
            else:
                print(f"warning: ignoring cached case {f} ({why}); it will be recomputed",
                      file=sys.stderr, flush=True)
    n_total, n_cached = len(cases), len(results)
    todo = [(c, h) for c, h in zip(cases, hashes) if h not in results]
    total_cost = sum(costs.values()) or 1.0
    cached_cost = sum(costs[h] for h in results)
    done = n_cached
    bar = Bar(total_cost, f"study {name}", enabled=progress, start=cached_cost,
              fmt=lambda d, t: f"{done}/{n_total} cases")
    say = bar.log
    where = (f"on dask ({scheduler})" if scheduler is not None
             else "in this process" if min(int(workers), len(todo)) <= 1
             else f"on {min(int(workers), len(todo))} worker processes")
    say(f"study {name}: {n_total} cases ({'quick' if quick else 'full'}), {n_cached} cached "
        f"in {case_dir}, {len(todo)} to run {where}")
    done_cost = cached_cost

    def record(params, h, outcome):
        nonlocal done, done_cost
        status, payload, seconds = outcome
        done += 1
        done_cost += costs[h]
        err_file = case_dir / f"{h}.error.txt"
        if status == "ok":
            doc = {"study": name, "version": version, "params": to_jsonable(params, "params"),
                   "result": payload, "seconds": seconds}
            text = json.dumps(doc, allow_nan=True)
            atomic_write_text(case_dir / f"{h}.json", text)
            if err_file.exists():
                err_file.unlink()
            results[h] = json.loads(text)["result"]
            bar.done = done_cost
            say(f"[{done}/{n_total}] case {_short(params)} done in {seconds:.1f} s")
        else:
            first = _error_summary(payload)
            atomic_write_text(err_file, f"study {name}\nparams {json.dumps(params)}\n"
                                        f"error {first}\n\n{payload}")
            errors[h] = err_file
            bar.done = done_cost
            say(f"[{done}/{n_total}] case {_short(params)} FAILED after {seconds:.1f} s: "
                f"{first} (traceback in {err_file})")

    n_workers = min(int(workers), len(todo))
    try:
        if scheduler is None and n_workers <= 1:
            bar.tick()      # a terminal's bar keeps its clock moving during a long case
            for c, h in todo:
                bar.draw(force=True)
                record(c, h, _execute(mod.run_case, c))
        elif todo:
            # largest first (stable: equal costs keep the order of cases)
            todo = sorted(todo, key=lambda ch: -costs[ch[1]])
            target = str(pathlib.Path(mod.__file__).resolve()) if getattr(mod, "__file__", None) \
                else mod.run_case
            executor, closer = _make_executor(n_workers, scheduler)
            try:
                # local workers share this machine's cores; a remote cluster's are its own
                threads = worker_threads(n_workers) if sched is None else (
                    worker_threads(sched[1]) if sched[0] == "local" else None)
                futures = {executor.submit(_execute, target, c, threads): (c, h)
                           for c, h in todo}
                bar.draw(force=True)
                pending = set(futures)
                while pending:
                    finished, pending = cf.wait(pending, timeout=1.0,
                                                return_when=cf.FIRST_COMPLETED)
                    for fut in finished:
                        c, h = futures[fut]
                        try:
                            outcome = fut.result()
                        except Exception as exc:  # the worker died: BrokenProcessPool, KilledWorker
                            outcome = ("error", _death_message(exc, scheduler), 0.0)
                        record(c, h, outcome)
                    bar.draw()
            except BaseException:
                _shutdown(executor, cancel=True)
                raise
            else:
                _shutdown(executor, cancel=False)
            finally:
                if closer is not None:
                    closer.close()
    finally:
        bar.close()

    ok = [(c, results[h]) for c, h in zip(cases, hashes) if h in results]
    failed = [(c, errors[h]) for c, h in zip(cases, hashes) if h in errors]
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    if ok:
        if "matplotlib" in sys.modules:
            import matplotlib
            matplotlib.use("Agg")
        t0 = time.perf_counter()
        mod.report(ok, root, quick)
        say(f"study {name}: report written to {root} in {time.perf_counter() - t0:.1f} s")
    else:
        say(f"study {name}: no successful case, no report")
    if failed:
        say(f"study {name}: {len(failed)} of {n_total} cases FAILED:")
        for c, f in failed:
            say(f"  {_short(c)}  -> {f}")
    return StudyRun(name=name, out=root, results=ok, failed=failed,
                    computed=len(todo) - len(failed), cached=n_cached)


def _death_message(exc, scheduler):
    if scheduler is None:
        return (f"{type(exc).__name__}: {exc}\nThe worker process running this case died "
                "(os._exit, a crash or out of memory), which also fails cases queued on the "
                "pool; finished cases are kept, rerun the study to retry the rest.\n")
    return (f"{type(exc).__name__}: {exc}\nThe dask workers running this case died each time "
            "it was (re)submitted (distributed's allowed-failures); finished cases are kept, "
            "rerun the study to retry it.\n")


def _shutdown(executor, cancel):
    """Shut a process pool or a dask ClientExecutor down (the latter has no cancel_futures)."""
    if isinstance(executor, cf.ProcessPoolExecutor):
        executor.shutdown(wait=not cancel, cancel_futures=cancel)
    else:
        executor.shutdown(wait=not cancel)


# ------------------------------------------------------------------ tables

def _plain(v):
    return v.item() if hasattr(v, "item") and getattr(v, "ndim", None) == 0 else v


def _cell_csv(v):
    v = _plain(v)
    if isinstance(v, float):
        return repr(v)  # shortest repr that round-trips
    return "" if v is None else str(v)


def _cell_md(v, floatfmt):
    v = _plain(v)
    if v is None:
        s = ""
    elif isinstance(v, float):
        s = floatfmt.format(v)
    else:
        s = str(v)
    return s.replace("|", "\\|").replace("\n", " ")


def write_table(rows, path_stem, columns=None, floatfmt="{:.4g}"):
    """Write ``rows`` as ``path_stem.csv`` (full float precision) and ``path_stem.md`` (pipe table).

    Parameters
    ----------
    rows : list of dict
        One dict per row; a missing key gives an empty cell.
    path_stem : str or pathlib.Path
        Output path without suffix (``out / "orders"`` -> ``orders.csv``, ``orders.md``);
        parent folders are created. Both files are written atomically.
    columns : list of str, optional
        Column order; default: keys in order of first appearance over the rows.
    floatfmt : str
        ``str.format`` spec for floats in the Markdown table.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The CSV and Markdown paths.
    """
    rows = [dict(r) for r in rows]
    if columns is None:
        columns = list(dict.fromkeys(k for r in rows for k in r))
    columns = list(columns)
    if not columns:
        raise ValueError("write_table: no columns given and the rows are empty; pass columns=")
    stem = str(path_stem)
    csv_path, md_path = pathlib.Path(stem + ".csv"), pathlib.Path(stem + ".md")

    buf = _stdio.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_cell_csv(r.get(k)) for k in columns])
    atomic_write_text(csv_path, buf.getvalue())

    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    for r in rows:
        lines.append("| " + " | ".join(_cell_md(r.get(k), floatfmt) for k in columns) + " |")
    atomic_write_text(md_path, "\n".join(lines) + "\n")
    return csv_path, md_path


def write_headline(out, entries) -> pathlib.Path:
    """Write ``out/headline.json`` (the "Study headline contract", docs/usage.md) atomically.

    ``entries``: ``{question: {"label": str, "table": "FILE.md", "better": "lower" | "higher" |
    "closer to 1", "values": {method: float or None}}}``; non-finite values are stored as null
    (shown as "missing" by ``meshless report``).
    """
    import math
    clean = {}
    for q, e in entries.items():
        vals = {}
        for m, v in (e.get("values") or {}).items():
            v = _plain(v)
            vals[m] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) \
                and math.isfinite(v) else None
        clean[q] = {**e, "values": vals}
    out = pathlib.Path(out)
    return atomic_write_text(out / "headline.json", json.dumps(clean, indent=1, sort_keys=True) + "\n")


def write_index(out="results") -> pathlib.Path:
    """Gather every study's Markdown tables under ``out`` into ``out/index.md``.

    One section per study folder, one subsection per table (``*.md``) and a list of its figures
    (``*.png``), so a whole ``meshless study all`` run reads as one report.
    """
    out = pathlib.Path(out)
    lines = ["# meshless results", ""]
    for d in sorted(p for p in out.iterdir() if p.is_dir()) if out.is_dir() else []:
        tables = sorted(d.glob("*.md"))
        figures = sorted(d.glob("*.png"))
        if not tables and not figures:
            continue
        lines += [f"## {d.name}", ""]
        for t in tables:
            text, why = _read_text(t)
            lines += [f"### {t.stem}", "", (text if text is not None else f"({why})").rstrip(), ""]
        if figures:
            lines += ["Figures: " + ", ".join(f"[{f.name}]({d.name}/{f.name})" for f in figures), ""]
    path = out / "index.md"
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


# ------------------------------------------------------------------ failures as data

def _failures():
    import numpy as np
    return (ValueError, ArithmeticError, np.linalg.LinAlgError)


#: the errors a case records as its outcome instead of crashing: the engine's
#: :class:`meshless.errors.Breakdown` (a ValueError), any other ValueError (a refusal, a metric
#: refusing a NaN state), floating-point and linear-algebra errors
FAILURES = _failures()

#: the keys of a failed (or refused) case's record, besides ``status``
FAILURE_KEYS = ("t_fail", "error", "particle", "quantity")
_ERROR_CHARS = 2000


def failure_record(exc, status="failed", t=None, where=None) -> dict:
    """The one encoding of a case that did not run to its end, built from the exception.

    Parameters
    ----------
    exc : BaseException
        What the run raised.  A :class:`meshless.errors.Breakdown` gives its attributes
        (``as_record()``: the time, the particle, the quantity); any other exception gives its
        message and no particle or quantity.
    status : ``"failed"`` (it broke down while running) or ``"unsupported"`` (the scheme
        refused the problem at set-up, before any step).
    t : float, optional
        The time to record when the exception names none (the sample time a study was
        heading for); ignored for ``"unsupported"``, whose ``t_fail`` is None.
    where : str, optional
        A prefix of the error text naming which run of a case failed (``"background run"``).

    Returns
    -------
    dict
        ``{"status", "t_fail", "error", "particle", "quantity"}``: ``error`` is
        ``"Type: message"`` (at most 2000 characters), ``t_fail`` a float or None,
        ``particle`` an int or None, ``quantity`` a string or None.

    Examples
    --------
    >>> from meshless.errors import Breakdown
    >>> exc = Breakdown("internal energy of particle 7 is -0.1", t=0.25, particle=7, quantity="u")
    >>> rec = failure_record(exc)
    >>> rec["status"], rec["t_fail"], rec["particle"], rec["quantity"]
    ('failed', 0.25, 7, 'u')
    >>> rec["error"]
    'Breakdown: internal energy of particle 7 is -0.1'
    >>> failure_record(ValueError("mfm needs a periodic box"), "unsupported")["t_fail"] is None
    True
    """
    if status not in ("failed", "unsupported"):
        raise ValueError(f"failure_record: status={status!r}; use 'failed' or 'unsupported'")
    as_record = getattr(exc, "as_record", None)
    if callable(as_record):
        rec = dict(as_record())
    else:
        rec = {"error": f"{type(exc).__name__}: {exc}", "t_fail": None, "particle": None,
               "quantity": None}
    if rec.get("t_fail") is None and t is not None:
        rec["t_fail"] = float(t)
    if status == "unsupported":
        rec["t_fail"] = None
    err = str(rec.get("error") or type(exc).__name__)
    if where:
        err = f"{where}: {err}"
    rec["error"] = err if len(err) <= _ERROR_CHARS else err[:_ERROR_CHARS - 3] + "..."
    return {"status": status, **{k: rec.get(k) for k in FAILURE_KEYS}}


def case_outcome(result) -> dict:
    """``{"status", "t_fail", "error", "particle", "quantity"}`` of a case's result dict.

    ``status`` is ``"ok"``, ``"failed"`` or ``"unsupported"``.  Reads the one encoding of
    :func:`failure_record` and, for caches written before it, the older ones: a result with a
    ``status`` but without ``particle`` / ``quantity`` (these read as None) and the
    ``{"failed": message}`` of the contact and shocks studies (``t_fail`` None: the old record
    kept no time).

    Examples
    --------
    >>> case_outcome({"blip": 0.5})["status"]
    'ok'
    >>> case_outcome({"failed": "ValueError: u < 0"})["error"]
    'ValueError: u < 0'
    """
    r = result if isinstance(result, dict) else {}
    if "status" in r:
        st = r["status"] if r["status"] in ("ok", "failed", "unsupported") else "failed"
        return {"status": st, **{k: r.get(k) for k in FAILURE_KEYS}}
    if "failed" in r:
        return {"status": "failed", "t_fail": None, "error": str(r["failed"]), "particle": None,
                "quantity": None}
    return {"status": "ok", "t_fail": None, "error": None, "particle": None, "quantity": None}


def status_text(result, width=110) -> str:
    """The one-line status of a case for a table: ``ok``, ``failed at t = 0.31 (particle 12,
    u): message`` or ``unsupported: message`` (the message cut to ``width`` characters).

    Examples
    --------
    >>> status_text({"status": "failed", "t_fail": 0.3125, "error": "Breakdown: u < 0",
    ...              "particle": 12, "quantity": "u"})
    'failed at t = 0.312 (particle 12, u): Breakdown: u < 0'
    >>> status_text({"status": "unsupported", "error": "ValueError: no"})
    'unsupported: ValueError: no'
    """
    o = case_outcome(result)
    if o["status"] == "ok":
        return "ok"
    msg = (o["error"] or "").splitlines()[0] if o["error"] else ""
    msg = msg if len(msg) <= width else msg[:width - 3] + "..."
    if o["status"] == "unsupported":
        return f"unsupported: {msg}"
    where = [f"particle {o['particle']}"] if o["particle"] is not None else []
    where += [str(o["quantity"])] if o["quantity"] else []
    head = "failed" + (f" at t = {o['t_fail']:.3g}" if isinstance(o["t_fail"], (int, float))
                       and not isinstance(o["t_fail"], bool) else "")
    return head + (f" ({', '.join(where)})" if where else "") + f": {msg}"


# ------------------------------------------------------------------ reading tables back

class TableError(ValueError):
    """A results table (CSV) that cannot be used: unreadable, not text, a missing column or a
    cell that is not a number where one is needed.  The message names the file and the field."""


def read_table(path, columns=(), numeric=()):
    """The rows of a CSV written by :func:`write_table`, validated.

    Parameters
    ----------
    path : str or pathlib.Path
    columns : the columns the caller reads (each must be in the header)
    numeric : the columns whose cells must be numbers; they are returned as floats (an empty
        cell, ``nan`` or ``inf`` as None)

    Returns
    -------
    list of dict, or None when the file does not exist (the study has not been run).

    Raises
    ------
    TableError
        The file is unreadable or not UTF-8 text, has no header, lacks one of ``columns`` or
        ``numeric``, or holds a non-numeric cell in a ``numeric`` column; the message names
        the file, the column and the row.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "t.csv").write_text("scheme,l1\\nssph,0.5\\ndisph,\\n")
    >>> read_table(d / "t.csv", ["scheme"], ["l1"])
    [{'scheme': 'ssph', 'l1': 0.5}, {'scheme': 'disph', 'l1': None}]
    >>> read_table(d / "t.csv", ["order"])
    Traceback (most recent call last):
    ...
    meshless.study.TableError: ...t.csv: no column 'order' (its columns: scheme, l1)
    """
    import math
    path = pathlib.Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise TableError(f"{path}: unreadable ({exc.strerror or type(exc).__name__})") from None
    if b"\0" in raw:
        raise TableError(f"{path}: a binary file, not a CSV table")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise TableError(f"{path}: not UTF-8 text (byte {exc.start}); rewrite it with the "
                         "study (meshless study NAME)") from None
    try:
        reader = csv.DictReader(_stdio.StringIO(text))
        header = reader.fieldnames
        rows = list(reader)
    except csv.Error as exc:
        raise TableError(f"{path}: not a CSV table ({exc})") from None
    if not header:
        raise TableError(f"{path}: empty, no header line")
    for c in list(columns) + [c for c in numeric if c not in columns]:
        if c not in header:
            raise TableError(f"{path}: no column {c!r} (its columns: {', '.join(header)})")
    out = []
    for k, r in enumerate(rows, start=2):
        if None in r:      # more cells than the header has columns
            raise TableError(f"{path}, line {k}: {len(header) + len(r[None])} cells for "
                             f"{len(header)} columns")
        row = {key: ("" if v is None else v) for key, v in r.items()}
        for c in numeric:
            s = row[c].strip()
            if s == "":
                row[c] = None
                continue
            try:
                v = float(s)
            except ValueError:
                raise TableError(f"{path}, line {k}: column {c!r} holds {s[:40]!r}, not a "
                                 "number") from None
            row[c] = v if math.isfinite(v) else None
        out.append(row)
    return out


def markdown_table(header, rows) -> str:
    """A pipe table from a header and rows of strings (cells with ``|`` escaped).

    >>> print(markdown_table(["a", "b"], [["1", "x|y"]]))
    | a | b |
    |---|---|
    | 1 | x\\|y |
    """
    esc = lambda c: str(c).replace("|", "\\|")   # noqa: E731
    return "\n".join(["| " + " | ".join(esc(h) for h in header) + " |",
                      "|" + "---|" * len(header)]
                     + ["| " + " | ".join(esc(c) for c in r) + " |" for r in rows])


def scheme_order(names) -> list:
    """``names`` sorted in the one scheme order, ``meshless.hydro.SCHEMES`` (registration
    order), other names after them alphabetically."""
    from meshless.hydro import SCHEMES
    order = {m: k for k, m in enumerate(SCHEMES)}
    return sorted(names, key=lambda m: (order.get(m, len(order)), m))


# ------------------------------------------------------------------ report sections

class ReportWarning(UserWarning):
    """A malformed input of the report (the message names the file and the field); the report
    goes on without it (``meshless report`` prints each once)."""


def _read_text(path):
    """``(text, None)`` or ``(None, reason)`` of a UTF-8 text file."""
    try:
        raw = pathlib.Path(path).read_bytes()
    except OSError as exc:
        return None, f"{path}: unreadable ({exc.strerror or type(exc).__name__})"
    if b"\0" in raw:
        return None, f"{path}: a binary file, not text"
    try:
        return raw.decode("utf-8"), None
    except UnicodeDecodeError as exc:
        return None, f"{path}: not UTF-8 text (byte {exc.start})"


def report_section(out, items=(), rest=True, warn=None) -> str:
    """The Markdown body of a study's section of ``meshless report``, from its result folder.

    Parameters
    ----------
    out : pathlib.Path
        The study's result folder (``results/NAME``).
    items : sequence
        What to show, in order: a string (a paragraph), ``("table", STEM, caption)`` (the
        ``STEM.md`` table :func:`write_table` wrote, under a ``### NAME/STEM`` heading) or
        ``("figure", FILE, caption)`` (a PNG of the folder).  Items whose file is absent are
        left out (a partial run).
    rest : bool
        Append every other ``*.md`` table and ``*.png`` figure of the folder, alphabetically,
        so nothing a study wrote is missing from the report.
    warn : callable(str), optional
        Called with a line naming each table file that is not readable text (it is skipped);
        default: a :class:`ReportWarning`.

    Returns
    -------
    str
        Markdown: paragraphs, ``### NAME/STEM`` headings followed by the table text, and
        ``![NAME/FILE](NAME/FILE)`` image lines (paths relative to the results root).
    """
    out = pathlib.Path(out)
    name = out.name
    lines, shown = [], set()
    if warn is None:
        import warnings

        def warn(msg):
            warnings.warn(msg, ReportWarning, stacklevel=4)

    def table(stem, caption=None):
        f = out / f"{stem}.md"
        shown.add(f.name)
        if not f.is_file():
            return
        text, why = _read_text(f)
        if text is None:
            if warn is not None:
                warn(why + "; left out of the report")
            return
        lines.extend([f"### {name}/{stem}", ""] + ([caption, ""] if caption else [])
                     + [text.rstrip(), ""])

    def figure(fname, caption=None):
        f = out / fname
        shown.add(f.name)
        if not f.is_file():
            return
        lines.extend([f"![{name}/{fname}]({name}/{fname})", ""]
                     + ([f"*{caption}*", ""] if caption else []))

    for it in items:
        if isinstance(it, str):
            lines.extend([it, ""])
        elif it[0] == "table":
            table(it[1], it[2] if len(it) > 2 else None)
        elif it[0] == "figure":
            figure(it[1], it[2] if len(it) > 2 else None)
        else:
            raise ValueError(f"report_section: item {it!r:.60}: use a string, ('table', STEM, "
                             "caption) or ('figure', FILE, caption)")
    if rest and out.is_dir():
        for f in sorted(out.glob("*.md")):
            if f.name not in shown:
                table(f.stem)
        for f in sorted(out.glob("*.png")):
            if f.name not in shown:
                figure(f.name)
    return "\n".join(lines).rstrip() + "\n" if lines else ""
