"""Failures as data: the errors and warnings a run raises, with the numbers that name them.

* :class:`Breakdown` (a ``ValueError``): a run that cannot go on -- a negative internal energy,
  a particle outside a non-periodic box, a smoothing length that cannot be solved for, a time
  step that collapses.  It carries the time, the particle and the quantity, so a study records
  a failed case from the attributes (``as_record()``), never by parsing the message.
* :class:`ConvergenceWarning` (a ``RuntimeWarning``): an iterative solve stopped above its
  tolerance (legal but doubtful); :class:`ConvergenceError` (a :class:`Breakdown`): it stopped
  above the hard threshold, where its answer is wrong, not merely inexact.

Both error classes pickle with their attributes (a study's worker processes send them back).
"""
from __future__ import annotations

import warnings

import numbers

__all__ = ["Breakdown", "ConvergenceError", "ConvergenceWarning", "warn_convergence",
           "check_maxiter"]


class Breakdown(ValueError):
    """A run that broke down, with where and why as attributes.

    Parameters
    ----------
    message : str
        The sentence a user reads: what went wrong, the numbers, and the fix.
    t : float, optional
        The simulated time of the state that failed.
    particle : int, optional
        The first offending particle (None when the failure is global, e.g. a time step).
    quantity : str, optional
        What failed: ``"u"``, ``"x"``, ``"H"``, ``"Z/y"``, ``"V"``, ``"dt"``, ``"residual"``, ...
    value : float, optional
        The offending value.
    """

    def __init__(self, message, *, t=None, particle=None, quantity=None, value=None):
        super().__init__(message)
        self.t = None if t is None else float(t)
        self.particle = None if particle is None else int(particle)
        self.quantity = quantity
        self.value = value

    def __reduce__(self):
        return (_rebuild, (type(self), str(self), self.t, self.particle, self.quantity,
                           self.value))

    def as_record(self) -> dict:
        """``{"error", "t_fail", "particle", "quantity"}``: the one encoding of a failed case."""
        return {"error": f"{type(self).__name__}: {self}", "t_fail": self.t,
                "particle": self.particle, "quantity": self.quantity}


class ConvergenceError(Breakdown):
    """An iterative solve ended above its hard threshold (its answer would be wrong)."""


class ConvergenceWarning(RuntimeWarning):
    """An iterative solve stopped above its tolerance (the message names the solve, the
    residual and the step)."""


def check_maxiter(maxiter, who="maxiter"):
    """An iteration cap as an int >= 1, else a ValueError naming it (``who``).

    A cap of 0 or -5 let efg's CG return its zero start (zero forces: Sod never moved) and 2.5
    was truncated silently; both are refused where the option enters."""
    if isinstance(maxiter, bool) or not isinstance(maxiter, numbers.Integral) or maxiter < 1:
        raise ValueError(f"{who}={maxiter!r} must be an integer >= 1 (an iteration cap); fewer "
                         "iterations leave the solve unconverged")
    return int(maxiter)


def warn_convergence(sim, key, template, value, where, stacklevel=3):
    """One :class:`ConvergenceWarning` per solve and run, kept up to date in ``sim.warnings``.

    An unconverged solve usually stays unconverged for many steps: the first occurrence is
    warned (``warnings.warn``) with its residual and step, and the run's list of warnings
    (``sim.warnings``, the ``info["warnings"]`` of :func:`meshless.hydro.run`) holds one line
    per ``key``, rewritten at every occurrence with the count and the worst residual.

    Parameters
    ----------
    sim : object with a ``warnings`` list (``meshless.hydro.integrate.Simulation``)
    key : str, the solve (e.g. ``"ydisph relaxation"``)
    template : str with the fields ``{res}`` (first residual), ``{first}`` (first step),
        ``{count}`` (occurrences) and ``{worst}`` (largest residual)
    value : float, this occurrence's residual
    where : str, this occurrence's step and time
    """
    book = sim.__dict__.setdefault("_convergence", {})
    rec = book.get(key)
    if rec is None:
        rec = book[key] = {"first": where, "res": value, "count": 0, "worst": value,
                           "index": None}
    rec["count"] += 1
    if not value <= rec["worst"]:
        rec["worst"] = value
    text = template.format(res=rec["res"], first=rec["first"], count=rec["count"],
                           worst=rec["worst"])
    if rec["index"] is None:
        sim.warnings.append(text)
        rec["index"] = len(sim.warnings) - 1
        warnings.warn(ConvergenceWarning(text), stacklevel=stacklevel)
    else:
        sim.warnings[rec["index"]] = text


def _rebuild(cls, message, t, particle, quantity, value):
    return cls(message, t=t, particle=particle, quantity=quantity, value=value)
