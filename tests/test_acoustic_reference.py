"""The scikit-fem acoustic reference (meshless.reference.acoustic).

* 1D: P2 / Newmark against the exact reflection and transmission of a plane pulse at a contact
  (R = (Z2 - Z1)/(Z2 + Z1), T = 2 Z2/(Z1 + Z2)), contrast 4 and 10;
* 2D (Must-show): the disc problem converges, two meshes agree to 1% (relative L2 of p' on a
  probe grid); the default geometry of the acoustic-contact problem at its reference resolution
  is checked in the slow run.
"""
import numpy as np
import pytest

from meshless.reference import acoustic as ac


@pytest.mark.parametrize("contrast", [4.0, 10.0])
def test_1d_against_impedance_formula(contrast):
    t = 0.9
    sol = ac.solve_1d(contrast, 400, [t])
    x = np.linspace(-1.0, 1.0, 4001)
    ex = ac.plane_wave_1d(x, t, 1.0, contrast, 0.6, 5.0 / 3.0, 1e-3, -0.5, 0.04)
    p = sol.pressure(x[:, None])
    err = np.linalg.norm(p - ex["dp"]) / np.linalg.norm(ex["dp"])
    # amplitudes by least squares on the exact unit shapes
    c1, c2 = 1.0, 1.0 / np.sqrt(contrast)
    A = 0.6e-3
    phi_r = ac.ricker(-x + 0.5 - c1 * t, 0.04) * (x < 0)
    phi_t = ac.ricker((c1 / c2) * x + 0.5 - c1 * t, 0.04) * (x > 0)
    R = np.sum(p * phi_r) / np.sum(phi_r ** 2) / A
    T = np.sum(p * phi_t) / np.sum(phi_t ** 2) / A
    Rx, Tx = ac.impedance_coefficients(1.0, np.sqrt(contrast))
    print(f"1D P2 n=400 contrast {contrast:g}: rel L2 {err:.2e}, R {R:.5f} ({Rx:.5f}), "
          f"T {T:.5f} ({Tx:.5f})")
    assert err < 4e-3                                    # measured 2.2e-3 / 2.1e-3 at t = 0.7
    assert abs(R / Rx - 1) < 5e-3 and abs(T / Tx - 1) < 5e-3
    v = sol.velocity(x[:, None])[:, 0]
    assert np.linalg.norm(v - ex["dv"]) / np.linalg.norm(ex["dv"]) < 2e-2


def _disc(n, width, t, contrast=4.0, distance=0.25):
    src = -distance * np.array([1.0, 1.0]) / np.sqrt(2.0)

    def p_init(P):
        q = 0.5 * (np.linalg.norm(P - src[None, :], axis=1) / width) ** 2
        return 6e-4 * (1.0 - q) * np.exp(-q)

    return ac.solve_disc(contrast, n, [t], p_init)


def _probe_grid(k=21):
    g = np.linspace(-0.49, 0.49, k)
    X, Y = np.meshgrid(g, g, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


def test_2d_two_meshes_agree():
    """Must-show: the 2D reference converges (wide pulse w = 0.08, t = 0.1, meshes 40 and 80;
    measured 4.3e-3)."""
    pts = _probe_grid()
    a, b = _disc(40, 0.08, 0.1), _disc(80, 0.08, 0.1)
    pa, pb = a.pressure(pts), b.pressure(pts)
    d = np.linalg.norm(pa - pb) / np.linalg.norm(pb)
    print(f"2D disc P2: meshes 40 / 80 ({a.ndof} / {b.ndof} dofs) differ by {d:.2e}")
    assert d < 0.01
    assert np.abs(pb).max() > 1e-5                       # the pulse is in the probed field


@pytest.mark.full
def test_2d_default_geometry_converges():
    """The acoustic-contact problem's default pulse (w = 0.04 at distance 0.2, t = 0.2): meshes
    96 and 192 agree to 0.94% (at w = 0.03 only to 2.0%, which is why the default is 0.04)."""
    from meshless.problems.acoustic_contact import GEOMETRY_2D as G
    pts = _probe_grid(41)
    a = _disc(96, G["width"], 0.2, distance=G["distance"])
    b = _disc(192, G["width"], 0.2, distance=G["distance"])
    d = np.linalg.norm(a.pressure(pts) - b.pressure(pts)) / np.linalg.norm(b.pressure(pts))
    print(f"2D disc default geometry: meshes 96 / 192 differ by {d:.2e}")
    assert d < 0.01


def test_probes_on_curved_mesh():
    from skfem import Basis, ElementTriP2
    from meshless.reference.fem import circle_fitted_mesh
    m, _ = circle_fitted_mesh(16, r0=0.1, curved=True)
    b = Basis(m, ElementTriP2())
    pts = np.random.default_rng(0).random((2, 50)) * 0.98 + 0.01
    far = np.abs(np.hypot(pts[0] - 0.5, pts[1] - 0.5) - 0.1) > 0.07   # away from curved cells
    f = lambda P: P[0] ** 2 + 3 * P[0] * P[1] - P[1]                     # noqa: E731
    err = np.abs(ac.probes(b, pts) @ f(b.doflocs) - f(pts))
    assert err[far].max() < 1e-13                        # P2-exact where the cells are straight
    assert err.max() < 1e-2                              # h^2/(8R) misplacement in curved cells
