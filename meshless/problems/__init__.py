"""Hydrodynamics test problems: initial conditions, reference solutions and metrics.

Every problem is built by :func:`get` and returned as a :class:`Problem`:

>>> from meshless import problems
>>> prob = problems.get("sod", dim=1, n=100)      # 1D Sod shock tube, ~100 particles per tube
>>> prob.x.shape, prob.v.shape, prob.m.shape, prob.u.shape    # the initial particle state
((198, 1), (198, 1), (198,), (198,))
>>> sorted(prob.reference(prob.x, 0.2))           # exact solution at the particles at t = 0.2
['p', 'rho', 'v']

``prob.errors(state, t=0.2)`` gives the L1 errors of rho, v, p of a run's state away from the
boundaries. ``names()`` lists the problems (one module each):

====================  ======================================================================
``sod``               Sod (1978) shock tube, 1D (2D/3D: a tube with periodic cross-section)
``strong_shock``      Toro (2009) test 3 (p = 1000 | 0.01), a tube like ``sod``
``contact``           contact discontinuity in pressure equilibrium moving at uniform
                      velocity (density contrast 4 or 10), periodic, 1D/2D/3D
``square``            Saitoh & Makino (2013) 2D square test, with or without bulk velocity
``soundwave``         a travelling linear sound wave in a periodic box (Hopkins 2015, sect. 4)
``noh``               Noh (1987) implosion, planar (1D) or cylindrical (2D)
``kh``                Kelvin-Helmholtz: the smooth McNally, Lyra & Passy (2012) test and a
                      sharp variant; the pyro grid reference (:func:`kh.grid_reference`)
``gresho``            the Gresho-Chan vortex, a steady rotating flow in pressure balance
``shear``             a cold Keplerian disc (Hopkins 2015's "Keplerian disk"), shear noise
``hydrostatic``       air on water: two ideal-gas layers at rest under uniform gravity
``free_surface``      a liquid layer at rest under gravity, zero pressure above it
``acoustic_contact``  a small sound pulse crossing a contact (pressure uniform)
====================  ======================================================================

The geometry, the meaning of ``n`` and every choice the papers leave open are written down in
``docs/problems.md``. The metric functions (plain functions of arrays) are in
:mod:`meshless.problems.measures`; a problem binds them to its reference through
:meth:`Problem.measure`.
"""
from __future__ import annotations

import dataclasses
import importlib
from typing import Callable

import numpy as np

from meshless.geometry import Box

__all__ = ["Problem", "get", "names", "state_arrays", "particle_count", "check_resolution"]

#: problem name -> module (in this package) defining ``build(dim, n, **params) -> Problem``
_MODULES = {
    "sod": "sod",
    "strong_shock": "strong_shock",
    "contact": "contact",
    "square": "square",
    "soundwave": "soundwave",
    "noh": "noh",
    "kh": "kh",
    "gresho": "gresho",
    "shear": "shear",
    "hydrostatic": "hydrostatic",
    "free_surface": "free_surface",
    "acoustic_contact": "acoustic_contact",
}


def _available(module):
    import importlib.util
    return importlib.util.find_spec(f"meshless.problems.{module}") is not None


