"""Particle hydrodynamics: every method of the talk as a flavour of one engine (SWIFT-style).

>>> from meshless import hydro, problems
>>> list(hydro.SCHEMES)                   # the one scheme order (registration order)
['ssph', 'ssph-ac', 'disph', 'ydisph', 've', 'spsph', 'mfm', 'efg']
>>> res = hydro.run(problems.get("sod", n=50), scheme="disph", t_end=0.01, progress=False)
>>> res.state.rho.shape == (res.state.n,), res.steps > 0, res.t
(True, True, 0.01)

>>> sim = hydro.Simulation(problems.get("gresho", dim=2, n=16), "mfm")
>>> for t in (0.01, 0.02):
...     _ = sim.advance_to(t)                # lands on t exactly; sim.log grows step by step
>>> float(sim.t), sim.output_state().v.shape
(0.02, (256, 2))

The engine (files at the top): :mod:`~meshless.hydro.state` (particle state),
:mod:`~meshless.hydro.eos` (ideal gas, stiffened gas, Tait; compiled),
:mod:`~meshless.hydro.viscosity` (Monaghan 1997 AV, Balsara, Morris & Monaghan 1997),
:mod:`~meshless.hydro.defaults` (``hydro.defaults(scheme, dim)``: kernel, neighbours and
viscosity per scheme and dimension, docs/defaults.md),
:mod:`~meshless.hydro.external` (compiled gravity and point mass),
:mod:`~meshless.hydro.pairkernels` and :mod:`~meshless.hydro.pairlist` (pair primitives, the
Verlet list and H), :mod:`~meshless.hydro.scheme` (the scheme protocol: hooks, flags, the
``Evaluation`` record, ``register``, ``SCHEMES``), :mod:`~meshless.hydro.stages` (the compiled
KDK stages), :mod:`~meshless.hydro.integrate` (``Simulation``: the Python step,
``advance_to``), :mod:`~meshless.hydro.steploop` (the compiled driver),
:mod:`~meshless.hydro.checkpoint`, :mod:`~meshless.hydro.run` (the run driver, CLI runner).
The families, one folder each, register their schemes on import in this order:
:mod:`~meshless.hydro.sph` (the (Z, y) SPH family: ssph, ssph-ac, disph, ydisph, ve, spsph),
:mod:`~meshless.hydro.mfm` (meshless finite mass), :mod:`~meshless.hydro.efg` (element-free
Galerkin).  Derivations: docs/hydro.md.
"""
from meshless.errors import Breakdown, ConvergenceError, ConvergenceWarning
from meshless.hydro.defaults import defaults
from meshless.hydro.eos import IdealGas
from meshless.hydro.integrate import DEFAULT_NEIGHBOURS, STEP_BUDGET, Context, Simulation
from meshless.hydro.run import Result, run
from meshless.hydro.scheme import SCHEMES, Evaluation, Scheme, make, register
from meshless.hydro.state import State
from meshless.hydro.viscosity import Viscosity
from meshless.hydro.sph.volume_element import ImplicitVolume, implicit_volume

# the flavours register themselves in SCHEMES when imported (this order is the scheme order)
from meshless.hydro import sph, mfm, efg  # noqa: E402,F401

__all__ = ["run", "Result", "SCHEMES", "Scheme", "Evaluation", "register", "make",
           "State", "Simulation", "Context", "Viscosity", "IdealGas", "implicit_volume",
           "ImplicitVolume", "DEFAULT_NEIGHBOURS", "STEP_BUDGET", "Breakdown",
           "ConvergenceError", "ConvergenceWarning", "defaults"]
