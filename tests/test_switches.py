"""The values the switches act on, pinned (issue 12, item 1).

The energy identity holds for any Z, y, f and viscosity, so conservation tests cannot see an
error in div v, |curl v|, the Balsara factor, the conductivity or the Morris & Monaghan rate:
these tests compare the values themselves with independent numbers.

* div v and |curl v| (the Z-weighted SPH estimates of ``density_sums``,
  div_i = -(1/y_i) sum_j Z_j v_ij . grad W_ij(H_i), curl_i = -(1/y_i) sum_j Z_j v_ij x grad W_ij)
  of linear velocity fields v = A x + b: against a numpy evaluation of the same sums (1e-12) and
  against the exact tr A and the rotation of A (interior particles of an open lattice / glass);
* the Balsara (1995) factor F = |div| / (|div| + |curl| + 1e-4 c / h), h = H/2, by hand and in
  the engine: pure shear -> F ~ 0 (the viscous heating vanishes), pure compression -> F ~ 1;
* Price (2008) artificial conductivity (``ssph-ac``) and the Morris & Monaghan (1997) rate
  d alpha/dt on a three-particle configuration against pair sums written out by hand
  (docs/hydro.md sec. 1).
"""
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial import cKDTree

from meshless import kernels, particles
from meshless.geometry import Box
from meshless.hydro import Simulation as _Simulation, Viscosity


def Simulation(*args, **kw):
    """The engine at the classic configuration these by-hand checks are written for (cubic
    spline, constant alpha unless ``av`` is given), not the library defaults (docs/defaults.md)."""
    kw.setdefault("kernel", "cubic")
    kw.setdefault("av", {})
    return _Simulation(*args, **kw)

GAMMA = 5.0 / 3.0


def problem(x, v, m=None, u=None, box=None, gamma=GAMMA):
    n = x.shape[0]
    return SimpleNamespace(box=box, x=x, v=v, m=np.full(n, 1.0 / n) if m is None else m,
                           u=np.ones(n) if u is None else u, gamma=gamma, fixed=None,
                           accel=None, rho=None, name="switch-test")


def reference_div_curl(x, v, Z, H, kernel="cubic"):
    """-(1/y_i) sum_j Z_j v_ij . grad W_ij(H_i) and the curl analogue, by numpy pair sums."""
    n, dim = x.shape
    k = kernels.get(kernel, dim)
    tree = cKDTree(x)
    div = np.empty(n)
    curl = np.empty((n, 3))
    for i in range(n):
        j = np.array(tree.query_ball_point(x[i], H[i]))
        dx = x[i] - x[j]
        r = np.linalg.norm(dx, axis=1)
        keep = r < H[i]
        j, dx, r = j[keep], dx[keep], r[keep]
        y = np.sum(Z[j] * k.w(r, H[i]))
        nz = r > 0
        g = np.zeros_like(dx)
        g[nz] = (k.dw(r[nz], H[i]) / r[nz])[:, None] * dx[nz]      # grad_i W_ij(H_i)
        vij = v[i] - v[j]
        div[i] = -np.sum(Z[j] * np.sum(vij * g, axis=1)) / y
        v3 = np.zeros((len(j), 3))
        g3 = np.zeros((len(j), 3))
        v3[:, :dim] = vij
        g3[:, :dim] = g
        curl[i] = -np.sum(Z[j][:, None] * np.cross(v3, g3), axis=0) / y
    return div, np.linalg.norm(curl, axis=1)


def open_set(kind, dim):
    """A lattice or glass filling the unit box (used as an open set: no periodic images)."""
    n = open_set.n[dim]
    box = Box([0.0] * dim, [1.0] * dim, periodic=True)
    x = particles.lattice(n, box) if kind == "lattice" else particles.glass(n ** dim, box, seed=4)
    return x


open_set.n = {2: 20, 3: 10}


#: glass: measured max relative errors of div and |curl| on the interior particles (2D 0.022 /
#: 0.021, 3D 0.051 / 0.037): the SPH difference estimate's first-moment error on an irregular
#: set; bounds ~1.2x above them
GLASS_TOL = {2: 0.027, 3: 0.062}


def lattice_moment(dim, spacing, H, kernel="cubic"):
    """c = -sum_j x_j^2 W'(r_j)/r_j / sum_j W(r_j) over an infinite square/cubic lattice.

    On a lattice the second-moment matrix of the SPH difference estimate is c I (cubic
    symmetry), so for v = A x it returns c tr A and c |omega| exactly; c - 1 is the lattice
    aliasing error of the kernel at this H (the analogue of the 1D density bias).
    """
    k = kernels.get(kernel, dim)
    m = int(np.ceil(H / spacing)) + 1
    g = np.arange(-m, m + 1) * spacing
    pts = np.stack(np.meshgrid(*([g] * dim), indexing="ij"), -1).reshape(-1, dim)
    r = np.linalg.norm(pts, axis=1)
    nz = r > 0
    return -np.sum(pts[nz, 0] ** 2 * k.dw(r[nz], H) / r[nz]) / np.sum(k.w(r, H))