@dataclasses.dataclass
class Problem:
    """A hydrodynamics test problem: initial particle state, box, reference and metrics.

    Attributes
    ----------
    name : str
        Registry name (``"sod"``, ...).
    dim : int
        1, 2 or 3.
    box : meshless.geometry.Box
        Domain; non-periodic axes are allowed (then ``fixed`` marks the wall particles).
    x, v : (N, dim) float64 arrays
        Initial positions (inside ``box``, wrapped on periodic axes) and velocities.
    m, u : (N,) float64 arrays
        Masses and specific internal energies.
    gamma : float
        Ratio of specific heats of the ideal gas, p = (gamma - 1) rho u.
    t_end : float
        Default end time.
    fixed : (N,) bool array or None
        Wall / boundary particles whose x, v and u must stay at their initial values (they
        still enter the neighbour sums); ``None`` when there are none.
    accel : callable or None
        External acceleration ``accel(x, t) -> (N, dim)``; ``None`` for none.
    reference : callable or None
        ``reference(x, t) -> {"rho": (N,), "v": (N, dim), "p": (N,)}``, the exact (or advected
        initial) solution at positions ``x``; ``None`` when unknown.
    params : dict
        The parameters the problem was built with, completed with the derived values
        (particle counts, spacings, interface positions, ...).
    rho : (N,) float64 array or None
        The nominal initial density the particle set was built for (useful for an initial
        smoothing-length guess); the scheme computes its own density.
    window : callable or None
        ``window(x) -> (N,) bool``: particles that enter the error metrics ("away from the
        boundaries"); ``None`` means every non-fixed particle.
    metrics : dict
        Extra metrics: name -> ``f(problem, state, t) -> float`` (see :meth:`measure`).
    description : str
        One line naming the setup and its source.
    """

    name: str
    dim: int
    box: Box
    x: np.ndarray
    v: np.ndarray
    m: np.ndarray
    u: np.ndarray
    gamma: float
    t_end: float
    fixed: np.ndarray | None = None
    accel: Callable | None = None
    reference: Callable | None = None
    params: dict = dataclasses.field(default_factory=dict)
    rho: np.ndarray | None = None
    window: Callable | None = None
    metrics: dict = dataclasses.field(default_factory=dict)
    description: str = ""

    def __post_init__(self):
        self.x = np.ascontiguousarray(self.x, dtype=np.float64).reshape(-1, self.dim)
        n = self.x.shape[0]
        self.v = np.ascontiguousarray(self.v, dtype=np.float64).reshape(n, self.dim)
        self.m = np.ascontiguousarray(self.m, dtype=np.float64).reshape(n)
        self.u = np.ascontiguousarray(self.u, dtype=np.float64).reshape(n)
        if self.fixed is not None:
            self.fixed = np.asarray(self.fixed, dtype=bool).reshape(n)
            if not self.fixed.any():
                self.fixed = None
        if self.rho is not None:
            self.rho = np.ascontiguousarray(self.rho, dtype=np.float64).reshape(n)
        self.box.check(self.x, f"{self.name}.x")
        for nm in ("v", "m", "u"):
            if not np.all(np.isfinite(getattr(self, nm))):
                raise ValueError(f"problem {self.name}: initial {nm} is not finite")
        if np.any(self.m <= 0) or np.any(self.u <= 0):
            raise ValueError(f"problem {self.name}: masses and internal energies must be > 0")

    # ------------------------------------------------------------------ convenience
    @property
    def n_particles(self) -> int:
        """Number of particles (including fixed ones)."""
        return int(self.x.shape[0])

    @property
    def p(self) -> np.ndarray | None:
        """Nominal initial pressure (gamma - 1) rho u, or None without a nominal density."""
        return None if self.rho is None else (self.gamma - 1.0) * self.rho * self.u

    def mask(self, x=None) -> np.ndarray:
        """Particles that enter the metrics: ``window(x)`` and not fixed.

        Parameters
        ----------
        x : (N, dim) array, optional
            Positions (default: the initial ones).
        """
        x = self.x if x is None else np.asarray(x, dtype=float).reshape(-1, self.dim)
        keep = np.ones(x.shape[0], dtype=bool) if self.window is None else \
            np.asarray(self.window(x), dtype=bool)
        if self.fixed is not None and self.fixed.size == keep.size:
            keep &= ~self.fixed
        return keep

    def _time(self, state, t):
        """The time a measurement compares at: ``t``, else the state's, else ``t_end``."""
        if t is not None:
            return float(t)
        own = getattr(state, "t", None)
        return self.t_end if own is None else float(own)

    def errors(self, state, t=None, quantities=("rho", "v", "p")) -> dict:
        """L1 errors against the reference over :meth:`mask`: ``{q: mean_i |q_i - q_exact|}``.

        ``t``: the time of the reference; default the state's own time (``state.t``, which
        a run's states carry: ``Result.state``, ``output_state()``; a snapshot's arrays come with
        their time in the ``(t, arrays)`` pair), else
        ``t_end``. ``|.|`` of a velocity is the Euclidean norm of the difference vector. See
        :func:`meshless.problems.measures.l1_errors`.
        """
        from meshless.problems import measures
        if self.reference is None:
            raise ValueError(f"problem {self.name} has no reference solution; errors() needs one")
        t = self._time(state, t)
        s = state_arrays(state)
        return measures.l1_errors(s, self.reference(s["x"], t), self.mask(s["x"]), quantities)

    def measure(self, state, t=None) -> dict:
        """Every metric of this problem on ``state`` at time ``t`` (default: the state's own
        ``t``, else ``t_end``; see :meth:`errors`).

        Returns ``{"l1_rho": ..., "l1_v": ..., "l1_p": ...}`` (when a reference exists) plus
        the problem's own metrics (``blip``, ``width``, ``shape_error``, ...).
        """
        t = self._time(state, t)
        out = {}
        if self.reference is not None:
            out.update({f"l1_{k}": v for k, v in self.errors(state, t).items()})
        for name, f in self.metrics.items():
            val = f(self, state, t)
            if isinstance(val, dict):
                out.update(val)
            else:
                out[name] = val
        return out

    def initial_state(self) -> dict:
        """The initial state as a dict of arrays (copies): x, v, m, u, rho (nominal), p (nominal)."""
        out = {k: np.array(getattr(self, k)) for k in ("x", "v", "m", "u")}
        if self.rho is not None:
            out["rho"] = self.rho.copy()
            out["p"] = self.p
        return out


