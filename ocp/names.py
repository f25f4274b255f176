"""The one rule for the names a spec gives: nodes, contacts, arms, joints and phases.

Names become CSV column names (``Y.<node>.<coord>``, ``q.<arm>.<joint>``), keys of result
files, CasADi function and constraint names (``torque_limit[phase=…, arm=…, joint=…]``) and
plot labels.  A name is an identifier: an ASCII letter first, then ASCII letters, digits and
underscores, at most 64 characters, and it does not end in an underscore.

Why these limits:

- no ``.``: columns are ``<kind>.<name>.<coord>`` and are selected by the prefix
  ``<kind>.<name>.``; with dots excluded no name's columns can be a prefix of another name's
  (``a`` next to ``a.z`` would make ``Y.a.z`` ambiguous);
- no ``,``, quotes, spaces, control characters or non-ASCII letters: they break CSV headers,
  shell use and CasADi's identifiers;
- no trailing ``_``: CasADi names are built by joining parts with ``_``, so ``arm_`` + ``_x``
  would collide with ``arm`` + ``__x``;
- no path separators or ``..``: names never reach the file system, and this keeps it so.
"""
from __future__ import annotations

import re

MAX_NAME = 64
NAME_RULE = ("an identifier: an ASCII letter first, then ASCII letters, digits or '_', not ending in '_', "
             f"at most {MAX_NAME} characters")
_NAME = re.compile(r"[A-Za-z](?:[A-Za-z0-9_]*[A-Za-z0-9])?")


def is_name(name) -> bool:
    """Whether ``name`` follows the name rule."""
    return isinstance(name, str) and len(name) <= MAX_NAME and _NAME.fullmatch(name) is not None


def check_name(name: str) -> str:
    """``name`` itself if it follows the rule, else ValueError giving the name and the rule."""
    if not is_name(name):
        raise ValueError(f"expected a name that is {NAME_RULE}, got {name!r}")
    return name
