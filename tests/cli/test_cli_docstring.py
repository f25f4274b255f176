"""The CLI's module docstring documents every subcommand the parser has, and nothing else."""
from __future__ import annotations

import argparse
import re

import ocp.cli as cli


def _subcommands() -> set[str]:
    parser = cli._parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(sub.choices)


def test_docstring_lists_every_subcommand():
    commands = _subcommands()
    assert {"solve", "compare", "simulate", "animate", "validate", "schema", "plot"} <= commands
    doc = cli.__doc__
    first = {w.strip() for w in doc.splitlines()[0].strip("`. ").removeprefix("ocp ").split("/")}
    bullets = set(re.findall(r"^- ``(\w+)``:", doc, flags=re.M))
    assert first == commands, first ^ commands
    assert bullets == commands, bullets ^ commands
