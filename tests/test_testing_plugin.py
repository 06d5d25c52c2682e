"""The pytest plugin (issue 21, "must show"): ``pytest --meshless-scheme
tests.examples.my_scheme:MyScheme`` run in a temporary folder outside the repository (no test
file there) reports every property of the conformance suite as its own test id, and a planted
bug turns exactly the expected ids red:

* ``SignBug`` (the force on one particle with its sign flipped): momentum, energy,
  energy_identity;
* ``GlobalRNGBug`` (forces scaled by a draw from the global numpy.random): restart only.

Each runs pytest in a subprocess (the plugin is the installed ``pytest11`` entry point).
"""
import os
import pathlib
import re
import subprocess
import sys

import pytest

from meshless.testing import PROPERTIES

ROOT = pathlib.Path(__file__).resolve().parents[1]
IDS = [f"test_meshless_conformance[my-wendland-sph:{p}]" for p in PROPERTIES]
#: what MyScheme does not claim (reported as skipped with the measured value)
UNCLAIMED = {"linear_consistency", "soundwave_1d", "soundwave_2d", "contact", "engines"}


def pytest_in(tmp_path, *args, timeout=600):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "-rA",
                          *args], cwd=tmp_path, env=env, capture_output=True, text=True,
                         timeout=timeout)
    return out.returncode, out.stdout + out.stderr


def outcomes(text, scheme="my-wendland-sph"):
    """{property: PASSED / FAILED / SKIPPED} from a ``-rA`` summary."""
    got = {}
    for word, prop in re.findall(r"^(PASSED|FAILED) \S*test_meshless_conformance\["
                                 + re.escape(scheme) + r":([\w:]+)\]", text, re.M):
        got[prop] = word
    for prop in re.findall(r"^SKIPPED \[1\] \S+: ([\w:]+) not claimed", text, re.M):
        got[prop] = "SKIPPED"
    return got


def test_every_property_is_a_test_id(tmp_path):
    assert not any(tmp_path.glob("*.py")) and ROOT not in tmp_path.parents
    code, text = pytest_in(tmp_path, "--meshless-scheme", "tests.examples.my_scheme:MyScheme",
                           "--collect-only", "-q")
    assert code == 0, text
    listed = re.findall(r"test_meshless_conformance\[[^\]]+\]", text)
    assert listed == IDS


def test_bad_option_is_a_usage_error(tmp_path):
    code, text = pytest_in(tmp_path, "--meshless-scheme", "no_such_module:X", "--collect-only")
    assert code == 4 and "cannot import 'no_such_module'" in text


@pytest.mark.slow
def test_unknown_scheme_name_is_a_usage_error(tmp_path):
    code, text = pytest_in(tmp_path, "--meshless-scheme", "sphh", "--collect-only")
    assert code == 4 and "give module:Class" in text and "ssph" in text


@pytest.mark.slow
def test_clean_scheme_passes_its_claims(tmp_path):
    code, text = pytest_in(tmp_path, "--meshless-scheme", "tests.examples.my_scheme:MyScheme")
    assert code == 0, text
    got = outcomes(text)
    assert set(got) == set(PROPERTIES)
    assert {p for p, w in got.items() if w == "SKIPPED"} == UNCLAIMED
    assert {p for p, w in got.items() if w == "FAILED"} == set()
    # the skip reason carries the measured number
    assert re.search(r"contact not claimed: measured 0\.\d+, bound <= 0\.2, fails", text)


@pytest.mark.slow
@pytest.mark.parametrize("bug,red", [
    ("SignBug", {"momentum", "energy", "energy_identity"}),
    ("GlobalRNGBug", {"restart"}),
])
def test_planted_bug_turns_exactly_the_expected_ids_red(tmp_path, bug, red):
    scheme = {"SignBug": "my-wendland-sph-sign-bug", "GlobalRNGBug": "my-wendland-sph-rng-bug"}
    code, text = pytest_in(tmp_path, "--meshless-scheme",
                           f"tests.examples.my_scheme_planted:{bug}")
    assert code == 1, text
    got = outcomes(text, scheme[bug])
    assert set(got) == set(PROPERTIES)
    assert {p for p, w in got.items() if w == "FAILED"} == red
    assert {p for p, w in got.items() if w == "SKIPPED"} == UNCLAIMED
    # each red id says what it measured against which bound
    for p in red:
        assert re.search(rf"claims '{p}': measured \S+, bound ", text), p


@pytest.mark.slow
def test_fixtures_in_a_users_test_file(tmp_path):
    """``scheme`` (the --meshless-scheme object), ``problem`` and ``converged`` in a user's own
    test file; the conformance ids deselected with -k."""
    (tmp_path / "test_mine.py").write_text(
        "from meshless import hydro\n\n\n"
        "def test_mine(scheme, problem, converged):\n"
        "    assert scheme.name == 'my-wendland-sph' and scheme.default_kernel == 'wendland_c2'\n"
        "    res = hydro.run(problem('uniform', dim=2, n=8), scheme=scheme, max_steps=3,\n"
        "                    progress=False)\n"
        "    assert res.steps == 3\n"
        "    o = converged(scheme, 'soundwave', [32, 64, 128], 'l1_v_rel', dim=1, t_end=0.25)\n"
        "    assert abs(o.order - 0.99) < 0.05, o\n")
    code, text = pytest_in(tmp_path, "--meshless-scheme", "tests.examples.my_scheme:MyScheme",
                           "-k", "test_mine")
    assert code == 0, text
    assert re.search(r"^PASSED test_mine.py::test_mine$", text, re.M), text
