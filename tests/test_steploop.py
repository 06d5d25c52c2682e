"""The compiled step loop (meshless.hydro.steploop) is the Python step, bitwise, and fails alike.

Also the pair-list pieces it leans on: the 1D symmetric builder (same rows as the cell search)
and the rebuild radii (a rebuild must not inflate the list).
"""
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings, strategies as hs

from meshless import hydro, neighbors, problems
from meshless.geometry import Box
from meshless.hydro.integrate import Simulation
from meshless.neighbors import _symmetric_pairs_1d

FIELDS = ("x", "v", "u", "H", "rho", "p", "c", "Z", "y", "V", "alpha_visc", "a", "du", "dalpha",
          "dH", "divv")


def _pair(prob, **kw):
    runs = {e: hydro.run(prob, progress=False, engine=e, **kw) for e in ("python", "compiled")}
    return runs["python"], runs["compiled"]


#: the (Z, y) family, every member through the compiled driver (issue 18)
ZY = ("ssph", "ssph-ac", "disph", "ydisph", "ve", "spsph")


def _box3d(n=6, seed=2):
    """A 3D periodic box of jittered particles with a velocity field (n^3 particles)."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x + 0.15 / n * rng.standard_normal(x.shape)
    N = x.shape[0]
    return SimpleNamespace(box=Box([0.0] * 3, [1.0] * 3, periodic=True), x=x % 1.0,
                           v=0.2 * np.sin(2 * np.pi * x[:, [1, 2, 0]]), m=np.full(N, 1.0 / N),
                           u=1.0 + 0.3 * np.cos(2 * np.pi * x[:, 0]), gamma=5 / 3, t_end=0.05,
                           fixed=None, accel=None, rho=None, name="box3d")


CASES = {
    "sod-1d": (lambda: problems.get("sod", n=120), dict(t_end=0.04)),
    "sod-walls-1d": (lambda: problems.get("sod", n=100, boundary="walls"), dict(t_end=0.03)),
    "gresho-2d-switch": (lambda: problems.get("gresho", dim=2, n=16),
                         dict(t_end=0.04, av={"switch": "mm97", "balsara": True})),
    "box-3d-mass-quintic": (_box3d, dict(t_end=0.12, kernel="quintic", neighbours=40,
                                         h_from="mass", snapshots=(0.05,))),
    "column-2d-gravity": (lambda: problems.get("hydrostatic", dim=2, n=12, ratio=10.0),
                          dict(t_end=0.05, neighbours=16)),
    "surface-2d-stiffened-gravity": (lambda: problems.get("free_surface", dim=2, n=12),
                                     dict(t_end=0.01, neighbours=16)),
}


@pytest.mark.parametrize("scheme", ZY)
@pytest.mark.parametrize("case", sorted(CASES))
def test_compiled_step_is_the_python_step_bitwise(case, scheme):
    """Every member of the family, 1D / 2D / 3D, walls, gravity (a compiled external
    acceleration) and a stiffened-gas EOS: the compiled driver's state is the Python step's,
    bitwise, step for step; the logs' sums agree to round-off."""
    make, kw = CASES[case]
    py, cc = _pair(make(), scheme=scheme, **kw)
    assert py.steps == cc.steps > 3 and py.t == cc.t
    for f in FIELDS:
        assert np.array_equal(getattr(py.state, f), getattr(cc.state, f)), f
    for k in py.state.extra:
        assert np.array_equal(py.state.extra[k], cc.state.extra[k]), k
    for (ta, a), (tb, b) in zip(py.snapshots, cc.snapshots):
        assert ta == tb and all(np.array_equal(a[k], b[k]) for k in a)
    assert np.array_equal(py.log["t"], cc.log["t"]) and np.array_equal(py.log["dt"], cc.log["dt"])
    assert np.array_equal(py.log["rebuilds"], cc.log["rebuilds"])
    assert np.array_equal(py.log["iterations"], cc.log["iterations"])
    # the log's energy sums: sequential in the loop, pairwise in numpy
    e = py.log["energy"]
    assert np.max(np.abs(cc.log["energy"] - e)) <= 1e-14 * np.max(np.abs(e)) * 10
    assert np.allclose(cc.log["momentum"], py.log["momentum"], rtol=0, atol=1e-15)