@pytest.mark.parametrize("kind,dim", [("lattice", 2), ("glass", 2), ("lattice", 3), ("glass", 3)])
def test_div_and_curl_of_linear_fields(kind, dim):
    rng = np.random.default_rng(11 + dim)
    x = open_set(kind, dim)
    A = rng.standard_normal((dim, dim))
    v = x @ A.T + rng.standard_normal(dim)
    m = (1.0 + 0.5 * rng.random(len(x))) / len(x)       # unequal masses: Z = m weights the sums
    # a switch reads div v, so the engine computes it (without one the density pass skips it)
    sim = Simulation(problem(x, v, m=m), "ssph", av={"switch": "mm97"})
    st = sim.state
    s = sim.sums(st.x, st.v, st.m)
    ref_div, ref_curl = reference_div_curl(st.x, st.v, st.m, st.H)
    # the engine's sums are exactly the SPH estimates (every particle, edges included)
    assert np.allclose(s["div"], ref_div, rtol=0, atol=1e-12 * np.abs(ref_div).max())
    assert np.allclose(s["curl"], ref_curl, rtol=0, atol=1e-12 * ref_curl.max())
    # the state's div v (what the switches use) is the same number
    assert np.array_equal(st.divv, s["div"])
    # interior particles, equal weights: the estimates of a linear field against the exact values
    s = sim.sums(st.x, st.v, np.full(st.n, 1.0 / st.n))
    Hc = st.H[:, None]
    inner = np.all((st.x - Hc >= 0) & (st.x + Hc <= 1), axis=1)      # the support inside the set
    assert inner.sum() >= 20
    tr = np.trace(A)
    om = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]]) if dim == 3 else \
        np.array([A[1, 0] - A[0, 1]])
    if kind == "lattice":
        # exactly c tr A and c |omega| with the lattice moment c at the (uniform) interior H
        H = st.H[inner]
        assert np.ptp(H) < 1e-12 * H.mean()
        c = lattice_moment(dim, 1.0 / open_set.n[dim], H.mean())
        # measured c - 1: 2D -0.0091 (H = 3.19 dx), 3D -0.0181 (H = 2.48 dx)
        assert c - 1 == pytest.approx({2: -0.00912, 3: -0.0181}[dim], rel=0.1)
        assert np.allclose(s["div"][inner], c * tr, rtol=1e-12, atol=0)
        assert np.allclose(s["curl"][inner], c * np.linalg.norm(om), rtol=1e-12, atol=0)
    else:
        e_div = np.max(np.abs(s["div"][inner] - tr)) / abs(tr)
        e_curl = np.max(np.abs(s["curl"][inner] - np.linalg.norm(om))) / np.linalg.norm(om)
        print(f"glass {dim}D: div error {e_div:.3g}, curl error {e_curl:.3g}")
        assert e_div < GLASS_TOL[dim] and e_curl < GLASS_TOL[dim], (e_div, e_curl)


def test_balsara_factor_by_hand():
    """F_i = |div| / (|div| + |curl| + 1e-4 c_i / h_i), h = H/2 (Balsara 1995; viscosity.py)."""
    div = np.array([0.0, -2.0, -2.0, 3.0, -1e-6])
    curl = np.array([5.0, 0.0, 2.0, 1.0, 0.0])
    c = np.array([1.0, 1.0, 2.0, 0.5, 1.0])
    H = np.array([0.1, 0.1, 0.2, 0.05, 0.1])
    alpha = np.array([1.0, 1.0, 0.5, 1.5, 1.0])
    want = alpha * np.array([0.0, 2.0 / (2.0 + 1e-4 / 0.05), 2.0 / (4.0 + 2e-4 / 0.1),
                             3.0 / (4.0 + 0.5e-4 / 0.025), 1e-6 / (1e-6 + 1e-4 / 0.05)])
    got = Viscosity(balsara=True).effective_alpha(alpha, div, curl, c, H)
    assert np.allclose(got, want, rtol=1e-14, atol=0)
    assert np.array_equal(Viscosity().effective_alpha(alpha, div, curl, c, H), alpha)


