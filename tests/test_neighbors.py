"""Pair lists against scipy.spatial.cKDTree; errors; adaptive smoothing lengths."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs
from scipy.spatial import cKDTree

from meshless import kernels, neighbors
from meshless.geometry import Box


def _sets(dim, rng):
    n = 1500
    uniform = rng.random((n, dim))
    centres = rng.random((5, dim))
    clustered = np.clip(centres[rng.integers(0, 5, n)] + 0.03 * rng.standard_normal((n, dim)), 0, 1)
    return {"random": uniform, "clustered": clustered}


def _reference(x, H, box, mode):
    """Pairs from cKDTree (with boxsize for periodic axes) as a set of (i, j)."""
    n, dim = x.shape
    Harr = np.broadcast_to(H, (n,))
    periodic = box is not None and box.periodic.any()
    boxsize = box.length if periodic else None
    tree = cKDTree(x - (box.lo if periodic else 0), boxsize=boxsize)
    rmax = Harr.max()
    m = tree.sparse_distance_matrix(tree, rmax, output_type="ndarray")
    i, j, r = m["i"], m["j"], m["v"]
    i = np.concatenate([i, np.arange(n)])  # self pairs: sparse_distance_matrix drops r = 0
    j = np.concatenate([j, np.arange(n)])
    r = np.concatenate([r, np.zeros(n)])
    cut = Harr[i] if mode == "gather" else np.maximum(Harr[i], Harr[j])
    keep = r < cut
    return set(zip(i[keep].tolist(), j[keep].tolist()))


def _mine(pl):
    return set(zip(pl.rows().tolist(), pl.indices.tolist()))


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("mode", ["gather", "symmetric"])
@pytest.mark.parametrize("periodic", [False, True])
def test_pairs_match_ckdtree(dim, mode, periodic):
    rng = np.random.default_rng(10 * dim + periodic)
    box = Box(np.zeros(dim), np.ones(dim), periodic=periodic)
    for name, x in _sets(dim, rng).items():
        Hbase = {1: 0.01, 2: 0.04, 3: 0.1}[dim]
        for H in (Hbase, Hbase * (0.5 + rng.random(len(x)))):
            pl = neighbors.pairs(x, H, box=box, mode=mode)
            assert _mine(pl) == _reference(x, H, box, mode), (name, np.ndim(H))
            # dx is x_i - x_j by minimum image, r its norm
            dx = box.minimum_image(x[pl.rows()] - x[pl.indices])
            assert np.allclose(pl.dx, dx, atol=1e-14, rtol=0)
            assert np.allclose(pl.r, np.linalg.norm(dx, axis=1), atol=1e-14, rtol=0)


def test_symmetric_is_mutual():
    rng = np.random.default_rng(3)
    x = rng.random((800, 2))
    H = 0.03 + 0.05 * rng.random(800)
    pl = neighbors.pairs(x, H, box=Box([0, 0], [1, 1], True), mode="symmetric")
    s = _mine(pl)
    assert s == {(j, i) for i, j in s}


def test_periodic_box_with_few_cells_and_offset_box():
    """A periodic axis holding fewer than three cells is searched by minimum image per pair."""
    rng = np.random.default_rng(4)
    box = Box([-1.0, 2.0], [0.0, 2.5], periodic=(True, True))
    x = box.lo + rng.random((600, 2)) * box.length
    pl = neighbors.pairs(x, 0.2, box=box)
    assert _mine(pl) == _reference(x, 0.2, box, "gather")


def test_mixed_periodicity():
    rng = np.random.default_rng(5)
    box = Box([0, 0, 0], [1, 1, 2], periodic=(True, False, True))
    x = rng.random((2000, 3)) * box.length
    pl = neighbors.pairs(x, 0.12, box=box)
    ref = set()
    for i in range(len(x)):
        d = box.minimum_image(x[i] - x)
        ref |= {(i, j) for j in np.flatnonzero(np.linalg.norm(d, axis=1) < 0.12)}
    assert _mine(pl) == ref


@pytest.mark.parametrize("periodic", [False, True])
def test_cross_pairs_scatter(periodic):
    rng = np.random.default_rng(6)
    nodes, pts = rng.random((400, 2)), rng.random((900, 2))
    H = 0.05 + 0.1 * rng.random(400)
    box = Box([0, 0], [1, 1], periodic=periodic) if periodic else None
    pl = neighbors.cross_pairs(pts, nodes, H, box=box)
    ref = set()
    for p in range(len(pts)):
        d = pts[p] - nodes
        if periodic:
            d -= np.round(d)
        ref |= {(p, int(j)) for j in np.flatnonzero(np.linalg.norm(d, axis=1) < H)}
    assert _mine(pl) == ref



@settings(max_examples=60, deadline=None)
@given(n=hs.integers(1, 60), npts=hs.integers(0, 80), box_kind=hs.sampled_from(["periodic",
       "walls", "none"]), seed=hs.integers(0, 2**31), spread=hs.floats(1.0, 8.0),
       shared=hs.booleans())
def test_1d_cross_pairs_sort_has_the_pairs_of_the_cell_search(n, npts, box_kind, seed, spread,
                                                              shared):
    """The 1D scatter search by sort-and-scan: the same pairs, bitwise the same dx and r as the
    cell list, rows sorted by node index (points on nodes, supports 8x apart, the seam)."""
    rng = np.random.default_rng(seed)
    nodes = rng.uniform(-0.5, 1.5, (n, 1))
    pts = rng.uniform(-0.5, 1.5, (npts, 1))
    if shared:
        k = min(n, npts)
        pts[:k] = nodes[:k]
    H = rng.uniform(0.01, 0.1, n) * np.where(nodes[:, 0] > 0.5, spread, 1.0)
    box = {"periodic": Box([-0.5], [1.5], periodic=[True]),
           "walls": Box([-0.5], [1.5], periodic=[False]), "none": None}[box_kind]
    srt = neighbors.cross_pairs(pts, nodes, H, box=box, strategy="sort")
    ref = neighbors.cross_pairs(pts, nodes, H, box=box, strategy="cells")
    assert np.array_equal(srt.indptr, ref.indptr)
    for p in range(npts):
        a, b = slice(srt.indptr[p], srt.indptr[p + 1]), slice(ref.indptr[p], ref.indptr[p + 1])
        assert np.all(np.diff(srt.indices[a]) > 0)
        ob = np.argsort(ref.indices[b])
        assert np.array_equal(srt.indices[a], ref.indices[b][ob])
        assert np.array_equal(srt.dx[a], ref.dx[b][ob])
        assert np.array_equal(srt.r[a], ref.r[b][ob])
    if npts:                                   # and both are the brute-force scatter set
        d = pts[:, None, 0] - nodes[None, :, 0]
        if box_kind == "periodic":
            d -= 2.0 * np.round(d / 2.0)
        assert srt.npairs == int(np.count_nonzero(d * d < H * H))



@settings(max_examples=30, deadline=None)
@given(dim=hs.sampled_from([2, 3]), periodic=hs.booleans(), seed=hs.integers(0, 2**31),
       spread=hs.floats(1.0, 40.0))
def test_cross_pairs_support_levels_match_one_grid(dim, periodic, seed, spread):
    """Supports spread over several factors of 2 are searched level by level (one grid per
    level): the same pairs as one grid of the largest radius, bitwise the same dx and r."""
    rng = np.random.default_rng(seed)
    nodes = rng.random((300, dim))
    pts = rng.random((200, dim))
    H = 0.04 * np.where(nodes[:, 0] > 0.5, spread ** (1.0 / dim), 1.0) * rng.uniform(0.8, 1.2, 300)
    H = np.minimum(H, 0.45)
    box = Box([0.0] * dim, [1.0] * dim, periodic=periodic)
    lev = neighbors.cross_pairs(pts, nodes, H, box=box)
    keep = neighbors.LEVEL_SPREAD
    try:
        neighbors.LEVEL_SPREAD = np.inf                  # one grid of the largest radius
        one = neighbors.cross_pairs(pts, nodes, H, box=box)
    finally:
        neighbors.LEVEL_SPREAD = keep
    assert np.array_equal(lev.indptr, one.indptr)
    for p in range(len(pts)):
        a, b = slice(lev.indptr[p], lev.indptr[p + 1]), slice(one.indptr[p], one.indptr[p + 1])
        oa, ob = np.argsort(lev.indices[a]), np.argsort(one.indices[b])
        assert np.array_equal(lev.indices[a][oa], one.indices[b][ob])
        assert np.array_equal(lev.dx[a][oa], one.dx[b][ob])
        assert np.array_equal(lev.r[a][oa], one.r[b][ob])
    d = pts[:, None, :] - nodes[None, :, :]
    if periodic:
        d -= np.round(d)
    assert lev.npairs == int(np.count_nonzero((d * d).sum(-1) < H * H))
    if H.max() >= neighbors.LEVEL_SPREAD * H.min():
        assert len(neighbors._support_levels(H)) > 1

def test_1d_cross_pairs_strategy_errors():
    x = np.linspace(0.0, 1.0, 5)[:, None]
    with pytest.raises(ValueError, match="strategy must be"):
        neighbors.cross_pairs(x, x, 0.3, strategy="tree")
    with pytest.raises(ValueError, match="1D lists only"):
        neighbors.cross_pairs(np.zeros((2, 2)), np.zeros((2, 2)), 0.3, strategy="sort")

def test_errors_name_the_problem():
    box = Box([0, 0], [1, 1], periodic=(False, False))
    x = np.random.default_rng(0).random((10, 2))
    bad = x.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"x\[3\].*not finite"):
        neighbors.pairs(bad, 0.1)
    out = x.copy()
    out[7, 0] = 1.5
    with pytest.raises(ValueError, match="particle 7 .* outside the non-periodic box on axis 0"):
        neighbors.pairs(out, 0.1, box=box)
    with pytest.raises(ValueError, match="half the periodic box"):
        neighbors.pairs(x, 0.6, box=Box([0, 0], [1, 1], periodic=True))
    with pytest.raises(ValueError, match="H\\[0\\]"):
        neighbors.pairs(x, -1.0)
    with pytest.raises(ValueError, match="mode"):
        neighbors.pairs(x, 0.1, mode="scatter")


@pytest.mark.parametrize("dim,n_ngb", [(1, 5), (2, 32), (3, 64)])
def test_adaptive_H_hits_the_neighbour_number(dim, n_ngb):
    rng = np.random.default_rng(7)
    box = Box(np.zeros(dim), np.ones(dim), periodic=True)
    x = rng.random(({1: 300, 2: 2000, 3: 4000}[dim], dim))
    H = neighbors.adaptive_H(x, n_ngb, box=box, kernel="cubic")
    pl = neighbors.pairs(x, H, box=box)
    k = kernels.get("cubic", dim)
    wsum = np.add.reduceat(k.w(pl.r, H[pl.rows()]), pl.indptr[:-1])
    nk = kernels.unit_ball_volume(dim) * H ** dim * wsum
    assert np.max(np.abs(nk - n_ngb)) < 1e-9 * n_ngb


def test_pairs_without_geometry_lists_the_same_neighbours():
    rng = np.random.default_rng(8)
    x = rng.random((1000, 2))
    box = Box([0, 0], [1, 1], periodic=True)
    full = neighbors.pairs(x, 0.05, box=box, mode="symmetric")
    bare = neighbors.pairs(x, 0.05, box=box, mode="symmetric", geometry=False)
    assert bare.dx is None and bare.r is None
    assert np.array_equal(full.indptr, bare.indptr) and np.array_equal(full.indices, bare.indices)


# ------------------------------------------------------------------ property test (issue 11)

from hypothesis import example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _brute_force(x, H, box, mode):
    """Every (i, j) with r_ij < H_i (gather) or < max(H_i, H_j) (symmetric), by all N^2 pairs,
    in the search's own arithmetic: d = x_i - x_j, minimum image on periodic axes, r^2 = sum d^2."""
    if box is not None:
        x = box.wrap(x)
    d = x[:, None, :] - x[None, :, :]
    if box is not None:
        for a in np.flatnonzero(box.periodic):
            L = box.length[a]
            d[..., a] -= L * np.floor(d[..., a] / L + 0.5)
    r2 = np.zeros(d.shape[:2])
    for a in range(x.shape[1]):
        r2 += d[..., a] * d[..., a]
    h = H[:, None] if mode == "gather" else np.maximum(H[:, None], H[None, :])
    i, j = np.nonzero(r2 < h * h)
    return set(zip(i.tolist(), j.tolist()))


