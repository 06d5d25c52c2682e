"""A scheme written outside the package gets the whole engine by name (issue 18, Must show).

The scheme below is DISPH written as a user would, in a page: a (Z, y) member whose weight is
the compiled power-law hook Z = c m^a u^b with (c, a, b) = (gamma - 1, 1, 1).  Registered at
run time it runs by name through the compiled driver (``engine="compiled"``), in
``meshless run --scheme`` and in a study that loops over ``hydro.SCHEMES``, and its
trajectory equals the built-in DISPH bit for bit (pow(x, 1) is x exactly, so the hook computes
(gamma - 1) m u with the same operations).
"""
import numpy as np
import pytest

from meshless import hydro, problems, study
from meshless.hydro.sph import ZYScheme, flavour


class PowerWeight(ZYScheme):
    """Z = c m^a u^b (the Z_POWER hook): c = gamma - 1, a = b = 1 is DISPH; a = 1, b = 0 SSPH."""

    name = "power-weight"
    zkind = flavour.Z_POWER
    defaults = {"a": 1.0, "b": 1.0}

    def z_params(self, sim):
        return np.array([sim.gamma - 1.0, self.params["a"], self.params["b"]])


@pytest.fixture
def registered():
    """hydro.SCHEMES with PowerWeight registered, restored afterwards."""
    from meshless.hydro import scheme
    saved = dict(scheme.SCHEMES)
    hydro.register(PowerWeight)
    yield scheme.SCHEMES
    scheme.SCHEMES.clear()
    scheme.SCHEMES.update(saved)


def test_registered_scheme_runs_compiled_and_equals_disph(registered):
    assert "power-weight" in hydro.SCHEMES
    sod = problems.get("sod", n=100)
    mine = hydro.run(sod, scheme="power-weight", t_end=0.1, engine="compiled", progress=False)
    ref = hydro.run(sod, scheme="disph", t_end=0.1, engine="compiled", progress=False)
    assert mine.steps == ref.steps > 20
    for k in ("x", "v", "u", "H", "rho", "p", "Z", "y"):
        assert np.array_equal(getattr(mine.state, k), getattr(ref.state, k)), k
    # a = 1, b = 0 with c = 1 is standard SPH (Z = m): the same hook, other parameters
    gresho = problems.get("gresho", dim=2, n=12)

    class Mass(PowerWeight):
        name = "power-mass"

        def z_params(self, sim):
            return np.array([1.0, 1.0, 0.0])

    a = hydro.run(gresho, scheme=Mass(), t_end=0.05, progress=False)
    b = hydro.run(gresho, scheme="ssph", t_end=0.05, progress=False)
    assert a.steps == b.steps and np.array_equal(a.state.x, b.state.x)


def test_registered_scheme_in_the_cli_and_a_study(registered, tmp_path):
    from meshless import cli, io
    for name in ("power-weight", "disph"):
        assert cli.main(["run", "sod", "--scheme", name, "--n", "60", "--t-end", "0.05",
                         "--quiet", "--out", str(tmp_path / name)]) == 0
    a, _ = io.load_snapshot(tmp_path / "power-weight" / "final.npz")
    b, _ = io.load_snapshot(tmp_path / "disph" / "final.npz")
    assert all(np.array_equal(a[k], b[k]) for k in ("x", "v", "u", "rho"))
    mod = study.load_study("contact")
    names = {c["scheme"] for c in mod.cases(quick=True)}
    assert "power-weight" in names and "disph" in names
    case = {"test": "blip", "dim": 1, "scheme": "power-weight", "contrast": 4, "n": 100,
            "t_end": 0.1, "kernel": None, "neighbours": None}
    mine = mod.run_case(case)
    ref = mod.run_case({**case, "scheme": "disph"})
    assert mine["blip"] == ref["blip"] and 0 < mine["blip"] < 0.5
