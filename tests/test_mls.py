"""MLS shape functions (meshless.mls): consistency, derivatives, periodicity, errors."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st, HealthCheck

from meshless import kernels, mls
from meshless.geometry import Box

KERNELS = list(kernels.NAMES)
TOL = 1e-10


def _rows(sf):
    return np.repeat(np.arange(sf.n_points), np.diff(sf.pairs.indptr))


def _row_sum(sf, values):
    """sum over each point's row of per-pair values (pairs are aligned with every matrix's data)."""
    return np.bincount(_rows(sf), weights=values, minlength=sf.n_points)


def _monomial(y, e):
    """prod_a y_a^e_a and its first and second derivatives (dict over axes)."""
    e = np.asarray(e)
    f = np.prod(y ** e, axis=1)
    d1, d2 = {}, {}
    dim = y.shape[1]
    for a in range(dim):
        ea = e.copy()
        ca = ea[a]
        ea[a] -= 1
        d1[a] = ca * np.prod(y ** np.maximum(ea, 0), axis=1) if ca > 0 else np.zeros(len(y))
        for b in range(a, dim):
            eb = ea.copy()
            cb = eb[b] if ca > 0 else 0
            eb[b] -= 1
            ok = ca > 0 and cb > 0
            d2[(a, b)] = ca * cb * np.prod(y ** np.maximum(eb, 0), axis=1) if ok else np.zeros(len(y))
    return f, d1, d2


def test_basis_size_and_exponents():
    for dim in (1, 2, 3):
        for order in range(4):
            E = mls.exponents(order, dim)
            assert E.shape == (mls.basis_size(order, dim), dim)
            assert len({tuple(e) for e in E.tolist()}) == E.shape[0]      # distinct
            assert np.all(np.diff(E.sum(axis=1)) >= 0)                     # graded by degree
            assert E.sum(axis=1).max() == order
            assert E[0].tolist() == [0] * dim
            if order >= 1:
                assert E[1:dim + 1].tolist() == np.eye(dim, dtype=int).tolist()
    assert [mls.basis_size(k, 3) for k in range(4)] == [1, 4, 10, 20]
    with pytest.raises(ValueError, match="order"):
        mls.basis_size(4, 2)
    with pytest.raises(ValueError, match="dimension"):
        mls.basis_size(1, 4)


@pytest.mark.parametrize("name", KERNELS)
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_kernel_second_derivative_matches_finite_differences(name, dim):
    kid = kernels.kernel_id(name)
    q = np.linspace(0.013, 0.987, 61)
    q = q[np.all(np.abs(q[:, None] - np.array([1 / 3, 0.5, 2 / 3])[None, :]) > 1e-3, axis=1)]
    d = 1e-5
    for qi in q:
        fd = (kernels.shape(kid, dim, qi + d)[1] - kernels.shape(kid, dim, qi - d)[1]) / (2 * d)
        assert kernels.shape_d2(kid, dim, qi) == pytest.approx(fd, rel=1e-6, abs=1e-6)
    assert kernels.shape_d2(kid, dim, 1.0) == 0.0


@st.composite
def node_sets(draw):
    dim = draw(st.integers(1, 3))
    order = draw(st.integers(0, 3))
    kernel = draw(st.sampled_from(KERNELS))
    periodic = draw(st.booleans())
    seed = draw(st.integers(0, 2 ** 31 - 1))
    centre = draw(st.floats(-100.0, 100.0))
    scale = draw(st.sampled_from([1e-3, 1.0, 1e3]))
    return dim, order, kernel, periodic, seed, centre, scale


N_NODES = {1: 40, 2: 200, 3: 500}


def _setup(dim, order, periodic, seed, centre, scale, n_points=15):
    """Random nodes in a cube of side ``scale`` at ``centre``, per-node H (spread +-20 %) giving
    about 3 m + 6 nodes per point; points inside (open box) or anywhere (periodic box)."""
    rng = np.random.default_rng(seed)
    n = N_NODES[dim]
    m = mls.basis_size(order, dim)
    lo = np.full(dim, centre - 0.5 * scale)
    box = Box(lo, lo + scale, periodic=True) if periodic else None
    nodes = lo + scale * rng.uniform(0.0, 1.0, (n, dim))
    vol = kernels.unit_ball_volume(dim)
    H0 = scale * ((3 * m + 6) / (n * vol)) ** (1.0 / dim)
    H = H0 * rng.uniform(0.8, 1.2, n)
    assert H.max() < 0.5 * scale  # allowed in a periodic box
    if periodic:
        points = lo + scale * rng.uniform(0.0, 1.0, (n_points, dim))
    else:
        points = lo + scale * rng.uniform(0.0, 1.0, (n_points, dim)) * (1 - 2.5 * H0 / scale) + 1.25 * H0
    return nodes, points, H, box, lo, H0


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(node_sets())
def test_partition_of_unity_and_polynomial_reproduction(case):
    """sum phi = 1, sum dphi = 0, and every monomial up to the order (its first derivatives, and
    second for order >= 2) reproduced to 1e-10 relative, on random node sets in 1-3D."""
    dim, order, kernel, periodic, seed, centre, scale = case
    nodes, points, H, box, lo, H0 = _setup(dim, order, periodic, seed, centre, scale)
    nder = 2 if order >= 2 else 1
    sf = mls.shape_functions(nodes, points, H, order=order, kernel=kernel, derivatives=nder, box=box)
    assert sf.phi.shape == (len(points), len(nodes))
    assert sf.phi.has_canonical_format and len(sf.dphi) == dim
    assert np.all(np.diff(sf.pairs.indptr) >= mls.basis_size(order, dim))

    rows = _rows(sf)
    # node images seen from each point (minimum image in a periodic box), in units of the cube,
    # relative to the cube's lower corner: y in [0, 1] (up to one periodic image)
    y_node = (points[rows] - sf.pairs.dx - lo) / scale
    y_pt = (points - lo) / scale
    # errors are relative to the summed magnitudes sum_I |phi_I f_I| plus, for derivatives, the
    # natural derivative scale of the shape functions, 1/H and 1/H^2 (in units of the cube)
    d1s, d2s = scale / H0, (scale / H0) ** 2
    assert np.abs(_row_sum(sf, sf.phi.data) - 1.0).max() < TOL
    for a in range(dim):
        ref = _row_sum(sf, np.abs(sf.dphi[a].data)) * scale + d1s
        assert np.all(np.abs(_row_sum(sf, sf.dphi[a].data)) * scale <= TOL * ref)
    for e in mls.exponents(order, dim):
        f_node = _monomial(y_node, e)[0]
        f, d1, d2 = _monomial(y_pt, e)
        got = _row_sum(sf, sf.phi.data * f_node)
        ref = _row_sum(sf, np.abs(sf.phi.data * f_node))
        assert np.all(np.abs(got - f) <= TOL * ref), (e, np.abs(got - f).max())
        for a in range(dim):
            # d/dx_a of f((x - lo)/scale) = f_,a / scale
            got = _row_sum(sf, sf.dphi[a].data * f_node) * scale
            ref = _row_sum(sf, np.abs(sf.dphi[a].data * f_node)) * scale + d1s
            assert np.all(np.abs(got - d1[a]) <= TOL * ref), (e, a, np.abs(got - d1[a]).max())
        if order >= 2:
            for ab, mat in sf.ddphi.items():
                got = _row_sum(sf, mat.data * f_node) * scale ** 2
                ref = _row_sum(sf, np.abs(mat.data * f_node)) * scale ** 2 + d2s
                assert np.all(np.abs(got - d2[ab]) <= TOL * ref), (e, ab, np.abs(got - d2[ab]).max())


@pytest.mark.parametrize("dim,order,kernel", [(1, 3, "quintic"), (2, 1, "cubic"), (2, 2, "wendland_c2"),
                                               (3, 2, "wendland_c4"), (2, 0, "cubic")])
def test_derivatives_match_finite_differences(dim, order, kernel):
    """Reproduction holds for any consistent weight derivative; finite differences check the
    derivatives are the true derivatives of phi (weights, moment matrices, basis terms)."""
    nodes, points, H, box, lo, H0 = _setup(dim, order, False, 7 + dim + order, 0.3, 1.0, n_points=6)
    sf = mls.shape_functions(nodes, points, H, order=order, kernel=kernel, derivatives=2)
    h = 1e-5
    dphi_ref = [d.toarray() for d in sf.dphi]
    scale1 = max(np.abs(d).max() for d in dphi_ref)
    for a in range(dim):
        e = np.zeros(dim)
        e[a] = h
        sp_ = mls.shape_functions(nodes, points + e, H, order=order, kernel=kernel, derivatives=1)
        sm_ = mls.shape_functions(nodes, points - e, H, order=order, kernel=kernel, derivatives=1)
        fd = (sp_.phi.toarray() - sm_.phi.toarray()) / (2 * h)
        assert np.abs(fd - dphi_ref[a]).max() < 1e-6 * scale1
        scale2 = max(np.abs(m.toarray()).max() for m in sf.ddphi.values())
        for b in range(dim):
            fd2 = (sp_.dphi[b].toarray() - sm_.dphi[b].toarray()) / (2 * h)
            assert np.abs(fd2 - sf.ddphi[(min(a, b), max(a, b))].toarray()).max() < 1e-5 * scale2


@pytest.mark.parametrize("dim,order,kernel", [(1, 2, "cubic"), (2, 2, "cubic"), (2, 3, "quintic"),
                                               (3, 2, "wendland_c4")])
def test_second_derivatives_at_nodes(dim, order, kernel):
    """At a point that coincides with a node the weight's w'(q)/q is taken from the small-q
    branch (q < 1e-3, Simpson's rule on w''): the second derivatives there must still be the
    finite differences of the first (a wrong Simpson weight leaves reproduction intact but
    is ~20% off here)."""
    nodes, _points, H, box, lo, H0 = _setup(dim, order, False, 31 + dim, 0.0, 1.0)
    inner = np.all((nodes > lo + 1.25 * H0) & (nodes < lo + 1 - 1.25 * H0), axis=1)
    points = nodes[inner][:6]
    assert len(points) >= 3
    sf = mls.shape_functions(nodes, points, H, order=order, kernel=kernel, derivatives=2)
    # h = 1e-6 relative: the cubic's |q|^3 term makes w'' kink at the node, so central
    # differences across it carry an O(h / H) error (measured worst 1e-5 of the scale)
    h = 1e-6
    scale2 = max(np.abs(m.toarray()).max() for m in sf.ddphi.values())
    worst = 0.0
    for a in range(dim):
        e = np.zeros(dim)
        e[a] = h
        sp_ = mls.shape_functions(nodes, points + e, H, order=order, kernel=kernel, derivatives=1)
        sm_ = mls.shape_functions(nodes, points - e, H, order=order, kernel=kernel, derivatives=1)
        for b in range(dim):
            fd2 = (sp_.dphi[b].toarray() - sm_.dphi[b].toarray()) / (2 * h)
            worst = max(worst, np.abs(fd2 - sf.ddphi[(min(a, b), max(a, b))].toarray()).max())
    print(f"{dim}D order {order} {kernel}: worst |fd - ddphi| / scale = {worst / scale2:.2e}")
    assert worst < 1e-4 * scale2, worst / scale2


def test_order_zero_is_shepard():
    rng = np.random.default_rng(3)
    nodes = rng.uniform(0, 1, (60, 2))
    points = rng.uniform(0.2, 0.8, (10, 2))
    H = 0.3
    sf = mls.shape_functions(nodes, points, H, order=0, kernel="wendland_c2", derivatives=0)
    assert sf.dphi == () and sf.ddphi is None
    r = np.linalg.norm(points[:, None, :] - nodes[None, :, :], axis=2)
    w = kernels.get("wendland_c2", 2).w(r, H)
    np.testing.assert_allclose(sf.phi.toarray(), w / w.sum(axis=1, keepdims=True), rtol=1e-13, atol=1e-15)


def test_periodic_box_equals_explicit_images():
    rng = np.random.default_rng(11)
    box = Box([0.0, 0.0], [1.0, 2.0], periodic=True)
    nodes = rng.uniform(0, 1, (150, 2)) * box.length
    points = np.array([[0.01, 0.02], [0.99, 1.97], [0.5, 1.0], [0.0, 1.99]])
    H = 0.35
    sf = mls.shape_functions(nodes, points, H, order=2, derivatives=2, box=box)
    shifts = np.array([[i, j] for i in (-1, 0, 1) for j in (-1, 0, 1)]) * box.length
    images = np.concatenate([nodes + s for s in shifts])
    ref = mls.shape_functions(images, points, H, order=2, derivatives=2)

    def fold(mat):
        return mat.toarray().reshape(len(points), len(shifts), len(nodes)).sum(axis=1)

    np.testing.assert_allclose(sf.phi.toarray(), fold(ref.phi), atol=1e-12)
    for a in range(2):
        np.testing.assert_allclose(sf.dphi[a].toarray(), fold(ref.dphi[a]), atol=1e-10)
    for ab in sf.ddphi:
        np.testing.assert_allclose(sf.ddphi[ab].toarray(), fold(ref.ddphi[ab]), atol=1e-8)


def test_shift_and_scale_invariance():
    """The shifted, scaled basis makes phi independent of where and how large the domain is."""
    rng = np.random.default_rng(5)
    nodes = rng.uniform(0, 1, (300, 3))
    points = rng.uniform(0.3, 0.7, (20, 3))
    H = 0.35
    a = mls.shape_functions(nodes, points, H, order=3, derivatives=1)
    # at x ~ 100 with spacing ~ 1e-4 an unshifted cubic basis would have cond(A) ~ 1e36; the
    # residual differences come from rounding the inputs (1e-14 absolute = 1e-11 of the spacing)
    off, s = 100.0, 1e-3
    b = mls.shape_functions(off + s * nodes, off + s * points, s * H, order=3, derivatives=1)
    np.testing.assert_allclose(b.phi.toarray(), a.phi.toarray(), atol=1e-9)
    np.testing.assert_allclose(s * b.dphi[1].toarray(), a.dphi[1].toarray(), atol=1e-8)
    assert b.cond.max() < 1e5 and b.cond.max() == pytest.approx(a.cond.max(), rel=1e-3)


def test_approximate_and_structure():
    rng = np.random.default_rng(2)
    nodes = rng.uniform(0, 1, (200, 2))
    points = rng.uniform(0.25, 0.75, (30, 2))
    sf = mls.shape_functions(nodes, points, 0.25, order=1)
    vals = np.column_stack([1 + 2 * nodes[:, 0] - 3 * nodes[:, 1], nodes[:, 1]])
    u, g = mls.approximate(sf, vals)
    assert u.shape == (30, 2) and g.shape == (30, 2, 2)
    np.testing.assert_allclose(u[:, 0], 1 + 2 * points[:, 0] - 3 * points[:, 1], atol=1e-12)
    np.testing.assert_allclose(g[:, :, 0], np.tile([2.0, -3.0], (30, 1)), atol=1e-10)
    u1, g1 = mls.approximate(sf, vals[:, 1])
    assert u1.shape == (30,) and g1.shape == (30, 2)
    with pytest.raises(ValueError, match="one per node"):
        mls.approximate(sf, np.ones(7))
    # canonical CSR aligned with the pair list, shared read-only structure
    assert sf.phi.has_sorted_indices
    assert np.array_equal(sf.phi.indices, sf.pairs.indices)
    assert not sf.phi.indices.flags.writeable
    with pytest.raises(ValueError):
        sf.phi.eliminate_zeros()  # would corrupt dphi's structure: refused, not silent
    assert np.array_equal(sf.dphi[0].indices, sf.pairs.indices)


def test_too_few_nodes_message():
    nodes = np.arange(11.0)[:, None]
    with pytest.raises(ValueError) as err:
        mls.shape_functions(nodes, [[3.0], [0.5]], H=1.2, order=2)
    msg = str(err.value)
    assert "point 1" in msg and "0.5" in msg
    assert "saw 2 nodes" in msg and "at least 3" in msg
    assert "larger support H" in msg and "lower order" in msg
    # the same set works with a lower order or a larger support
    mls.shape_functions(nodes, [[3.0], [0.5]], H=1.2, order=1)
    mls.shape_functions(nodes, [[3.0], [0.5]], H=2.5, order=2)


def test_point_outside_all_supports_and_collinear_nodes():
    nodes = np.column_stack([np.linspace(0, 1, 21), np.zeros(21)])
    with pytest.raises(ValueError, match=r"point 0 .*(singular|ill-conditioned).*saw \d+ nodes"):
        mls.shape_functions(nodes, [[0.5, 0.0]], H=0.3, order=1)
    with pytest.raises(ValueError, match="saw 0 nodes"):
        mls.shape_functions(nodes, [[0.5, 0.9]], H=0.3, order=1)
    # Shepard functions (order 0) only need one node
    sf = mls.shape_functions(nodes, [[0.5, 0.0]], H=0.3, order=0)
    assert sf.phi.sum() == pytest.approx(1.0, abs=1e-14)


def test_cond_max_is_enforced():
    rng = np.random.default_rng(1)
    nodes = rng.uniform(0, 1, (100, 2))
    sf = mls.shape_functions(nodes, [[0.5, 0.5]], 0.3, order=2)
    c = float(sf.cond[0])
    assert 1.0 < c < 1e4
    with pytest.raises(ValueError, match="ill-conditioned.*cond_max"):
        mls.shape_functions(nodes, [[0.5, 0.5]], 0.3, order=2, cond_max=0.5 * c)


def test_input_errors():
    nodes = np.random.default_rng(0).uniform(0, 1, (30, 2))
    pts = np.array([[0.5, 0.5]])
    bad = pts.copy()
    bad[0, 1] = np.nan
    with pytest.raises(ValueError, match="points"):
        mls.shape_functions(nodes, bad, 0.4)
    nn = nodes.copy()
    nn[3, 0] = np.inf
    with pytest.raises(ValueError, match=r"nodes\[3\]"):
        mls.shape_functions(nn, pts, 0.4)
    with pytest.raises(ValueError, match="dim"):
        mls.shape_functions(nodes, np.array([[0.5, 0.5, 0.5]]), 0.4)
    with pytest.raises(ValueError, match=r"H\[2\]"):
        H = np.full(30, 0.4)
        H[2] = -1.0
        mls.shape_functions(nodes, pts, H)
    with pytest.raises(ValueError, match="one support radius per node"):
        mls.shape_functions(nodes, pts, np.full(5, 0.4))
    with pytest.raises(ValueError, match="order"):
        mls.shape_functions(nodes, pts, 0.4, order=4)
    with pytest.raises(ValueError, match="derivatives"):
        mls.shape_functions(nodes, pts, 0.4, derivatives=3)
    with pytest.raises(ValueError, match="unknown kernel"):
        mls.shape_functions(nodes, pts, 0.4, kernel="gauss")


# ------------------------------------------------------------ sparse points: dilated supports
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dim=st.sampled_from([1, 2]), order=st.sampled_from([1, 2]), periodic=st.booleans(),
       seed=st.integers(0, 2**31), n=st.integers(24, 60))
def test_grow_serves_every_point_and_leaves_the_served_ones_bitwise(dim, order, periodic, seed, n):
    """Nodes in one corner of the box, points anywhere: grow=True builds a basis at every point
    that reproduces the basis' polynomials (relative to the point, minimum image) to 1e-10 of
    the dilated support, and every point the given H serves keeps its row bitwise."""
    rng = np.random.default_rng(seed)
    box = Box([0.0] * dim, [1.0] * dim, periodic=[periodic] * dim)
    nodes = rng.uniform(0.0, 0.7, (n, dim))
    pts = rng.uniform(0.0, 1.0, (25, dim))
    H = 2.5 * (0.7 ** dim / n) ** (1.0 / dim)
    sf = mls.shape_functions(nodes, pts, H, order=order, derivatives=0, box=box, grow=True)
    rows = _rows(sf)
    d = box.minimum_image(nodes[sf.pairs.indices] - pts[rows])
    scale = (H * sf.dilation)[rows]
    # round-off grows with the moment matrix's condition (extrapolation far from every node,
    # or a point two nodes barely cover): 1e-14 cond, at least 1e-13
    tol = 1e-14 * np.maximum(sf.cond, 10.0)
    assert np.all(np.abs(_row_sum(sf, sf.phi.data) - 1.0) < tol)
    for e in mls.exponents(order, dim)[1:]:
        mono = np.prod((d / scale[:, None]) ** e, axis=1)
        assert np.all(np.abs(_row_sum(sf, sf.phi.data * mono)) < tol)
    assert np.all(sf.dilation >= 1.0)
    served = np.flatnonzero(sf.dilation == 1.0)
    if served.size:
        ref = mls.shape_functions(nodes, pts[served], H, order=order, derivatives=0, box=box)
        sub = sf.phi[served]
        assert np.array_equal(sub.indptr, ref.phi.indptr)
        assert np.array_equal(sub.indices, ref.phi.indices)
        assert np.array_equal(sub.data, ref.phi.data)


def test_grow_refuses_derivatives_and_a_set_it_cannot_serve():
    nodes = np.column_stack([np.linspace(0, 0.3, 8), np.zeros(8)])    # all on a line
    with pytest.raises(ValueError, match="grow=True needs derivatives=0"):
        mls.shape_functions(nodes, [[0.9, 0.9]], 0.1, grow=True)
    with pytest.raises(ValueError, match=r"grow=True: point 0 .* could not be served.*dilated"):
        mls.shape_functions(nodes, [[0.9, 0.9]], 0.1, grow=True, derivatives=0)
    per = Box([0.0, 0.0], [1.0, 1.0], periodic=[True, True])     # out of reach: the cap
    few = np.array([[0.0, 0.0], [0.05, 0.0], [0.0, 0.05], [0.05, 0.05]])
    with pytest.raises(ValueError, match="half the periodic box length"):
        mls.shape_functions(few, [[0.5, 0.5]], 0.1, grow=True, derivatives=0, box=per, order=2)
    # the dilation: the point sits at GROW_AT of the dilated radius of its 2m-th closest node
    x = np.arange(10.0)[:, None]
    sf = mls.shape_functions(x, [[20.0]], 1.5, order=1, derivatives=0, grow=True)
    f = 1.5 * sf.dilation[0]                      # the 4th closest node is 14 away
    assert 14.0 / mls.GROW_AT <= f < 14.0 / mls.GROW_AT * mls.GROW_STEP
    assert sf.phi @ x[:, 0] == pytest.approx([20.0], abs=1e-10)
