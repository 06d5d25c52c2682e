"""Issue 17, "Test strength, round two": tests of properties, not of lines.

* every ``mass=`` option of efg against its definition (meshless/hydro/efg/mass.py): lu solves
  Phi c = v and Phi^T g = f exactly; cg and cg-ilu solve M c = Phi^T m v and M a = f with
  M = Phi^T diag(m) Phi to their tolerance; lumped divides by the row sums Phi^T m; particle is
  the identity; every option is Galilean-exact (a uniform flow gives c = vbar) and its forces
  sum to zero (the momentum projection);
* the Riemann solvers: the compiled exact star of mfm against Toro's Table 4.2, HLLC's P* and S*
  against Toro's equations 10.67-10.70 and 10.36 written out here, the contact and mirror
  properties, the exact wave speeds against Toro's tabulated star states;
* the initial conditions against the published formulas (never the module's own profile
  helper): McNally et al. 2012 KH, Gresho & Chan 1990 (Liska & Wendroff 2003), Noh 1987, the
  Keplerian disc, Sod 1978, the contact;
* efg's RK2 stage: the half state (x, u, V at t + dt/2) is second-order accurate on its own;
* the study cache key changes with every field of every case of every study.
"""
import math

import numpy as np
import pytest

from meshless import hydro, mls, problems, study
from meshless.geometry import Box
from meshless.hydro.efg import mass as efg_mass
from meshless.hydro.mfm import riemann as mfm_riemann
from meshless.reference import riemann as ref_riemann


# ------------------------------------------------------------------ efg mass options
@pytest.fixture(scope="module")
def phi_and_masses():
    rng = np.random.default_rng(3)
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    n = 12
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = box.wrap(x + 0.15 / n * rng.standard_normal(x.shape))
    H = np.full(len(x), 2.0 / n)                   # kappa = 2, as efg's default support
    phi = mls.shape_functions(x, x, H, order=1, derivatives=0, box=box).phi
    m = rng.uniform(0.5, 1.5, len(x)) / len(x)
    return phi.tocsr(), m, rng


def _fields(rng, n):
    v = rng.standard_normal((n, 2))
    f = rng.standard_normal((n, 2))
    return v, f - f.mean(axis=0)                   # forces of a closed system sum to zero


