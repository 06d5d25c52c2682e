"""Reference (exact or high-accuracy) solutions the particle methods are measured against.

* :mod:`meshless.reference.riemann` -- exact Riemann solver for the ideal-gas Euler equations
  (Toro 2009, ch. 4).
* :mod:`meshless.reference.fem` -- scikit-fem P1/P2 references for the Galerkin problems.
* :mod:`meshless.reference.acoustic` -- scikit-fem P2 / Newmark solution of the linear acoustic
  equations with piecewise density (the acoustic-contact problem).
* :mod:`meshless.reference.grid` -- the grid hydro code pyro (optional extra ``grid``) on a 2D
  initial profile and metric the caller passes (the McNally Kelvin-Helmholtz problem,
  :func:`meshless.problems.kh.grid_reference`: results for two resolutions ship with the
  package).
"""
from . import riemann

__all__ = ["riemann", "acoustic", "grid"]


def __getattr__(name):
    """Import ``acoustic`` and ``grid`` on first use (they pull in scikit-fem, ~1 s)."""
    if name in ("acoustic", "grid", "fem"):
        import importlib
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
