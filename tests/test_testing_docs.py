"""docs/testing-your-scheme.md (issue 21, Deliver 5): its worked example runs.

The page's first Python block is the user's scheme and must be tests/examples/my_scheme.py; the
second is the user's test file. Both are written into a temporary folder outside the
repository and pytest runs there (slow: a subprocess that runs the conformance suite).
"""
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "testing-your-scheme.md"


def blocks():
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), re.S)


def test_scheme_block_is_the_example_file():
    scheme, tests = blocks()[:2]
    assert scheme == (ROOT / "tests" / "examples" / "my_scheme.py").read_text()
    # "ten lines": the test file, blank lines and comments aside
    code = [ln for ln in tests.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    assert len(code) <= 10, code


@pytest.mark.slow
def test_worked_example_runs(tmp_path):
    scheme, tests = blocks()[:2]
    (tmp_path / "my_scheme.py").write_text(scheme)
    (tmp_path / "test_my_scheme.py").write_text(tests)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-rA"], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "2 passed" in out.stdout
