"""The meshless command line: help, version, study listing and dispatch."""
import subprocess
import sys

import pytest

import meshless
from meshless import cli


def test_help_lists_subcommands(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "usage: meshless" in out and "study" in out and "run" in out


def test_subcommand_help(capsys):
    assert cli.main(["study", "--help"]) == 0
    out = capsys.readouterr().out
    for opt in ("--list", "--quick", "--full", "--workers", "--out"):
        assert opt in out
    assert cli.main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    for opt in ("--scheme", "--n", "--dim", "--kernel", "--neighbours", "--t-end",
                "--snapshots", "--checkpoint-every", "--restart"):
        assert opt in out


def test_python_m_version():
    r = subprocess.run([sys.executable, "-m", "meshless", "--version"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0
    assert r.stdout.strip() == f"meshless {meshless.__version__}"


def test_study_list(tmp_path, capsys):
    (tmp_path / "alpha.py").write_text('DESCRIPTION = "first study"\n')
    (tmp_path / "beta.py").write_text('"""Second study."""\n')
    assert cli.main(["study", "--list", "--studies-dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "alpha  first study" in out and "beta   Second study." in out
    # the repository's own studies folder lists without error too
    assert cli.main(["study", "--list"]) == 0


def test_study_usage_errors(tmp_path, capsys):
    assert cli.main(["study"]) == 2
    assert cli.main(["study", "nope", "--studies-dir", str(tmp_path)]) == 2
    assert "no study named 'nope'" in capsys.readouterr().err
    assert cli.main(["study", "x", "--quick", "--full"]) == 2    # mutually exclusive
    assert cli.main(["study", "x", "--workers", "0"]) == 2


def test_study_all_and_quick_flag(tmp_path, capsys):
    body = ('SEEN = []\n'
            'def cases(quick): return [{"q": quick}]\n'
            'def run_case(p): return {"q": p["q"]}\n'
            'def report(results, out, quick):\n'
            '    (out / "q.txt").write_text(str([r["q"] for _, r in results]) + str(quick))\n')
    for name in ("a", "b"):
        (tmp_path / f"{name}.py").write_text(body)
    out = tmp_path / "res"
    common = ["--studies-dir", str(tmp_path), "--out", str(out), "--workers", "1"]
    assert cli.main(["study", "all", *common]) == 0
    assert (out / "a" / "q.txt").read_text() == "[True]True"
    assert (out / "b" / "q.txt").read_text() == "[True]True"
    assert cli.main(["study", "a", "--full", *common]) == 0
    assert (out / "a" / "q.txt").read_text() == "[False]False"


def test_run_dispatches_to_hydro(monkeypatch, capsys):
    import types
    seen = {}
    fake = types.ModuleType("meshless.cli_run")
    fake.run_command = lambda args: seen.setdefault("args", args) and 0
    monkeypatch.setitem(sys.modules, "meshless.cli_run", fake)
    argv = ["run", "sod", "--scheme", "disph", "--n", "700", "--t-end", "0.2",
            "--snapshots", "0.05,0.1", "--dim", "1"]
    assert cli.main(argv) == 0
    a = seen["args"]
    assert (a.problem, a.scheme, a.n, a.t_end, a.snapshots, a.dim) == \
        ("sod", "disph", 700, 0.2, [0.05, 0.1], 1)
    assert a.kernel is None and a.restart is None
    assert cli.main(["run", "sod", "--scheme", "disph", "--n", "7", "--snapshots", "a,b"]) == 2


def test_run_without_hydro_is_a_clear_error(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "meshless.cli_run", None)   # import raises ImportError
    assert cli.main(["run", "sod", "--scheme", "ssph", "--n", "10"]) == 2
    assert "the hydro engine is not available" in capsys.readouterr().err


def test_new_subcommands_and_options_in_help(capsys):
    assert cli.main(["--help"]) == 0
    out = capsys.readouterr().out
    assert "report" in out and "plot" in out
    assert cli.main(["study", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    for opt in ("--status", "--scheduler ADDRESS", "local:N", "--quiet", "--no-report"):
        assert opt in out, opt
    assert cli.main(["run", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--format {npz,h5}" in out and "--quiet" in out
    assert cli.main(["report", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--readme" in out and "results:begin" in out
    assert cli.main(["plot", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--reference" in out and "--out PNG" in out


def test_status_of_an_unknown_study_is_a_usage_error(tmp_path, capsys):
    assert cli.main(["study", "nope", "--status", "--studies-dir", str(tmp_path)]) == 2
    assert "no study named 'nope'" in capsys.readouterr().err


# ------------------------------------------------------------------ words that match the code

def test_run_help_lists_the_registries(capsys):
    """``meshless run --help`` lists every scheme of hydro.SCHEMES (in its order), every
    problem of problems.names() and every kernel; unknown ones are usage errors naming them."""
    from meshless import hydro, kernels, problems
    assert cli.main(["run", "--help"]) == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "scheme name (meshless.hydro.SCHEMES): " + ", ".join(hydro.SCHEMES) in out
    assert "problem name: " + ", ".join(problems.names()) in out
    assert ", ".join(kernels.NAMES) in out
    for argv, says in ((["run", "sod", "--scheme", "nope", "--n", "8"], "invalid choice: 'nope'"),
                       (["run", "nope", "--scheme", "ssph", "--n", "8"], "invalid choice: 'nope'"),
                       (["run", "sod", "--scheme", "ssph", "--n", "8", "--kernel", "gauss"],
                        "invalid choice: 'gauss'")):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert says in err and "Traceback" not in err


def test_a_registered_scheme_is_in_the_help_and_runs_by_name(monkeypatch, capsys):
    from meshless import hydro
    from meshless.hydro.sph.schemes import SSPH

    class Mine(SSPH):
        name = "mine-test"
        defaults = {"knob": 1.5}

    monkeypatch.setitem(hydro.SCHEMES, "mine-test", Mine)
    assert cli.main(["run", "--help"]) == 0
    assert "mfm, efg, mine-test" in " ".join(capsys.readouterr().out.split())
    seen = {}
    from meshless import cli_run
    monkeypatch.setattr(cli_run, "run_command", lambda args: seen.setdefault("a", args) and 0)
    assert cli.main(["run", "sod", "--scheme", "mine-test", "--n", "8", "--set", "knob=2"]) == 0
    assert seen["a"].scheme_params == {"knob": 2} and seen["a"].engine_params == {}


@pytest.mark.parametrize("items,scheme,want", [
    ([("alpha", "0.3"), ("max_iter", "50")], "ydisph", ({"alpha": 0.3, "max_iter": 50}, {})),
    ([("cfl", "0.2"), ("av", "false"), ("h_from", "mass")], "ssph",
     ({}, {"cfl": 0.2, "av": False, "h_from": "mass"})),
    ([("av", '{"switch": "mm97", "balsara": true}'), ("step_budget", "none")], "disph",
     ({}, {"av": {"switch": "mm97", "balsara": True}, "step_budget": None})),
    ([("z", "pV"), ("alpha_y", "2")], "spsph", ({"z": "pV", "alpha_y": 2}, {})),
    ([("riemann", "exact"), ("limiter", "false")], "mfm",
     ({"riemann": "exact", "limiter": False}, {})),
])
def test_parse_set_passes_scheme_and_engine_parameters(items, scheme, want):
    assert cli.parse_set(items, scheme) == want


@pytest.mark.parametrize("items,scheme,says", [
    ([("alpha", "0.3")], "ssph", "scheme 'ssph' has no parameter 'alpha' (its parameters: none; "
                                 "engine parameters: av, cfl"),
    ([("alpah", "0.3")], "ydisph", "no parameter 'alpah' (its parameters: alpha, chebyshev, "
                                   "max_iter, relax, tol, warm;"),
    ([("alpha", "abc")], "ydisph", "ydisph's 'alpha' takes a number (default 0.5), not \"abc\""),
    ([("max_iter", "2.5")], "ydisph", "'max_iter' takes an integer (default 500), not 2.5"),
    ([("limiter", "1")], "mfm", "'limiter' takes true or false (default true), not 1"),
    ([("cfl", "fast")], "ssph", "the engine's 'cfl' takes number, not \"fast\""),
    ([("h_from", "volume")], "ssph", "'h_from' takes 'number' or 'mass', not \"volume\""),
    ([("av", "1")], "ssph", "'av' takes false, or an object"),
    ([("cfl", "0.2"), ("cfl", "0.3")], "ssph", "'cfl' is given twice"),
    ([("z", "bogus")], "spsph", "spsph z='bogus': choose 'volume'"),       # the scheme's check
])
def test_parse_set_errors_name_the_key_and_the_value(items, scheme, says):
    with pytest.raises(ValueError) as info:
        cli.parse_set(items, scheme)
    assert says in str(info.value)


def test_run_set_reaches_the_run(tmp_path, capsys):
    """``meshless run --set`` passes a scheme parameter and an engine one into the run (the
    snapshot's meta records both); a bad key is exit 2 with one line, before anything runs."""
    from meshless import io
    out = tmp_path / "run"
    assert cli.main(["run", "sod", "--scheme", "ssph-ac", "--n", "40", "--t-end", "0.002",
                     "--set", "alpha_u=0.5", "--set", "cfl=0.2", "--out", str(out),
                     "--quiet"]) == 0
    meta = io.load_snapshot(out / "final.npz")[1]
    assert meta["scheme"]["alpha_u"] == 0.5 and meta["cfl"] == 0.2
    capsys.readouterr()
    assert cli.main(["run", "sod", "--scheme", "ssph-ac", "--n", "40", "--set", "alpha=1",
                     "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no parameter 'alpha' (its parameters: alpha_u" in err
    assert not (tmp_path / "x").exists()
    assert cli.main(["run", "sod", "--scheme", "ssph", "--n", "40", "--set", "cfl"]) == 2
    assert "'cfl' is not KEY=VALUE" in capsys.readouterr().err
