"""Issue 17, Deliver 4: memory is estimated before allocating.

* every problem knows its particle count from n, dim and its parameters without building
  (``problems.particle_count``): equal to the built count (exact layouts) or within 5 %;
* ``problems.get``, ``hydro.run`` and ``meshless run`` refuse a resolution whose estimate
  exceeds the available memory or ``max_memory`` / ``--max-memory``, naming the count, the
  estimate and the fix, before allocating (the issue's ``sod --n 1000000000``, ``kh --n
  100000``, ``noh --dim 3 --n 2000``: each refused in well under a second);
* a MemoryError anywhere in the CLI is one line and exit status 2;
* (not here: a measurement) the estimate is an upper bound of the measured peak RSS within 25 %
  (``benchmarks/bench_memory.py``; the measured table is in docs/reliability.md).
"""
import time

import numpy as np
import pytest

from meshless import cli, hydro, memory, problems
from meshless.hydro import memory as hydro_memory

#: (name, dim, n, params): every problem, each dimension it has, two sizes, the parameters that
#: change the layout
EXACT_CASES = [
    ("sod", 1, 40, {}), ("sod", 2, 24, {}), ("sod", 3, 12, {}), ("sod", 1, 41, {"boundary": "walls"}),
    ("sod", 2, 20, {"n_cross": 5, "boundary": "walls"}),
    ("sod", 1, 50, {"left": (1.0, 0.0, 1.0), "right": (0.5, 0.0, 1.0)}),
    ("strong_shock", 1, 60, {}), ("strong_shock", 2, 16, {}),
    ("contact", 1, 32, {}), ("contact", 2, 16, {"contrast": 10}), ("contact", 3, 8, {}),
    ("contact", 2, 12, {"width": 0.3}),
    ("square", None, 16, {}), ("square", 2, 24, {"contrast": 10, "side": 0.25}),
    ("soundwave", 1, 30, {}), ("soundwave", 2, 12, {}), ("soundwave", 3, 8, {}),
    ("noh", 1, 20, {}), ("noh", 2, 12, {}), ("noh", 3, 8, {"L": 0.8, "t_end": 0.3}),
    ("kh", None, 16, {}), ("kh", 3, 8, {"layers": 4}),
    ("gresho", None, 12, {}), ("gresho", 3, 8, {"layers": 3}),
    ("gresho", None, 16, {"lattice_kind": "hex"}), ("soundwave", 2, 16, {"kind": "hex"}),
    ("soundwave", 3, 8, {"kind": "hex"}), ("kh", None, 16, {"lattice": "hex"}),
    ("hydrostatic", 1, 16, {}), ("hydrostatic", 2, 16, {"wall_rows": 3}),
    ("hydrostatic", 3, 8, {"depth_upper": 0.25}),
    ("free_surface", None, 16, {}), ("free_surface", 2, 20, {"depth": 0.5, "width": 0.25}),
    ("shear", None, 16, {}), ("shear", 2, 40, {}),
]


@pytest.mark.parametrize("name,dim,n,params", EXACT_CASES)
def test_particle_count_equals_the_built_count(name, dim, n, params):
    kw = {} if dim is None else {"dim": dim}
    built = problems.get(name, n=n, **kw, **params).n_particles
    assert problems.particle_count(name, n=n, **kw, **params) == built


@pytest.mark.parametrize("name,dim,n,params", [
    ("acoustic_contact", 1, 100, {}), ("acoustic_contact", 1, 60, {"contrast": 10}),
    ("acoustic_contact", 2, 32, {"fem_n": 16}), ("kh", None, 16, {"variant": "sharp"})])
def test_particle_count_estimates_within_5_percent(name, dim, n, params):
    kw = {} if dim is None else {"dim": dim}
    built = problems.get(name, n=n, **kw, **params).n_particles
    est = problems.particle_count(name, n=n, **kw, **params)
    assert abs(est / built - 1) < 0.05, (est, built)


def test_particle_count_of_huge_resolutions_is_instant():
    t0 = time.perf_counter()
    assert problems.particle_count("sod", n=10 ** 9) == 1_999_999_998
    assert problems.particle_count("kh", n=100_000) == 10 ** 10
    assert problems.particle_count("noh", dim=3, n=2000) == 5000 ** 3
    assert problems.particle_count("shear", n=10 ** 6) == pytest.approx(
        np.pi * (2.0 ** 2 - 0.5 ** 2) / (4e-6) ** 2, rel=1e-9)
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("name,kw,count", [("sod", {"n": 10 ** 9}, "1,999,999,998"),
                                           ("kh", {"n": 100_000}, "10,000,000,000"),
                                           ("noh", {"dim": 3, "n": 2000}, "125,000,000,000")])
