"""Interface problems (meshless.galerkin.interface) and the static air-on-water measurement."""
import numpy as np
import pytest

from meshless.galerkin.air_water import AirWater, measure
from meshless.galerkin.interface import (CircleInterface, LineInterface, interface_nitsche,
                                         make_basis, solve_interface)
from meshless.metrics import convergence_order
from meshless.reference import fem
import readme_tables as readme

#: README "Weak form" table (L2 orders of the galerkin study's quick sizes, read from README.md)
WEAK = "poisson-sine"


def _fem_order(rs, sizes):
    """P1 order with h = 1/n, as the galerkin study fits it (not the longest mesh edge)."""
    return convergence_order([1.0 / n for n in sizes], [r.errors["l2"] for r in rs])


def _order(sols, norm="l2"):
    return convergence_order([s.h for s in sols], [s.errors[norm] for s in sols])


@pytest.mark.parametrize("pb", [LineInterface(1.0, 10.0), CircleInterface(1.0, 10.0)])
def test_exact_solutions_have_a_kink_with_continuous_flux(pb):
    rng = np.random.default_rng(0)
    if isinstance(pb, LineInterface):
        xg = np.column_stack([np.full(20, 0.5), rng.random(20)])
        nrm = np.tile([1.0, 0.0], (20, 1))
    else:
        th = rng.random(20) * 2 * np.pi
        nrm = np.column_stack([np.cos(th), np.sin(th)])
        xg = pb.center + pb.r0 * nrm
    s0, s1 = np.zeros(20, int), np.ones(20, int)
    assert np.allclose(pb.exact(xg, s0), pb.exact(xg, s1), atol=1e-14)
    f0 = pb.k1 * np.sum(pb.exact_grad(xg, s0) * nrm, axis=1)
    f1 = pb.k2 * np.sum(pb.exact_grad(xg, s1) * nrm, axis=1)
    assert np.allclose(f0, f1, atol=1e-12)
    d0 = np.sum(pb.exact_grad(xg, s0) * nrm, axis=1)
    d1 = np.sum(pb.exact_grad(xg, s1) * nrm, axis=1)
    nz = np.abs(d0) > 1e-3
    assert np.allclose(d0[nz] / d1[nz], pb.k2 / pb.k1)                 # the kink
    # -div(k grad u) = f on both sides (central differences)
    x = rng.random((30, 2)) * 0.8 + 0.1
    x = x[np.abs(pb.level_set(x)) > 0.02]
    s, e = pb.side(x), 1e-4
    lap = sum((pb.exact(x + d, s) - 2 * pb.exact(x, s) + pb.exact(x - d, s)) / e ** 2
              for d in ([e, 0.0], [0.0, e]))
    assert np.allclose(-pb.conductivity(x, s) * lap, pb.source(x, s), atol=1e-4)


def test_split_basis_reproduces_linear_fields_on_each_side():
    pb = CircleInterface()
    nodes, spacing = pb.nodes(16)
    b = make_basis("split", nodes, 2.5 * spacing, 1, "cubic", pb, band=1.5 / 16)
    assert 0 < b.n_doubled < len(nodes) // 2      # the nodes within 1.5 h of the circle
    rng = np.random.default_rng(1)
    x = rng.random((400, 2))
    side = pb.side(x)
    sf = b.shape(x, side)
    # coefficients: side-s copies of two different linear fields
    f = [lambda y: 1.0 + 2.0 * y[:, 0] - y[:, 1], lambda y: -3.0 + 0.5 * y[:, 0] + 4.0 * y[:, 1]]
    c = np.empty(b.ndof)
    for s in (0, 1):
        mem = b.members[s]
        c[b.colmap[s, mem]] = f[s](nodes[mem])
    u = sf.phi @ c
    want = np.where(side == 0, f[0](x), f[1](x))
    assert np.abs(u - want).max() < 1e-10
    gx = sf.dphi[0] @ c
    assert np.abs(gx - np.where(side == 0, 2.0, 0.5)).max() < 1e-9


def test_interface_nitsche_is_symmetric_and_kills_continuous_fields():
    pb = LineInterface()
    nodes, spacing = pb.nodes(8)
    b = make_basis("split", nodes, 2.5 * spacing, 1, "cubic", pb, band=1.5 / 8)
    xg, wg, ng = pb.interface_quadrature(8)
    g0 = b.shape(xg, np.zeros(len(xg), int))
    g1 = b.shape(xg, np.ones(len(xg), int))
    Kg = interface_nitsche(g0, g1, wg, ng, 1.0, 10.0, 1 / 8, 100.0)
    assert abs(Kg - Kg.T).max() < 1e-12 * abs(Kg).max()
    # a field that is the same linear function on both sides has no jump and a flux average
    # k~ grad u.n: a_G(u, u) = -2 int {k du/dn}[u] = 0
    c = np.empty(b.ndof)
    for s in (0, 1):
        mem = b.members[s]
        c[b.colmap[s, mem]] = 1.0 + nodes[mem, 1]
    assert abs(c @ (Kg @ c)) < 1e-10


def test_ridge_enrichment_is_local():
    pb = LineInterface()
    nodes, spacing = pb.nodes(16)
    b = make_basis("ridge", nodes, 2.5 * spacing, 1, "cubic", pb)
    assert np.all(np.abs(nodes[b.enriched, 0] - 0.5) < 2.5 / 16)
    x = np.array([[0.1, 0.5], [0.49, 0.5], [0.5, 0.5], [0.9, 0.5]])
    sf = b.shape(x, pb.side(x))
    extra = sf.phi[:, len(nodes):].toarray()
    assert np.abs(extra[[0, 3]]).max() == 0.0                # far from the interface: no psi
    assert np.abs(extra[1]).max() > 1e-3                     # next to it: enriched