def _cloud(rng, n, dim, layout):
    u = rng.random((n, dim))
    if layout == "clustered":
        c = rng.random((2, dim))
        u = np.clip(c[rng.integers(0, 2, n)] + 1e-3 * rng.standard_normal((n, dim)), 0, 1)
    elif layout == "duplicates":
        u[n // 2:] = u[: n - n // 2]
    elif layout == "lattice":
        k = max(1, round(n ** (1 / dim)))
        u = (np.indices((k,) * dim).reshape(dim, -1).T + 0.5) / k
    return u


@settings(max_examples=150)
@given(dim=st.integers(1, 3), n=st.integers(1, 40), seed=st.integers(0, 2**32 - 1),
       log_support=st.floats(-15, 3), log_extent=st.floats(-4, 4),
       periodic=st.lists(st.booleans(), min_size=3, max_size=3), open_box=st.booleans(),
       mode=st.sampled_from(["gather", "symmetric"]), varying=st.booleans(),
       layout=st.sampled_from(["uniform", "clustered", "duplicates", "lattice"]))
@example(dim=2, n=50, seed=0, log_support=-12, log_extent=0, periodic=[False] * 3, open_box=True,
         mode="gather", varying=False, layout="uniform")          # issue 11: negative dimensions
@example(dim=3, n=40, seed=1, log_support=-6.6, log_extent=0, periodic=[False] * 3,
         open_box=True, mode="gather", varying=False, layout="uniform")   # int64 cell overflow
@example(dim=1, n=3, seed=2, log_support=3, log_extent=0, periodic=[True] * 3, open_box=False,
         mode="symmetric", varying=True, layout="uniform")        # H beyond half the period
def test_pairs_is_brute_force_or_value_error(dim, n, seed, log_support, log_extent, periodic,
                                            open_box, mode, varying, layout):
    """Issue 11: over random clouds, supports from 1e-15 to 1e3 of the extent, dims 1-3, open and
    periodic, ``pairs`` returns exactly the brute-force pair set or raises ValueError (only for
    H >= half a periodic length), and never crashes."""
    rng = np.random.default_rng(seed)
    ext = 10.0 ** log_extent
    lo = rng.uniform(-2, 2, dim) * ext
    x = lo + ext * _cloud(rng, n, dim, layout)
    n = len(x)
    H = ext * 10.0 ** log_support * (0.5 + rng.random(n) if varying else np.ones(n))
    box = None if open_box else Box(lo, lo + ext, periodic=periodic[:dim])
    too_big = box is not None and box.periodic.any() and H.max() >= 0.5 * ext
    try:
        pl = neighbors.pairs(x, H if varying else H[0], box=box, mode=mode)
    except ValueError as exc:
        assert too_big, str(exc)
        assert "half the periodic box" in str(exc)
        return
    assert not too_big
    assert _mine(pl) == _brute_force(x, H, box, mode)
    assert pl.counts().min() >= 1                                 # the self pair is always there
