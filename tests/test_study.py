"""meshless.study: hashing, caching/resume after a kill, error recording, tables, pool."""
import csv
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from meshless import study

STUDY = '''
"""A toy study for the runner's tests."""
import os, pathlib
import numpy as np
from meshless.study import write_table

DESCRIPTION = "toy squares"
HERE = pathlib.Path(__file__).parent

def cases(quick):
    return [{"i": i, "kernel": "cubic"} for i in range(5 if quick else 8)]

def run_case(params):
    i = params["i"]
    if i in (3, 6) and (HERE / "kill").exists():
        os._exit(1)                      # the study process dies mid-run
    if i == 2 and (HERE / "fail").exists():
        raise ValueError(f"case {i} broken on purpose")
    with open(HERE / "counter.txt", "a") as f:
        f.write(f"{i}\\n")
    import numba
    return {"sq": float(i * i), "arr": np.arange(i), "pid": os.getpid(),
            "threads": numba.get_num_threads()}

def report(results, out, quick):
    rows = [{"i": p["i"], "sq": r["sq"], "len": len(r["arr"])} for p, r in results]
    write_table(rows, out / "squares", ["i", "sq", "len"])
'''


@pytest.fixture
def toy(tmp_path):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "toy.py").write_text(STUDY)
    return d


def _counter(d):
    f = d / "counter.txt"
    return sorted(int(s) for s in f.read_text().split()) if f.exists() else []


def _cli(args, env_extra=None, timeout=120):
    env = dict(os.environ, **(env_extra or {}))
    return subprocess.run([sys.executable, "-m", "meshless", *args], capture_output=True,
                          text=True, env=env, timeout=timeout)


def test_case_hash_canonical():
    a = study.case_hash("s", {"n": 4, "k": "cubic", "x": (1, 2)})
    assert a == study.case_hash("s", {"k": "cubic", "x": [1, 2], "n": np.int64(4)})
    assert len(a) == 40 and int(a, 16) >= 0
    assert a != study.case_hash("t", {"n": 4, "k": "cubic", "x": (1, 2)})
    assert a != study.case_hash("s", {"n": 4, "k": "cubic", "x": (1, 2)}, version=2)
    assert a != study.case_hash("s", {"n": 5, "k": "cubic", "x": (1, 2)})


def test_killed_study_resumes_without_recomputing(toy, tmp_path):
    out = tmp_path / "out"
    args = ["study", "toy", "--studies-dir", str(toy), "--out", str(out), "--workers", "1"]
    (toy / "kill").touch()
    first = _cli(args)
    assert first.returncode == 1, first.stderr       # os._exit(1) inside case 3
    cases_dir = out / "toy" / "cases"
    assert _counter(toy) == [0, 1, 2]
    assert len(list(cases_dir.glob("*.json"))) == 3  # finished cases were kept
    assert not (out / "toy" / "squares.csv").exists()
    assert not list(cases_dir.glob(".*tmp*"))        # no half-written files

    (toy / "kill").unlink()
    second = _cli(args)
    assert second.returncode == 0, second.stderr
    assert "3 cached" in second.stderr
    assert _counter(toy) == [0, 1, 2, 3, 4]          # each case computed exactly once
    assert len(list(cases_dir.glob("*.json"))) == 5
    rows = list(csv.DictReader(open(out / "toy" / "squares.csv")))
    assert [(int(r["i"]), float(r["sq"]), int(r["len"])) for r in rows] == \
        [(i, float(i * i), i) for i in range(5)]

    third = _cli(args)                                # everything cached: nothing recomputed
    assert third.returncode == 0 and _counter(toy) == [0, 1, 2, 3, 4]