def test_single_steps_and_sim_step_use_the_loop():
    prob = problems.get("sod", n=80)
    a = Simulation(prob, "disph", engine="python")
    b = Simulation(prob, "disph")
    assert a.fast is None and b.fast is not None
    for _ in range(15):
        dt = a.dt_next
        a.step(dt)
        b.step(dt)
    assert a.t == b.t and a.dt_next == b.dt_next and a.dt_limiter == b.dt_limiter
    for f in FIELDS:
        assert np.array_equal(getattr(a.state, f), getattr(b.state, f)), f
    assert np.array_equal(a.vsig, b.vsig)


class _PythonWeight(hydro.sph.ZYScheme):
    """Z from numpy (a Python ``weights``): the compiled evaluation with Z given."""

    name = "zy-python-weight"

    def weights(self, sim, u):
        return (sim.gamma - 1.0) * sim.state.m * u


def test_engine_choice():
    sod = problems.get("sod", n=60)
    for s in ZY:
        assert Simulation(sod, s).fast is not None                  # every member: compiled
    # compiled gravity (the cubic at 32: the defaults' quintic at 40 needs a wider column)
    col = problems.get("hydrostatic", n=16)
    assert Simulation(col, "ssph", kernel="cubic").fast is not None
    col.accel = lambda x, t: np.zeros_like(x)                        # a Python callable
    assert Simulation(col, "ssph", kernel="cubic").fast is None
    with pytest.raises(ValueError, match="external acceleration is a Python callable"):
        Simulation(col, "ssph", kernel="cubic", engine="compiled")
    for s in ("mfm", "efg"):
        with pytest.raises(ValueError, match="has no compiled hooks"):
            Simulation(sod, s, engine="compiled")
    with pytest.raises(ValueError, match="computes Z in Python"):
        Simulation(sod, _PythonWeight(), engine="compiled")
    with pytest.raises(ValueError, match="engine='fast'"):
        Simulation(sod, "ssph", engine="fast")
    # a Python weights() runs the same compiled evaluation with Z given: DISPH, bitwise
    a = hydro.run(sod, scheme=_PythonWeight(), t_end=0.02, progress=False)
    b = hydro.run(sod, scheme="disph", t_end=0.02, progress=False)
    assert a.steps == b.steps and np.array_equal(a.state.x, b.state.x)


def _blowup(u0):
    rng = np.random.default_rng(3)
    n = 64
    box = Box([0.0], [1.0], periodic=[False])
    x = np.sort(rng.uniform(0.3, 0.7, n))[:, None]
    return SimpleNamespace(box=box, x=x, v=np.zeros((n, 1)), m=np.full(n, 1.0 / n),
                           u=np.full(n, u0), gamma=1.4, t_end=1.0, name="blowup")


def test_errors_are_the_engines_errors():
    # a particle pushed out of a non-periodic box: the box's own message, from either engine
    prob = _blowup(1.0)
    prob.v = np.zeros((64, 1))
    prob.v[-1] = 50.0
    for engine in ("python", "compiled"):
        with pytest.raises(ValueError, match="outside the non-periodic box on axis 0"):
            hydro.run(prob, scheme="ssph", neighbours=6, progress=False, engine=engine)
    # a fixed time step far too large: non-positive internal energy, named
    for engine in ("python", "compiled"):
        sim = Simulation(problems.get("sod", n=60), "ssph", engine=engine)
        with pytest.raises(ValueError, match=r"internal energy of particle \d+ is"):
            for _ in range(40):
                sim.step(0.05)
    sim = Simulation(problems.get("sod", n=60), "ssph")
    with pytest.raises(ValueError, match="not a positive, finite time step"):
        sim.step(float("nan"))


