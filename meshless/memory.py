"""Memory before allocation: what the machine has, and the refusal of a run that would not fit.

``meshless run sod --n 1000000000`` used to die of a MemoryError after 42 s and
``noh --dim 3 --n 2000`` asked for 931 GiB (issue 17).  The particle count of every problem is
known before it is built (:func:`meshless.problems.particle_count`); this module turns a count
into bytes for the problem's own arrays (:func:`problem_bytes`) and compares an estimate with
the memory the machine has (:func:`available`, ``/proc/meminfo`` MemAvailable) or with a limit
the user gives (``max_memory``, ``meshless run --max-memory 4G``).  The per-scheme estimate of
a whole run is :mod:`meshless.hydro.memory`.
"""
from __future__ import annotations

import math
import re

__all__ = ["available", "check", "parse_size", "fmt", "problem_bytes", "MemoryEstimateError"]


#: a process-wide limit in bytes used when a check is given no ``max_memory`` (``meshless run
#: --max-memory`` sets it, so the problem builder honours it too); None: MemAvailable
LIMIT = None


class MemoryEstimateError(ValueError):
    """A run or problem refused before allocation: its estimated memory exceeds the limit.

    Attributes ``count`` (particles), ``estimate`` and ``limit`` (bytes)."""

    def __init__(self, message, count=None, estimate=None, limit=None):
        super().__init__(message)
        self.count, self.estimate, self.limit = count, estimate, limit


def available(meminfo="/proc/meminfo"):
    """Bytes the machine can give without swapping (MemAvailable), or None when unknown."""
    try:
        with open(meminfo) as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


_UNITS = {"": 1, "b": 1, "k": 2 ** 10, "kb": 10 ** 3, "kib": 2 ** 10, "m": 2 ** 20,
          "mb": 10 ** 6, "mib": 2 ** 20, "g": 2 ** 30, "gb": 10 ** 9, "gib": 2 ** 30,
          "t": 2 ** 40, "tb": 10 ** 12, "tib": 2 ** 40}


def parse_size(text):
    """``"4G"``, ``"512MiB"``, ``"2e9"`` -> bytes (K/M/G/T and KiB.. are powers of 2, kB.. of 10)."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        val, unit = float(text), ""
    else:
        m = re.fullmatch(r"\s*([0-9.]+(?:e[+-]?[0-9]+)?)\s*([a-zA-Z]*)\s*", str(text))
        if not m or m.group(2).lower() not in _UNITS:
            raise ValueError(f"memory size {text!r}: give bytes or a number with a unit, e.g. "
                             "4G, 512M, 2.5GB")
        val, unit = float(m.group(1)), m.group(2).lower()
    b = val * _UNITS[unit]
    if not (math.isfinite(b) and b > 0):
        raise ValueError(f"memory size {text!r} must be positive and finite")
    return int(b)


def fmt(nbytes) -> str:
    """Bytes in binary units, e.g. ``931 GiB``."""
    b = float(nbytes)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.3g} {unit}"
        b /= 1024
    return f"{b:.3g} PiB"


#: bytes per particle per float column the builders hold at their peak: x and v (dim columns
#: each), m, u, rho, the nominal p, and the lattice temporaries (meshgrid, masks, a copy on
#: concatenation) -- about three copies of each column
_BUILD_COPIES = 3


def problem_bytes(count, dim) -> int:
    """Peak bytes of building a problem of ``count`` particles in ``dim`` dimensions."""
    cols = 2 * int(dim) + 4
    return int(count) * cols * 8 * _BUILD_COPIES


def check(estimate, count, what, max_memory=None, fix=None, n=None, dim=None, base=0):
    """Refuse (:class:`MemoryEstimateError`, a ValueError) when ``estimate`` bytes exceed
    ``max_memory`` (bytes or a size string) or, without one, the available memory.

    The message names ``what``, the particle count, the estimate, the limit and the fix (the n
    that fits, from ``n`` and ``dim``, with ``base`` bytes independent of n).
    Unknown available memory (no /proc/meminfo) and no ``max_memory``: nothing is refused.
    """
    if max_memory is None and LIMIT is not None:
        max_memory = LIMIT
    if max_memory is not None:
        limit, source = parse_size(max_memory), "the limit max_memory (--max-memory)"
    else:
        limit, source = available(), "the available memory (MemAvailable)"
    if limit is None or estimate <= limit:
        return
    if fix is None and limit <= base:
        fix = (f"the limit is below the {fmt(base)} that the interpreter and the compiled kernels "
               "take before any particle: raise --max-memory / max_memory")
    elif fix is None:
        fit = ""
        if n and dim:
            ratio = (limit - base) / max(estimate - base, 1)
            fit = f" to about n={max(1, int(n * ratio ** (1.0 / dim)))}"
        fix = (f"lower n{fit} (the count grows as n^{dim or 'dim'}), or raise --max-memory / "
               "max_memory if the estimate is too pessimistic for this machine")
    raise MemoryEstimateError(f"{what} has {count:,} particles and needs about {fmt(estimate)}, "
                              f"more than {source} of {fmt(limit)}: {fix}",
                              count=count, estimate=estimate, limit=limit)


def default_dim(problem):
    """The dimension a problem is built in when none is given (for the estimate)."""
    return 2 if problem in ("square", "kh", "gresho", "shear", "hydrostatic",
                            "free_surface") else 1