def test_failing_case_recorded_and_report_runs(toy, tmp_path, capsys):
    (toy / "fail").touch()
    run = study.run_study("toy", workers=1, out=tmp_path / "out", directory=toy)
    assert [p["i"] for p, _ in run.results] == [0, 1, 3, 4]
    assert [p["i"] for p, _ in run.failed] == [2]
    err_file = run.failed[0][1]
    assert err_file.name.endswith(".error.txt")
    text = err_file.read_text()
    assert "ValueError: case 2 broken on purpose" in text and "Traceback" in text
    assert "FAILED" in capsys.readouterr().err
    # report ran on the successful ones; numpy arrays were stored as lists
    md = (run.out / "squares.md").read_text().splitlines()
    assert md[0] == "| i | sq | len |" and len(md) == 2 + 4
    assert run.results[-1][1]["arr"] == [0, 1, 2, 3]
    # the CLI exits non-zero while a case fails
    args = ["study", "toy", "--studies-dir", str(toy), "--out", str(tmp_path / "out"),
            "--workers", "1"]
    assert _cli(args).returncode == 1
    # fixed: the rerun computes only the failed case and removes its error file
    (toy / "fail").unlink()
    run2 = study.run_study("toy", workers=1, out=tmp_path / "out", directory=toy, progress=False)
    assert run2.ok and run2.computed == 1 and run2.cached == 4
    assert not err_file.exists()
    assert _counter(toy) == [0, 1, 2, 3, 4]


def test_process_pool_and_worker_death(toy, tmp_path, capsys):
    run = study.run_study(toy / "toy.py", workers=2, out=tmp_path / "out")
    assert run.ok and run.computed == 5
    pids = {r["pid"] for _, r in run.results}
    assert os.getpid() not in pids                    # ran in worker processes
    # each of the two workers runs its share of the cores, not every core
    assert {r["threads"] for _, r in run.results} == {study.worker_threads(2)}
    err = capsys.readouterr().err
    assert "[5/5] case " in err and " done in " in err
    # a worker that dies is a failed case, not a hung or crashed runner
    (toy / "kill").touch()
    run2 = study.run_study("toy", quick=False, workers=2, out=tmp_path / "out", directory=toy,
                           progress=False)
    assert run2.cached == 5
    done = {p["i"] for p, _ in run2.results}
    failed = {p["i"] for p, _ in run2.failed}
    assert done | failed == set(range(8)) and not done & failed
    assert 6 in failed
    assert "worker process" in run2.failed[0][1].read_text()


def test_worker_threads_share_the_cores():
    assert [study.worker_threads(w, cpus=2) for w in (1, 2, 3)] == [2, 1, 1]
    assert [study.worker_threads(w, cpus=8) for w in (1, 2, 3, 8, 16)] == [8, 4, 2, 1, 1]


def test_write_table_csv_and_markdown(tmp_path):
    rows = [{"estimator": "sph", "order": 0.0123456789, "n": np.int64(32)},
            {"estimator": "mls|1", "order": np.float64(1.98765), "n": 64, "extra": "x"}]
    csv_path, md_path = study.write_table(rows, tmp_path / "sub" / "orders")
    assert csv_path.name == "orders.csv" and md_path.name == "orders.md"
    assert csv_path.read_text().splitlines() == [
        "estimator,order,n,extra", "sph,0.0123456789,32,", "mls|1,1.98765,64,x"]
    assert md_path.read_text().splitlines() == [
        "| estimator | order | n | extra |", "|---|---|---|---|",
        "| sph | 0.01235 | 32 |  |", "| mls\\|1 | 1.988 | 64 | x |"]
    study.write_table(rows, tmp_path / "two", columns=["n", "estimator"])
    assert (tmp_path / "two.csv").read_text().splitlines()[:2] == ["n,estimator", "32,sph"]


def test_load_study_errors(toy, tmp_path):
    with pytest.raises(ValueError, match="no study named 'nope'.*available: toy"):
        study.load_study("nope", toy)
    (toy / "broken.py").write_text("def cases(quick):\n    return []\n")
    with pytest.raises(ValueError, match="run_case, report"):
        study.load_study("broken", toy)
    (toy / "dup.py").write_text(textwrap.dedent("""
        def cases(quick): return [{"a": 1}, {"a": 1}]
        def run_case(p): return {}
        def report(r, o, q): pass
    """))
    with pytest.raises(ValueError, match="appears twice"):
        study.run_study("dup", directory=toy, out=tmp_path / "o", progress=False)