def test_chunked_run_equals_single_steps_and_restarts(tmp_path):
    prob = problems.get("sod", n=100)
    kw = dict(scheme="ssph", t_end=0.05, progress=False)
    full = hydro.run(prob, checkpoint=tmp_path / "a.npz", **kw)
    part = hydro.run(prob, checkpoint=tmp_path / "b.npz", max_steps=full.steps // 3, **kw)
    rest = hydro.run(prob, restart=tmp_path / "b.npz", **kw)
    each = hydro.run(prob, checkpoint=tmp_path / "c.npz", checkpoint_every=0, **kw)  # 1 step a call
    assert part.steps == full.steps // 3
    for r in (rest, each):
        assert r.steps == full.steps
        for f in FIELDS:
            assert np.array_equal(getattr(r.state, f), getattr(full.state, f)), f
        assert np.array_equal(r.log["energy"], full.log["energy"])


# ------------------------------------------------------------------- pair-list pieces
@settings(max_examples=40, deadline=None)
@given(n=hs.integers(1, 90), periodic=hs.booleans(), seed=hs.integers(0, 2**31),
       spread=hs.floats(1.0, 8.0))
def test_1d_builder_has_the_rows_of_the_cell_search(n, periodic, seed, spread):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 2.0, n)
    Hs = rng.uniform(0.01, 0.1, n) * np.where(x > 1.0, spread, 1.0)
    box = Box([0.0], [2.0], periodic=[periodic])
    ip, ind = _symmetric_pairs_1d(x, Hs, 2.0, periodic)
    pl = neighbors.pairs(x[:, None], Hs, box=box, mode="symmetric", geometry=False,
                         strategy="cells")
    srt = neighbors.pairs(x[:, None], Hs, box=box, mode="symmetric", strategy="sort")
    ref = neighbors.pairs(x[:, None], Hs, box=box, mode="symmetric", strategy="cells")
    assert np.array_equal(srt.indptr, ref.indptr)
    for i in range(n):                      # the strategy of neighbors.pairs: same rows, dx, r
        a, b = slice(srt.indptr[i], srt.indptr[i + 1]), slice(ref.indptr[i], ref.indptr[i + 1])
        oa, ob = np.argsort(srt.indices[a]), np.argsort(ref.indices[b])
        assert np.array_equal(srt.indices[a][oa], ref.indices[b][ob])
        assert np.allclose(srt.dx[a][oa], ref.dx[b][ob], rtol=0, atol=1e-15)
        assert np.allclose(srt.r[a][oa], ref.r[b][ob], rtol=0, atol=1e-15)
    assert np.array_equal(ip, pl.indptr)
    for i in range(n):
        row = ind[ip[i]:ip[i + 1]]
        assert np.all(np.diff(row) > 0)                   # sorted, no duplicates
        assert np.array_equal(row, np.sort(pl.indices[pl.indptr[i]:pl.indptr[i + 1]]))


@pytest.mark.parametrize("name, kw, bound", [("gresho", dict(dim=2, n=32), 1.05),
                                             ("sod", dict(n=200), 1.15)])
def test_rebuilds_do_not_inflate_the_list(name, kw, bound):
    """Before, every rebuild searched 1.5x the largest iterate of each particle that ran out of
    margin (most of them at once): the Gresho list grew from 45 to 82 pairs per row on average
    and the run was 30% slower."""
    sim = Simulation(problems.get(name, **kw), "ssph")
    first = sim.pairs.indices.size
    b0 = sim.pairs.builds
    sizes = []
    for _ in range(120):
        sim.step(sim.dt_next)
        sizes.append(sim.pairs.indices.size)
    assert sim.pairs.builds - b0 >= 5
    assert np.mean(sizes) <= bound * first, np.mean(sizes) / first


