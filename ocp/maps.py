"""CasADi maps made once per Function and sample count.

``fn.map(n)`` is a new Function whose making costs O(n) (about 0.5 µs per sample): sampling
with the same Function on the same number of samples again (every variant of a sweep samples
the same output grid, a nominal samples it for its columns and again for its checks) should
make the map once.  CasADi keeps a Function's maps only while something holds them; this
module holds the most recent ones (and their Functions, so an id is never reused under it).
"""
from __future__ import annotations

from collections import OrderedDict

import casadi as ca

__all__ = ["mapped"]

KEPT = 64
_MAPS: "OrderedDict[tuple[int, int], tuple[ca.Function, ca.Function]]" = OrderedDict()


def mapped(fn: ca.Function, n: int) -> ca.Function:
    """``fn.map(n, "serial")``, made once while it is among the :data:`KEPT` most recent."""
    key = (id(fn), int(n))
    hit = _MAPS.get(key)
    if hit is not None and hit[0] is fn:
        _MAPS.move_to_end(key)
        return hit[1]
    out = fn.map(int(n), "serial")
    _MAPS[key] = (fn, out)
    while len(_MAPS) > KEPT:
        _MAPS.popitem(last=False)
    return out