def test_list_studies_and_env(toy, monkeypatch):
    (toy / "_helper.py").write_text("x = 1\n")
    (toy / "other.py").write_text('"""Docstring line one.\n\nmore"""\n')
    assert study.list_studies(toy) == [("other", "Docstring line one."), ("toy", "toy squares")]
    monkeypatch.setenv("MESHLESS_STUDIES", str(toy))
    assert study.studies_dir() == toy
    monkeypatch.delenv("MESHLESS_STUDIES")
    import meshless
    assert study.studies_dir() == __import__("pathlib").Path(meshless.__file__).resolve().parents[1] / "studies"


def test_scheduler_without_dask_is_a_clear_error(toy, tmp_path, monkeypatch):
    # dask is in the test extra: hide it (a None entry in sys.modules makes the import fail)
    import sys
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ImportError, match=r"pip install 'dask\[distributed\]'"):
        study.run_study("toy", directory=toy, out=tmp_path / "o", scheduler="tcp://127.0.0.1:1",
                        progress=False)


def test_write_index_gathers_every_table(tmp_path):
    from meshless import study

    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    study.write_table([{"x": 1, "y": 2.5}], tmp_path / "a" / "t1", ["x", "y"])
    study.write_table([{"z": "q"}], tmp_path / "b" / "t2", ["z"])
    (tmp_path / "b" / "fig.png").write_bytes(b"")
    text = study.write_index(tmp_path).read_text()
    assert text.index("## a") < text.index("### t1") < text.index("## b") < text.index("### t2")
    assert "| 1 | 2.5 |" in text and "| q |" in text and "[fig.png](b/fig.png)" in text


SLOW_TOY = '''
import os, pathlib, time
HERE = pathlib.Path(__file__).parent

def cases(quick):
    return [{"i": i} for i in range(6)]

def run_case(params):
    i = params["i"]
    if i == 1 and (HERE / "fail").exists():
        raise ValueError(f"case {i} broken on purpose\\nsecond line of the message")
    time.sleep(0.4)
    with open(HERE / "counter.txt", "a") as f:
        f.write(f"{i}\\n")
    return {"i": i}

def report(results, out, quick):
    (out / "rows.txt").write_text(" ".join(str(p["i"]) for p, _ in results))
'''


def _status_counts(text):
    import re
    m = re.search(r"(\d+) cases: (\d+) done, (\d+) failed, (\d+) pending", text)
    assert m, text
    return tuple(int(g) for g in m.groups())


