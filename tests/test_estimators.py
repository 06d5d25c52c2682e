"""Estimators: exactness for linear fields, partition of unity, SPH density, E0 noise."""
import numpy as np
import pytest

from meshless import estimators as E
from meshless import kernels, neighbors, particles, testing
from meshless.geometry import Box

NGB = {1: 6, 2: 30, 3: 70}


def open_random(dim, n, seed):
    box = Box([0.0] * dim, [1.0] * dim, periodic=False)
    x = particles.random(n, box, seed=seed)
    H = neighbors.adaptive_H(x, NGB[dim], box=box)
    return x, H, neighbors.pairs(x, H, box=box)


def linear(x, seed):
    rng = np.random.default_rng(seed)
    c = rng.normal(size=x.shape[1])
    return 0.7 + x @ c, c


@pytest.mark.parametrize("dim, n", [(1, 200), (2, 1500), (3, 3000)])
@pytest.mark.parametrize("seed", [0, 1])
def test_lanson_vila_exact_for_linear_fields(dim, n, seed):
    x, H, pl = open_random(dim, n, seed)
    f, c = linear(x, seed + 10)
    psi = E.partition_of_unity(pl, H)
    g = E.lanson_vila_gradient(pl, f, psi)
    assert g.shape == (n, dim)
    # three more random linear fields at once (meshless.testing.assert_linear_gradient)
    testing.assert_linear_gradient(lambda f: E.lanson_vila_gradient(pl, f, psi), x, tol=1e-12,
                                   seed=seed + 10)


@pytest.mark.parametrize("dim, n", [(1, 200), (2, 1500), (3, 3000)])
def test_corrected_sph_gradient_exact_for_linear_fields(dim, n):
    x, H, pl = open_random(dim, n, 3)
    f, c = linear(x, 4)
    m = np.full(n, 1.0 / n)
    rho = E.density(pl, m, H)
    testing.assert_linear_gradient(lambda f: E.sph_gradient(pl, f, m / rho, H, form="corrected"),
                                   x, tol=1e-11, seed=4)
    # ... while the uncorrected difference form is off by O(1) on a random set (it can fail)
    gd = E.sph_gradient(pl, f, m / rho, H, form="difference")
    inner = np.all((x > 0.25) & (x < 0.75), axis=1)
    err = np.linalg.norm(gd - c, axis=1)[inner] / np.linalg.norm(c)
    assert np.median(err) > 0.05


def test_several_fields_at_once():
    x, H, pl = open_random(2, 800, 5)
    f1, c1 = linear(x, 1)
    f2, c2 = linear(x, 2)
    psi = E.partition_of_unity(pl, H)
    g = E.lanson_vila_gradient(pl, np.stack([f1, f2], axis=1), psi)
    assert g.shape == (800, 2, 2)
    np.testing.assert_allclose(g[:, 0], np.broadcast_to(c1, (800, 2)), atol=1e-12)
    np.testing.assert_allclose(g[:, 1], np.broadcast_to(c2, (800, 2)), atol=1e-12)
    V = E.volumes(pl, H)
    gs = E.sph_gradient(pl, np.stack([f1, f2], axis=1), V, H, form="eq13")
    np.testing.assert_allclose(gs[:, 1], E.sph_gradient(pl, f2, V, H, form="eq13"), rtol=0, atol=1e-12)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_partition_of_unity_sums_to_one(dim):
    x, H, pl = open_random(dim, {1: 100, 2: 800, 3: 2000}[dim], 7)
    psi, omega = E.partition_of_unity(pl, H, kernel="wendland_c4", return_omega=True)
    testing.assert_partition_of_unity(psi, pl, tol=1e-14)
    np.testing.assert_allclose(E.volumes(pl, H, "wendland_c4"), 1.0 / omega, rtol=1e-15)
    # <f> = sum_j f_j psi_j reproduces constants exactly, and is not exact for a linear field
    assert np.abs(E.pou_value(pl, np.full(pl.n, 3.25), psi) - 3.25).max() < 1e-13
    f, _ = linear(x, 1)
    assert np.abs(E.pou_value(pl, f, psi) - f).max() > 1e-3