def periodic_lattice_problem(kind, n=16, amplitude=1.0, u=0.01):
    """v = (a sin 2 pi y, 0) (pure shear) or (a sin 2 pi x, 0) (pure compression) on a lattice.

    By the lattice's mirror symmetry the SPH div v of the shear flow and |curl v| of the
    compression flow are zero to round-off; the sound speed is small (u = 0.01, c = 0.15) next
    to the velocity gradients (~6), so the Balsara limiter term 1e-4 c/h is ~1e-4 of them.
    """
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    x = particles.lattice(n, box)
    axis = 1 if kind == "shear" else 0
    v = np.zeros_like(x)
    v[:, 0] = amplitude * np.sin(2 * np.pi * x[:, axis])
    return problem(x, v, u=np.full(len(x), u), box=box)


@pytest.mark.parametrize("kind", ["shear", "compression"])
def test_balsara_switch_in_the_engine(kind):
    """Pure shear: F ~ 0 and the viscous heating vanishes; pure compression: F ~ 1, unchanged."""
    sims = {}
    settings = {"off": False, "plain": {"alpha": 1.0}, "balsara": {"alpha": 1.0, "balsara": True}}
    for name, av in settings.items():
        sims[name] = Simulation(periodic_lattice_problem(kind), "ssph", av=av)
    st = sims["plain"].state
    s = sims["plain"].sums(st.x, st.v, st.m)
    F = Viscosity(balsara=True).effective_alpha(np.ones(st.n), s["div"], s["curl"], st.c, st.H)
    # the viscous heating (the pressure part is the same bitwise in the three runs)
    q_plain = sims["plain"].state.du - sims["off"].state.du
    q_bal = sims["balsara"].state.du - sims["off"].state.du
    scale = np.abs(q_plain).max()
    assert scale > 0.05                         # the viscosity acts (measured 0.095, 1.4)
    ratio = np.abs(q_bal - q_plain).max() / scale
    print(f"{kind}: F in [{F.min():.3g}, {F.max():.3g}], heating change {ratio:.3g}, "
          f"balsara heating / plain {np.abs(q_bal).max() / scale:.3g}")
    if kind == "shear":
        assert np.abs(s["div"]).max() < 1e-12 * s["curl"].max()
        assert F.max() < 1e-12                  # measured 4e-17 (div is round-off)
        assert np.abs(q_bal).max() < 1e-4 * scale
    else:
        assert s["curl"].max() < 1e-12 * np.abs(s["div"]).max()
        assert F[np.abs(s["div"]) > 0.1 * np.abs(s["div"]).max()].min() > 0.999
        # what is left is the limiter 1e-4 c/h next to |div|: measured 2.16e-5
        assert ratio == pytest.approx(2.16e-5, rel=0.1)


# ----------------------------------------------------------------- three particles by hand
def cubic_1d(r, H):
    """W and dW/dr of the 1D cubic spline, support H, written out (Monaghan's M4, sigma = 8/3)."""
    q = np.abs(r) / H
    w = np.where(q < 1, (1 - q) ** 3, 0.0) - 4 * np.where(q < 0.5, (0.5 - q) ** 3, 0.0)
    dw = np.where(q < 1, -3 * (1 - q) ** 2, 0.0) + 12 * np.where(q < 0.5, (0.5 - q) ** 2, 0.0)
    return 8 / 3 / H * w, 8 / 3 / H ** 2 * dw


THREE = dict(x=np.array([[0.0], [0.3], [0.7]]), m=np.array([1.0, 2.0, 1.5]),
             u=np.array([2.0, 1.0, 0.5]), v=np.array([[0.4], [0.1], [0.5]]))
N_NGB = 4.0


def three(v=True):
    p = THREE
    return problem(p["x"].copy(), p["v"].copy() if v else np.zeros((3, 1)), m=p["m"], u=p["u"],
                   gamma=1.4)


def hand_sums(st):
    """rho_i = sum_j m_j W(r_ij, H_i), div v_i, and the pair list with W'(H_i), W'(H_j)."""
    x, m, H = st.x[:, 0], st.m, st.H
    rho = np.array([np.sum(m * cubic_1d(x[i] - x, H[i])[0]) for i in range(3)])
    div = np.zeros(3)
    pairs = []
    for i in range(3):
        for j in range(3):
            if i == j:
                continue
            dx = x[i] - x[j]
            r = abs(dx)
            dwi, dwj = cubic_1d(r, H[i])[1], cubic_1d(r, H[j])[1]
            vij = st.v[i, 0] - st.v[j, 0]
            div[i] -= m[j] * vij * np.sign(dx) * dwi / rho[i]       # v_ij . grad W_ij(H_i)
            pairs.append((i, j, np.sign(dx), dwi, dwj, vij))
    return rho, div, pairs


