"""The pyro grid reference of the McNally KH test (meshless.problems.kh.grid_reference over the
problem-free adapter meshless.reference.grid).

Default run, from the shipped data only (no pyro needed):
* Must-show: two shipped resolutions agree on M(t) within 2% up to t = 1.5;
* the shipped files are small (< 2 MB in all), M(0) is the seed's 0.01, maps are float32 n x n;
* a resolution that is neither shipped nor cached, without pyro, raises with the install hint.
Slow: regenerate the start of one shipped curve with pyro (skipped without the extra).
The adapter knows no problem: it takes the initial profile and the metric as arguments (a
uniform state gives exact cell averages; the KH problem passes its own).
"""
import numpy as np
import pytest

from meshless.problems import kh
from meshless.reference import grid


def test_shipped_resolutions_agree():
    conv = kh.grid_convergence(kh.GRID_CONVERGED_PAIR, t_max=1.5)
    print(f"KH grid reference {conv['resolutions']}: max |dM|/M = {conv['max_rel']:.4f} at "
          f"t = {conv['t_at_max']:.2f} (t <= 1.5)")
    assert conv["max_rel"] < 0.02


def test_shipped_data():
    files = sorted(grid.data_dir().glob("kh_mcnally_*.npz"))
    assert len(files) >= 2
    assert sum(f.stat().st_size for f in files) < 2 * 1024 * 1024
    for n in kh.GRID_SHIPPED:
        r = kh.grid_reference(n, t_out=[0.0, 1.0, 1.5, 2.0], compute=False)
        assert r["resolution"] == n and r["solver"] == grid.DEFAULT_SOLVER
        assert r["M_out"][0] == pytest.approx(0.01, rel=5e-3)       # cell averages of the seed
        assert r["maps"].dtype == np.float32 and r["maps"].shape == (3, n, n)
        np.testing.assert_allclose(r["map_times"], kh.GRID_MAP_TIMES)
        # mass conservation of the grid code: the mean density stays 1.5
        np.testing.assert_allclose(r["maps"].mean(axis=(1, 2)), 1.5, rtol=1e-5)
        assert np.all(np.diff(r["M_out"][1:]) > 0)                  # M grows from 1 to 2


def test_missing_resolution_says_how(monkeypatch, tmp_path):
    monkeypatch.setenv("MESHLESS_CACHE", str(tmp_path))
    monkeypatch.setattr(grid, "have_pyro", lambda: False)
    with pytest.raises(ValueError, match=r'pip install -e "\.\[grid\]"'):
        kh.grid_reference(48)
    with pytest.raises(ValueError, match="compute=True"):
        kh.grid_reference(48, compute=False)


@pytest.mark.slow
def test_regenerate_with_pyro():
    if not grid.have_pyro():
        pytest.skip("needs the optional extra 'grid'")
    n = min(kh.GRID_SHIPPED)
    res = kh.run_grid(n, t_end=0.3, map_times=())
    ship = kh.grid_reference(n, compute=False)
    k = int(np.sum(ship["t"] <= 0.28 + 1e-12))        # before the run's final (landing) step
    np.testing.assert_allclose(res["M"][:k], ship["M"][:k], rtol=1e-9)


def test_cell_averages_of_a_profile():
    """The adapter's cell averages: exact for a profile linear in x and y (the Gauss rule),
    and the McNally state's M(0) is the seed's 0.01 on the cells."""
    lin = lambda x, y: (1.0 + 0.5 * x, 0.2 + y, 0.1 * x, 2.0 + x - y)   # noqa: E731
    xc, yc = np.meshgrid((np.arange(8) + 0.5) / 8, (np.arange(8) + 0.5) / 8, indexing="ij")
    r, mx, my, E = grid.cell_averages(lin, xc, yc, 1 / 8, 1 / 8, gamma=1.4)
    np.testing.assert_allclose(r, 1.0 + 0.5 * xc, rtol=1e-14)
    np.testing.assert_allclose(my, (1.0 + 0.5 * xc) * 0.1 * xc + 0.5 * 0.1 / 12 / 64, rtol=1e-13)
    n = 64
    xc, yc = np.meshgrid((np.arange(n) + 0.5) / n, (np.arange(n) + 0.5) / n, indexing="ij")
    r, _, my, _ = grid.cell_averages(kh.mcnally_state, xc, yc, 1 / n, 1 / n, gamma=5 / 3)
    M0 = kh.mode_amplitude(xc, yc, my / r, np.full(xc.size, 1 / n ** 2))
    assert M0 == pytest.approx(0.01, rel=5e-3)


def test_adapter_imports_no_problem():
    import ast
    import inspect
    tree = ast.parse(inspect.getsource(grid))
    names = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)} | \
        {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not any(m and m.startswith("meshless.problems") for m in names), names
