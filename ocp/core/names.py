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

The spec's own ``name`` is free text (it titles results), but only printable text:
:func:`check_spec_name` refuses control, format (bidirectional overrides) and separator
characters and caps its length.  :func:`printable` escapes such characters in anything else
that came from input (file paths, messages) before it is printed.
"""
from __future__ import annotations

import re
import unicodedata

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


# ------------------------------------------------------------------ the spec's own name and printed text

#: Longest spec ``name`` accepted (it titles the plots, the animation and every printed line).
MAX_SPEC_NAME = 200
#: Unicode categories that are not shown as themselves: controls (ESC, CR, ...), format
#: characters (the bidirectional overrides U+202A-U+202E, U+2066-U+2069, zero-width ones) and
#: the line and paragraph separators.
HIDDEN_CATEGORIES = ("Cc", "Cf", "Zl", "Zp")


_SHORT = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def _hidden(ch: str) -> bool:
    return unicodedata.category(ch) in HIDDEN_CATEGORIES


def check_spec_name(name: str) -> str:
    """``name`` itself if it is a spec name: 1 to :data:`MAX_SPEC_NAME` printable characters.

    The spec's ``name`` is free text, but it reaches the terminal, plot titles and the
    animation page, so a control or bidirectional-override character in it (which would move
    the cursor, rewrite a line or reverse the text that follows) is refused; ValueError names
    the first one and its position.
    """
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"expected a non-empty name, got {name!r}")
    if len(name) > MAX_SPEC_NAME:
        raise ValueError(f"expected a name of at most {MAX_SPEC_NAME} characters, got {len(name)}")
    for i, ch in enumerate(name):
        if _hidden(ch):
            raise ValueError(f"expected printable characters only, got {printable(ch)} "
                             f"({unicodedata.name(ch, 'a control character')}) at position {i}")
    return name


def printable(text) -> str:
    """``text`` (``str()`` of any object) with every control, format and line-separator character
    escaped (``\\x1b``, ``\\r``, ``\\u202e``), so that what came from input is shown as it is
    and cannot act on the terminal; everything else, non-ASCII letters included, is kept."""
    text = str(text)
    if not any(_hidden(ch) for ch in text):
        return text
    out = []
    for ch in text:
        if not _hidden(ch):
            out.append(ch)
        elif ch in _SHORT:
            out.append(_SHORT[ch])
        elif ord(ch) < 0x100:
            out.append(f"\\x{ord(ch):02x}")
        else:
            out.append(f"\\u{ord(ch):04x}" if ord(ch) < 0x10000 else f"\\U{ord(ch):08x}")
    return "".join(out)
