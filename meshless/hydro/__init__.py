"""Particle hydrodynamics: one engine, three method families (SWIFT-style schemes and hooks).

>>> from meshless import hydro, problems
>>> list(hydro.SCHEMES)                   # the one scheme order (registration order)
['ssph', 'ssph-ac', 'disph', 'ydisph', 've', 'spsph', 'mfm', 'efg']
>>> res = hydro.run(problems.get("sod", n=50), scheme="disph", t_end=0.01, progress=False)
>>> res.state.rho.shape == (res.state.n,), res.steps > 0, res.t
(True, True, 0.01)

The engine files: :mod:`~meshless.hydro.state` (particle state), :mod:`~meshless.hydro.eos`
(equations of state), :mod:`~meshless.hydro.viscosity` (Monaghan 1997 AV, Balsara, Morris &
Monaghan 1997), :mod:`~meshless.hydro.external` (compiled external accelerations),
:mod:`~meshless.hydro.pairkernels` (the shared numba pair primitives),
:mod:`~meshless.hydro.pairlist` (pair lists and H), :mod:`~meshless.hydro.scheme` (the scheme
protocol, :data:`SCHEMES`, :func:`register`, :func:`make`), :mod:`~meshless.hydro.stages`
(the compiled stages of a KDK step), :mod:`~meshless.hydro.steploop` (the compiled driver),
:mod:`~meshless.hydro.integrate` (the Simulation and ``advance_to``),
:mod:`~meshless.hydro.checkpoint` (checkpoints, the problem fingerprint) and
:mod:`~meshless.hydro.run` (the run driver).  The families, one folder each, register their
schemes on import: :mod:`~meshless.hydro.sph` (the (Z, y) SPH family: ssph, ssph-ac, disph,
ydisph, ve, spsph), :mod:`~meshless.hydro.mfm` (meshless finite mass) and
:mod:`~meshless.hydro.efg` (Lagrangian element-free Galerkin).  Derivations: docs/hydro.md.
"""
from meshless.hydro.eos import IdealGas
from meshless.hydro.integrate import DEFAULT_NEIGHBOURS, Simulation
from meshless.hydro.run import Result, run, run_cli
from meshless.hydro.scheme import SCHEMES, Scheme, make, register
from meshless.hydro.state import State
from meshless.hydro.viscosity import Viscosity
from meshless.hydro.sph.volume_element import ImplicitVolume, implicit_volume

# the flavours register themselves in SCHEMES when imported (this order is the scheme order)
from meshless.hydro import sph, mfm, efg  # noqa: E402,F401

__all__ = ["run", "run_cli", "Result", "SCHEMES", "Scheme", "State", "Simulation", "Viscosity",
           "IdealGas", "implicit_volume", "ImplicitVolume", "DEFAULT_NEIGHBOURS"]
