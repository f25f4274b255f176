"""Numeric-leaf paths on spec data: ``object.mass``, ``elastic.connections[1].stiffness``.

A path is a dotted list of keys with ``[i]`` list indices, the same syntax the spec errors use
for their YAML paths (``phases[2].trajectory.z.amplitude``).  It addresses one number in the
parsed YAML (a mapping).  The sweeps (:mod:`ocp.outputs.sweep.paths`) set such leaves; the parameters
(:mod:`ocp.spec.parameters`) make them CasADi symbols of the model.
"""
from __future__ import annotations

import re

from ocp.errors import SpecError

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_\-]*)|\[(\d+)\]|(\.)")


def parse_path(path: str) -> tuple[str | int, ...]:
    """Split ``a.b[1].c`` into ``("a", "b", 1, "c")``.

    Raises
    ------
    SpecError
        Named ``path``, when it is not keys joined by dots with ``[i]`` indices.
    """
    if not isinstance(path, str) or not path:
        raise SpecError(str(path), "expected a path like object.mass or elastic.connections[1].stiffness")
    out, pos, dot_ok, need_key = [], 0, False, True
    while pos < len(path):
        m = _TOKEN.match(path, pos)
        if m is None:
            break
        key, index, dot = m.groups()
        if dot:
            if not dot_ok:
                break
            dot_ok, need_key = False, True
        elif key is not None:
            if not need_key:
                break
            out.append(key)
            dot_ok, need_key = True, False
        else:
            if not out or need_key:
                break
            out.append(int(index))
            dot_ok = True
        pos = m.end()
    if pos != len(path) or need_key or not out:
        raise SpecError(path, "expected keys joined by dots with [i] list indices "
                        "(e.g. elastic.connections[1].stiffness)")
    return tuple(out)


def holder(data, tokens: tuple, path: str):
    """The container (mapping or list) holding the last token of ``tokens``, checked step by step."""
    node, where = data, ""
    for tok in tokens[:-1]:
        node, where = _step(node, tok, where, path), _join(where, tok)
    _step(node, tokens[-1], where, path)
    return node


def _join(where: str, tok) -> str:
    return f"{where}[{tok}]" if isinstance(tok, int) else (f"{where}.{tok}" if where else tok)


def _step(node, tok, where: str, path: str):
    if isinstance(tok, int):
        if not isinstance(node, list):
            raise SpecError(path, f"{where or '<root>'} is not a list, so [{tok}] names nothing")
        if not 0 <= tok < len(node):
            raise SpecError(path, f"{where} has {len(node)} entries, so [{tok}] names nothing")
        return node[tok]
    if not isinstance(node, dict):
        raise SpecError(path, f"{where or '<root>'} is not a mapping, so .{tok} names nothing")
    if tok not in node:
        keys = ", ".join(sorted(map(str, node))) or "none"
        raise SpecError(path, f"{_join(where, tok)} is not in the spec (keys here: {keys})")
    return node[tok]


def get_leaf(data: dict, path: str) -> float:
    """The number at ``path`` in ``data``, as a float (see :func:`leaf_value`)."""
    return float(leaf_value(data, path))


def leaf_value(data: dict, path: str) -> int | float:
    """The number at ``path`` in ``data``, as stored (an integer leaf stays an integer).

    Raises
    ------
    SpecError
        Named ``path``: a missing key or index, or a value that is not a number (a boolean,
        a string, a mapping or a list is not a numeric leaf).
    """
    tokens = parse_path(path)
    value = holder(data, tokens, path)[tokens[-1]]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = type(value).__name__ if value is not None else "nothing"
        raise SpecError(path, f"expected a numeric leaf of the spec, got {kind} "
                        f"({str(value)[:40]!r})")
    return value
