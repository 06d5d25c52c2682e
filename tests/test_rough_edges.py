"""Rough edges a new user hit (issue 10, item 7): kernel objects as kernel arguments, the 1D glass,
serial and parallel loops alike, the FEM reference below the Galerkin code, numba caches that
follow the kernel sources."""
import pathlib
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from meshless import estimators, kernels, mls, neighbors, particles
from meshless.geometry import Box

REPO = pathlib.Path(__file__).resolve().parents[1]


def _set(dim=2, n=12):
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    return particles.perturbed(particles.lattice(n, box), 0.2, box, seed=3), box


@pytest.mark.parametrize("name", ["wendland_c4", "quintic"])
def test_kernel_object_equals_kernel_name_everywhere(name):
    x, box = _set()
    k = kernels.get(name, 2)
    assert kernels.name_of(k) == kernels.name_of(name) == name
    H_n = neighbors.adaptive_H(x, 30, box=box, kernel=name)
    H_k = neighbors.adaptive_H(x, 30, box=box, kernel=k)
    np.testing.assert_array_equal(H_n, H_k)
    pl = neighbors.pairs(x, H_n, box=box)
    m = np.full(len(x), 1.0 / len(x))
    rho = estimators.density(pl, m, H_n, name)
    np.testing.assert_array_equal(rho, estimators.density(pl, m, H_n, k))
    f = np.sin(2 * np.pi * x[:, 0])
    V = m / rho
    for form in ("eq13", "corrected"):
        np.testing.assert_array_equal(estimators.sph_gradient(pl, f, V, H_n, name, form),
                                      estimators.sph_gradient(pl, f, V, H_n, k, form))
    np.testing.assert_array_equal(estimators.partition_of_unity(pl, H_n, name),
                                  estimators.partition_of_unity(pl, H_n, k))
    a = mls.shape_functions(x, x[:5], H_n, order=2, kernel=name, box=box)
    b = mls.shape_functions(x, x[:5], H_n, order=2, kernel=k, box=box)   # raised "unknown kernel"
    np.testing.assert_array_equal(a.phi.toarray(), b.phi.toarray())
    np.testing.assert_array_equal(particles.number_density(x, 0.2, box, name)[0],
                                  particles.number_density(x, 0.2, box, k)[0])


def test_kernel_object_in_galerkin_solve_and_wrong_dimension():
    from meshless import galerkin
    a = galerkin.solve(galerkin.make("poisson-sine"), n=6, kernel="quintic")
    b = galerkin.solve(galerkin.make("poisson-sine"), n=6, kernel=kernels.get("quintic", 2))
    np.testing.assert_array_equal(a.coef, b.coef)
    x, box = _set()
    with pytest.raises(ValueError, match=r"made for 3D .* positions are 2D: pass "
                                         r"kernels.get\('cubic', 2\)"):
        mls.shape_functions(x, x, 0.3, kernel=kernels.get("cubic", 3), box=box)
    with pytest.raises(ValueError, match="kernel=3: give a kernel name"):
        neighbors.adaptive_H(x, 30, box=box, kernel=3)
    with pytest.raises(ValueError, match="unknown kernel 'gauss'"):
        kernels.name_of("gauss")


def test_1d_glass_is_the_relaxed_lattice_at_once():
    box = Box([0.0], [1.0], periodic=True)
    x, hist = particles.glass(200, box, seed=1, return_history=True)
    gaps = np.diff(np.sort(x[:, 0]))
    np.testing.assert_allclose(gaps, 1 / 200, rtol=0, atol=1e-12)       # equal spacings
    assert len(hist) == 2 and hist[0] > 1e-3 and hist[1] < 1e-12
    # it is the fixed point of the relaxation: relaxing it further moves nothing
    y, h2 = particles.glass(200, box, x0=x, return_history=True)
    assert len(h2) == 1 and np.abs(y - x).max() < 1e-15
    # and the iteration from the same jittered start converges to it (centre kept: the
    # displacements sum to zero; measured max deviation 5e-5 spacings at N = 100)
    u = np.random.default_rng(3).random((100, 1))
    start = (np.arange(100)[:, None] + u) / 100
    z = particles.glass(100, box, x0=start, max_iter=5000)
    w = particles.glass(100, box, seed=3)
    assert np.abs(np.sort(z[:, 0]) - np.sort(w[:, 0])).max() < 0.02 / 100


