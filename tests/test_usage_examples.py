"""The worked examples of docs/usage.md run as written (a scheme of the (Z, y) family, a new
problem), so the page cannot rot."""
import pathlib
import re

import numpy as np
import pytest

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "usage.md"


def _blocks(section):
    text = DOC.read_text()
    part = text[text.index(section):]
    part = part[:part.index("\n## ", 1)] if "\n## " in part[1:] else part
    return re.findall(r"```python\n(.*?)```", part, re.S)


@pytest.fixture
def registry():
    """hydro.SCHEMES as it was before the test (a scheme registered by the test is dropped)."""
    from meshless.hydro import scheme
    saved = dict(scheme.SCHEMES)
    yield scheme.SCHEMES
    scheme.SCHEMES.clear()
    scheme.SCHEMES.update(saved)


def test_scheme_example_runs_and_q1_is_disph(registry):
    code, compiled = _blocks("## 4. Worked example")
    ns = {}
    exec(compile(code, str(DOC), "exec"), ns)       # its own assert: q = 1 is DISPH bitwise
    assert "zpow" in registry
    exec(compile(compiled, str(DOC), "exec"), ns)   # the compiled-hook version
    from meshless import hydro
    a = hydro.run(ns["prob"], scheme="zpow-compiled", q=1.0, t_end=0.05, engine="compiled",
                  progress=False)
    assert np.array_equal(a.state.x, ns["b"].state.x)       # q = 1 is DISPH, compiled too
    err = ns["prob"].errors(ns["res"].state)
    assert 0.005 < err["rho"] < 0.05                 # measured 0.021 (n = 100, q = 0.5)
    assert np.abs(ns["res"].log["momentum"]).max() < 1e-14


def test_problem_example_runs(tmp_path, monkeypatch):
    import meshless.problems as problems
    module, usage = _blocks("## 5. Worked example")
    (tmp_path / "entropy_wave.py").write_text(module)
    monkeypatch.setattr(problems, "__path__", list(problems.__path__) + [str(tmp_path)])
    monkeypatch.setitem(problems._MODULES, "entropy_wave", "entropy_wave")
    from meshless import hydro
    ns = {"problems": problems, "hydro": hydro}
    exec(compile(usage, str(DOC), "exec"), ns)
    err = ns["prob"].errors(ns["res"].state, 0.5)
    assert max(err.values()) < 1e-12                 # disph: round-off (measured 3.4e-15)
    res = hydro.run(ns["prob"], scheme="ssph", t_end=0.5, progress=False)
    e = ns["prob"].errors(res.state, 0.5)
    # the library defaults (quintic, 6 neighbours, switch); classic cubic / 8 / alpha = 1:
    # 3.1e-3 and 4.7e-3 (docs/usage.md)
    assert e["rho"] == pytest.approx(1.2e-3, rel=0.1) and e["p"] == pytest.approx(1.8e-3, rel=0.1)


def test_a_new_problem_with_its_own_count_joins_the_memory_check(tmp_path, monkeypatch):
    """docs/usage.md sec. 5: a module's particle_count(dim, n, **params) is used by the memory
    pre-check of problems.get (without one the problem is built unchecked, as above)."""
    import meshless.problems as problems
    module, _ = _blocks("## 5. Worked example")
    module += "\n\ndef particle_count(dim=1, n=None, **params):\n    return (64 if n is None else n) ** dim\n"
    (tmp_path / "entropy_wave_counted.py").write_text(module)
    monkeypatch.setattr(problems, "__path__", list(problems.__path__) + [str(tmp_path)])
    monkeypatch.setitem(problems._MODULES, "entropy_wave_counted", "entropy_wave_counted")
    assert problems.particle_count("entropy_wave_counted", dim=2, n=10) == 100
    with pytest.raises(ValueError, match="1,000,000,000|1000000000|1e\\+09"):
        problems.get("entropy_wave_counted", dim=3, n=1000, max_memory=1e6)
    assert problems.get("entropy_wave_counted", n=16).x.shape == (16, 1)
