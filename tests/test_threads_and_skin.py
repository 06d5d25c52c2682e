"""Results do not depend on the thread count or the Verlet skin (issue 12, item 4).

The numba kernels have no cross-row reductions and every loop skips the pairs outside the
current supports (docs/hydro.md sec. 3, "Threads", "Pair list"), so a run is claimed to be the
same bitwise whatever the number of threads and whatever the skin. Every other hydro test runs
below ``PARALLEL_MIN`` (one thread) with the default skin: here the threshold is lowered so the
prange path runs with 2 threads on a small set, and two skins are compared.
"""
from types import SimpleNamespace

import numba
import numpy as np
import pytest

from meshless.geometry import Box
from meshless.hydro import Simulation
from meshless.hydro import integrate, pairkernels

FIELDS = ("x", "v", "u", "H", "rho", "p", "Z", "y", "alpha_visc", "a", "du")


def problem(n=400, seed=17):
    rng = np.random.default_rng(seed)
    box = Box([0.0, 0.0], [1.0, 1.0], periodic=True)
    return SimpleNamespace(box=box, x=rng.random((n, 2)), v=0.3 * rng.standard_normal((n, 2)),
                           m=(1.0 + rng.random(n)) / n, u=1.0 + 0.5 * rng.random(n),
                           gamma=5.0 / 3.0, fixed=None, accel=None, rho=None, name="random")


def run(monkeypatch, scheme, threads, skin, steps=25):
    """``steps`` CFL steps; returns the final state and the thread counts the kernels ran with."""
    seen = []
    real = integrate.threads_for

    def recording(n):
        ctx = real(n)

        class Rec:
            def __enter__(self):
                ctx.__enter__()
                seen.append(numba.get_num_threads())

            def __exit__(self, *exc):
                return ctx.__exit__(*exc)
        return Rec()

    old = numba.get_num_threads()
    with monkeypatch.context() as mp:
        mp.setattr(integrate, "threads_for", recording)
        mp.setattr(pairkernels, "PARALLEL_MIN", 16 if threads > 1 else 10 ** 9)
        numba.set_num_threads(threads)
        try:
            kw = {"tol": 1e-12} if scheme == "ydisph" else {}
            sim = Simulation(problem(), scheme, kernel="cubic", neighbours=32, skin=skin,
                             av={"switch": "mm97", "balsara": True}, **kw)
            for _ in range(steps):
                sim.step(sim.dt_next)
        finally:
            numba.set_num_threads(old)
    return sim, set(seen)


@pytest.mark.parametrize("scheme", ["disph", "ssph-ac", "ve", "spsph"])   # compiled loop; Python step
def test_thread_count_and_skin_do_not_change_the_run(monkeypatch, scheme):
    assert numba.config.NUMBA_NUM_THREADS >= 2, "tests/conftest.py asks numba for 2 threads"
    runs = {}
    for threads, skin in ((1, 0.2), (2, 0.2), (1, 0.6), (2, 0.6), (1, 0.05)):
        sim, seen = run(monkeypatch, scheme, threads=threads, skin=skin)
        assert seen == {threads}                   # the parallel path really ran with 2 threads
        runs[threads, skin] = sim
    # thread count: bitwise, at either skin
    for skin in (0.2, 0.6):
        a, b = runs[1, skin], runs[2, skin]
        assert a.t == b.t and a.steps == b.steps
        for k in FIELDS:
            assert np.array_equal(getattr(a.state, k), getattr(b.state, k)), (skin, k)
    # skin: bitwise the same run.  The list's rows are sorted by j (pairlist: sorted rows and
    # the transpose map), so a row built at another time or with another margin sums its
    # members in the same order; entries outside the supports are skipped
    ref = runs[1, 0.2]
    for skin in (0.6, 0.05):
        sim = runs[1, skin]
        assert sim.steps == ref.steps and sim.t == ref.t
        for k in FIELDS:
            assert np.array_equal(getattr(sim.state, k), getattr(ref.state, k)), (skin, k)
    # the skins really differ: the list was rebuilt a different number of times
    assert runs[1, 0.05].pairs.builds > runs[1, 0.2].pairs.builds > runs[1, 0.6].pairs.builds
