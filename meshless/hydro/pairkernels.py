r"""The pair primitives every flavour's numba passes share, on the engine's ground floor.

* :func:`_sep`, :func:`_vdiff`: minimum-image separation x_i - x_j and velocity difference,
  padded to three components (antisymmetric in i, j bitwise);
* :func:`_powd`: h^dim without a pow call;
* :func:`_displacement2`: squared minimum-image displacement since the pair list was built;
* :func:`_solve_h`: the smoothing-length Newton solve, V_d H^d sum_j Zt_j W(r_ij, H) = target
  (:func:`meshless.neighbors._solve_h`, the one H solver: its weights Zt are an argument);
* :func:`pair_scratch`, ``_NO_MIR``: the per-pair buffer of the each-pair-once (single-threaded)
  force passes;
* :func:`_box_arrays`: a Box as the (L, periodic) arrays the kernels take;
* :func:`threads_for`: one numba thread below ``PARALLEL_MIN`` particles (the passes then take
  their each-pair-once form), all threads above (row-parallel).
"""
from __future__ import annotations

from collections import namedtuple
from contextlib import contextmanager

import numba
import numpy as np
from numba import njit, prange

from meshless.kernels import SIGMA, shape  # numba kernel shapes w(q), w'(q)
from meshless.neighbors import _powd, _sep, _solve_h, _vdiff  # noqa: F401 (re-exported)

#: below this many particles the numba kernels run on one thread: a parallel region costs
#: milliseconds on a loaded 2-core machine, far more than the work of a small set
PARALLEL_MIN = 20000


@contextmanager
def threads_for(n):
    """Run numba kernels single-threaded for n < PARALLEL_MIN (results are identical)."""
    if n >= PARALLEL_MIN:
        yield
        return
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(old)


@njit(parallel=True, cache=True)
def _displacement2(x, x0, L, per):
    n, dim = x.shape
    out = np.empty(n)
    for i in prange(n):
        s = 0.0
        for a in range(dim):
            d = x[i, a] - x0[i, a]
            if per[a]:
                d -= L[a] * np.rint(d / L[a])
            s += d * d
        out[i] = s
    return out


_NONE = np.empty(0)
_NO_TR = np.empty(0, dtype=np.int64)
_NO_MIR = np.empty((0, 10))
_MIR = [np.empty((0, 10))]


def pair_scratch(npairs):
    """The (npairs, 10) buffer of the single-threaded force pass (grown, never shrunk)."""
    if _MIR[0].shape[0] < npairs:
        _MIR[0] = np.empty((int(1.25 * npairs) + 16, 10))
    return _MIR[0][:npairs]


def _box_arrays(box, dim):
    L = np.ones(3)
    per = np.zeros(3, dtype=np.bool_)
    if box is not None:
        L[:dim] = box.length
        per[:dim] = box.periodic
    return L, per


#: the pair list as the compiled passes take it: CSR rows (``indptr``, ``indices``), the
#: transpose map ``tr`` (entry tr[p] of row j mirrors entry p of row i; empty: none), the
#: per-pair kernel-derivative buffer ``dwp`` of the density pass, the each-pair-once scratch
#: ``mir`` (empty: row-parallel), and the box as (L, per)
Pairs = namedtuple("Pairs", "indptr indices tr dwp mir L per")
