"""The scheme protocol: what a flavour of the hydro engine supplies, its flags, and the registry.

A scheme (SWIFT's "flavour") is a small object with fixed hooks and capability flags; the
engine (:mod:`meshless.hydro.integrate`) owns the state, the pair list and H, the loops, the
time step and the run.  Every scheme, those of the package included, enters
:data:`SCHEMES` only through :func:`register`, so a scheme a user defines outside the package
and registers runs by name in ``hydro.run``, ``meshless run --scheme`` and every study that
loops over ``hydro.SCHEMES``.

Families: :mod:`meshless.hydro.sph` (the (Z, y) SPH family), :mod:`meshless.hydro.mfm`
(meshless finite mass), :mod:`meshless.hydro.efg` (Lagrangian element-free Galerkin).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Scheme", "Evaluation", "SCHEMES", "register", "make"]


@dataclass
class Evaluation:
    """What a scheme's ``evaluate`` returns: the rates at one state, as (N,) arrays ((N, dim)
    for F).

    Required: ``F`` = m dv/dt without external forces, ``dU`` = m du/dt, ``rho``, ``P``,
    ``c``, ``vsig`` (the signal speed of the time step).  Optional (None: the engine's default):
    ``Z``, ``y``, ``V`` (the volume; not stored when the scheme evolves V), ``dV`` (dV/dt),
    ``dalpha`` (the viscosity switch rate; default from ``div`` and the engine's viscosity),
    ``dH`` (dH/dt, the next Newton start of H) or ``dyt`` (d yt/dt at fixed H, from which the
    engine forms dH/dt with its last density sums), ``rates`` ({name: d/dt} of the scheme's
    ``evolved`` fields), ``h`` (the length of the CFL condition; default H/2), ``div``,
    ``curl``, and ``info`` (scalar diagnostics logged per step).
    """

    F: np.ndarray
    dU: np.ndarray
    rho: np.ndarray
    P: np.ndarray
    c: np.ndarray
    vsig: np.ndarray
    Z: np.ndarray | None = None
    y: np.ndarray | None = None
    V: np.ndarray | None = None
    dV: np.ndarray | None = None
    dalpha: np.ndarray | None = None
    dH: np.ndarray | None = None
    dyt: np.ndarray | None = None
    rates: dict | None = None
    h: np.ndarray | None = None
    div: np.ndarray | None = None
    curl: np.ndarray | None = None
    info: dict = field(default_factory=dict)


class Scheme:
    """The protocol of a hydro scheme: hooks the engine calls and flags that say what it needs.

    Hooks (SWIFT's flavour hooks); ``sim`` is the engine's narrow, read-only
    :class:`~meshless.hydro.integrate.Context` (the state, the pair list, box, kernel, eos,
    viscosity, ...), never the engine itself:

    ``setup(sim)``
        once, after H is known (also after a restart, with ``sim.restarted`` True);
    ``evaluate(sim, x, v, u, V, alpha, t) -> Evaluation``
        the internal forces and heating at one state (H already solved when ``adaptive_h``),
        as an :class:`Evaluation` record;
    ``step(sim, dt) -> dict or None``
        ``None`` (the default): the engine's KDK leapfrog; else the scheme advances the state
        by dt itself and returns its diagnostics, with ``"h"`` and ``"vsig"`` arrays of the
        end state from which the engine takes the next time step (the scheme never sets it);
    ``output(sim) -> dict``
        Z, y, rho, V of the current (x, u), for snapshots.

    Flags: ``adaptive_h`` (the engine solves H from the neighbour number before ``evaluate``),
    ``evolves_volume`` (V is a state variable kicked by the leapfrog with dV), ``evolved``
    (names of extra per-particle fields in ``state.extra`` that the leapfrog kicks with the
    rates ``evaluate`` returns as ``rates={name: d/dt}``; read them with ``sim.field(name)``),
    ``general_eos`` (evaluate uses ``sim.eos`` for p and c, so any equation of state of
    :mod:`meshless.hydro.eos` works; False: ideal gas only; a tuple: the names of the
    equation-of-state classes it supports), ``uses_viscosity`` (False: the
    scheme ignores ``av``, e.g. a Riemann solver dissipates instead), ``conductivity``;
    ``default_neighbours`` / ``default_kernel`` override the engine's defaults per scheme;
    ``defaults`` lists the scheme's parameters and their default values; ``compiled``: the
    compiled step loop (:mod:`meshless.hydro.steploop`) can advance it, through the compiled
    hooks :meth:`compiled_hooks` returns (the (Z, y) family; see
    :class:`meshless.hydro.sph.schemes.ZYScheme`); ``claims`` the properties of
    :data:`meshless.testing.PROPERTIES` the scheme claims (a frozenset of names).
    """

    name = "scheme"
    conductivity = 0.0
    evolves_volume = False
    evolved: tuple = ()
    adaptive_h = True
    general_eos = True
    uses_viscosity = True
    default_neighbours: dict | None = None
    default_kernel: str | None = None
    defaults: dict = {}
    compiled = False
    claims: frozenset = frozenset()

    def __init__(self, **params):
        unknown = set(params) - set(self.defaults)
        if unknown:
            known = ", ".join(sorted(self.defaults)) or "none"
            raise ValueError(f"scheme {self.name!r} has no parameter(s) {sorted(unknown)}; "
                             f"its parameters: {known}")
        self.params = {**self.defaults, **params}

    def setup(self, sim):
        """Initialise per-scheme state (called once, after H is known)."""

    def evaluate(self, sim, x, v, u, V, alpha, t):
        """The forces and heating at one state (the class docstring lists the keys)."""
        raise NotImplementedError(f"scheme {self.name!r} does not implement evaluate()")

    def step(self, sim, dt):
        """None: the engine's KDK leapfrog advances this scheme."""
        return None

    def compiled_hooks(self, sim):
        """Why the compiled step loop cannot run this scheme (a string), or its compiled hooks
        (the flavour's evaluation and its settings; only for ``compiled`` schemes)."""
        return f"scheme {self.name!r} has no compiled hooks (compiled = False)"

    def output(self, sim):
        """Z, y, rho, V of the current (x, u), for snapshots."""
        raise NotImplementedError(f"scheme {self.name!r} does not implement output()")

    def describe(self) -> dict:
        return {"name": self.name, **self.params}




#: name -> scheme class, in registration order (the one scheme order of tables and studies)
SCHEMES: dict = {}


def register(cls):
    """Class decorator: add a Scheme subclass to :data:`SCHEMES` under ``cls.name``."""
    if not (isinstance(cls, type) and issubclass(cls, Scheme)):
        raise TypeError(f"register: {cls!r} is not a Scheme subclass")
    if not isinstance(getattr(cls, "name", None), str) or not cls.name or cls.name == "scheme":
        raise ValueError(f"register: {cls.__name__} needs a class attribute name (a string), "
                         "the name it runs by")
    SCHEMES[cls.name] = cls
    return cls


def make(scheme, **params) -> Scheme:
    """A scheme object from a name (``SCHEMES``) or an existing Scheme (params must be empty)."""
    if isinstance(scheme, Scheme):
        if params:
            raise ValueError("pass scheme parameters either to the Scheme object or as keywords, not both")
        return scheme
    try:
        cls = SCHEMES[scheme]
    except (KeyError, TypeError):
        raise ValueError(f"unknown scheme {scheme!r}; choose one of {', '.join(SCHEMES)}") from None
    return cls(**params)