@settings(max_examples=30, deadline=None)
@given(n=hs.integers(2, 80), seed=hs.integers(0, 2**31))
def test_sorted_rows_and_transpose_map(n, seed):
    from meshless.hydro.pairlist import _sort_rows_and_transpose
    rng = np.random.default_rng(seed)
    x = rng.random((n, 2))
    Hs = rng.uniform(0.05, 0.3, n)
    pl = neighbors.pairs(x, Hs, box=Box([0.0, 0.0], [1.0, 1.0], periodic=True),
                         mode="symmetric", geometry=False)
    ind, tr = _sort_rows_and_transpose(pl.indptr, pl.indices.astype(np.int32))
    rows = np.repeat(np.arange(n), np.diff(pl.indptr))
    for i in range(n):
        row = ind[pl.indptr[i]:pl.indptr[i + 1]]
        assert np.all(np.diff(row) > 0)
        assert np.array_equal(row, np.sort(pl.indices[pl.indptr[i]:pl.indptr[i + 1]]))
    assert np.array_equal(ind[tr], rows) and np.array_equal(rows[tr], ind)   # tr mirrors
    assert np.array_equal(tr[tr], np.arange(ind.size))


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_force_pass_reading_the_density_pass_kernel_derivatives_is_bitwise(dim):
    """forces(..., dw=...) reads w'(r/H_i), w'(r/H_j) stored by the density pass (entries p,
    tr[p]) instead of evaluating them: every output equal bitwise."""
    from meshless.hydro.sph import volume_element as ve
    prob = random_problem_like(dim)
    sim = Simulation(prob, "ssph", neighbours={1: 6, 2: 20, 3: 40}[dim], engine="python")
    st = sim.state
    s = sim.sums(st.x, st.v, st.m)
    assert s["dw"] is not None and s["dw"].shape == sim.pairs.indices.shape
    g = sim.grad_h(s)
    args = (st.x, st.v, st.m, st.u, st.H, st.m, sim.Zt, g, s["y"], st.p, s["ym"], st.c,
            st.alpha_visc, sim.pairs, sim.box, sim.kid)
    a = ve.forces(*args, alpha_u=1.0)
    b = ve.forces(*args, alpha_u=1.0, dw=s["dw"])
    for u, w in zip(a, b):
        assert np.array_equal(u, w)
    with pytest.raises(ValueError, match="one entry per pair"):
        ve.forces(*args, dw=s["dw"][:-1])


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_pair_once_force_loop_is_the_per_row_loop_with_mass_defined_h(scheme):
    """The force pass evaluated once per pair (single-threaded with the density pass's dw:
    row i also writes row j's terms, the "mirror") against every row on its own (no dw), with
    h_from="mass" (Zt = m) and masses spread by a factor 2, so that the Zt_i and Zt_j of the
    grad-h terms f_ij = Z_j - Zt_j g_i are told apart: every output bitwise. The mirror is
    antisymmetric by construction, so a wrong index in one row's term conserves momentum and
    energy; only this comparison sees it."""
    import numba
    from meshless.hydro.sph import volume_element as ve
    prob = random_problem_like(2)
    prob.m = (1.0 + np.random.default_rng(3).random(len(prob.m))) / len(prob.m)
    sim = Simulation(prob, scheme, neighbours=20, h_from="mass", engine="python")
    st = sim.state
    s = sim.sums(st.x, st.v, st.m)
    g = sim.grad_h(s)
    assert np.ptp(sim.Zt) > 0.3 * np.mean(sim.Zt)
    args = (st.x, st.v, st.m, st.u, st.H, st.Z, sim.Zt, g, s["y"], st.p, s["ym"], st.c,
            st.alpha_visc, sim.pairs, sim.box, sim.kid)
    rows = ve.forces(*args, alpha_u=1.0)
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        once = ve.forces(*args, alpha_u=1.0, dw=s["dw"])
    finally:
        numba.set_num_threads(old)
    for a, b in zip(rows, once):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("scheme", ["ssph", "disph"])
