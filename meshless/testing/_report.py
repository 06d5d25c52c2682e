"""The one failure format of :mod:`meshless.testing` (numpy.testing's style: a title line, then
the measured value, the bound and what to try, one per line)."""
from __future__ import annotations

__all__ = ["fail", "fmt"]


def fmt(v) -> str:
    """A number as the messages print it (4 significant digits; ints and strings as they are)."""
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return str(v)
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if float(f).is_integer() and abs(f) < 1e6:
        return str(int(f)) if isinstance(v, int) else f"{f:g}"
    return f"{f:.4g}"


def fail(title, measured, bound, hint, **details):
    """Raise ``AssertionError`` with the house message::

        <title>
         measured: <measured>
         bound:    <bound>
         <detail>: <value>          (one line per keyword, in order)
         try:      <hint>
    """
    lines = [title, f" measured: {measured}", f" bound:    {bound}"]
    for k, v in details.items():
        lines.append(f" {k.replace('_', ' ')}: {v}")
    lines.append(f" try:      {hint}")
    raise AssertionError("\n".join(lines))