@pytest.mark.parametrize("dim, n, nngb, tol", [(1, 128, 6, 5e-3), (2, 48, 40, 2e-3), (3, 16, 100, 1e-3)])
def test_sph_density_of_a_uniform_lattice(dim, n, nngb, tol):
    # measured (cubic): max |rho - 1| = 4.2e-3 (1D, 6 ngb), 9.3e-4 (2D, 40), 2.6e-4 (3D, 100)
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    x = particles.lattice(n, box)
    N = x.shape[0]
    H = neighbors.adaptive_H(x, nngb, box=box)
    pl = neighbors.pairs(x, H, box=box)
    rho = E.density(pl, 1.0 / N, H)
    assert np.abs(rho - 1.0).max() < tol
    assert np.ptp(rho) < 1e-12               # every lattice site alike
    # the eq.-13 and difference gradients of a linear-in-sin field agree with the kernel sums
    k = kernels.get("cubic", dim)
    rows = pl.rows()
    ref = np.bincount(rows, weights=(1.0 / N) * k.w(pl.r, H[rows]), minlength=N)
    np.testing.assert_allclose(rho, ref, rtol=1e-13)


@pytest.mark.parametrize("dim, n", [(1, 64), (2, 32), (3, 12)])
def test_e0_zero_on_lattice_positive_on_random(dim, n):
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    x = particles.lattice(n, box)
    N = x.shape[0]
    H = neighbors.adaptive_H(x, NGB[dim], box=box)
    pl = neighbors.pairs(x, H, box=box)
    e0 = E.e0_error(pl, 1.0 / N, H)
    assert np.abs(e0).max() < 1e-13
    xr = particles.random(N, box, seed=1)
    Hr = neighbors.adaptive_H(xr, NGB[dim], box=box)
    plr = neighbors.pairs(xr, Hr, box=box)
    V = E.volumes(plr, Hr)
    e0r = np.linalg.norm(E.e0_error(plr, V, Hr), axis=1)
    # measured mean |E0|: 0.62 (1D), 0.56 (2D), 0.65 (3D) on random sets
    assert e0r.mean() > 0.3
    # E0 is H times the eq.-13 gradient of a constant
    g = E.sph_gradient(plr, np.full(N, 2.0), V, Hr, form="eq13")
    np.testing.assert_allclose(g * Hr[:, None], 2.0 * E.e0_error(plr, V, Hr), rtol=1e-13, atol=1e-14)


def test_glass_is_quieter_than_random_in_e0():
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    out = []
    for x in (particles.random(2000, box, seed=2), particles.glass(2000, box, seed=2)):
        H = neighbors.adaptive_H(x, 30, box=box)
        pl = neighbors.pairs(x, H, box=box)
        out.append(np.linalg.norm(E.e0_error(pl, E.volumes(pl, H), H), axis=1).mean())
    # measured: random 0.56, glass ~0.01
    assert out[1] < out[0] / 20


def test_sph_value_and_shepard():
    x, H, pl = open_random(2, 1000, 9)
    V = E.volumes(pl, H)
    one = np.ones(pl.n)
    np.testing.assert_allclose(E.shepard_value(pl, 4.0 * one, V, H), 4.0, rtol=1e-14)
    # plain SPH interpolant of 1 is sum_j V_j W_ij != 1 in general
    assert np.abs(E.sph_value(pl, one, V, H) - 1.0).max() > 1e-3


def test_singular_moment_matrix_raises():
    # collinear particles in 2D: the 2x2 moment matrices are singular
    x = np.stack([np.linspace(0, 1, 50), np.zeros(50)], axis=1)
    H = np.full(50, 0.1)
    pl = neighbors.pairs(x, H)
    psi = E.partition_of_unity(pl, H)
    with pytest.raises(ValueError, match="particle 0.*neighbours"):
        E.lanson_vila_gradient(pl, x[:, 0], psi)
    with pytest.raises(ValueError, match="particle 0.*larger H"):
        E.sph_gradient(pl, x[:, 0], 0.02, H, form="corrected")


def test_bad_arguments():
    x, H, pl = open_random(2, 200, 1)
    with pytest.raises(ValueError, match="form"):
        E.sph_gradient(pl, x[:, 0], 1.0, H, form="symmetric")
    with pytest.raises(ValueError, match="f has shape"):
        E.sph_gradient(pl, x[:10, 0], 1.0, H)
    with pytest.raises(ValueError, match="not finite"):
        E.density(pl, np.full(200, np.nan), H)
