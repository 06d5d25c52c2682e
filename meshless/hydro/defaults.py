"""Defaults a practitioner would pick: one table of kernel, neighbour number and viscosity per
scheme and per dimension (issue 20; the table, the measurements behind it and what each choice
moved: docs/defaults.md).

``defaults(scheme, dim)`` is what :class:`~meshless.hydro.integrate.Simulation` (and so
``hydro.run``, ``meshless run`` and every study case that names no other setting) uses for each
of ``kernel``, ``neighbours`` and ``av`` the caller leaves at None:

* the SPH family (a scheme with an artificial viscosity and an adaptive H: the flags
  ``uses_viscosity`` and ``adaptive_h``, so a scheme registered outside the package joins by
  name) runs the Morris & Monaghan (1997) time-dependent viscosity (alpha up to 1.5, with
  Rosswog et al. 2000's source factor) and, in 2D and 3D, the Balsara (1995) shear limiter, as
  PHANTOM (Price et al. 2018, sec. 2.2.9), SWIFT and GASOLINE2 (Wadsley, Keller & Quinn 2017)
  default to a time-dependent switch; the quintic (M6) spline at 40 / 113 neighbours in 2D / 3D
  (40: the studies' measured ``flow`` setting; 113: h = 1.0 (m/rho)^(1/3), PHANTOM's M6 value,
  not measured here) and in 1D the cubic at 8 neighbours (H = 4 dx) with the switch's floor
  alpha_min = 0.3 (disph, ydisph, spsph: the contact blip and Sod stay within 10% of the
  constant alpha = 1's);
* ``ssph`` and ``ssph-ac`` in 1D take the quintic at 6 neighbours (H = 3 dx, PHANTOM's
  h = 1.0 (m/rho)^(1/d) for M6) with the switch's floor at 0.1: it narrows their shocks (planar
  Noh at Spheral's norm, Toro 3, Sod) and lowers their blips; ``ve`` in 1D keeps the cubic at
  8 neighbours with constant alpha = 1 (its implicit volume K V = 1 at the quintic's H = 3 dx
  breaks down on Toro 3 with the switch);
* every other scheme (mfm: a Riemann solver, no viscosity; efg: its own support and edge
  viscosity), and an SPH-family scheme that declares its own ``default_kernel`` or
  ``default_neighbours`` (a user's variant: the scheme protocol's promise that these
  override the engine's defaults), keeps its own ``default_kernel`` / ``default_neighbours``
  and the constant viscosity of :class:`~meshless.hydro.viscosity.Viscosity` (efg's limiter
  is its own).

A kernel named by the caller without a neighbour number gets the neighbour number that goes
with that kernel: the table's when it is the table's kernel, else the scheme's own or the
engine's cubic-spline numbers :data:`ENGINE_NEIGHBOURS` (8 / 32 / 64), so ``kernel="cubic"``
alone still means the classic cubic configuration.
"""
from __future__ import annotations

from meshless import kernels as _kernels

__all__ = ["defaults", "resolve", "liquid", "SPH_FAMILY", "PER_SCHEME", "ENGINE_NEIGHBOURS",
           "table"]

#: the engine's neighbour numbers for the cubic spline (H = 4 dx in 1D; the pre-issue-20 default)
ENGINE_NEIGHBOURS = {1: 8.0, 2: 32.0, 3: 64.0}

#: the SPH family's defaults per dimension (module docstring; docs/defaults.md)
SPH_FAMILY = {
    1: {"kernel": "cubic", "neighbours": 8.0, "av": {"switch": "mm97", "alpha_min": 0.3}},
    2: {"kernel": "quintic", "neighbours": 40.0, "av": {"switch": "mm97", "balsara": True}},
    3: {"kernel": "quintic", "neighbours": 113.0, "av": {"switch": "mm97", "balsara": True}},
}

#: per-scheme exceptions to :data:`SPH_FAMILY`: {name: {dim: settings}}
PER_SCHEME = {
    # the quintic at H = 3 dx narrows every shock of ssph and ssph-ac (planar Noh 1.9x, Toro 3
    # 1.5x) and lowers their contact blips; for disph, ydisph and spsph it doubles or triples
    # the blip (docs/defaults.md), so the family's 1D entry stays at the cubic
    "ssph": {1: {"kernel": "quintic", "neighbours": 6.0, "av": {"switch": "mm97"}}},
    "ssph-ac": {1: {"kernel": "quintic", "neighbours": 6.0, "av": {"switch": "mm97"}}},
    # the implicit volume at the quintic's H = 3 dx breaks down on Toro 3 with the switch
    "ve": {1: {"kernel": "cubic", "neighbours": 8.0, "av": {}}},
}


def _flags(scheme):
    """(name, class-like object with the scheme flags) of a name, a Scheme class or object."""
    from meshless.hydro.scheme import SCHEMES, Scheme
    if isinstance(scheme, str):
        try:
            return scheme, SCHEMES[scheme]
        except KeyError:
            raise ValueError(f"unknown scheme {scheme!r}; choose one of "
                             f"{', '.join(SCHEMES) or '(none registered: import meshless.hydro)'}"
                             ) from None
    if isinstance(scheme, Scheme) or (isinstance(scheme, type) and issubclass(scheme, Scheme)):
        return scheme.name, scheme
    raise ValueError(f"scheme={scheme!r}: give a scheme name (meshless.hydro.SCHEMES) or a Scheme")


