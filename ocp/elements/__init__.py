"""The elastic elements: one module per ``kind`` of the spec's ``elastic:`` section, and their registry.

Every public module of this package except :mod:`ocp.elements.base` defines one element: a
subclass of :class:`~ocp.elements.base.Element` whose ``kind`` field is a literal.  The
registry finds the modules by listing the package (in alphabetical order), so adding an element
is adding its module (docs/elements.md); :data:`Elastic` is the spec's ``elastic:`` union of
them, discriminated by ``kind``.  Nothing outside this package compares a kind: the spec, the
model and the outputs call the element's methods (``tests/elements/test_elements.py`` scans for it).
"""
from __future__ import annotations

import importlib
import pkgutil
import typing
from typing import Annotated, Union

from pydantic import Field

from ocp.elements.base import Element, Leaf, Nodes

__all__ = ["KINDS", "Elastic", "Element", "Leaf", "Nodes", "element"]


def _kind(cls: type) -> str:
    (kind,) = typing.get_args(cls.model_fields["kind"].annotation)
    return kind


def _discover() -> dict[str, type[Element]]:
    kinds = {}
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_") or info.name == "base":
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        found = [c for c in vars(module).values() if isinstance(c, type) and issubclass(c, Element)
                 and c.__module__ == module.__name__ and "kind" in c.model_fields]
        if len(found) != 1:
            raise ImportError(f"{module.__name__}: expected one element (an Element with a kind literal), "
                              f"found {[c.__name__ for c in found]}")
        kind = _kind(found[0])
        if kind in kinds:
            raise ImportError(f"{module.__name__}: kind {kind!r} is already {kinds[kind].__module__}'s")
        kinds[kind] = found[0]
    return kinds


#: The elements by kind, in the modules' alphabetical order.
KINDS: dict[str, type[Element]] = _discover()

#: The spec's ``elastic:`` section: one of the elements, by its ``kind``.
Elastic = Annotated[Union[tuple(KINDS.values())], Field(discriminator="kind")]


def element(kind: str) -> type[Element]:
    """The element class of ``kind`` (KeyError naming the kinds for another)."""
    try:
        return KINDS[kind]
    except KeyError:
        raise KeyError(f"elastic kind {kind!r}: expected one of {list(KINDS)}") from None
