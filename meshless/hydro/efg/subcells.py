r"""Subcells of the conforming cells and the subzonal (hourglass) pressures of the EFG scheme.

The SCNI operator (:mod:`meshless.hydro.efg.cells`) smooths the divergence over a whole cell
Omega_K, so a velocity or displacement pattern that leaves every cell's boundary flux unchanged
costs no energy: the saw-tooth (pairing) mode of a 1D row, and its 2D relatives, are
zero-energy modes (docs/methods/efg-hydro.md sec. 10). The cure taken here is the one of
staggered-grid Lagrangian hydrodynamics: Caramana & Shashkov (1998, JCP 142, 521, "Elimination
of artificial grid distortion and hourglass-type motions by means of Lagrangian subzonal masses
and pressures") split each zone into subzones of fixed mass, let each subzone's density follow
its own volume and add the difference of the subzonal and zonal pressures as a force; the
meshfree analogue for nodal integration is the subcell strain smoothing of Puso, Chen, Zywicz &
Elmer (2008, IJNME 74, 416, sec. 4: "stabilised" SCNI with the cell split into subcells).

**Subcells.** Each face f between cells K and L defines two subcells: the pyramid (triangle in
2D, segment in 1D) with apex at the generator x_K and base f, and the one with apex x_L. They
tile Omega_K (resp. Omega_L); for Voronoi cells both have the volume omega_f = |f| s_f /
(2 dim) (s_f the generator distance). The flux of the velocity field v^h = sum_I phi_I c_I
through the boundary of subcell r = (K, f),

    D_r = integral over the boundary of r of v^h . n dS = sum_I c_I . b_I,r,              (S1)

is computed like the cell operator: the face part with the face quadrature of ``cells``, the
internal sides (from x_K to the face's two Voronoi vertices z_j in 2D; the point x_K in 1D)
with the trapezoidal rule (v_K + v^h(z_j))/2 . N_j, exact for linear v^h, where
v_K = v^h(x_K) = (Phi c)_K and N_j is the side's area vector. The area vectors of a subcell
close (N_0 + N_1 = -|f| n_f is imposed), so sum_I b_I,r = 0 (momentum), and the subcells of a
cell add up to the cell: sum_{r in K} D_r = D_K in exact arithmetic (the internal sides cancel).

**Subzonal pressures.** A subzone keeps the mass it had; with the particle's density rho_K and a
subcell strain eps_r relative to its cell, its pressure differs by
dp_r = -k rho_K c_K^2 eps_r (the linearised subzonal pressure of Caramana & Shashkov, eq. 10,
with their merit factor k). The relative strains of a cell's subcells are summarised by one
vector per particle, xi_K (the displacement of the particle relative to the mass of its
subzones), eps_r = -2 n_r . xi_K / s_r (moving the apex by xi changes the height s/2 of
pyramid r by -n_r . xi), so

    dp_r = 2 k rho_K c_K^2 (n_r . xi_K) / s_r,                                           (S2)

and xi_K follows the subcell fluxes by least squares with the weights omega_r:

    d xi_K / dt = -M_K^-1 sum_{r in K} omega_r (2 / s_r) n_r (D_r / omega_r - D_K / Omega_K),
    M_K = sum_{r in K} omega_r (4 / s_r^2) n_r n_r^T                                      (S3)

(D_K, Omega_K the sums over the cell's subcells). xi is a state per particle, not per subcell,
so it survives the rebuilds of the Voronoi cells (their faces change; the particles do not).

**Conservation** holds for any field dp_r: the force f_I += sum_r dp_r b_I,r and the heating
m_K du_K/dt -= sum_{r in K} dp_r D_r come from the same operator (S1), so the kinetic and the
internal rates cancel as in docs/methods/efg-hydro.md sec. 3 (and stage by stage in the
RK2-average), and sum_I b_I,r = 0 keeps momentum. With (S2, S3) the heating is the rate of the
elastic energy W = sum_K k rho_K c_K^2 sum_r omega_r eps_r^2 / 2 (the cross term vanishes
because sum_r omega_r (2/s_r) n_r = (1/dim) sum_f |f| n_f = 0 for a closed cell): the term is a
restoring stiffness held in the internal energy, not a dissipation.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["Subcells", "supported"]


def supported(dim):
    """Subcells are built in 1D and 2D (3D would need the internal triangles of the fans)."""
    return dim in (1, 2)


class Subcells:
    """The 2 nf + ns subcells of a face set (rows 0..nf-1: the owners' side, nf..2nf-1: the
    neighbours', then one per free-surface face), their geometry and the selection matrices
    of (S1).

    ``S[a]`` (2 nf + ns, n + nq + nsq + nv) maps the shape functions at [particles, face
    quadrature points, surface quadrature points, Voronoi vertices] to the subcell operator:
    B_sub,a = S[a] @ Psi_all.
    """

    def __init__(self, faces, n):
        dim = faces.normal.shape[1]
        if not supported(dim):
            raise ValueError(f"efg hourglass subcells are built in 1D and 2D only (got {dim}D): "
                             "use hourglass=0 in 3D")
        nf = faces.n_faces
        nq = faces.qface.size
        K, L = faces.owner, faces.neigh
        sf = faces.surface                    # free-surface faces: one subcell each (owner side)
        ns = 0 if sf is None else sf.n_faces
        nsq = 0 if sf is None else sf.qface.size
        self.n, self.nf, self.dim = n, nf, dim
        om = faces.area * faces.sep / (2.0 * dim)
        cell, normal, sep, omega = [K, L], [faces.normal, -faces.normal], [faces.sep, faces.sep], [om, om]
        if sf is not None:
            cell.append(sf.owner)
            normal.append(sf.normal)
            sep.append(sf.sep)
            omega.append(sf.area * sf.sep / (2.0 * dim))
        self.cell = np.concatenate(cell)
        self.normal = np.concatenate(normal)
        self.sep = np.concatenate(sep)
        self.omega = np.concatenate(omega)
        self.omega_cell = np.bincount(self.cell, weights=self.omega, minlength=n)
        q = np.arange(nq)
        qf = faces.qface
        rows, cols, vals = [], [], [[] for _ in range(dim)]

        def add(r, c, w):
            rows.append(r)
            cols.append(c)
            for a in range(dim):
                vals[a].append(w[:, a])

        # face parts: + qn on the owner's subcell, - qn on the neighbour's
        add(qf, n + q, faces.qn)
        add(nf + qf, n + q, -faces.qn)
        if sf is not None:
            add(2 * nf + sf.qface, n + nq + np.arange(nsq), sf.qn)
        if dim == 1:
            # internal side = the generator point, outward normal opposite to the face's
            add(np.arange(nf), K, -faces.normal)
            add(nf + np.arange(nf), L, faces.normal)
            if sf is not None:
                add(2 * nf + np.arange(ns), sf.owner, -sf.normal)
            nv = 0
        else:
            an = faces.area[:, None] * faces.normal            # area vector, owner -> neighbour
            nv = faces.vpts.shape[0]
            sides = [(K, an, faces.frel[:, 0], faces.fvert, 0),
                     (L, -an, faces.frel[:, 1], faces.fvert, nf)]
            if sf is not None:
                sides.append((sf.owner, sf.area[:, None] * sf.normal, sf.frel, sf.fvert, 2 * nf))
            for gen, out, rel, fv, r0 in sides:
                z0, z1 = rel[:, 0], rel[:, 1]
                N0 = np.stack([z0[:, 1], -z0[:, 0]], axis=1)
                s0 = np.where((N0 * z1).sum(axis=1) > 0.0, -1.0, 1.0)
                N0 *= s0[:, None]
                N1 = -out - N0                                  # closure of the triangle
                r = r0 + np.arange(gen.size)
                add(r, gen, 0.5 * (N0 + N1))
                add(r, n + nq + nsq + fv[:, 0], 0.5 * N0)
                add(r, n + nq + nsq + fv[:, 1], 0.5 * N1)
        R, C = np.concatenate(rows), np.concatenate(cols)
        shape = (2 * nf + ns, n + nq + nsq + nv)
        self.S = tuple(sp.csr_matrix((np.concatenate(vals[a]), (R, C)), shape=shape)
                       for a in range(dim))
        self.ST = tuple(S.T.tocsr() for S in self.S)
        # geometric offset of the generator from its cell's centroid, x_K - c_K = -Q_K / |Omega_K|,
        # Q_K = sum_r omega_r dim/(dim+1) (y_r - x_K), y_r the centroid of the base of pyramid r
        if dim == 1:
            base = self.normal * (0.5 * self.sep)[:, None]
        else:
            base = [faces.frel[:, 0, 0] + faces.frel[:, 0, 1], faces.frel[:, 1, 0] + faces.frel[:, 1, 1]]
            if sf is not None:
                base.append(sf.frel[:, 0] + sf.frel[:, 1])
            base = 0.5 * np.concatenate(base)
        Q = np.stack([np.bincount(self.cell, weights=self.omega * base[:, a], minlength=n)
                      for a in range(dim)], axis=1) * (dim / (dim + 1.0))
        self.offset = -Q / np.maximum(self.omega_cell, 1e-300)[:, None]
        # least-squares metric of (S3), per cell
        w = self.omega * 4.0 / self.sep ** 2
        M = np.zeros((n, dim, dim))
        for a in range(dim):
            for b in range(dim):
                M[:, a, b] = np.bincount(self.cell, weights=w * self.normal[:, a] * self.normal[:, b],
                                         minlength=n)
        self.Minv = np.linalg.inv(M)

    def flux(self, psi_all, chat):
        """D_r of (S1) for the coefficients chat (N, dim): S_a applied to the field at the
        points, sum_a S_a (Psi_all chat)_a (never forming B_sub: Psi_all has ~3x fewer
        non-zeros)."""
        Y = psi_all @ chat
        return sum(self.S[a] @ Y[:, a] for a in range(self.dim))

    def force(self, psi_all_T, dp):
        """sum_r dp_r b_I,r per axis (N, dim): Psi_all^T (S_a^T dp)."""
        Y = np.stack([self.ST[a] @ dp for a in range(self.dim)], axis=1)
        return psi_all_T @ Y

    def operator(self, psi_all):
        """B_sub,a = S_a Psi_all (CSR (2 nf, N) per axis): row r, column I = b_I,r,a (S1)."""
        return tuple((S @ psi_all).tocsr() for S in self.S)

    def pressures(self, xi, rho, c, k):
        """dp_r of (S2) for the particle state xi (N, dim), densities and sound speeds."""
        K = self.cell
        nx = (self.normal * xi[K]).sum(axis=1)
        return 2.0 * k * rho[K] * c[K] ** 2 * nx / self.sep

    def xi_rate(self, Dsub):
        """d xi / dt of (S3) from the subcell fluxes D_r."""
        n, K = self.n, self.cell
        Dc = np.bincount(K, weights=Dsub, minlength=n)
        rel = Dsub / np.maximum(self.omega, 1e-300) - Dc[K] / self.omega_cell[K]
        rel = np.where(self.omega > 0.0, rel, 0.0)
        wt = self.omega * 2.0 / self.sep * rel
        rhs = np.stack([np.bincount(K, weights=wt * self.normal[:, a], minlength=n)
                        for a in range(self.dim)], axis=1)
        return -np.einsum("kab,kb->ka", self.Minv, rhs)
