"""Memory of a hydro run, estimated before anything is allocated (issue 17, Deliver 4).

estimate = BASE + N (bytes per particle of the scheme) + P (bytes per pair),
P = N n_ngb (1 + skin)^dim

with N from :func:`meshless.problems.particle_count` (no particles built), n_ngb the run's
neighbour number (the scheme's default unless given) and skin the Verlet margin
(``integrate.DEFAULT_SKIN``).  BASE is the interpreter with numpy, scipy, numba and the compiled
kernels; the per-particle bytes hold the state (x, v, a, u, du, m, H, rho, p, c, Z, y, V, ...
and their leapfrog copies) and the scheme's own arrays (mfm's gradients and faces, efg's shape
functions, cell faces, ILU factors); the per-pair bytes the CSR pair list (index, r, dx) and the
pair-length temporaries of a pass.  The coefficients were fitted to the peak resident set size
of runs of two sizes per scheme (``benchmarks/bench_memory.py``, which prints estimate / peak
side by side; the table in docs/reliability.md, "Memory").

:func:`check` refuses a run whose estimate exceeds the available memory (``/proc/meminfo``
MemAvailable) or ``max_memory``, naming the count, the estimate and the fix
(:class:`meshless.memory.MemoryEstimateError`, a ValueError).
"""
from __future__ import annotations

from meshless import memory as _mem

__all__ = ["estimate", "check", "check_run", "BYTES_PER_PARTICLE", "BYTES_PER_PAIR", "BASE"]

#: interpreter, numpy/scipy/numba and the compiled kernels (peak RSS of a tiny run)
BASE = 180 * 2 ** 20
#: bytes per particle by scheme (fitted, about 10 % above the measured slopes, see the module
#: docstring); other names: "default"
BYTES_PER_PARTICLE = {"default": 900, "mfm": 1100, "efg": 13500}
#: bytes per pair (CSR index, r, dx and the pair-length temporaries of one pass), by scheme;
#: ydisph's relaxation keeps w' beside w in its pair buffer (measured +12 bytes per pair:
#: gresho 128^2 / 192^2 peaks 296 / 455 MiB against ssph's 290 / 437)
BYTES_PER_PAIR = {"default": 150, "mfm": 210, "efg": 110, "ydisph": 165}
#: neighbour numbers of the schemes whose default is not the engine's (kept in step by a test)
_DEFAULT_NGB = {1: 8.0, 2: 32.0, 3: 64.0}


def _scheme_name(scheme):
    return scheme if isinstance(scheme, str) else getattr(scheme, "name", "default")


def estimate(problem, scheme="ssph", dim=None, n=None, neighbours=None, skin=None, count=None,
             **params) -> dict:
    """Bytes a run of ``scheme`` on a problem will take at its peak, without building it.

    Parameters
    ----------
    problem : str (a name of ``meshless.problems``, counted with ``dim``, ``n`` and ``params``)
        or a problem object (its ``x`` gives N and dim)
    scheme : scheme name or object
    neighbours, skin : as for ``hydro.run`` (default the scheme's / the engine's)
    count : particle count, if already known

    Returns
    -------
    dict with ``bytes``, ``count``, ``pairs``, ``dim``, ``scheme``
    """
    from meshless.hydro import integrate
    from meshless.hydro import scheme as _schemes
    name = _scheme_name(scheme)
    if isinstance(problem, str):
        from meshless import problems
        if count is None:
            count = problems.particle_count(problem, dim=dim, n=n, **params)
        d = dim or _mem.default_dim(problem.replace("-", "_"))
    else:
        x = getattr(problem, "x")
        count = int(len(getattr(problem, "m"))) if count is None else count
        d = int(x.shape[1]) if getattr(x, "ndim", 1) == 2 else 1
    if neighbours is None:
        cls = _schemes.SCHEMES.get(name) if isinstance(scheme, str) else type(scheme)
        ngb = getattr(cls, "default_neighbours", None) if cls is not None else None
        neighbours = (ngb or _DEFAULT_NGB)[d]
    skin = integrate.DEFAULT_SKIN[d] if skin is None else float(skin)
    pairs = int(count * float(neighbours) * (1.0 + skin) ** d)
    a = BYTES_PER_PARTICLE.get(name, BYTES_PER_PARTICLE["default"])
    b = BYTES_PER_PAIR.get(name, BYTES_PER_PAIR["default"])
    total = BASE + count * a + pairs * b
    return {"bytes": int(total), "count": int(count), "pairs": pairs, "dim": d, "scheme": name}


def check(problem, scheme="ssph", max_memory=None, what=None, **kw):
    """Refuse a run whose :func:`estimate` exceeds the available memory or ``max_memory``.

    Call it where a run starts, before the particles exist (``meshless run``) or right after
    (``hydro.run``: the problem is built, the pair lists and scheme arrays are not).
    Returns the estimate dict.
    """
    est = estimate(problem, scheme, **kw)
    label = what or (f"{problem!r} with {est['scheme']}" if isinstance(problem, str) else
                     f"problem {getattr(problem, 'name', 'run')!r} with {est['scheme']}")
    _mem.check(est["bytes"], est["count"], label, max_memory=max_memory, n=kw.get("n"),
               dim=est["dim"], base=BASE)
    return est


def check_run(problem, scheme, neighbours=None, skin=None, max_memory=None):
    """:func:`check` for ``hydro.run``: the problem is built, its pair lists and the scheme's
    arrays are not yet.  A problem-like object without usable ``x`` and ``m`` is left to
    ``validate_problem``, which names what is wrong with it."""
    import numpy as np
    try:
        x = np.asarray(problem.x)
        m = np.asarray(problem.m)
        count = int(m.size) if m.ndim == 1 and m.size else int(x.shape[0])
        if x.ndim not in (1, 2) or count < 1 or (x.ndim == 2 and x.shape[1] not in (1, 2, 3)):
            return None
    except Exception:           # noqa: BLE001 -- validate_problem reports it
        return None
    try:
        nb = None if neighbours is None else float(neighbours)
        sk = None if skin is None else float(skin)
    except (TypeError, ValueError):
        return None
    return check(problem, scheme, max_memory=max_memory, neighbours=nb, skin=sk, count=count)