@pytest.mark.skipif(not hasattr(__import__("signal"), "SIGKILL"), reason="needs SIGKILL")
def test_sigkilled_study_resumes_and_status_counts(tmp_path):
    """Issue 10: a study SIGKILLed mid-way resumes computing only the missing cases, and
    --status reports done / failed / pending (with the first line of the error) before and
    after, without running anything."""
    import signal
    import time
    d = tmp_path / "studies"
    d.mkdir()
    (d / "slow.py").write_text(SLOW_TOY)
    (d / "fail").touch()
    out = tmp_path / "out"
    args = ["study", "slow", "--studies-dir", str(d), "--out", str(out), "--workers", "1"]
    st0 = _cli(args + ["--status"])
    assert st0.returncode == 0 and _status_counts(st0.stdout) == (6, 0, 0, 6)
    p = subprocess.Popen([sys.executable, "-m", "meshless", *args, "--quiet"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        t0 = time.time()
        while len(_counter(d)) < 2 and time.time() - t0 < 60:
            time.sleep(0.05)
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait()
    done_before = _counter(d)
    assert 2 <= len(done_before) < 5 and 1 not in done_before
    st1 = _cli(args + ["--status"])
    total, done, failed, pending = _status_counts(st1.stdout)
    assert (total, done, failed, pending) == (6, len(done_before), 1, 6 - 1 - len(done_before))
    lines = st1.stdout.splitlines()
    k = next(j for j, s in enumerate(lines) if s.strip().startswith("failed"))
    assert "i=1" in lines[k]
    assert lines[k + 1].strip() == "error: ValueError: case 1 broken on purpose"
    assert _counter(d) == done_before                      # --status ran nothing

    (d / "fail").unlink()
    r = _cli(args)
    assert r.returncode == 0, r.stderr
    assert f"{len(done_before)} cached" in r.stderr
    assert _counter(d) == list(range(6))                   # each case computed exactly once
    assert _status_counts(_cli(args + ["--status"]).stdout) == (6, 6, 0, 0)
    assert (out / "slow" / "rows.txt").read_text() == "0 1 2 3 4 5"


def test_default_cost_and_largest_first(toy, tmp_path, monkeypatch):
    assert study.default_cost({"n": 10, "dim": 2}) == pytest.approx(100 ** 1.5)
    assert study.default_cost({"N": 1000, "dim": 3, "t_end": 2.0}) == pytest.approx(2e4)
    assert study.default_cost({"kernel": "cubic"}) == 1.0
    assert study.default_cost({"n": 8, "dim": True}) == pytest.approx(64)   # bool ignored
    # a study's cost() orders a pool's submissions: the largest case starts first
    (toy / "ordered.py").write_text(
        "import os, time, pathlib\nHERE = pathlib.Path(__file__).parent\n"
        "def cases(q): return [{'i': i} for i in range(4)]\n"
        "def cost(p): return float(p['i'])\n"
        "def run_case(p):\n"
        "    with open(HERE / 'order.txt', 'a') as f: f.write(f\"{p['i']}\\n\")\n"
        "    time.sleep(0.2)\n    return {'i': p['i']}\n"
        "def report(r, o, q): pass\n")
    # the order of submission is the claim; the order the workers start in is not (a worker
    # whose spawn stalls under load lets the other take the next case first), so the pool's
    # submissions are recorded, and the cases still run on a real pool of two
    submitted = []
    make = study._make_executor

    class Recording:
        def __init__(self, ex):
            self._ex = ex

        def submit(self, fn, target, case, *args):
            submitted.append(case["i"])
            return self._ex.submit(fn, target, case, *args)

        def __getattr__(self, name):
            return getattr(self._ex, name)

    def recording(workers, scheduler):
        ex, closer = make(workers, scheduler)
        return Recording(ex), closer
    monkeypatch.setattr(study, "_make_executor", recording)
    run = study.run_study("ordered", workers=2, out=tmp_path / "o", directory=toy, progress=False)
    assert run.ok
    assert submitted == [3, 2, 1, 0]
    assert sorted(int(s) for s in (toy / "order.txt").read_text().split()) == [0, 1, 2, 3]
    (toy / "badcost.py").write_text((toy / "ordered.py").read_text().replace(
        "return float(p['i'])", "return float('nan')"))
    with pytest.raises(ValueError, match="cost.*return a finite number"):
        study.run_study("badcost", workers=2, out=tmp_path / "o", directory=toy, progress=False)


def test_malformed_local_scheduler_is_a_usage_error(toy, tmp_path):
    for bad in ("local:0", "local:x", "local"):
        r = _cli(["study", "toy", "--studies-dir", str(toy), "--out", str(tmp_path / "o"),
                  "--scheduler", bad])
        assert r.returncode == 2 and "write local:N with N >= 1" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
    assert _counter(toy) == []


# ------------------------------------------------------------------ failures as data (issue 18)

def test_failure_records_from_breakdown_attributes():
    """One encoding of a failed case, read from the Breakdown's attributes (never from its
    message): a message whose text names another time, particle or quantity does not change
    the record; a refusal at set-up is "unsupported" with no time; old caches still read."""
    from meshless.errors import Breakdown
    from meshless.study import case_outcome, failure_record, status_text
    exc = Breakdown("internal energy of particle 3 is -1 at t=9.9 (quantity rho)", t=0.125,
                    particle=16, quantity="u", value=-4.36)
    rec = failure_record(exc, t=0.5)
    assert rec == {"status": "failed", "t_fail": 0.125, "particle": 16, "quantity": "u",
                   "error": "Breakdown: internal energy of particle 3 is -1 at t=9.9 "
                            "(quantity rho)"}
    assert failure_record(ValueError("a metric refused NaN"), t=0.5) == {
        "status": "failed", "t_fail": 0.5, "particle": None, "quantity": None,
        "error": "ValueError: a metric refused NaN"}
    un = failure_record(exc, "unsupported")
    assert un["status"] == "unsupported" and un["t_fail"] is None
    assert failure_record(exc, where="background run")["error"].startswith("background run: ")
    assert len(failure_record(ValueError("x" * 5000))["error"]) == 2000
    with pytest.raises(ValueError, match="status='broken'"):
        failure_record(exc, "broken")
    assert status_text(rec) == ("failed at t = 0.125 (particle 16, u): Breakdown: internal "
                                "energy of particle 3 is -1 at t=9.9 (quantity rho)")
    assert status_text(un, width=30) == "unsupported: Breakdown: internal energy ..."
    assert status_text({"blip": 0.5}) == "ok"
    # the caches of before: {"failed": message} (contact, shocks) and a status without particle
    assert case_outcome({"failed": "ValueError: u < 0"}) == {
        "status": "failed", "t_fail": None, "error": "ValueError: u < 0", "particle": None,
        "quantity": None}
    assert status_text({"failed": "ValueError: u < 0"}) == "failed: ValueError: u < 0"
    assert case_outcome({"status": "failed", "t_fail": 0.3, "error": "E"})["particle"] is None
    # the record survives the cache (JSON) unchanged
    assert json.loads(json.dumps(rec)) == rec


def test_studies_record_a_breakdown_and_a_refusal(tmp_path):
    """Through the studies' helper (studies/_flows.py): a real breakdown of the engine (ssph on
    the 1D free surface, n = 8: u < 0 at particle 16) is "failed" with the engine's time,
    particle and quantity; mfm on the stiffened gas is "unsupported"; run_series keeps the samples
    before the breakdown.

    After the merge of issues 17, 19 and 20: ``problems.get`` defaults to the problem's own
    dimension (2 for free_surface, where n = 8 is refused at set-up: H larger than half the
    periodic box), so the 1D column is asked for by ``dim=1``; the breakdown is checked at the
    ``classic`` settings (cubic, constant viscosity: t_fail 0.0223, in the band; at the
    defaults, quintic with the switch, it comes earlier, 0.0145). The refusal is mfm's of an
    equation of state outside hydro/eos.py (it runs the stiffened gas and the Tait equation
    since issue 18's EOS item): efg, the refusal here before, runs walls since issue 19 and free
    surfaces, 1D included, since its cut cells."""
    from meshless import problems
    from meshless.study import load_helper, studies_dir
    flows = load_helper(studies_dir() / "kh.py", "_flows")
    prob = problems.get("free_surface", dim=1, n=8)
    classic = flows.run_options("ssph", "classic")
    with pytest.raises(flows.CaseFailed) as info:
        flows.run(prob, "ssph", t_end=0.05, **classic)
    rec = info.value.record
    assert rec["status"] == "failed" and rec["particle"] == 16 and rec["quantity"] == "u"
    assert 0.02 < rec["t_fail"] < 0.025 and "internal energy of particle 16" in rec["error"]
    class VanDerWaals:            # an equation of state mfm's Riemann solver does not take
        gamma = 1.4

        def pressure(self, rho, u):
            return 0.4 * rho * u

        def sound_speed(self, rho, u):
            return np.sqrt(1.4 * 0.4 * u)

    foreign = problems.get("sod", n=40)
    foreign.eos = VanDerWaals()
    with pytest.raises(flows.CaseFailed) as info:
        flows.run(foreign, "mfm", t_end=0.05)
    assert info.value.record["status"] == "unsupported"
    assert "supports IdealGas, StiffenedGas, Tait only" in info.value.record["error"]
    r = flows.run_series(prob, "ssph", [0.0, 0.01, 0.02, 0.03, 0.04],
                         lambda st, t: {"t": t}, **classic)
    assert r["t"] == [0.0, 0.01, 0.02] and r["status"] == "failed"
    assert (r["particle"], r["quantity"]) == (16, "u") and 0.02 < r["t_fail"] < 0.03


def test_studies_follow_the_one_scheme_order_live(monkeypatch):
    """Every hydro study lists its schemes in hydro.SCHEMES's order, read at each use: a
    scheme registered after the study was imported joins its cases and headline by name."""
    from meshless import hydro
    from meshless.hydro.sph.schemes import SSPH
    from meshless.study import load_study
    names = ("acoustic", "contact", "hydrostatic", "kh", "noise", "shocks")
    mods = {n: load_study(n) for n in names}
    for n, mod in mods.items():
        assert list(mod.SCHEMES) == list(hydro.SCHEMES), n

    class Late(SSPH):
        name = "late-test"

    monkeypatch.setitem(hydro.SCHEMES, "late-test", Late)
    for n, mod in mods.items():
        assert list(mod.SCHEMES)[-1] == "late-test", n
        assert any(c.get("scheme") == "late-test" for c in mod.cases(True)), n
    assert "late-test" in mods["contact"].headline([], [])["contact_blip"]["values"]


def test_pool_workers_know_the_schemes_registered_in_the_study_process(tmp_path, monkeypatch):
    """A scheme registered from a user's module runs by name in the pool's workers too (they
    import the modules of the registered schemes, meshless.study.user_scheme_modules)."""
    from meshless import hydro, study
    (tmp_path / "plug_scheme_mod.py").write_text(textwrap.dedent('''
        from meshless import hydro
        from meshless.hydro.sph.schemes import SSPH

        @hydro.register
        class Plug(SSPH):
            name = "plug-test"
        '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(hydro.SCHEMES, "ssph", hydro.SCHEMES["ssph"])   # restored after
    import plug_scheme_mod   # noqa: F401  (registers plug-test here)
    try:
        assert study.user_scheme_modules() == ("plug_scheme_mod",)
        d = tmp_path / "studies"
        d.mkdir()
        (d / "knows.py").write_text(textwrap.dedent('''
            def cases(quick):
                return [{"k": 0}, {"k": 1}]
            def run_case(p):
                from meshless import hydro
                return {"known": "plug-test" in hydro.SCHEMES}
            def report(results, out, quick):
                pass
            '''))
        run = study.run_study("knows", workers=2, out=tmp_path / "res", directory=d,
                              progress=False)
        assert run.ok and [r["known"] for _, r in run.results] == [True, True]
    finally:
        hydro.SCHEMES.pop("plug-test", None)
        sys.modules.pop("plug_scheme_mod", None)


def test_list_studies_survives_unreadable_files_and_caches(tmp_path):
    """A study file that is not UTF-8 or holds a NUL byte is listed as unreadable (never a
    crash); a description is re-read when its file changes."""
    from meshless.study import list_studies
    (tmp_path / "bin.py").write_bytes(b"\xff\xfe\x00junk")
    (tmp_path / "nul.py").write_bytes(b"x = 1\x00\n")
    (tmp_path / "ok.py").write_text('DESCRIPTION = "first"\n')
    got = dict(list_studies(tmp_path))
    assert got["bin"].startswith("(unreadable: ") and got["nul"].startswith("(unreadable: ")
    assert got["ok"] == "first"
    (tmp_path / "ok.py").write_text('DESCRIPTION = "second, longer"\n')
    assert dict(list_studies(tmp_path))["ok"] == "second, longer"
