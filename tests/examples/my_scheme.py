"""A user's scheme, defined outside the package: standard SPH with the Wendland C2 kernel.

Wendland kernels do not pair particles at large neighbour numbers (Dehnen & Aly 2012, MNRAS
425, 1068), so this variant takes 40 neighbours in 2D. It is the scheme of
docs/testing-your-scheme.md; ``pytest --meshless-scheme tests.examples.my_scheme:MyScheme``
runs the conformance suite on it.
"""
from meshless.hydro.sph import ZYScheme


class MyScheme(ZYScheme):
    name = "my-wendland-sph"
    default_kernel = "wendland_c2"
    default_neighbours = {1: 5.0, 2: 40.0, 3: 100.0}
    claims = frozenset({"momentum", "mass", "energy", "energy_identity", "uniform",
                        "galilean", "restart", "errors"})
