"""Readers of the package's own source and command line, shared by the registry tests: which
choices a flag offers, and where a module compares a string of a registry (a method's or a
solver's name) instead of asking the registry."""
from __future__ import annotations

import argparse
import ast


def flag_choices(parser: argparse.ArgumentParser, flag: str) -> dict[str, tuple]:
    """The choices of ``flag`` in every subcommand that has it, by subcommand."""
    out = {}
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for cmd, sub in subs.choices.items():
        for action in sub._actions:
            if flag in action.option_strings:
                out[cmd] = tuple(action.choices)
    return out


def _compares(node: ast.Compare, names: set[str], in_literals: bool) -> bool:
    if not in_literals and not any(isinstance(op, (ast.Eq, ast.NotEq)) for op in node.ops):
        return False
    for operand in [node.left, *node.comparators]:
        items = operand.elts if in_literals and isinstance(operand, (ast.Tuple, ast.List, ast.Set)) else [operand]
        if any(isinstance(e, ast.Constant) and e.value in names for e in items):
            return True
    return False


def string_comparisons(source: str, names: set[str], in_literals: bool = True) -> list[int]:
    """Lines of ``source`` that compare a string in ``names``: with ``==`` or ``!=``, and with
    ``in_literals`` also ``in`` a literal tuple, list or set.  A tuple of names that is not
    compared (a label) does not count."""
    return [n.lineno for n in ast.walk(ast.parse(source))
            if isinstance(n, ast.Compare) and _compares(n, names, in_literals)]
