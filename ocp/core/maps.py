"""CasADi maps made once per Function and sample count.

``fn.map(n)`` is a new Function whose making costs O(n): sampling with the same Function on the same
number of samples again (every variant of a sweep samples the same output grid, a nominal samples it
for its columns and again for its checks) should make the map once.  CasADi keeps a Function's maps
only while something holds them; this module holds the most recent ones (and their Functions, so an
id is never reused under it).

:func:`evaluate` calls such a map on numpy arrays through a CasADi buffer (``Function.buffer``):
CasADi reads the arguments and writes the results in place, where a plain call converts every
argument to a DM and every result back through a Python list (on a long output grid that
conversion costs as much as the evaluation: benchmarks/RESULTS.md, "Measurements behind the
code's choices").
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.core import caches

__all__ = ["evaluate", "mapped"]

KEPT = 64
_MAPS = caches.cache("maps", KEPT)  # (id of fn, n) -> (fn, its map): fn held so that its id is not reused


def mapped(fn: ca.Function, n: int) -> ca.Function:
    """``fn.map(n, "serial")``, made once while it is among the :data:`KEPT` most recent."""
    key = (id(fn), int(n))
    hit = _MAPS.get(key)
    if hit is not None and hit[0] is fn:
        return hit[1]
    out = fn.map(int(n), "serial")
    _MAPS.put(key, (fn, out))
    return out


def evaluate(fn: ca.Function, n: int, *args) -> list[np.ndarray]:
    """The results of ``mapped(fn, n)(*args)`` as dense numpy arrays, one per output.

    Each argument is an array of the map's input shape (``fn``'s rows, ``n`` times its columns
    side by side), or of ``fn``'s own input shape, which stands for every sample (as the map
    takes it); a 1-D array is a column.  Each result has the map's output shape, as
    ``numpy.asarray`` of the DM the plain call returns.
    """
    F = mapped(fn, n)
    buf, trigger = F.buffer()
    keep = []  # the arrays CasADi reads and writes must live until the trigger
    for k, a in enumerate(args):
        a = np.asarray(a, dtype=float)
        a = a.reshape(-1, 1) if a.ndim < 2 else a
        sp = F.sparsity_in(k)
        if a.shape != sp.shape and a.shape == fn.sparsity_in(k).shape:
            a = np.tile(a, (1, int(n)))
        if a.shape != sp.shape or not sp.is_dense():
            raise ValueError(f"{fn.name()}: argument {k} has shape {a.shape}, the map of {n} takes {sp.shape} (dense)")
        if sp.nnz():
            x = np.asfortranarray(a).ravel(order="F")  # CasADi's nonzeros: column-major
            keep.append(x)
            buf.set_arg(k, memoryview(x))
    res = []
    for k in range(F.n_out()):
        r = np.empty(F.nnz_out(k))
        buf.set_res(k, memoryview(r))
        res.append(r)
    trigger()
    out = []
    for k, r in enumerate(res):
        sp = F.sparsity_out(k)
        if sp.is_dense():
            dense = r
        else:
            dense = np.zeros(sp.numel())
            dense[np.asarray(sp.find(), dtype=np.int64)] = r
        out.append(dense.reshape(sp.shape, order="F"))
    return out
