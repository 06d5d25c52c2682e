"""SPSPH (smoothed pseudo-density SPH): what docs/methods/spsph.md claims, as numbers.

Conservation over 100 steps in 2D and 3D (momentum to round-off, the semi-discrete energy
identity, the O(dt^2) energy error of the leapfrog) is tested for every scheme, spsph included,
in tests/test_hydro_conservation.py; here: the pseudo-density equations themselves, the contact
and square tests against ssph, and Toro's test 3.
"""
import warnings

import numpy as np
import pytest

from meshless import hydro, problems
from meshless.hydro import Simulation
from tests.test_hydro_conservation import random_problem


def test_pseudo_density_starts_as_the_kernel_sum_of_constant_weights():
    sim = Simulation(random_problem(2, 200), "spsph", kernel="cubic", neighbours=32, z="volume")
    st = sim.state
    Z = st.extra["spsph_Z"]
    # Z = m / rho0 with rho0 the SPH density (the random problem gives no nominal density);
    # H has since been re-solved once more (changes ~1e-10), hence the tolerance
    rho_sph = sim.sums(st.x, st.v, st.m, want_div=False)["y"]
    assert np.allclose(Z, st.m / rho_sph, rtol=1e-8, atol=0)
    y_sum = sim.sums(st.x, st.v, Z, want_div=False)["y"]
    assert np.allclose(st.extra["spsph_y"], y_sum, rtol=1e-8, atol=0)
    assert np.allclose(st.rho, st.m * st.extra["spsph_y"] / Z, rtol=1e-14, atol=0)
    # with a nominal density, Z is the initial volume m / rho0 exactly
    c = problems.get("contact", dim=1, n=40, contrast=4)
    s2 = Simulation(c, "spsph", kernel="cubic", z="volume", y_init="sum").state
    assert np.allclose(s2.extra["spsph_Z"], c.m / c.rho, rtol=1e-15, atol=0)
    dev = np.abs(s2.extra["spsph_y"] - 1.0)          # y starts near 1: off by <= 10% within H
    assert dev.max() < 0.12 and np.median(dev) < 1e-6, (dev.max(), np.median(dev))
    # the default: Z = m / rho0 and y = 1 exactly (y_init "exact" when rho0 is given), so the
    # initial pressure is exact (no blip at t = 0); z="pV": Z = (gamma - 1) m u = p V, y = p
    s3 = Simulation(c, "spsph").state
    assert np.allclose(s3.extra["spsph_Z"], c.m / c.rho, rtol=1e-15, atol=0)
    assert np.all(s3.extra["spsph_y"] == 1.0)
    assert np.allclose(s3.p, c.p, rtol=1e-14, atol=0)
    s4 = Simulation(c, "spsph", z="pV").state
    assert np.allclose(s4.extra["spsph_Z"], c.p * c.m / c.rho, rtol=1e-14, atol=0)
    assert np.allclose(s4.extra["spsph_y"], c.p, rtol=1e-14, atol=0)


def test_pseudo_density_rate_is_continuity_plus_diffusion():
    """dy_i/dt = sum_j Z_j v_ij . grad W_ij(H_i) + D_i, and D = 0 for alpha_y = 0."""
    plain = Simulation(random_problem(2, 200), "spsph", neighbours=32, alpha_y=0.0)
    st = plain.state
    Z, y = st.extra["spsph_Z"], st.extra["spsph_y"]
    # continuity part: the kernel's kinematic volume rate, dV = -(Z/y^2) dy
    assert np.allclose(st.extra["spsph_y_rate"], -st.dV * y * y / Z, rtol=1e-13, atol=0)
    # finite-difference check of the continuity part: y_sum(x + eps v) at fixed H
    eps = 1e-6
    x0 = st.x.copy()
    yp = plain.sums(plain.box.wrap(x0 + eps * st.v), st.v, Z, want_div=False)["y"]
    ym = plain.sums(plain.box.wrap(x0 - eps * st.v), st.v, Z, want_div=False)["y"]
    fd = (yp - ym) / (2 * eps)
    rate = st.extra["spsph_y_rate"]
    assert np.max(np.abs(fd - rate)) < 1e-6 * np.max(np.abs(rate))
    # diffusion: conserves nothing special, but vanishes for equal y and smooths a jump
    diff = Simulation(random_problem(2, 200), "spsph", neighbours=32, alpha_y=1.0)
    D = diff.state.extra["spsph_y_rate"] - rate
    assert np.linalg.norm(D) > 1e-3 * np.linalg.norm(rate)
    yd = diff.state.extra["spsph_y"]
    # D_i opposes the local deviation of y: correlated negatively with y - mean(y)
    assert np.corrcoef(D, yd - yd.mean())[0, 1] < -0.3


def test_diffusion_moves_volume_not_energy():
    """u is never diffused: du/dt is the same with and without the y diffusion at one state."""
    a = Simulation(random_problem(2, 200), "spsph", neighbours=32, alpha_y=0.0, av=False)
    b = Simulation(random_problem(2, 200), "spsph", neighbours=32, alpha_y=2.0, av=False)
    assert np.array_equal(a.state.du, b.state.du)
    assert not np.array_equal(a.state.extra["spsph_y_rate"], b.state.extra["spsph_y_rate"])


def _blip(scheme, contrast=4):
    prob = problems.get("contact", dim=1, n=200, contrast=contrast)
    res = hydro.run(prob, scheme=scheme, t_end=0.5, progress=False)
    return prob.measure(res.state, 0.5)["blip"]


def test_contact_blip_five_times_smaller_than_ssph():
    b_ssph, b_sp = _blip("ssph"), _blip("spsph")
    # measured: ssph 0.510, spsph 0.0887 (5.75x)
    assert b_sp < b_ssph / 5, (b_sp, b_ssph)
    assert b_sp == pytest.approx(0.0887, rel=0.1)


def test_free_surface_holds_where_ssph_fails():
    """The stiffened-gas layer under gravity with p = 0 on top (problems.free_surface): ssph's
    summed density is halved at the surface and the layer tears (u < 0 within t = 0.006);
    spsph's evolved y starts exact and keeps the surface at rest."""
    fs = problems.get("free_surface", dim=2, n=32)
    with pytest.raises(ValueError, match="internal energy of particle"):
        hydro.run(fs, scheme="ssph", t_end=0.2, progress=False)
    res = hydro.run(fs, scheme="spsph", t_end=0.2, progress=False)
    m = fs.measure(res.state, 0.2)
    assert m["mach_max"] < 1e-3 and m["surface_displacement_dx"] < 0.05, m


@pytest.mark.parametrize("neighbours", [None, 4, 5, 8, 10])
def test_strong_shock_has_no_density_spike(neighbours):
    """None: the library default (quintic, 6); the neighbour scan is the cubic's."""
    prob = problems.get("strong_shock", n=400)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = hydro.run(prob, scheme="spsph", neighbours=neighbours, progress=False,
                        kernel=None if neighbours is None else "cubic")
    assert res.state.rho.max() < 1.5 * 6.0, res.state.rho.max()
