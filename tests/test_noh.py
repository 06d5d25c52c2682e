"""Must show (issue 9): the Noh (1987) implosion, planar 1D and cylindrical 2D.

* the exact solution (with the tapered inflow at the box edge): the initial state at t = 0, the
  post-shock plateau (rho 4 planar / 16 cylindrical, v = 0, p = (gamma - 1) rho v0^2 / 2) inside
  r = t/3, the compressed pre-shock gas rho = (1 + t/r)^(d-1), and mass conservation of the
  reference over the periodic box to the quadrature error;
* Noh 1D (100 particles per unit length, t = 0.6) completes for efg and every SPH scheme, with the
  post-shock mean density 4 within 0.05 and each scheme's value pinned within 0.5% of the measured
  one; efg conserves total energy to round-off and its windowed L1(rho) is pinned;
* bad parameters raise ValueError naming the fix.
"""
import numpy as np
import pytest

from meshless import hydro, problems
from meshless.problems import noh

#: post-shock mean density (0.05 <= |x| <= 0.15 at t = 0.6, n = 100) measured per scheme
POST_SHOCK = {"efg": 3.9965, "ssph": 3.9902, "ssph-ac": 3.9909, "disph": 3.9912,
              "ydisph": 3.9915, "ve": 4.0489}


def test_reference_initial_state_and_plateau():
    for dim, rho_post in ((1, 4.0), (2, 16.0)):
        prob = problems.get("noh", dim=dim, n=20)
        ref0 = prob.reference(prob.x, 0.0)
        assert np.allclose(ref0["v"], prob.v, atol=1e-13) and np.allclose(ref0["rho"], 1.0)
        t = 0.6
        r = np.sqrt((prob.x ** 2).sum(axis=1))
        ref = prob.reference(prob.x, t)
        post = r < t / 3.0
        assert post.any()
        assert np.allclose(ref["rho"][post], rho_post) and np.allclose(ref["v"][post], 0.0)
        assert np.allclose(ref["p"][post], (2.0 / 3.0) * rho_post * 0.5)
        # pre-shock, inside the untapered region: rho = (1 + t/r)^(d-1), v = -x/r
        pre = (r > t / 3.0) & (r < prob.params["L"] - prob.params["w"] - t)
        assert np.allclose(ref["rho"][pre], (1.0 + t / r[pre]) ** (dim - 1), rtol=1e-12)
        assert np.allclose(ref["v"][pre], -prob.x[pre] / r[pre, None], atol=1e-12)
        assert prob.params["rho_post"] == rho_post


@pytest.mark.parametrize("dim,m", [(1, 20000), (2, 500)])
def test_reference_conserves_mass_over_the_box(dim, m):
    prob = problems.get("noh", dim=dim, n=20)
    L = prob.params["L"]
    g = -L + (np.arange(m) + 0.5) * (2 * L / m)
    x = g[:, None] if dim == 1 else np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    for t in (0.3, 0.6):
        mass = prob.reference(x, t)["rho"].sum() * (2 * L / m) ** dim
        err = abs(mass / (2 * L) ** dim - 1.0)
        print(f"Noh {dim}D reference at t={t}: relative mass error {err:.2e} on {m}^{dim} points")
        assert err < (1e-5 if dim == 1 else 3e-3)


def test_bad_parameters_raise():
    with pytest.raises(ValueError, match="t_end"):
        problems.get("noh", dim=1, t_end=2.0)
    with pytest.raises(ValueError, match="n="):
        problems.get("noh", dim=1, n=3)
    with pytest.raises(ValueError, match="dim"):
        noh.build(dim=4)


@pytest.mark.parametrize("scheme", list(POST_SHOCK))
def test_noh_1d_every_scheme(scheme):
    prob = problems.get("noh", dim=1, n=100)
    res = hydro.run(prob, scheme=scheme, progress=False)
    m = prob.measure(res.state)
    E = res.log["energy"]
    print(f"Noh 1D n=100 {scheme}: post-shock rho {m['post_shock_rho']:.4f}, centre "
          f"{m['center_rho']:.3f}, L1(rho) {m['l1_rho']:.4f}, |dE|/E {abs(E[-1] - E[0]) / E[0]:.1e}")
    assert res.t == pytest.approx(0.6)
    assert abs(m["post_shock_rho"] - 4.0) < 0.05
    assert m["post_shock_rho"] == pytest.approx(POST_SHOCK[scheme], rel=5e-3)
    if scheme == "efg":
        assert abs(E[-1] - E[0]) / E[0] < 1e-13
        # 0.074 before issue 19; 0.0660 with its subzonal pressures and limited edge viscosity
        # (measured on main after the merge). Spheral: SPH 0.054, CRKSPH 0.051
        assert m["l1_rho"] == pytest.approx(0.0660, rel=0.1)


@pytest.mark.parametrize("scheme", [pytest.param("efg", marks=pytest.mark.full),   # 90 s
                                    pytest.param("ssph", marks=pytest.mark.slow)])
def test_noh_2d_cylindrical(scheme):
    prob = problems.get("noh", dim=2, n=30)
    res = hydro.run(prob, scheme=scheme, progress=False)
    m = prob.measure(res.state)
    print(f"Noh 2D n=30 {scheme}: post-shock rho {m['post_shock_rho']:.3f} (exact 16), centre "
          f"{m['center_rho']:.3f}, L1(rho) {m['l1_rho']:.4f}")
    assert m["post_shock_rho"] == pytest.approx(NOH_2D[scheme], rel=0.05)


#: measured at n = 30 (75^2 particles), t = 0.6; exact 16. efg (windows of 10 steps with the
#: strain trigger): 12.05; every-evaluation rebuilds give 12.4, frozen windows without the
#: trigger 9.86 (docs/methods/efg-hydro.md)
NOH_2D = {"efg": 12.05, "ssph": 12.98}
