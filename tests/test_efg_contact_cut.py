"""efg's shape functions cut at a contact (issue 19, Deliver 4: the talk's "discontinuous shape
functions"; docs/methods/efg-hydro.md sec. 7.2): each material's MLS functions from its own
nodes, the mean of the touching materials' at a point on two materials' cells.

Must show: the cut keeps the operator identities (closure, sum_I b_IK = 0, sum_K b_IK = 0 on a
periodic set, the patch test, the subcells' sum), the energy identity and momentum; the
functions of a point in one material's cells see none of the other's nodes; the square stays
exact; and what the cut changes at the air-on-water interface (full tier: it is noisier).
"""
from types import SimpleNamespace

import numpy as np
import pytest

from meshless import hydro, problems
from meshless.geometry import Box
from meshless.hydro.efg import cells as efg_cells
from meshless.hydro.efg.scheme import EFG, Operators
from meshless.hydro.integrate import Simulation
from meshless.particles import lattice, perturbed


def two_materials(n=16, amp=0.2, seed=3):
    """A jittered periodic unit square, material 1 in the strip 0.25 <= y < 0.75."""
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    x = perturbed(lattice((n, n), box), amp, box, seed=seed)
    mat = ((x[:, 1] >= 0.25) & (x[:, 1] < 0.75)).astype(np.int64)
    return x, box, mat


def test_cut_operator_identities_and_the_cut():
    x, box, mat = two_materials()
    n = x.shape[0]
    V = efg_cells.cells(x, box).volume
    ops = Operators(x, 2.0 * np.sqrt(V), box, np.full(n, 1.0 / n), 1, "cubic", "lu", 1e-10, 100,
                    subcells=True, material=mat)
    fc, B = ops.faces, ops.B
    rows = max(np.abs(B[a] @ np.ones(n)).max() for a in range(2))     # sum_I b_IK = 0
    cols = max(np.abs(B[a].T @ np.ones(n)).max() for a in range(2))   # sum_K b_IK = 0
    A = np.array([[0.3, -0.7], [0.5, 1.1]])
    c = x @ A.T + np.array([0.2, -0.4])
    D = B[0] @ c[:, 0] + B[1] @ c[:, 1]
    # cells whose supports stay off the periodic wrap (a linear field is not periodic)
    mid = (x[:, 0] > 0.3) & (x[:, 0] < 0.7) & (x[:, 1] > 0.15) & (x[:, 1] < 0.85)
    inter = np.zeros(n, bool)
    cross = mat[fc.owner] != mat[fc.neigh]
    inter[fc.owner[cross]] = inter[fc.neigh[cross]] = True
    patch = np.abs(D / ops.vol - np.trace(A))[mid].max()
    sub = ops.sub
    Dsub = sub.flux(ops.psi_all, c)
    subsum = np.abs(np.bincount(sub.cell, weights=Dsub, minlength=n) - D).max()
    # the cut: the particles' functions and a same-material face's see only their material
    phi = ops.phi.tocoo()
    psi = ops.psi_all[n:n + fc.qface.size].tocoo()
    same = ~cross[fc.qface[psi.row]]
    leak = max(int((mat[phi.row] != mat[phi.col]).sum()),
               int((mat[fc.owner[fc.qface[psi.row]]] != mat[psi.col])[same].sum()))
    print(f"contact cut: rows {rows:.1e}, columns {cols:.1e}, patch {patch:.1e} on "
          f"{(mid & inter).sum()} interface cells, subcells' sum {subsum:.1e}, cross entries {leak}")
    assert (mid & inter).sum() >= 6 and cross.sum() >= 2 * 16
    assert rows < 1e-13 and cols < 1e-13 and patch < 1e-11 and subsum < 1e-12
    assert leak == 0
    # an interface face point takes both materials' functions, half each
    w = np.zeros((fc.qface.size, 2))
    np.add.at(w, (psi.row, mat[psi.col]), psi.data)
    assert np.abs(w[cross[fc.qface]] - 0.5).max() < 1e-12


def test_cut_keeps_the_energy_identity_and_momentum():
    x, box, mat = two_materials(n=12)
    n = x.shape[0]
    V = efg_cells.cells(x, box).volume
    m = np.where(mat == 1, 4.0, 1.0) / n
    rng = np.random.default_rng(5)

    def prob():
        return SimpleNamespace(box=box, x=x, v=0.3 * rng.standard_normal(x.shape), m=m,
                               u=np.where(mat == 1, 0.25, 1.0) * 1.5 / (m / V), gamma=5.0 / 3.0,
                               t_end=1.0, fixed=None, accel=None, rho=m / V, name="two")
    p = prob()
    sim = Simulation(p, scheme=EFG(materials=mat, mass="lu", tol=1e-12))
    rate, scale = sim.rates_at()
    p = prob()
    P0 = m @ p.v
    res = hydro.run(p, scheme=EFG(materials="density", mass="lu", tol=1e-12), max_steps=5,
                    progress=False)
    drift = np.abs(res.log["momentum"][-1] - P0).max() / np.abs(m[:, None] * p.v).sum()
    print(f"contact cut: energy rate {rate:.1e} of {scale:.1e}, momentum drift {drift:.1e}")
    assert abs(rate) < 1e-13 * scale and drift < 1e-14


def test_cut_square_stays_exact_and_bad_labels_are_refused():
    prob = problems.get("square", n=16)
    sch = EFG(materials="density")
    res = hydro.run(prob, scheme=sch, t_end=0.5, progress=False)
    m = prob.metrics["square"](prob, res.state, 0.5)
    print(f"square n=16 with the contact cut, t = 0.5: shape error {m['shape_error']}")
    assert sch.material is not None and set(np.unique(sch.material)) == {0, 1}
    assert m["shape_error"] < 1e-12
    with pytest.raises(ValueError, match="no contact to cut"):
        hydro.run(problems.get("gresho", n=16), scheme="efg", materials="density", max_steps=1,
                  progress=False)
    with pytest.raises(ValueError, match="one integer label per particle"):
        hydro.run(prob, scheme="efg", materials=np.zeros(3, int), max_steps=1, progress=False)
    with pytest.raises(ValueError, match="materials='dens'"):
        hydro.run(prob, scheme="efg", materials="dens", max_steps=1, progress=False)


@pytest.mark.full
def test_cut_at_the_air_on_water_interface_is_noisier():
    # what the cut changes at air on water (ratio 10, n = 32, t = 1): measured v_rms/c_s 1.2e-3
    # with the cut (0.79e-3 to 1.75e-3 over three one-ulp perturbed starts: seeded by
    # round-off, so only the factor is pinned) against 3.3e-5 without; with hourglass=0 3.6e-4
    # against 1.2e-4. The
    # one-sided fields meet at the interface faces and the subcells' vertices, where the
    # subzonal pressures then see a relative flux the uncut field does not have
    prob = problems.get("hydrostatic", dim=2, n=32, ratio=10.0, t_end=1.0)
    cut = hydro.run(prob, scheme="efg", t_end=1.0, materials="density", progress=False)
    m_cut = prob.metrics["column"](prob, cut.state, 1.0)["mach_rms"]
    uncut = hydro.run(prob, scheme="efg", t_end=1.0, progress=False)
    m_uncut = prob.metrics["column"](prob, uncut.state, 1.0)["mach_rms"]
    print(f"air on water ratio 10, v_rms/c_s at t = 1: cut {m_cut:.3g}, uncut {m_uncut:.3g}")
    assert m_uncut < 1e-4 and m_cut > 5 * m_uncut
