"""meshless: particle methods for fluid dynamics, measured side by side.

Submodules are imported lazily so ``import meshless`` stays cheap:

>>> import meshless
>>> k = meshless.kernels.get("cubic", 2)
>>> float(k.w(0.0, 1.0)) > 0          # the kernel's value at r = 0 for H = 1
True
"""
import importlib

__version__ = "0.1.0"

_SUBMODULES = (
    "geometry", "kernels", "neighbors", "particles", "estimators", "mls",
    "metrics", "study", "io", "hydro", "galerkin", "reference", "problems",
)


def __getattr__(name):
    if name in _SUBMODULES:
        return importlib.import_module(f"meshless.{name}")
    raise AttributeError(f"module 'meshless' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + list(_SUBMODULES))


__all__ = list(_SUBMODULES)
