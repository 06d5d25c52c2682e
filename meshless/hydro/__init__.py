"""Particle hydrodynamics: the (Z, y) SPH family on one engine (SWIFT-style schemes + hooks).

::

    from meshless import hydro, problems
    res = hydro.run(problems.get("sod", n=700), scheme="disph")
    res.state.rho, res.steps, res.log["energy"]

Modules: :mod:`~meshless.hydro.state` (particle state), :mod:`~meshless.hydro.eos` (ideal gas),
:mod:`~meshless.hydro.sph.volume_element` (the one force / energy kernel, grad-h, K V = 1 solve),
:mod:`~meshless.hydro.sph.schemes` (ssph, ssph-ac, disph, ydisph, ve, spsph),
:mod:`~meshless.hydro.scheme` (the scheme protocol and registry), :mod:`~meshless.hydro.mfm`,
:mod:`~meshless.hydro.efg` (the other two families),
:mod:`~meshless.hydro.viscosity` (Monaghan 1997 AV, Balsara, Morris & Monaghan 1997),
:mod:`~meshless.hydro.defaults` (``hydro.defaults(scheme, dim)``: kernel, neighbours and
viscosity per scheme and dimension, docs/defaults.md),
:mod:`~meshless.hydro.integrate` (KDK leapfrog, adaptive H), :mod:`~meshless.hydro.run`
(run loop, checkpoints, CLI).  Derivations: docs/hydro.md.
"""
from meshless.hydro.defaults import defaults
from meshless.hydro.eos import IdealGas
from meshless.hydro.integrate import DEFAULT_NEIGHBOURS, Simulation
from meshless.hydro.run import Result, run, run_cli
from meshless.hydro.scheme import SCHEMES, Scheme, make, register
from meshless.hydro.state import State
from meshless.hydro.viscosity import Viscosity
from meshless.hydro.sph.volume_element import ImplicitVolume, implicit_volume

# the flavours register themselves in SCHEMES when imported (this order is the scheme order)
from meshless.hydro import sph, efg, mfm  # noqa: E402,F401

__all__ = ["run", "run_cli", "Result", "SCHEMES", "Scheme", "State", "Simulation", "Viscosity",
           "IdealGas", "implicit_volume", "ImplicitVolume", "DEFAULT_NEIGHBOURS", "defaults"]
