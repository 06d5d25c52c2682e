"""The README's one-screen tour runs as printed and prints what its comments say."""
import contextlib
import io
import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def tour_code():
    text = README.read_text()
    section = text.split("## A one-screen tour", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_tour_runs_as_printed():
    out = io.StringIO()
    ns = {}
    with contextlib.redirect_stdout(out):
        exec(compile(tour_code(), "README tour", "exec"), ns)
    lines = out.getvalue().splitlines()
    # the comments next to the prints state what they print
    assert lines[0].split() == "['ssph', 'ssph-ac', 'disph', 'ydisph', 've', 'spsph', 'mfm', " \
                               "'efg']".split()
    assert "'rho'" in lines[1]
    assert lines[2].startswith("['sod', 'strong_shock', 'contact', 'square', 'soundwave', 'noh', "
                               "'kh', 'gresho'")
    # the estimators the tour computes are what it says: Lanson-Vila exact for linear fields
    # is tested elsewhere; here the SPH density-sum gradient is O(1) off and MLS2 close
    import numpy as np
    x = ns["x"]
    g_exact = 2 * np.pi * np.stack([np.cos(2 * np.pi * x[:, 0]) * np.sin(2 * np.pi * x[:, 1]),
                                    np.sin(2 * np.pi * x[:, 0]) * np.cos(2 * np.pi * x[:, 1])], 1)
    e_mls = np.abs(ns["g_mls"] - g_exact).mean()
    e_sph = np.abs(ns["g_sph"] - g_exact).mean()
    assert e_mls < 0.05 * e_sph, (e_mls, e_sph)
    err = ns["sod"].errors(ns["res"].state)
    assert err["rho"] < 4e-3