def test_get_refuses_before_allocating(name, kw, count):
    t0 = time.perf_counter()
    with pytest.raises(memory.MemoryEstimateError, match=rf"has {count} particles and needs "
                                                         r"about [\d.]+ [GTP]iB, more than"):
        problems.get(name, **kw)
    assert time.perf_counter() - t0 < 2.0


def test_max_memory_limit_and_suggested_n():
    with pytest.raises(ValueError, match=r"problem 'sod' at n=100000 has 199,998 particles and "
                                         r"needs about 27.5 MiB, more than the limit max_memory "
                                         r"\(--max-memory\) of 1 MiB: lower n to about n=3640"):
        problems.get("sod", n=100_000, max_memory="1M")
    assert problems.get("sod", n=100, max_memory="1M").n_particles == 198
    for bad in ("lots", "-4G", 0, "1e400"):
        with pytest.raises(ValueError, match="memory size"):
            problems.get("sod", n=100, max_memory=bad)
    assert memory.parse_size("4G") == 4 * 2 ** 30 and memory.parse_size("2.5GB") == 2.5e9
    assert memory.parse_size("512MiB") == 2 ** 29 and memory.parse_size(1024) == 1024


def test_available_memory_from_meminfo(tmp_path):
    f = tmp_path / "meminfo"
    f.write_text("MemTotal:       24000000 kB\nMemFree:  1 kB\nMemAvailable:   2000 kB\n")
    assert memory.available(f) == 2000 * 1024
    assert memory.available(tmp_path / "none") is None
    assert memory.available() is None or memory.available() > 2 ** 26


def test_hydro_run_checks_before_the_pair_lists(monkeypatch):
    prob = problems.get("sod", n=200)
    monkeypatch.setattr(memory, "LIMIT", 100 * 2 ** 20)        # below the 180 MiB base
    with pytest.raises(memory.MemoryEstimateError, match=r"problem 'sod' with ssph has 396 "
                                                         r"particles and needs about 181 MiB, "
                                                         r"more than .* of 100 MiB: the limit is "
                                                         r"below the 180 MiB"):
        hydro.run(prob, scheme="ssph", progress=False)
    monkeypatch.setattr(memory, "LIMIT", None)
    assert hydro.run(prob, scheme="ssph", progress=False, max_steps=1).steps == 1


def test_estimate_grows_with_neighbours_and_scheme():
    a = hydro_memory.estimate("gresho", "ssph", n=64)
    b = hydro_memory.estimate("gresho", "ssph", n=64, neighbours=64)
    c = hydro_memory.estimate("gresho", "efg", n=64)
    assert a["count"] == 4096 and abs(b["pairs"] - 2 * a["pairs"]) <= 1 and b["bytes"] > a["bytes"]
    assert c["pairs"] < a["pairs"] and c["bytes"] > a["bytes"]      # efg: few pairs, big rows
    prob = problems.get("gresho", n=64)
    assert hydro_memory.estimate(prob, "ssph") == a


@pytest.mark.parametrize("argv,count", [
    (["run", "sod", "--scheme", "ssph", "--n", "1000000000"], "1,999,999,998"),
    (["run", "kh", "--scheme", "disph", "--n", "100000"], "10,000,000,000"),
    (["run", "noh", "--scheme", "ssph", "--dim", "3", "--n", "2000"], "125,000,000,000"),
    (["run", "sod", "--scheme", "efg", "--n", "40000", "--max-memory", "200M"], "79,992")])
def test_cli_refuses_in_one_line_exit_2(argv, count, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    t0 = time.perf_counter()
    assert cli.main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert time.perf_counter() - t0 < 5.0
    assert err.count("\n") == 1 and err.startswith("meshless run: error: meshless run ")
    assert f"has {count} particles and needs about" in err and "lower n to about n=" in err
    assert not (tmp_path / "o").exists()                # nothing was started


def test_cli_memory_error_anywhere_is_one_line_exit_2(capsys, monkeypatch, tmp_path):
    from meshless import cli_run

    def boom(args):
        np.empty((2 ** 22, 2 ** 22, 2 ** 8))       # numpy's own MemoryError (32 PiB)

    monkeypatch.setattr(cli_run, "run_command", boom)
    assert cli.main(["run", "sod", "--scheme", "ssph", "--n", "100"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "meshless run: error: out of memory (Unable to allocate" in err
    from meshless import plot

    def boom_plot(*a, **k):
        raise MemoryError

    monkeypatch.setattr(plot, "plot_snapshot", boom_plot)
    assert cli.main(["plot", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == ("meshless plot: error: out of memory (the allocation failed); lower "
                           "the resolution (--n) or free memory")