@pytest.mark.parametrize("method", efg_mass.METHODS)
def test_mass_option_against_its_definition(method, phi_and_masses):
    phi, m, rng = phi_and_masses
    n = phi.shape[0]
    v, f = _fields(rng, n)
    s = efg_mass.MassSolver(phi, m, method, tol=1e-13, maxiter=5000)
    chat, vbar, _ = s.coefficients(v)
    c = chat + vbar
    g, _ = s.forces(f)
    np.testing.assert_allclose(vbar, m @ v / m.sum(), rtol=1e-14)
    Mop = phi.T @ (m[:, None] * phi.toarray())
    w = v - vbar
    if method == "lu":
        np.testing.assert_allclose(phi @ c, v, atol=1e-12)            # Phi c = v
        np.testing.assert_allclose(phi.T @ g, f, atol=1e-12)          # Phi^T g = f
    elif method in ("cg", "cg-ilu"):
        rhs = phi.T @ (m[:, None] * w)
        assert np.linalg.norm(Mop @ chat - rhs) <= 1e-11 * np.linalg.norm(rhs)
        np.testing.assert_allclose(phi.T @ g, f, atol=1e-11 * np.abs(f).max())
    elif method == "ilu":                                             # refinement on Phi itself
        for a in range(w.shape[1]):
            assert np.linalg.norm(phi @ chat[:, a] - w[:, a]) <= 1e-13 * np.linalg.norm(w[:, a])
        np.testing.assert_allclose(phi.T @ g, f, atol=1e-12 * np.abs(f).max())
    elif method == "lumped":
        ml = phi.T @ m
        np.testing.assert_allclose(chat, (phi.T @ (m[:, None] * w)) / ml[:, None], rtol=1e-13)
        np.testing.assert_allclose(g, m[:, None] * (phi @ (f / ml[:, None])), rtol=1e-12,
                                   atol=1e-15)
    else:
        np.testing.assert_array_equal(chat, w)
        np.testing.assert_allclose(g, f, atol=1e-15)
    # the momentum projection: the particle forces of any option sum to zero
    assert np.abs(g.sum(axis=0)).max() <= 1e-14 * np.abs(g).sum()
    # Galilean exactness: a uniform flow has c = vbar to round-off (u - vbar is round-off and
    # the solve of a round-off right-hand side stays round-off: the projection of the module)
    u = np.tile([0.3, -1.7], (n, 1))
    cu, vu, _ = s.coefficients(u)
    assert np.abs(cu).max() <= 64 * np.finfo(float).eps * 1.7
    np.testing.assert_allclose(vu, [0.3, -1.7], rtol=4e-16)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_compiled_ilu_substitutions_are_superlus(phi_and_masses, k):
    """``efg_mass.ILU.solve`` (compiled substitutions on SuperLU's factors, the columns in
    parallel) gives SuperLU's own solve to round-off, for A^-1 and A^-T and any column count;
    a wrong permutation or factor would only slow CG down, so this is its test."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    phi, m, rng = phi_and_masses
    n = phi.shape[0]
    # Phi's ILU pivots symmetrically (perm_r = perm_c); a matrix with a weak diagonal makes
    # SuperLU pivot rows, so that the two permutations are told apart
    weak = (sp.random(n, n, density=4.0 / n, random_state=np.random.default_rng(7))
            + sp.random(n, n, density=1.0 / n, random_state=np.random.default_rng(8)) * 50
            + sp.eye(n) * 1e-3).tocsc()
    for A in (phi.tocsc(), weak):
        ref = spla.spilu(A, drop_tol=efg_mass.ILU_DROP, fill_factor=efg_mass.ILU_FILL)
        mine = efg_mass.ILU(ref)
        if A is weak:
            assert np.mean(ref.perm_r != ref.perm_c) > 0.5
        b = rng.standard_normal((n, k))
        for trans in ("N", "T"):
            want = np.stack([ref.solve(np.ascontiguousarray(b[:, c]), trans=trans)
                             for c in range(k)], axis=1)
            got = mine.solve(b, trans=trans)
            assert np.abs(got - want).max() <= 1e-12 * np.abs(want).max(), trans
        np.testing.assert_array_equal(mine.solve(b[:, 0]), mine.solve(b)[:, 0])
    # efg_mass.ilu factorises Phi in the reverse Cuthill-McKee order p: its solves are those of
    # SuperLU's factors of Phi[p][:, p], with the order composed into the permutations
    p = efg_mass.ordering(phi)
    assert np.array_equal(np.sort(p), np.arange(n))
    ref = spla.spilu(phi[p][:, p].tocsc(), drop_tol=efg_mass.ILU_DROP,
                     fill_factor=efg_mass.ILU_FILL, permc_spec="NATURAL")
    mine = efg_mass.ilu(phi)
    b = rng.standard_normal((n, k))
    for trans in ("N", "T"):
        want = np.empty_like(b)
        want[p] = np.stack([ref.solve(np.ascontiguousarray(b[p, c]), trans=trans)
                            for c in range(k)], axis=1)
        assert np.abs(mine.solve(b, trans=trans) - want).max() <= 1e-12 * np.abs(want).max()
    with pytest.raises(ValueError, match=r"right-hand side has 3 rows"):
        mine.solve(np.ones(3))


def test_ilu_refinement_contracts_and_hands_a_stale_ilu_to_cg(phi_and_masses):
    """mass="ilu": with the ILU of this Phi each sweep cuts the residual by far more than
    ``ILU_CONTRACTION`` (2 sweeps a column at tol 1e-10); with the ILU of another particle set
    (an every-evaluation frame reusing an old one) a column that contracts less goes to CG on
    M and still meets the tolerance, its CG iterations counted with the sweeps."""
    phi, m, rng = phi_and_masses
    v, f = _fields(rng, phi.shape[0])
    own = efg_mass.MassSolver(phi, m, "ilu", tol=1e-10)
    c, vbar, st = own.coefficients(v)
    assert st.iterations <= 2 * v.shape[1] and st.unconverged == 0
    w = v - vbar
    for a in range(2):
        assert np.linalg.norm(phi @ c[:, a] - w[:, a]) <= 1e-10 * np.linalg.norm(w[:, a])
    # an ILU of a much-moved set: the refinement alone contracts by less than the threshold
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    n = int(round(np.sqrt(phi.shape[0])))
    g = (np.arange(n) + 0.5) / n
    x = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = box.wrap(x + 0.3 / n * np.random.default_rng(9).standard_normal(x.shape))
    other = mls.shape_functions(x, x, np.full(len(x), 2.0 / n), order=1, derivatives=0,
                                box=box).phi
    stale = efg_mass.ilu(other.tocsr())
    _, slow_st, slow = efg_mass.refine(lambda X: phi @ X,
                                       lambda R: stale.solve(R), w, 1e-10, 50)
    assert slow.all() and slow_st.iterations <= 2 * w.shape[1]   # handed on at once
    s = efg_mass.MassSolver(phi, m, "ilu", tol=1e-10, precond=stale)
    c2, _, st2 = s.coefficients(v)
    gf, sf = s.forces(f)
    assert st2.unconverged == 0 and st2.iterations > st.iterations
    rhs = phi.T @ (m[:, None] * w)
    Mop = phi.T @ (m[:, None] * phi.toarray())
    assert np.linalg.norm(Mop @ c2 - rhs) <= 1e-10 * np.linalg.norm(rhs)
    np.testing.assert_allclose(phi.T @ gf, f, atol=1e-9 * np.abs(f).max())


def test_cg_projection_restores_momentum_of_an_inexact_solve(phi_and_masses):
    """With a loose tolerance the CG forces carry a residual whose sum is not zero; the
    projection g -= m <g> removes it (EFG_HYDRO.md, residual projection)."""
    phi, m, rng = phi_and_masses
    _, f = _fields(rng, phi.shape[0])
    s = efg_mass.MassSolver(phi, m, "cg", tol=1e-2, maxiter=3)
    g, st = s.forces(f)
    assert st.residual > 1e-4                        # really inexact
    assert np.abs(g.sum(axis=0)).max() <= 1e-14 * np.abs(g).sum()
    assert np.linalg.norm(phi.T @ g - f) > 1e-5 * np.linalg.norm(f)


# ------------------------------------------------------------------ Riemann solvers
G = 1.4
#: Toro (2009) Table 4.1 data and Table 4.2 star values: (left, right, p*, u*, rho*L, rho*R)
TORO = {
    1: ((1.0, 0.0, 1.0), (0.125, 0.0, 0.1), "0.30313", "0.92745", "0.42632", "0.26557"),
    2: ((1.0, -2.0, 0.4), (1.0, 2.0, 0.4), "0.00189", "0.00000", "0.02185", "0.02185"),
    3: ((1.0, 0.0, 1000.0), (1.0, 0.0, 0.01), "460.894", "19.5975", "0.57506", "5.99924"),
    4: ((1.0, 0.0, 0.01), (1.0, 0.0, 100.0), "46.0950", "-6.19633", "5.99242", "0.57511"),
}


def _table(value, text):
    decimals = len(text.split(".")[1])
    return abs(value - float(text)) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9)


@pytest.mark.parametrize("k", sorted(TORO))
def test_mfm_exact_star_against_toro_table(k):
    left, right, ps, us = TORO[k][:4]
    p, s = mfm_riemann.star(left, right, G, solver="exact")
    assert _table(p, ps) and _table(s, us), (k, p, s)


def _hllc_by_hand(left, right, g):
    """Toro (2009) eqs. 10.67 (PVRS), 10.69 (q_K), 10.68 (S_L, S_R), 10.70 (S*), 10.36 (P*)."""
    (rl, ul, pl), (rr, ur, pr) = left, right
    cl, cr = math.sqrt(g * pl / rl), math.sqrt(g * pr / rr)
    rho_bar, c_bar = 0.5 * (rl + rr), 0.5 * (cl + cr)
    p_pvrs = 0.5 * (pl + pr) - 0.5 * (ur - ul) * rho_bar * c_bar
    pe = max(0.0, p_pvrs)

    def q(pk):
        return 1.0 if pe <= pk else math.sqrt(1.0 + (g + 1.0) / (2.0 * g) * (pe / pk - 1.0))

    SL, SR = ul - cl * q(pl), ur + cr * q(pr)
    Ss = (pr - pl + rl * ul * (SL - ul) - rr * ur * (SR - ur)) / (rl * (SL - ul) - rr * (SR - ur))
    PL = pl + rl * (SL - ul) * (Ss - ul)
    PR = pr + rr * (SR - ur) * (Ss - ur)
    return max(0.0, 0.5 * (PL + PR)), Ss, SL, SR, PL, PR


@pytest.mark.parametrize("k", sorted(TORO))
def test_hllc_star_and_wave_speeds_against_toro_equations(k):
    left, right = TORO[k][:2]
    p, s = mfm_riemann.star(left, right, G, solver="hllc")
    ph, sh, SL, SR, PL, PR = _hllc_by_hand(left, right, G)
    assert p == pytest.approx(ph, rel=1e-13, abs=1e-15) and s == pytest.approx(sh, rel=1e-13,
                                                                               abs=1e-14)
    assert PL == pytest.approx(PR, rel=1e-12, abs=1e-14)          # eq. 10.36: one P* per side
    # the wave-speed estimates bracket the exact waves (Toro sec. 10.5: pressure-based bounds)
    exact = ref_riemann.wave_speeds(left, right, G)
    speeds = list(exact.values())
    assert SL <= min(speeds) + 1e-9 * abs(min(speeds)) or k == 2
    assert SR >= max(speeds) - 1e-9 * abs(max(speeds)) or k == 2
    # S* lies between the two wave-speed estimates (a contact inside the Riemann fan)
    assert SL < s < SR


def test_hllc_against_toro_equations_on_random_states():
    """Toro's tests 1-4 have u_L = u_R or a clamped PVRS pressure, so the velocity term of eq.
    9.20 and the shock factors are exercised here: random states, colliding and separating."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        L = (rng.uniform(0.1, 5), rng.uniform(-2, 2), rng.uniform(0.1, 5))
        R = (rng.uniform(0.1, 5), rng.uniform(-2, 2), rng.uniform(0.1, 5))
        p, s = mfm_riemann.star(L, R, G, solver="hllc")
        ph, sh, *_ = _hllc_by_hand(L, R, G)
        assert p == pytest.approx(ph, rel=1e-12, abs=1e-14), (L, R)
        assert s == pytest.approx(sh, rel=1e-12, abs=1e-13), (L, R)


