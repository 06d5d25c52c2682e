"""Every docstring example of the package runs, in the default tier (issue 18, item 8).

Each module under ``meshless/`` is imported and its ``>>>`` examples run with :mod:`doctest`
(ELLIPSIS and NORMALIZE_WHITESPACE, as ``pytest --doctest-modules`` would); a module whose
examples fail shows the example, what it printed and what its docstring says.  The study
protocol's example study (a ``::`` block of ``meshless/study.py``, a file, not a session) is
written to a folder and run.  ``test_examples_are_collected`` fails if the collector stops
finding the examples (a count that only goes up when examples are added).
"""
import doctest
import importlib
import pathlib
import re
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "meshless"
#: modules run as scripts only (importing them would run a command)
SKIP = {"meshless.__main__"}


def module_names():
    out = []
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join(parts)
        if name not in SKIP:
            out.append(name)
    return out


def _tests(name):
    mod = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    return [t for t in finder.find(mod, name, module=mod) if t.examples]


@pytest.mark.parametrize("name", [n for n in module_names()])
def test_docstring_examples_run(name):
    flags = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    runner = doctest.DocTestRunner(optionflags=flags)
    failures = []
    for t in _tests(name):
        out = []
        res = runner.run(t, out=out.append, clear_globs=True)
        if res.failed:
            failures.append("".join(out))
    assert not failures, "\n".join(failures)


#: examples found when this test was written; raise it as examples are added
MIN_EXAMPLES = 140


def test_examples_are_collected():
    n = sum(len(t.examples) for name in module_names() for t in _tests(name))
    assert n >= MIN_EXAMPLES, f"only {n} docstring examples found (expected >= {MIN_EXAMPLES})"


def test_study_protocol_example_runs(tmp_path):
    """The example study file of ``meshless.study``'s docstring, run as the docstring says:
    ``run_study("demo")`` writes ``results/demo/squares.csv`` and ``squares.md``."""
    from meshless import study
    doc = study.__doc__
    block = re.search(r"A study file ``studies/demo.py``::\n\n(.*?)\n\n(?=\S)", doc, re.S).group(1)
    (tmp_path / "demo.py").write_text(textwrap.dedent(block) + "\n")
    run = study.run_study("demo", workers=1, out=tmp_path / "results", directory=tmp_path,
                          progress=False)
    assert run.ok and len(run.results) == 3
    csv = (tmp_path / "results" / "demo" / "squares.csv").read_text().splitlines()
    assert csv == ["n,sq", "0,0", "1,1", "2,4"]
    assert (tmp_path / "results" / "demo" / "squares.md").exists()