def test_dH_is_the_rate_of_the_solved_H(scheme):
    """stages.h_rate's dH/dt (the Newton start of the next step's H) against the rate of the H
    the solve finds after one small step: (H(t + dt) - H(t)) / dt = dH + O(dt). Measured (2D,
    200 random particles, ||.|| relative): 0.0386 at dt = 1e-4, 0.0772 at 2e-4, 0.154 at 4e-4,
    first order as it should be; a wrong sign or factor in dH gives O(1) at every dt."""
    err = []
    for dt in (2e-4, 1e-4):
        sim = Simulation(random_problem_like(2), scheme, neighbours=20, engine="python")
        H0, dH = sim.state.H.copy(), sim.state.dH.copy()
        sim.step(dt)
        err.append(np.linalg.norm((sim.state.H - H0) / dt - dH) / np.linalg.norm(dH))
    assert err[1] < 0.05
    assert 1.8 < err[0] / err[1] < 2.2


def random_problem_like(dim, seed=5):
    n = {1: 120, 2: 200, 3: 400}[dim]
    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    return SimpleNamespace(box=box, x=rng.random((n, dim)), v=0.3 * rng.standard_normal((n, dim)),
                           m=np.full(n, 1.0 / n), u=1.0 + rng.random(n), gamma=5 / 3, t_end=0.1,
                           fixed=None, accel=None, rho=None, name="random")


def test_cli_engine_flag_gives_the_same_final_state(tmp_path):
    from meshless import cli, io
    finals = {}
    for engine in ("python", "compiled"):
        out = tmp_path / engine
        assert cli.main(["run", "sod", "--scheme", "disph", "--n", "60", "--t-end", "0.05",
                         "--engine", engine, "--quiet", "--out", str(out)]) == 0
        finals[engine], _ = io.load_snapshot(out / "final.npz")
    for k, a in finals["python"].items():
        assert np.array_equal(a, finals["compiled"][k]), k
    assert cli.main(["run", "sod", "--scheme", "ssph", "--n", "60", "--engine", "fast"]) == 2


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_force_pass_evaluating_each_pair_once_is_bitwise(dim):
    """Single-threaded, the force pass evaluates each pair once (row i writes row j's terms at
    entry tr[p]): F, du, dV, v_sig, dyt and the spsph diffusion equal bitwise the row-by-row
    pass, with viscosity, conductivity (alpha_u) and y diffusion (alpha_y) all on."""
    from meshless.hydro.sph import volume_element as ve
    prob = random_problem_like(dim)
    sim = Simulation(prob, "ssph", neighbours={1: 6, 2: 20, 3: 40}[dim], engine="python")
    st = sim.state
    s = sim.sums(st.x, st.v, st.m)
    g = sim.grad_h(s)
    L, per = ve._box_arrays(sim.box, dim)
    pr = sim.pairs
    alpha = 0.5 + np.random.default_rng(1).random(st.n)

    def run(mir):
        out = [np.zeros((st.n, dim))] + [np.full(st.n, np.nan) for _ in range(5)]
        A = st.p / (s["y"] * s["y"])
        ve._force(st.x, st.v, st.m, st.u, st.H, st.m, sim.Zt, g, A, s["ym"], st.c, alpha,
                  pr.indptr, pr.indices, L, per, sim.kid, 2.0, 1.0, st.p, *out[:5], s["y"], 0.5,
                  out[5], s["dw"], pr.tr, mir)
        return out

    import numba
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        full = run(ve._NO_MIR)
        once = run(ve.pair_scratch(pr.indices.size))
    finally:
        numba.set_num_threads(old)
    for a, b in zip(full, once):
        assert np.all(np.isfinite(a)) and np.array_equal(a, b)
