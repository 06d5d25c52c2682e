"""Row-parallel products of a sparse matrix with dense vectors, bitwise scipy's own.

scipy.sparse multiplies on one thread, and several columns at a time 2-3x slower per column
than one. :class:`RowParallel` holds a CSR matrix's arrays and computes Y = A X (X of shape
(N, k), k >= 2; one column goes to scipy) in a numba loop over the rows, in parallel. Each
row's sum starts at 0.0 and adds the products a_ij x_j in the row's stored order, which is
what scipy's ``csr_matvec`` / ``csr_matvecs`` do, so the result is bitwise scipy's. The
transpose (:meth:`RowParallel.transpose_of`) is an explicit CSR with sorted rows: row i of A^T
lists j ascending, the order in which scipy's CSC kernel (``A.T @ x`` on a CSR A) scatters
into y_i, so that product is bitwise scipy's too (``tests/test_sparse.py``).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

__all__ = ["RowParallel"]


@njit(parallel=True, cache=True)
def _spmv(indptr, indices, data, x, y):
    n, k = y.shape
    if k == 2:                               # efg's two velocity / force columns: one pass
        for i in prange(n):
            s0 = 0.0
            s1 = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                a = data[p]
                j = indices[p]
                s0 += a * x[j, 0]
                s1 += a * x[j, 1]
            y[i, 0] = s0
            y[i, 1] = s1
        return
    for i in prange(n):
        for c in range(k):
            s = 0.0
            for p in range(indptr[i], indptr[i + 1]):
                s += data[p] * x[indices[p], c]
            y[i, c] = s


class RowParallel:
    """A CSR matrix for ``A @ x`` with x dense, the rows in parallel (module docstring)."""

    def __init__(self, a):
        a = sp.csr_matrix(a)
        self.csr = a
        self.shape = a.shape
        self.nnz = a.nnz
        self._arrays = (a.indptr, a.indices, np.ascontiguousarray(a.data, dtype=float))

    @classmethod
    def transpose_of(cls, a):
        """A^T as an explicit CSR with sorted rows (bitwise scipy's ``a.T @ x``)."""
        t = sp.csr_matrix(a).T.tocsr()
        t.sort_indices()
        return cls(t)

    def __matmul__(self, x):
        x = np.asarray(x, dtype=float)
        if x.shape[0] != self.shape[1]:
            raise ValueError(f"RowParallel: a ({self.shape[0]}, {self.shape[1]}) matrix "
                             f"cannot multiply an array of {x.shape[0]} rows")
        X = np.ascontiguousarray(x.reshape(x.shape[0], -1))
        if X.shape[1] == 1:
            # one column: scipy's csr_matvec is as fast (measured on efg's operators at 1e5:
            # 1.1-11.5 ms against 1.4-15.9); several: csr_matvecs is 2-3x slower per column
            return self.csr @ x
        y = np.empty((self.shape[0], X.shape[1]))
        _spmv(*self._arrays, X, y)
        return y.reshape((self.shape[0],) + x.shape[1:])
