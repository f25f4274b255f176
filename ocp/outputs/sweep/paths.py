"""Setting numeric leaves of spec data: every variant of a sweep starts from the same data.

The path syntax and the reading of a leaf are :mod:`ocp.spec.leaves`' (shared with the parameters of
:mod:`ocp.spec.parameters`); setting a leaf returns a new mapping and leaves the input untouched.
"""
from __future__ import annotations

import copy

from ocp.spec.leaves import get_leaf, holder, leaf_value, parse_path

__all__ = ["parse_path", "get_leaf", "leaf_value", "set_leaf", "without_leaves"]


def set_leaf(data: dict, path: str, value: float) -> dict:
    """A deep copy of ``data`` with the number at ``path`` replaced by ``value``.

    An integer leaf stays an integer when ``value`` is integral (an interval count), else the
    leaf becomes a float.
    """
    get_leaf(data, path)  # checks the path and the leaf
    tokens = parse_path(path)
    out = copy.deepcopy(data)
    box = holder(out, tokens, path)
    was_int = isinstance(box[tokens[-1]], int)
    box[tokens[-1]] = int(value) if was_int and float(value).is_integer() else float(value)
    return out


def without_leaves(data: dict, paths) -> dict:
    """``data`` with the leaves at ``paths`` replaced by a marker: what the structure hash reads."""
    out = copy.deepcopy(data)
    for path in paths:
        tokens = parse_path(path)
        holder(out, tokens, path)[tokens[-1]] = "<swept>"
    return out