def state_arrays(state) -> dict:
    """Arrays x, v, m, u, rho, p of a state given as an object with attributes or a dict.

    Accepts ``hydro.run(...).state``, a result with ``.state``, a dict or an ``.npz`` mapping.
    Missing entries are left out.
    """
    if hasattr(state, "state") and not isinstance(state, dict):
        state = state.state
    out = {}
    for k in ("x", "v", "m", "u", "rho", "p"):
        try:
            val = state[k] if isinstance(state, dict) or hasattr(state, "files") else getattr(state, k)
        except (KeyError, AttributeError):
            continue
        if val is not None:
            out[k] = np.asarray(val, dtype=np.float64)
    if "x" in out and out["x"].ndim == 1:
        out["x"] = out["x"][:, None]
    if "v" in out and out["v"].ndim == 1:
        out["v"] = out["v"][:, None]
    return out


def names() -> list[str]:
    """Names of the available problems (for :func:`get`)."""
    return [k for k, mod in _MODULES.items() if _available(mod)]


def _module_key(name) -> str:
    """The registry key of ``name`` (``-`` read as ``_``), else a ValueError listing the names."""
    key = str(name).replace("-", "_")
    if key not in _MODULES or not _available(_MODULES[key]):
        raise ValueError(f"unknown problem {name!r}; available: {', '.join(names())}")
    return key


def check_resolution(n):
    """``n`` as an int (or None), else a ValueError naming it.

    An integer-valued float (16.0, from a JSON case) is accepted; 16.5, nan, inf, True, "16"
    are refused (issue 17: ``int(n)`` built 16 for ``n=16.5`` and named nothing for nan).
    """
    import numbers
    if n is None:
        return None
    if isinstance(n, bool) or not isinstance(n, numbers.Real):
        raise ValueError(f"n={n!r} must be an integer resolution (e.g. 64), not a "
                         f"{type(n).__name__}")
    if isinstance(n, numbers.Integral):
        return int(n)
    f = float(n)
    if not np.isfinite(f):
        raise ValueError(f"n={n!r} must be a finite integer resolution (e.g. 64)")
    if f != round(f):
        raise ValueError(f"n={n!r} is not an integer; give a whole number of particles (e.g. "
                         f"{int(round(f))})")
    return int(f)


def particle_count(name: str, dim: int | None = None, n: int | None = None, **params) -> int:
    """Particles of ``get(name, dim=dim, n=n, **params)``, computed without building it
    (:mod:`meshless.problems.counts`)."""
    from meshless.problems.counts import particle_count as count
    return count(name, dim=dim, n=n, **params)


def get(name: str, dim: int | None = None, n: int | None = None, max_memory=None,
        **params) -> Problem:
    """Build a test problem.

    Parameters
    ----------
    name : str
        One of :func:`names`: ``"sod"``, ``"strong_shock"``, ``"contact"``, ``"square"`` ...
    dim : int, optional
        Dimension (1, 2, 3); default the problem's own (1 for the tubes, contact, soundwave,
        noh; 2 for square, kh, gresho, shear, hydrostatic, free_surface). A dimension the
        problem does not have is a ValueError (``shear`` with ``dim=1`` ran 2D).
    n : int, optional
        Resolution; its meaning depends on the problem (see ``docs/problems.md``):
        ``sod``/``strong_shock``: particles (1D) or particle layers along the tube (multi-D) in
        one copy of the unit tube; ``contact``: low-density particles per unit length (per
        side); ``square``: outer particles per side (a multiple of 4). Default: the problem's.
        A non-integer or non-finite n is a ValueError naming it.
    max_memory : int or float, optional
        Bytes the particles may take; default the machine's available memory
        (``/proc/meminfo`` MemAvailable). A resolution whose particle arrays alone (counted by
        :func:`particle_count` before anything is allocated) would exceed it is refused with
        a ValueError naming the count, the estimate and the fix (:mod:`meshless.memory`).
        A problem :mod:`meshless.problems.counts` has no count for (one a user added) is
        checked when its module defines ``particle_count(dim, n, **params)``, else built
        without the check.
    **params
        Problem parameters (states, velocity, boundary kind, ...), listed in each module's
        ``build`` docstring.

    Returns
    -------
    Problem

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones), invalid parameters, or a
        resolution too large for the memory.
    """
    key = _module_key(name)
    n = check_resolution(n)
    if dim is not None and (isinstance(dim, bool) or dim not in (1, 2, 3)):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    from meshless import memory
    from meshless.problems.counts import NoCount
    try:
        count = particle_count(key, dim=dim, n=n, **params)
    except NoCount:                     # a problem added without a count: built unchecked
        count = None
    if count is not None:
        d = dim or memory.default_dim(key)
        memory.check(memory.problem_bytes(count, d), count, f"problem {key!r} at n={n}",
                     max_memory=max_memory, n=n, dim=d)
    mod = importlib.import_module(f"meshless.problems.{_MODULES[key]}")
    if dim is None:
        return mod.build(n=n, **params)
    return mod.build(dim=dim, n=n, **params)
