"""benchmarks/RESULTS.md is written section by section: each benchmark replaces its own.

``benchmarks/run.py`` rewrites the file from its report and keeps the sections of :data:`KEPT`
(:func:`keep_sections`): those of ``sweep.py`` and ``cli_overhead.py``, and the hand-kept
"Measurements behind the code's choices", which no script measures again.
"""
from __future__ import annotations

import re
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "RESULTS.md"


def write_section(section: str, text: str, path: Path = RESULTS) -> None:
    """Replace the section headed ``section`` (a ``## …`` line) with ``text``, or append it;
    the rest of the file stays as it is."""
    old = path.read_text(encoding="utf-8") if path.is_file() else "# Benchmarks\n"
    pattern = re.compile(rf"^{re.escape(section)}\n.*?(?=^## |\Z)", re.S | re.M)
    new = pattern.sub(lambda _: text, old) if pattern.search(old) else old.rstrip("\n") + "\n\n" + text
    path.write_text(new, encoding="utf-8")



#: Sections other scripts write (``sweep.py``, ``cli_overhead.py``, ``smoothness.py``, ``real_arms.py``) and the hand-kept one that
#: no script measures again: ``benchmarks/run.py`` keeps them as they are.
SWEEP = "## Sweeps: the problem built once per structure (issue 11)"
CLI_OVERHEAD = "## Command-line overhead (issue 23)"
MEASUREMENTS = "## Measurements behind the code's choices"
SMOOTHNESS = "## Smoothness of the nominals (issue 25)"
REAL_ARMS = "## Real arms against the Pinocchio floor (issue 22)"
KEPT = (SWEEP, CLI_OVERHEAD, MEASUREMENTS, SMOOTHNESS, REAL_ARMS)

_SECTION = re.compile(r"^## .*?(?=^## |\Z)", re.S | re.M)


def keep_sections(old: str, new: str, headings: tuple[str, ...] = KEPT) -> str:
    """``new`` followed by the sections of ``old`` headed by one of ``headings`` that ``new``
    lacks, in ``old``'s order."""
    have = {m.group(0).split("\n", 1)[0] for m in _SECTION.finditer(new)}
    kept = [m.group(0).rstrip("\n") for m in _SECTION.finditer(old)
            if m.group(0).split("\n", 1)[0] in headings and m.group(0).split("\n", 1)[0] not in have]
    return "\n\n".join([new.rstrip("\n"), *kept]) + "\n"