def defaults(scheme, dim) -> dict:
    """The default ``kernel``, ``neighbours`` and ``av`` of ``scheme`` in ``dim`` dimensions.

    Parameters
    ----------
    scheme : str, Scheme class or Scheme object
    dim : 1, 2 or 3

    Returns
    -------
    dict
        ``kernel`` (name), ``neighbours`` (float), ``av`` (dict of
        :class:`~meshless.hydro.viscosity.Viscosity` fields; {} = constant alpha = 1, beta = 2)
        and ``source``: "sph-family", "scheme" (a per-scheme entry of :data:`PER_SCHEME`) or
        "own" (the scheme's own defaults; the engine's where it has none).

    Examples
    --------
    >>> from meshless import hydro
    >>> hydro.defaults("ssph", 2)["kernel"], hydro.defaults("ssph", 2)["neighbours"]
    ('quintic', 40.0)
    >>> hydro.defaults("mfm", 2)["neighbours"]
    16.0
    """
    if dim not in (1, 2, 3) or isinstance(dim, bool):
        raise ValueError(f"dim={dim!r} must be 1, 2 or 3")
    name, cls = _flags(scheme)
    own = PER_SCHEME.get(name, {}).get(dim)
    if own is not None:
        return {**_copy(own), "source": "scheme"}
    # a scheme that declares its own kernel or neighbours (a user's SPH variant, e.g.
    # tests/examples/my_scheme.py on the Wendland C2) keeps them: the "own" branch below
    declares = (getattr(cls, "default_kernel", None) is not None
                or getattr(cls, "default_neighbours", None) is not None)
    if getattr(cls, "uses_viscosity", True) and getattr(cls, "adaptive_h", True) and not declares:
        return {**_copy(SPH_FAMILY[dim]), "source": "sph-family"}
    kernel = getattr(cls, "default_kernel", None) or "cubic"
    nn = (getattr(cls, "default_neighbours", None) or ENGINE_NEIGHBOURS)[dim]
    return {"kernel": kernel, "neighbours": float(nn), "av": {}, "source": "own"}


def _copy(d):
    return {k: (dict(v) if isinstance(v, dict) else v) for k, v in d.items()}


def liquid(eos) -> bool:
    """A weakly compressible liquid: the Tait equation, or a stiffened gas with p_inf > 0 (its
    sound speed is set by the stiffness, not by the flow)."""
    from meshless.hydro.eos import StiffenedGas, Tait
    return isinstance(eos, Tait) or (isinstance(eos, StiffenedGas) and eos.p_inf > 0)


def resolve(scheme, dim, kernel=None, neighbours=None, av=None, eos=None):
    """Fill what the caller left at None from :func:`defaults` (module docstring).

    A scheme with a ``liquid_av`` attribute ({dim: av}) takes that viscosity for a liquid
    ``eos`` (:func:`liquid`): efg's edge viscosity without its linear term in 1D and 2D
    (docs/defaults.md).

    Returns
    -------
    (kernel name, neighbours, av): ``av`` is the caller's (a dict, Viscosity, False, ...)
    when given, else the table's dict.
    """
    d = defaults(scheme, dim)
    if av is None and eos is not None and liquid(eos):
        lav = (getattr(_flags(scheme)[1], "liquid_av", None) or {}).get(dim)
        if lav is not None:
            d["av"] = dict(lav)
    kname = d["kernel"] if kernel is None else _kernels.name_of(kernel, dim)
    if neighbours is None:
        if kname == d["kernel"]:
            neighbours = d["neighbours"]
        else:
            _, cls = _flags(scheme)
            neighbours = (getattr(cls, "default_neighbours", None) or ENGINE_NEIGHBOURS)[dim]
    return kname, neighbours, (d["av"] if av is None else av)


def table(schemes, dims=(1, 2, 3)) -> list:
    """Rows (scheme, dim, kernel, neighbours, viscosity) of the defaults, for docs and tests."""
    rows = []
    for s in schemes:
        for dim in dims:
            d = defaults(s, dim)
            av = d["av"]
            _, cls = _flags(s)
            if not getattr(cls, "uses_viscosity", True):
                visc = "none (the Riemann solver dissipates)"
            elif getattr(cls, "viscosity_text", {}).get(dim):
                visc = cls.viscosity_text[dim]
            elif not getattr(cls, "adaptive_h", True):
                visc = "its own (constant alpha = 1, beta = 2 on its edges)"
            elif av.get("switch"):
                visc = f"{av['switch']} switch" + (" x Balsara" if av.get("balsara") else "")
            else:
                visc = "constant alpha = 1, beta = 2"
            rows.append({"scheme": _flags(s)[0], "dim": dim, "kernel": d["kernel"],
                         "neighbours": d["neighbours"], "viscosity": visc, "source": d["source"]})
    return rows
