"""Planted bugs in the user's scheme of ``my_scheme.py`` (tests/test_testing_plugin.py runs the
conformance suite on each and asserts exactly which test ids turn red).

* ``SignBug``: the force on particle 0 with its sign flipped (its pair forces no longer cancel):
  momentum, energy (the semi-discrete energy is not conserved, so the energy error does not
  fall with dt) and the energy identity fail;
* ``GlobalRNGBug``: forces and heating scaled by 1 + 1e-12 x (a draw from the global
  numpy.random): nothing conserves worse, but a restart cannot reproduce the draws, so only
  restart fails.
"""
import numpy as np

from .my_scheme import MyScheme


class SignBug(MyScheme):
    name = "my-wendland-sph-sign-bug"

    def evaluate(self, sim, x, v, u, V, alpha, t):
        out = super().evaluate(sim, x, v, u, V, alpha, t)
        out.F[0] = -out.F[0]
        return out


class GlobalRNGBug(MyScheme):
    name = "my-wendland-sph-rng-bug"

    def evaluate(self, sim, x, v, u, V, alpha, t):
        out = super().evaluate(sim, x, v, u, V, alpha, t)
        factor = 1.0 + 1e-12 * np.random.random()
        out.F = out.F * factor
        out.dU = out.dU * factor
        return out