@pytest.mark.parametrize("solver", ["hllc", "exact"])
def test_star_of_a_contact_and_mirror_symmetry(solver):
    p, s = mfm_riemann.star((1.0, 0.3, 2.0), (4.0, 0.3, 2.0), G, solver=solver)
    assert p == pytest.approx(2.0, rel=1e-12) and s == pytest.approx(0.3, rel=1e-12)
    rng = np.random.default_rng(5)
    for _ in range(20):
        L = (rng.uniform(0.1, 5), rng.uniform(-1, 1), rng.uniform(0.1, 5))
        R = (rng.uniform(0.1, 5), rng.uniform(-1, 1), rng.uniform(0.1, 5))
        p1, s1 = mfm_riemann.star(L, R, G, solver=solver)
        p2, s2 = mfm_riemann.star((R[0], -R[1], R[2]), (L[0], -L[1], L[2]), G, solver=solver)
        assert p1 == pytest.approx(p2, rel=1e-10) and s1 == pytest.approx(-s2, rel=1e-9,
                                                                           abs=1e-12)


@pytest.mark.parametrize("k", sorted(TORO))
def test_exact_wave_speeds_against_toro_star_values(k):
    """Toro sec. 4.4 formulas evaluated with the star values of Table 4.2 (not the solver's):
    shock S_K = u_K -/+ c_K sqrt((g+1)/(2g) p*/p_K + (g-1)/(2g)), rarefaction head u_K -/+ c_K,
    tail u* -/+ c*_K with c*_K = sqrt(g p* / rho*_K)."""
    left, right, ps, us, rls, rrs = TORO[k]
    p, u = float(ps), float(us)
    got = ref_riemann.wave_speeds(left, right, G)

    def half(text):                  # half a unit of the table's last digit
        return 0.5 * 10.0 ** -len(text.split(".")[1])
    for side, (rk, uk, pk), rs, sgn in (("left", left, float(rls), -1.0),
                                        ("right", right, float(rrs), 1.0)):
        ck = math.sqrt(G * pk / rk)
        if p > pk:
            want = uk + sgn * ck * math.sqrt((G + 1) / (2 * G) * p / pk + (G - 1) / (2 * G))
            assert got[f"{side}_shock"] == pytest.approx(want, rel=2e-4, abs=2e-4)
        else:
            assert got[f"{side}_head"] == pytest.approx(uk + sgn * ck, rel=1e-12)
            cs = math.sqrt(G * p / rs)
            rtext = rls if side == "left" else rrs
            tol = half(us) + 0.5 * cs * (half(ps) / p + half(rtext) / rs) * 1.01
            assert abs(got[f"{side}_tail"] - (u + sgn * cs)) <= tol
    assert got["contact"] == pytest.approx(u, rel=1e-4, abs=1e-5)