def test_line_interface_orders():
    """Plain EFG loses its order at the kink; the split (visibility + Nitsche) and ridge bases
    keep L2 order >= 1.8, as P1 on the fitted mesh does (order 2)."""
    sizes = (8, 16, 32)
    pb = LineInterface(1.0, 10.0)
    plain = [solve_interface(pb, n, "plain", 1) for n in sizes]
    split = [solve_interface(pb, n, "split", 1) for n in sizes]
    ridge = [solve_interface(pb, n, "ridge", 1) for n in sizes]
    p1 = [fem.solve_interface(pb, n, 1) for n in sizes]
    assert _order(plain) < 1.3
    assert _order(plain, "energy") < 0.7
    assert _order(split) >= 1.8 and _order(split, "energy") >= 0.9
    assert _order(ridge) >= 1.8
    assert convergence_order([r.h for r in p1], [r.errors["l2"] for r in p1]) >= 1.9
    # the galerkin study's quick cases (n = 8, 16, 32): measured 1.01, 2.37, 1.99
    readme.check(_order(plain), WEAK, "efg1-plain", "interface-line")
    readme.check(_order(split), WEAK, "efg1-split", "interface-line")
    readme.check(_fem_order(p1, sizes), WEAK, "fem-p1", "interface-line")
    assert split[-1].errors["l2"] < 0.01 * plain[-1].errors["l2"]
    split2 = [solve_interface(pb, n, "split", 2) for n in (8, 12, 16)]
    assert _order(split2) >= 2.7 and _order(split2, "energy") >= 1.8


def test_circle_interface_orders():
    sizes = (16, 24, 32)
    pb = CircleInterface(1.0, 10.0)
    plain = [solve_interface(pb, n, "plain", 1) for n in sizes]
    split = [solve_interface(pb, n, "split", 1) for n in sizes]
    p1 = [fem.solve_interface(pb, n, 1) for n in sizes]
    assert _order(plain) < 1.3
    assert _order(split) >= 1.8 and _order(split, "energy") >= 0.9
    assert convergence_order([r.h for r in p1], [r.errors["l2"] for r in p1]) >= 1.8
    # the galerkin study's quick cases (n = 16, 24, 32): measured 0.94, 2.31, 1.96
    readme.check(_order(plain), WEAK, "efg1-plain", "interface-circle")
    readme.check(_order(split), WEAK, "efg1-split", "interface-circle")
    readme.check(_fem_order(p1, sizes), WEAK, "fem-p1", "interface-circle")
    assert split[-1].errors["l2"] < 0.02 * plain[-1].errors["l2"]


@pytest.mark.full
def test_circle_interface_order2_split():
    sizes = (16, 24, 32, 48)
    pb = CircleInterface(1.0, 10.0)
    split2 = [solve_interface(pb, n, "split", 2) for n in sizes]
    assert _order(split2) >= 2.7 and _order(split2, "energy") >= 1.8


def test_air_water_pressure_is_hydrostatic():
    pb = AirWater(1000.0)
    y = np.linspace(0, 1, 11)
    x = np.column_stack([np.zeros_like(y), y])
    p = pb.pressure(x)
    assert p[-1] == pytest.approx(pb.p_top)
    assert np.all(np.diff(p) < 0)
    e = 1e-7
    for s in (0, 1):                                  # continuous, kinked at y0 = 1/2
        assert pb.pressure([[0.3, 0.5]], [s])[0] == pytest.approx(pb.p_top + 0.5)
    dp = (pb.pressure(x + [0, e]) - pb.pressure(x - [0, e])) / (2 * e)
    away = np.abs(y - 0.5) > 1e-3
    assert np.allclose(dp[away], pb.pressure_grad(x)[away, 1], rtol=1e-5)


def test_air_water_errors_near_the_interface():
    """Every smooth estimator has an O(1) relative error of grad p within 2H of the interface
    (up to the density ratio on the light side), far from it the MLS gradients are exact and the
    lattice SPH ones nearly so; the interface-aware (split) EFG projection is exact everywhere."""
    rows = {(r["method"], r["density_ratio"]): r for r in measure(10.0, n=32)}
    rows.update({(r["method"], r["density_ratio"]): r for r in measure(
        1000.0, n=32, methods=("sph-eq13", "sph-diff", "disph-eq13", "mls1", "efg1-split"))})
    assert rows[("efg2-split", 10.0)]["err_near"] < 1e-8
    assert rows[("efg1-plain", 10.0)]["err_far"] > 1e-3         # global projection pollutes
    for ratio in (10.0, 1000.0):
        R = lambda m: rows[(m, ratio)]
        assert R("efg1-split")["err_near"] < 1e-8 and R("efg1-split")["err_far"] < 1e-8
        assert R("mls1")["err_far"] < 1e-10 and R("mls1")["err_near"] > 0.1 * ratio
        assert R("sph-eq13")["err_far"] < 1e-2 and R("sph-eq13")["err_near"] > 1.0
        # DISPH's volume element (smooth p) removes the density-smearing part of the error
        assert R("disph-eq13")["err_near"] < R("sph-eq13")["err_near"]
        assert R("sph-eq13")["err_near_light"] > 10 * R("sph-eq13")["err_near_heavy"]
    assert rows[("sph-diff", 1000.0)]["err_near"] > 50 * rows[("sph-diff", 10.0)]["err_near"]
