"""Meshless finite mass (Hopkins 2015): partition-of-unity faces, gradients and the Riemann star.

:mod:`~meshless.hydro.mfm.scheme` (the flavour: geometry, gradients, faces; registered as
``"mfm"`` on import), :mod:`~meshless.hydro.mfm.integrate` (its own time step: kick-drift-kick on
momentum and total energy, the cold-flow entropy floor) and :mod:`~meshless.hydro.mfm.riemann`
(HLLC; the exact star state is :func:`meshless.reference.riemann.exact_star`, the one copy).
Choices and sources: docs/methods/mfm.md.
"""
from meshless.hydro.mfm import integrate, riemann, scheme
from meshless.hydro.mfm.scheme import MFM, geometry, gradients

__all__ = ["integrate", "riemann", "scheme", "MFM", "geometry", "gradients"]
