"""Studies on a dask.distributed cluster (issue 10, item 1): the same tables as the local pool,
and a killed worker loses only its running case, which is resubmitted."""
import filecmp
import os
import pathlib
import signal
import subprocess
import sys
import time

import pytest

from meshless import study

pytest.importorskip("dask.distributed", reason="needs the optional extra 'dist'")

REPO = pathlib.Path(__file__).resolve().parents[1]

#: the quick consistency study on a reduced grid: n = 16 and 22 per side (2D, lattice and glass,
#: both neighbour regimes, and the FEM cases), so both executors stay fast
SMALL = f'''
"""Quick consistency study on a reduced case list (test of the executors)."""
from meshless.study import load_study
_c = load_study({str(REPO / "studies" / "consistency.py")!r})
VERSION = _c.VERSION

def cases(quick):
    out = []
    for c in _c.cases(True):
        if c["n"] not in (32, 45) or c.get("arrangement") == "perturbed":
            continue
        n = c["n"] // 2
        c = dict(c, n=n)
        if c["kind"] == "particles":
            c.update(n_coarsest=16, seed=1000 + n)
        out.append(c)
    return out

run_case = _c.run_case
report = _c.report
'''


def test_local_cluster_workers_share_the_cores(tmp_path):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "threads.py").write_text(
        "def cases(quick):\n    return [{'i': i} for i in range(2)]\n"
        "def run_case(params):\n    import numba\n    return {'t': numba.get_num_threads()}\n"
        "def report(results, out, quick):\n    pass\n")
    run = study.run_study("threads", out=tmp_path / "out", directory=d, progress=False,
                          scheduler="local:2")
    assert run.ok and {r["t"] for _, r in run.results} == {study.worker_threads(2)}


def test_local_cluster_tables_identical_to_process_pool(tmp_path):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "consistency_small.py").write_text(SMALL)
    pool = study.run_study("consistency_small", workers=2, out=tmp_path / "pool", directory=d,
                           progress=False)
    dask = study.run_study("consistency_small", out=tmp_path / "dask", directory=d,
                           progress=False, scheduler="local:2")
    assert pool.ok and dask.ok and pool.computed == dask.computed == 6
    a, b = tmp_path / "pool" / "consistency_small", tmp_path / "dask" / "consistency_small"
    tables = sorted(p.name for p in a.iterdir() if p.suffix in (".csv", ".md", ".json"))
    assert {"errors.csv", "errors.md", "orders.csv", "orders.md", "headline.json"} <= set(tables)
    match, mismatch, errors = filecmp.cmpfiles(a, b, tables, shallow=False)
    assert not mismatch and not errors, (mismatch, errors)
    # the orders table is not empty: two resolutions per series
    assert len((a / "orders.csv").read_text().splitlines()) > 20


KILLABLE = '''
import os, pathlib, time
HERE = pathlib.Path(__file__).parent

def cases(quick):
    return [{"i": i, "N": 1000 if i == 0 else 10} for i in range(5)]   # case 0 is the largest

def run_case(params):
    i = params["i"]
    if i == 0 and not (HERE / "victim").exists():
        (HERE / "victim").write_text(str(os.getpid()))   # first attempt: wait to be killed
        time.sleep(120)
    else:
        time.sleep(0.3)
    with open(HERE / "counter.txt", "a") as f:
        f.write(f"{i} {os.getpid()}\\n")
    return {"i": i, "pid": os.getpid()}

def report(results, out, quick):
    (out / "rows.txt").write_text(" ".join(str(r["i"]) for _, r in results))
'''


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_killed_worker_loses_only_its_running_case(tmp_path):
    d = tmp_path / "studies"
    d.mkdir()
    (d / "killable.py").write_text(KILLABLE)
    p = subprocess.Popen([sys.executable, "-m", "meshless", "study", "killable", "--studies-dir",
                          str(d), "--out", str(tmp_path / "out"), "--scheduler", "local:2"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.time()
        # the worker creates the file, then writes its pid: wait for the pid, not the file
        while time.time() - t0 < 120:
            text = (d / "victim").read_text() if (d / "victim").exists() else ""
            if text.strip():
                break
            assert p.poll() is None, p.communicate()
            time.sleep(0.1)
        victim = int((d / "victim").read_text())
        os.kill(victim, signal.SIGKILL)              # the worker running case 0 dies
        out, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 0, err
    runs = [tuple(map(int, s.split())) for s in (d / "counter.txt").read_text().splitlines()]
    assert sorted(i for i, _ in runs) == [0, 1, 2, 3, 4]      # each case finished exactly once
    assert dict(runs)[0] != victim                            # case 0 was resubmitted elsewhere
    assert (tmp_path / "out" / "killable" / "rows.txt").read_text() == "0 1 2 3 4"
    assert "5 cases ok (0 cached, 5 computed), 0 failed" in out