# ------------------------------------------------------------------ initial conditions
def test_kh_initial_state_is_mcnally_2012():
    """McNally, Lyra & Passy (2012) eqs. 1-4 written out, at the particles."""
    prob = problems.get("kh", n=32)
    x, y = prob.x[:, 0], prob.x[:, 1]
    r1, r2, u1, u2, L = 1.0, 2.0, 0.5, -0.5, 0.025
    rm, um = (r1 - r2) / 2, (u1 - u2) / 2
    rho = np.empty_like(y)
    vx = np.empty_like(y)
    for lo, hi, sign, base_r, base_u, ref in ((0.0, 0.25, -1, r1, u1, 0.25), (0.25, 0.5, 1, r2, u2, 0.25),
                                              (0.5, 0.75, 1, r2, u2, 0.75), (0.75, 1.0, -1, r1, u1, 0.75)):
        k = (y >= lo) & (y < hi)
        e = np.exp(-np.abs(y[k] - ref) / L)
        rho[k] = base_r + sign * rm * e
        vx[k] = base_u + sign * um * e
    np.testing.assert_allclose(prob.rho, rho, rtol=1e-13)
    np.testing.assert_allclose(prob.v[:, 0], vx, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(prob.v[:, 1], 0.01 * np.sin(4 * np.pi * x), rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose((prob.gamma - 1) * prob.rho * prob.u, 2.5, rtol=1e-13)
    assert prob.gamma == 5.0 / 3.0
    # equal masses on rows at equal steps of the cumulative mass: row spacing mu(1)/(n rho)
    rows = np.unique(np.round(y, 12))
    assert len(rows) == 32 and np.ptp(prob.m) == 0.0
    assert prob.m[0] * 32 * 32 == pytest.approx(1.5, rel=1e-12)   # mu(1) = (r1 + r2)/2 exactly


def test_gresho_initial_state_is_gresho_chan_1990():
    prob = problems.get("gresho", n=32)
    d = prob.x - 0.5
    r = np.hypot(d[:, 0], d[:, 1])
    vphi = np.where(r < 0.2, 5 * r, np.where(r < 0.4, 2 - 5 * r, 0.0))
    with np.errstate(divide="ignore"):
        p = np.where(r < 0.2, 5 + 12.5 * r ** 2,
                     np.where(r < 0.4, 9 + 12.5 * r ** 2 - 20 * r + 4 * np.log(5 * r),
                              3 + 4 * np.log(2)))
    ephi = np.stack([-d[:, 1], d[:, 0]], 1) / r[:, None]
    np.testing.assert_allclose(prob.v, vphi[:, None] * ephi, atol=1e-14)
    np.testing.assert_allclose((prob.gamma - 1) * prob.rho * prob.u, p, rtol=1e-13)
    np.testing.assert_allclose(prob.rho, 1.0)
    # the stated properties: p continuous at r = 0.2 and 0.4, dp/dr = rho v^2 / r
    assert 5 + 12.5 * 0.04 == pytest.approx(9 + 12.5 * 0.04 - 4 + 4 * np.log(1.0))
    assert 9 + 12.5 * 0.16 - 8 + 4 * np.log(2.0) == pytest.approx(3 + 4 * np.log(2.0))


def test_noh_initial_state_is_noh_1987():
    for dim in (1, 2, 3):
        prob = problems.get("noh", dim=dim, n=12)
        r = np.linalg.norm(prob.x, axis=1)
        np.testing.assert_allclose(prob.v, -prob.x / r[:, None] * np.minimum(1.0, _taper(prob, r))
                                   [:, None], atol=1e-14)
        np.testing.assert_allclose((prob.gamma - 1) * prob.rho * prob.u, 1e-6, rtol=1e-12)
        assert np.all(prob.rho == 1.0) and prob.gamma == 5.0 / 3.0


def _taper(prob, r):
    """v0 = 1 inside L - w; the module tapers the inflow over the last w = 0.25 to the box edge
    (docs/problems.md); inside the taper the speed is below 1."""
    L = float(prob.box.hi[0])
    w = 0.25
    return np.where(r <= L - w, 1.0, np.linalg.norm(prob.v, axis=1))


def test_noh_inflow_speed_is_one_inside_the_taper():
    prob = problems.get("noh", dim=2, n=20)
    r = np.linalg.norm(prob.x, axis=1)
    inside = r <= float(prob.box.hi[0]) - 0.25
    np.testing.assert_allclose(np.linalg.norm(prob.v[inside], axis=1), 1.0, rtol=1e-14)


def test_shear_disc_is_keplerian():
    prob = problems.get("shear", n=32)
    r = np.hypot(prob.x[:, 0], prob.x[:, 1])
    assert r.min() >= 0.5 and r.max() <= 2.0
    ephi = np.stack([-prob.x[:, 1], prob.x[:, 0]], 1) / r[:, None]
    np.testing.assert_allclose(prob.v, np.sqrt(1.0 / r)[:, None] * ephi, rtol=1e-13)
    a = prob.accel(prob.x, 0.0)
    np.testing.assert_allclose(a, -prob.x / r[:, None] ** 3, rtol=1e-13)
    # centripetal balance |a| = v^2 / r
    np.testing.assert_allclose(np.linalg.norm(a, axis=1), np.sum(prob.v ** 2, 1) / r, rtol=1e-12)


def test_sod_and_contact_states():
    prob = problems.get("sod", n=100)
    xs = prob.x[:, 0]
    left = (xs < 0) | (xs >= 2 * prob.params["length_right"])
    p = (prob.gamma - 1) * prob.rho * prob.u
    assert np.all(prob.rho[left] == 1.0) and np.all(prob.rho[~left] == 0.125)
    np.testing.assert_allclose(p[left], 1.0, rtol=1e-14)
    np.testing.assert_allclose(p[~left], 0.1, rtol=1e-14)
    assert prob.gamma == 1.4 and np.all(prob.v == 0)
    c = problems.get("contact", dim=1, n=64, contrast=4)
    inside = np.abs(c.x[:, 0]) < 0.25
    assert np.ptp(c.rho[inside]) == 0 and np.ptp(c.rho[~inside]) == 0
    assert c.rho[inside][0] / c.rho[~inside][0] == pytest.approx(4.0, rel=1e-12)
    np.testing.assert_allclose((c.gamma - 1) * c.rho * c.u, 1.0, rtol=1e-14)
    np.testing.assert_allclose(c.v[:, 0], 1.0)


# ------------------------------------------------------------------ efg RK2 half state
def _half_state_error(dt):
    """Error of efg's stage-1 half state (x, u, V at dt/2, as the stage sees it) against a
    converged reference at t = dt/2 (32 steps of dt/64)."""
    from meshless.hydro.efg import scheme as efg_scheme
    seen = []
    orig = efg_scheme.EFG._check

    def spy(self, sim, u, V, x, v, t):
        seen.append((np.array(x), np.array(u), np.array(V)))
        return orig(self, sim, u, V, x, v, t)

    def make():
        return problems.get("soundwave", dim=1, n=64, amplitude=1e-3)

    efg_scheme.EFG._check = spy
    try:
        hydro.run(make(), scheme="efg", dt=dt, t_end=dt, progress=False)
    finally:
        efg_scheme.EFG._check = orig
    xh, uh, Vh = seen[0]                 # the first check of the step: the half state
    ref = hydro.run(make(), scheme="efg", dt=dt / 64, t_end=dt / 2, progress=False).state
    return (np.abs(xh - ref.x).max(), np.abs(uh - ref.u).max(), np.abs(Vh - ref.V).max())


def test_efg_rk2_half_state_is_second_order():
    e1, e2 = _half_state_error(4e-3), _half_state_error(2e-3)
    for name, a, b in zip(("x", "u", "V"), e1, e2):
        order = math.log2(a / b)
        print(f"half state {name}: error {a:.3e} -> {b:.3e}, local order {order:.2f}")
        assert 1.7 < order < 2.5, (name, a, b)


# ------------------------------------------------------------------ study cache key
def _changed(value):
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, (int, float)):
        return [value + 1, value * 2 + 0.5, -value if value else 1.0]
    if isinstance(value, str):
        return [value + "x", value.upper() + "_"]
    if value is None:
        return [0, "none"]
    if isinstance(value, (list, tuple)):
        return [list(value) + [0]] + ([list(value)[::-1]] if len(set(map(str, value))) > 1
                                      else [])
    if isinstance(value, dict):
        return [{**value, "_extra": 1}]
    return []


@pytest.mark.parametrize("name", [n for n, _ in study.list_studies()])
def test_case_key_depends_on_every_field(name):
    mod = study.load_study(name)
    version = getattr(mod, "VERSION", None)
    for quick in (True, False):
        cases = mod.cases(quick)
        keys = [study.case_hash(name, c, version) for c in cases]
        assert len(set(keys)) == len(keys), f"{name}: two cases share a cache key"
        for c in cases[:40]:
            base = study.case_hash(name, c, version)
            for k, v in c.items():
                for new in _changed(v):
                    assert study.case_hash(name, {**c, k: new}, version) != base, (name, k, new)
            assert study.case_hash(name, {**c, "_new_field": 1}, version) != base
            assert study.case_hash(name, c, (version or 0) + 1) != base
            assert study.case_hash(name + "_", c, version) != base
            floats = [k for k, v in c.items() if isinstance(v, float) and v]
            for k in floats:      # one ulp of a float parameter is another case
                assert study.case_hash(name, {**c, k: np.nextafter(c[k], np.inf)}, version) != base