def test_three_particles_h_and_density_by_hand():
    sim = Simulation(three(), "ssph", neighbours=N_NGB, av={"switch": "mm97"})   # reads div v
    st = sim.state
    x = st.x[:, 0]
    # H solves 2 H sum_j W(r_ij, H_i) = N_ngb (number density, Zt = 1)
    counts = [2 * st.H[i] * np.sum(cubic_1d(x[i] - x, st.H[i])[0]) for i in range(3)]
    assert np.allclose(counts, N_NGB, rtol=1e-9, atol=0)
    rho, div, _ = hand_sums(st)
    assert np.allclose(st.rho, rho, rtol=1e-13, atol=0)
    assert np.allclose(st.divv, div, rtol=1e-13, atol=1e-13 * np.abs(div).max())
    assert np.allclose(st.p, 0.4 * rho * st.u, rtol=1e-13, atol=0)
    # without a switch (or Balsara) nothing reads div v: the density pass skips it
    plain = Simulation(three(), "ssph", neighbours=N_NGB, av=False)
    assert np.array_equal(plain.state.divv, np.zeros(3))
    assert np.array_equal(plain.state.rho, st.rho) and np.array_equal(plain.state.H, st.H)


@pytest.mark.parametrize("moving", [False, True])
def test_artificial_conductivity_by_hand(moving):
    """Price 2008 (docs/hydro.md): m_i du_i/dt += sum_j m_i m_j (alpha_u/2) v^u_sig (u_i - u_j)
    / rho_ij r^_ij . gradbar W_ij with v^u_sig = sqrt(|p_i - p_j| / rho_ij)."""
    alpha_u = 0.7
    ac = Simulation(three(moving), "ssph-ac", neighbours=N_NGB, alpha_u=alpha_u)
    plain = Simulation(three(moving), "ssph", neighbours=N_NGB)
    st = ac.state
    rho, _, pairs = hand_sums(st)
    P = 0.4 * rho * st.u
    want = np.zeros(3)
    for i, j, _, dwi, dwj, _ in pairs:
        rij = 0.5 * (rho[i] + rho[j])
        vsu = np.sqrt(abs(P[i] - P[j]) / rij)
        want[i] += st.m[j] * 0.5 * alpha_u * vsu * (st.u[i] - st.u[j]) / rij * 0.5 * (dwi + dwj)
    got = st.du - plain.state.du
    assert np.abs(want).min() > 0.01                    # every particle conducts
    assert np.allclose(got, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    if not moving:                                      # at rest the conduction is all there is
        assert np.allclose(st.du, want, rtol=1e-12, atol=0)
    # heat flows from hot (particle 0, u = 2) to cold (particle 2, u = 0.5), energy is conserved
    assert want[0] < 0 < want[2]
    assert abs(np.sum(st.m * st.du) - np.sum(plain.state.m * plain.state.du)) < 1e-13


def test_viscous_heating_by_hand():
    """Monaghan 1997: m_i du_i/dt += 1/2 sum_j m_i m_j Pi_ij v_ij . gradbar W_ij for w_ij < 0,
    Pi_ij = -(alpha_ij/2) v_sig w_ij / rho_ij, v_sig = c_i + c_j - beta w_ij."""
    on = Simulation(three(), "ssph", neighbours=N_NGB, av={"alpha": 0.8, "beta": 1.5})
    off = Simulation(three(), "ssph", neighbours=N_NGB, av=False)
    st = on.state
    rho, _, pairs = hand_sums(st)
    c = np.sqrt(1.4 * 0.4 * st.u)
    want = np.zeros(3)
    for i, j, e, dwi, dwj, vij in pairs:
        w = vij * e
        if w < 0:
            Pi = -(0.8 / 2) * (c[i] + c[j] - 1.5 * w) * w / (0.5 * (rho[i] + rho[j]))
            want[i] += 0.5 * st.m[j] * Pi * w * 0.5 * (dwi + dwj)
    assert np.count_nonzero(want) >= 2
    assert np.allclose(st.du - off.state.du, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())


def test_morris_monaghan_rate_by_hand():
    """d alpha_i/dt = -(alpha_i - alpha_min)/tau_i + max(-div v_i, 0)(alpha_max - alpha_i),
    tau_i = h_i / (ell c_i), h = H/2 (Morris & Monaghan 1997; Rosswog et al. 2000 source)."""
    sim = Simulation(three(), "ssph", neighbours=N_NGB, av={"switch": "mm97"})
    st = sim.state
    alpha = np.array([0.3, 1.2, 0.7])
    sim.evaluate(st.x, st.v, st.u, st.V, alpha, 0.0)
    _, div, _ = hand_sums(st)
    assert div.min() < 0 < div.max()            # compression at some particles, not at others
    c = np.sqrt(1.4 * 0.4 * st.u)
    tau = 0.5 * st.H / (0.1 * c)
    want = -(alpha - 0.1) / tau + np.maximum(-div, 0.0) * (1.5 - alpha)
    assert np.allclose(st.dalpha, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
