"""How many particles a problem has, from its name, ``n``, ``dim`` and parameters, without building it.

A resolution too large for the memory must be refused before anything is allocated (issue 17:
``meshless run sod --n 1000000000`` died of a MemoryError after 42 s). Each problem's count is
computed here from the same arithmetic its builder uses (lattice counts per axis, layer counts,
the rows of a column, the lattice points inside a region counted axis by axis), never from the
positions: :func:`particle_count` costs O(n) memory at most.

Exact (equal to ``problems.get(...).n_particles``, checked over dims, sizes and parameters in
``tests/test_problem_counts.py``): the tubes (sod, strong_shock, any boundary, n_cross, states),
contact and square (the two-density square lattices), soundwave, noh, kh (McNally) and gresho
(square and hex lattices), hydrostatic, free_surface, shear up to n = 20000.  Estimated (the disc's area over the cell area for shear
beyond n = 20000; a formula from the layout for acoustic_contact and kh's sharp variant,
:func:`_approx`): within a few percent (the same test bounds it).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["particle_count", "EXACT", "NoCount"]


class NoCount(ValueError):
    """No count for a problem this module does not know (e.g. one a user added to
    ``meshless/problems/``) whose module defines no ``particle_count(dim, n, **params)``."""


def _axis(nn):
    """Cell-centred lattice coordinates on [-0.5, 0.5), as :func:`meshless.particles.lattice`."""
    return -0.5 + (np.arange(int(nn)) + 0.5) * (1.0 / int(nn))


def _two_density(n, dim, contrast, axes_inside):
    """Count of :func:`meshless.particles.two_density` (square kind) in the unit box centred at
    0, with a region |x_a| < half for the axes in ``axes_inside`` (a separable region)."""
    from meshless.particles import _best_counts
    nn = np.full(dim, int(n), dtype=np.int64)
    cin = _best_counts(nn, float(contrast), dim)

    def inside(counts):
        k = 1
        for a in range(dim):
            if a in axes_inside:
                half = axes_inside[a]
                k *= int(np.count_nonzero(np.abs(_axis(counts[a])) < half))
            else:
                k *= int(counts[a])
        return k

    return int(np.prod(nn)) - inside(nn) + inside(cin)


def _tube(mod, dim, n, left=None, right=None, boundary="periodic", n_cross=None, wall=0.1, **_):
    from meshless.problems import _tube as tube
    n = mod.N_DEFAULT[dim] if n is None else n
    return tube.count(dim, n, mod.LEFT if left is None else left,
                      mod.RIGHT if right is None else right, boundary, n_cross, wall)


def _sod(dim=1, n=None, **p):
    from meshless.problems import sod
    return _tube(sod, dim, n, **p)


def _strong(dim=1, n=None, **p):
    from meshless.problems import strong_shock
    return _tube(strong_shock, dim, n, **p)


def _contact(dim=1, n=None, contrast=4.0, width=0.5, **_):
    from meshless.problems import contact
    n = contact.N_DEFAULT[dim] if n is None else n
    return _two_density(n, dim, contrast, {0: 0.5 * float(width)})


def _square(dim=None, n=None, contrast=4.0, side=0.5, **_):
    from meshless.problems import square
    n = square.N_DEFAULT if n is None else n
    h = 0.5 * float(side)
    return _two_density(n, 2, contrast, {0: h, 1: h})


def _hex(n, dim, lengths):
    """Particles of ``lattice(n, box, "hex")`` from :func:`meshless.particles.hex_counts`."""
    from meshless.geometry import Box
    from meshless.particles import hex_counts
    c = hex_counts(int(n), Box([0.0] * dim, list(lengths)))
    return int(np.prod(c)) * (4 if dim == 3 else 1)


def _soundwave(dim=1, n=None, kind="square", **_):
    from meshless.problems import soundwave
    n = soundwave.N_DEFAULT[dim] if n is None else int(n)
    if kind == "hex" and dim > 1:
        return _hex(n, dim, [1.0] * dim)
    return n ** dim


def _noh(dim=1, n=None, L=1.25, **_):
    from meshless.problems import noh
    n = noh.N_DEFAULT[dim] if n is None else int(n)
    return (2 * int(round(L * n))) ** dim


def _kh(dim=None, n=None, variant="mcnally", lattice="square", layers=None, **_):
    from meshless.problems import kh
    if variant != "mcnally":
        return None
    dim = 2 if dim is None else dim
    n = kh.N_DEFAULT if n is None else int(n)
    layers = kh.LAYERS_3D if layers is None else int(layers)
    return n * n * (layers if dim == 3 else 1)


def _gresho(dim=None, n=None, lattice_kind="square", layers=8, **_):
    from meshless.problems import gresho
    dim = 2 if dim is None else dim
    n = gresho.N_DEFAULT if n is None else int(n)
    per = _hex(n, 2, [1.0, 1.0]) if lattice_kind == "hex" else n * n
    return per * (int(layers) if dim == 3 else 1)


def _column(dim, n, height, width, walls):
    rows = int(round(height * n))
    nc = 1 if dim == 1 else int(round(width * n))
    return (rows + walls) * nc ** (dim - 1)


def _hydrostatic(dim=None, n=None, depth_lower=0.5, depth_upper=0.5, width=0.5, wall_rows=None,
                 **_):
    from meshless.problems import hydrostatic
    dim = 2 if dim is None else dim
    n = hydrostatic.N_DEFAULT.get(dim, 32) if n is None else int(n)
    kw = hydrostatic.WALL_ROWS[dim] if wall_rows is None else int(wall_rows)
    return _column(dim, n, depth_lower + depth_upper, width, 2 * kw)


def _free_surface(dim=None, n=None, depth=1.0, width=0.5, wall_rows=None, **_):
    from meshless.problems import free_surface, hydrostatic
    dim = 2 if dim is None else dim
    n = free_surface.N_DEFAULT.get(dim, 32) if n is None else int(n)
    kw = hydrostatic.WALL_ROWS[dim] if wall_rows is None else int(wall_rows)
    return _column(dim, n, depth, width, kw)


def _shear(dim=None, n=None, **_):
    from meshless.problems import shear
    n = shear.N_DEFAULT if n is None else int(n)
    dx = 4.0 / n
    if n > 20000:       # O(n^2) work to count exactly: the annulus area over the cell area
        return int(round(math.pi * (shear.R_OUT ** 2 - shear.R_IN ** 2) / dx ** 2))
    c = -2.0 + (np.arange(n) + 0.5) * dx
    total = 0
    for cy in c:
        r = np.hypot(c, cy)
        total += int(np.count_nonzero((r >= shear.R_IN) & (r <= shear.R_OUT)))
    return total


#: problem name -> exact count function (None from it: not exact for these parameters)
EXACT = {"sod": _sod, "strong_shock": _strong, "contact": _contact, "square": _square,
         "soundwave": _soundwave, "noh": _noh, "kh": _kh, "gresho": _gresho,
         "hydrostatic": _hydrostatic, "free_surface": _free_surface, "shear": _shear}

def _approx(name, dim, n, params):
    """A count estimate without building, for the layouts not in :data:`EXACT`: the hex
    lattices target the square lattice's number density (n^dim), kh's sharp variant holds
    (1 + contrast) / 2 n^2, the acoustic contact a background of n per unit length plus its
    denser slab or disc (measured ratios in the test)."""
    from meshless.problems import acoustic_contact, gresho, kh, soundwave
    if name == "acoustic_contact":
        dim = 1 if dim is None else dim
        n = acoustic_contact.N_DEFAULT[dim] if n is None else int(n)
        c = float(params.get("contrast", 4.0))
        if dim == 1:
            return int(round(n * (acoustic_contact.LENGTH_1D if hasattr(acoustic_contact, "LENGTH_1D")
                                  else 2.0) * (1.0 + c) / 2.0))
        return int(round(1.1 * n * n))
    if name == "kh":
        n = kh.N_DEFAULT if n is None else int(n)
        c = float(params.get("contrast", 2.0))
        k = (1.0 + c) / 2.0 if params.get("variant", "mcnally") == "sharp" else 1.0
        layers = kh.LAYERS_3D if params.get("layers") is None else int(params["layers"])
        return int(round(k * n * n * (layers if dim == 3 else 1)))
    if name == "gresho":
        n = gresho.N_DEFAULT if n is None else int(n)
        return n * n * (int(params.get("layers", 8)) if dim == 3 else 1)
    if name == "soundwave":
        dim = 1 if dim is None else dim
        n = soundwave.N_DEFAULT[dim] if n is None else int(n)
        return n ** dim
    import importlib
    from meshless.problems import _MODULES
    own = getattr(importlib.import_module(f"meshless.problems.{_MODULES[name]}"),
                  "particle_count", None)
    if own is not None:                 # a problem module may count its own particles
        kw = dict(params) if dim is None else {**params, "dim": dim}
        return int(own(n=n, **kw))
    raise NoCount(f"no particle count for problem {name!r}: give its module a "
                  "particle_count(dim, n, **params) function")


def particle_count(name, dim=None, n=None, **params) -> int:
    """The number of particles ``meshless.problems.get(name, dim=dim, n=n, **params)`` builds.

    Computed without allocating the particles (module docstring): exact for the problems of
    :data:`EXACT` at their usual parameters, an estimate within a few percent otherwise.
    ``n`` and ``dim`` are checked as :func:`meshless.problems.get` checks them.
    """
    from meshless.problems import _module_key, check_resolution
    key = _module_key(name)
    n = check_resolution(n)
    if dim is not None and dim not in (1, 2, 3):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    fn = EXACT.get(key)
    if fn is not None:
        kw = dict(params)
        if dim is not None:
            kw["dim"] = dim
        got = fn(n=n, **kw)
        if got is not None:
            return int(got)
    return int(_approx(key, dim, n, params))