def test_serial_and_parallel_loops_agree_bitwise(monkeypatch):
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs 2 numba threads")
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    out = {}
    for mode, (q, p) in {"serial": (10 ** 9, 10 ** 12), "parallel": (1, 1)}.items():
        monkeypatch.setattr(neighbors, "PARALLEL_MIN_QUERIES", q)
        monkeypatch.setattr(particles, "PARALLEL_MIN_PAIRS", p)
        x = particles.glass(200, box, seed=5)
        pl = neighbors.pairs(x, 0.1, box=box, mode="symmetric")
        out[mode] = (x, pl)
    (xa, a), (xb, b) = out["serial"], out["parallel"]
    np.testing.assert_array_equal(xa, xb)
    for f in ("indptr", "indices", "dx", "r"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_fem_reference_imports_no_galerkin_code():
    code = ("import sys\nimport meshless.reference.fem as f\n"
            "bad = sorted(m for m in sys.modules if m.startswith('meshless.galerkin'))\n"
            "import meshless.galerkin.timestep as t, meshless.timestepping as s\n"
            "assert t.theta_scheme is s.theta_scheme and f.theta_scheme is s.theta_scheme\n"
            "print(bad)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"
    # a leaf module: its only meshless import is meshless.errors (itself a leaf: the
    # convergence report of its CG, issue 17), never a Galerkin or reference module
    src = (REPO / "meshless" / "timestepping.py").read_text()
    imports = re.findall(r"^\s*(?:from|import) (meshless[\w.]*)", src, flags=re.M)
    assert set(imports) <= {"meshless.errors"}, imports
    errors = (REPO / "meshless" / "errors.py").read_text()
    assert not re.findall(r"^\s*(?:from|import) meshless", errors, flags=re.M)


DEP = '''
from numba import njit
from pkg import kernels

@njit(cache=True)
def norm_at_zero():
    return kernels.w_scalar(0, 1, 0.0, 1.0)     # sigma_1 (1 - 4/8): 4/3 for the cubic

print(repr(norm_at_zero()))
'''


def _import_printing(tmp_path, module, env_check="1"):
    """Import ``pkg.<module>`` in a fresh interpreter (the numba cache check on or off) and
    return the last number it prints."""
    env = {"PYTHONPATH": str(tmp_path), "MESHLESS_NUMBA_CACHE_CHECK": env_check,
           "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", f"import pkg.{module}"], capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    return float(r.stdout.strip().splitlines()[-1])


def test_numba_cache_follows_the_kernel_sources(tmp_path):
    """A dependent's numba cache holds the kernel code it was compiled with: editing
    kernels.py must not leave it running the old kernels (it did, silently)."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    shutil.copy(REPO / "meshless" / "kernels.py", pkg / "kernels.py")
    (pkg / "dep.py").write_text(DEP)

    def run(env_check="1"):
        return _import_printing(tmp_path, "dep", env_check)

    assert run() == pytest.approx(4.0 / 3.0, rel=1e-15)
    assert list((pkg / "__pycache__").glob("dep.norm_at_zero-*.nbi"))  # cached
    src = (pkg / "kernels.py").read_text()
    edited = src.replace("[8.0 / 3.0, 80.0 / (7.0 * _PI), 16.0 / _PI]",
                         "[3.0, 80.0 / (7.0 * _PI), 16.0 / _PI]")
    assert edited != src
    (pkg / "kernels.py").write_text(edited)
    assert run() == pytest.approx(1.5, rel=1e-15)          # recompiled against the new sigma
    # without the check the stale cache answers (this is what the check prevents)
    (pkg / "kernels.py").write_text(src)
    assert run(env_check="0") == pytest.approx(1.5, rel=1e-15)


MID = """
from numba import njit
from pkg import kernels  # noqa: F401  (the freshness check runs at its import)

@njit(cache=True)
def constant():
    return 2.0
"""
TOP = """
from numba import njit
from pkg import mid

@njit(cache=True)
def twice():
    return 2.0 * mid.constant()

print(repr(twice()))
"""


def test_numba_cache_follows_any_compiled_module(tmp_path):
    """The same staleness one level up, found 2026-12-21: the compiled driver (steploop) held
    the flavour's evaluation (flavour.py) from its cache after flavour.py was edited, so the
    compiled and the Python engine ran different physics. The stamp now covers every module
    with numba code: editing mid.py makes top.py recompile."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    shutil.copy(REPO / "meshless" / "kernels.py", pkg / "kernels.py")
    (pkg / "mid.py").write_text(MID)
    (pkg / "top.py").write_text(TOP)

    def run(env_check="1"):
        return _import_printing(tmp_path, "top", env_check)

    assert run() == 4.0
    assert list((pkg / "__pycache__").glob("top.twice-*.nbi"))          # cached
    (pkg / "mid.py").write_text(MID.replace("return 2.0", "return 3.0"))
    assert run() == 6.0                                                  # recompiled
    (pkg / "mid.py").write_text(MID)
    assert run(env_check="0") == 6.0      # without the check the stale cache answers


def test_clear_stale_dependent_caches_keeps_own_and_unrelated_files(tmp_path):
    root = tmp_path / "pkgx"
    (root / "sub" / "__pycache__").mkdir(parents=True)
    (root / "__pycache__").mkdir()
    for f in ("a.py", "kernels.py", "sub/b.py"):
        (root / f).write_text("")
    files = {"dep": root / "__pycache__" / "a.f-3.py311.nbi",
             "dep2": root / "__pycache__" / "a.f-3.py311.1.nbc",
             "own": root / "__pycache__" / "kernels.shape-53.py311.nbi",
             "pyc": root / "__pycache__" / "a.cpython-311.pyc",
             "sub": root / "sub" / "__pycache__" / "b.g-9.py311.nbi",
             "other": root / "__pycache__" / "zz.h-1.py311.nbi"}     # no zz.py here
    for p in files.values():
        p.write_text("x")
    removed = {pathlib.Path(p) for p in kernels.clear_stale_dependent_caches(root)}
    assert removed == {files["dep"], files["dep2"], files["sub"]}
    assert all(files[k].exists() for k in ("own", "pyc", "other"))
    stamp = root / "__pycache__" / kernels._STAMP
    assert stamp.read_text().strip() == kernels.package_numba_digest(root)
    files["dep"].write_text("x")                                    # fresh stamp: kept
    assert kernels.clear_stale_dependent_caches(root) == []
    stamp.write_text("old\n")
    assert [pathlib.Path(p) for p in kernels.clear_stale_dependent_caches(root)] == [files["dep"]]


POOL_SCRIPT = """
import numpy as np
from meshless import neighbors
from meshless.geometry import Box
neighbors.POOL_MIN_PAIRS = 1000
box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
x = np.random.default_rng(2).random((3000, 2))
a = neighbors.pairs(x, 0.04, box=box)
keep = (a.indices.copy(), a.dx.copy(), a.r.copy())
b = neighbors.pairs(x + 1e-3, 0.04, box=box)           # a is alive: fresh buffers
assert not np.shares_memory(a.indices, b.indices) and not np.shares_memory(a.dx, b.dx)
assert (a.indices == keep[0]).all() and (a.r == keep[2]).all()
held_r = b.r                                            # a view keeps b's buffer busy
addr_a = a.indices.ctypes.data
del a
c = neighbors.pairs(x, 0.04, box=box)                   # reuses a's buffer
assert c.indices.ctypes.data == addr_a
assert not np.shares_memory(c.r, held_r)
assert (c.indices == keep[0]).all() and (c.dx == keep[1]).all() and (c.r == keep[2]).all()
del c                                                   # the pool is [b's, a's]: a's is free
d = neighbors.pairs(x, 0.04, box=box)                   # reuses the second entry
assert d.indices.ctypes.data == addr_a and len(neighbors._POOL) == 2
del b, d, held_r
assert neighbors.release_buffers() == 2 and len(neighbors._POOL) == 0
print("ok")
"""


def test_pair_buffers_are_reused_only_when_no_list_holds_them():
    # in a plain interpreter: pytest itself keeps references to a test's locals
    r = subprocess.run([sys.executable, "-c", POOL_SCRIPT], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_a_state_knows_its_time_and_errors_compare_at_it():
    """``Problem.errors(state)`` compares at the state's own time, not t_end: a state taken at
    t = 0.1 against the t = 0.2 solution would count the waves' displacement as error."""
    from meshless import problems
    from meshless.hydro import Simulation, run

    prob = problems.get("sod", n=100)
    sim = Simulation(prob, "ssph")
    sim.advance_to(0.1)
    st = sim.output_state()
    assert st.t == sim.t == pytest.approx(0.1) and st.copy().t == st.t
    own, at_01, at_end = prob.errors(st), prob.errors(st, t=0.1), prob.errors(st, t=prob.t_end)
    assert own == at_01
    assert at_end["rho"] > 3 * own["rho"]          # the trap this closes
    assert prob.measure(st)["l1_rho"] == own["rho"]
    res = run(prob, "ssph", t_end=0.1, progress=False)
    assert res.state.t == res.t and prob.errors(res.state) == prob.errors(res.state, t=res.t)
    # a state built by hand has no time: t_end, as before
    assert type(st).from_arrays(st.arrays()).t is None
