"""meshless.sparse.RowParallel: the row-parallel products are bitwise scipy's (module docstring).

A property test over random sparse matrices (shapes, densities, unsorted rows, explicit zeros,
empty rows, one to four columns), for A @ X and for the explicit transpose against scipy's
A.T @ Y (the CSC kernel). Bitwise, not to a tolerance: efg's trajectories were checked bitwise
unchanged when its products moved here, and that rests on this.
"""
import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from meshless.sparse import RowParallel


def _matrix(seed, m, n, density, shuffle):
    rng = np.random.default_rng(seed)
    a = sp.random(m, n, density=density, random_state=rng, format="csr")
    a.data[rng.random(a.nnz) < 0.1] = 0.0                 # explicit zeros stay entries
    if shuffle and a.nnz:                                  # rows stored out of column order
        for i in range(m):
            s, e = a.indptr[i], a.indptr[i + 1]
            order = rng.permutation(e - s)
            a.indices[s:e] = a.indices[s:e][order]
            a.data[s:e] = a.data[s:e][order]
        a.has_sorted_indices = False
    return a, rng


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), m=st.integers(1, 60), n=st.integers(1, 60),
       density=st.floats(0.0, 0.5), k=st.integers(1, 4), shuffle=st.booleans())
def test_row_parallel_products_are_bitwise_scipys(seed, m, n, density, k, shuffle):
    a, rng = _matrix(seed, m, n, density, shuffle)
    x = rng.standard_normal((n, k))
    assert np.array_equal(RowParallel(a) @ x, a @ x)
    assert np.array_equal(RowParallel(a) @ x[:, 0], a @ x[:, 0])      # a vector: scipy's
    y = rng.standard_normal((m, k))
    at = RowParallel.transpose_of(a)
    assert at.shape == (n, m)
    assert np.array_equal(at @ y, a.T @ y)


def test_row_parallel_names_a_shape_mismatch():
    a = sp.eye(4, 3, format="csr")
    with pytest.raises(ValueError, match=r"a \(4, 3\) matrix cannot multiply an array of 4 rows"):
        RowParallel(a) @ np.ones((4, 2))
