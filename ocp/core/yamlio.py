"""A strict YAML reader for spec files: YAML 1.2 scalars, no duplicate keys, no aliases.

PyYAML implements YAML 1.1, where ``yes``/``no``/``on``/``off`` are booleans, ``1:30`` is the
sexagesimal number 90, ``0123`` is octal and a repeated key silently replaces the first one.
A spec read that way can mean something else than it says, so this reader:

- resolves plain scalars by the YAML 1.2 core schema: ``true``/``false`` (any case form YAML
  allows) are booleans, decimal integers and floats (``1e3`` included) are numbers,
  ``.inf``/``.nan`` are floats (which the spec models then refuse), everything else is a string
  (``yes``, ``on``, ``1:30``, ``0123``, ``2024-01-01``);
- refuses a key that repeats in one mapping, naming its YAML path and both lines;
- refuses anchors and aliases (``&a``/``*a``, a "billion laughs" expands exponentially) and
  ``<<`` merge keys;
- refuses nesting deeper than :data:`MAX_DEPTH` before composing, so that no recursion can
  overflow (a spec nests about eight levels deep), and more than :data:`MAX_NODES` nodes, so
  that reading a spec takes seconds, not minutes;
- refuses an integer of more than :data:`MAX_INT_DIGITS` digits, naming its YAML path (Python
  refuses to convert one of thousands of digits at all, and a float's range ends at 309);
- reads at most :data:`MAX_SPEC_BYTES` bytes of UTF-8, with libyaml's C parser where installed.

Every problem is a :class:`~ocp.errors.SpecError`.
"""
from __future__ import annotations

import re
from pathlib import Path

import yaml

from ocp.errors import SpecError
from ocp.core.input_files import decode, read_bytes

#: Largest spec file read, bytes.
MAX_SPEC_BYTES = 8 * 1024 * 1024
#: Most nodes (scalars, mappings, lists) in a spec.  PyYAML resolves every scalar in Python, so
#: time and memory grow with the nodes; this many still read in seconds (benchmarks/RESULTS.md,
#: "Measurements behind the code's choices"), and a condensed FEM stiffness over 80 spatial
#: nodes (480×480 numbers) has 230 000.
MAX_NODES = 250_000
#: Deepest nesting of mappings and lists accepted.
MAX_DEPTH = 64
#: Most digits of an integer in a spec (a float ends near 1.8e308, 309 digits).
MAX_INT_DIGITS = 400
_INT_TAG = "tag:yaml.org,2002:int"

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_KEEP = {"tag:yaml.org,2002:null", "tag:yaml.org,2002:yaml"}


class StrictLoader(_Base):
    """SafeLoader (libyaml's where available) with YAML 1.2 core-schema implicit types."""

    yaml_implicit_resolvers = {
        first: [(tag, rx) for tag, rx in pairs if tag in _KEEP]
        for first, pairs in _Base.yaml_implicit_resolvers.items()
    }


#: A finite number as YAML 1.2 writes it: a decimal integer, or a float with a dot or an exponent.
NUMBER = re.compile(r"[-+]?(?:(?:0|[1-9][0-9]*)|(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|[0-9]+[eE][-+]?[0-9]+)")

StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF"))
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^[-+]?(?:0|[1-9][0-9]*)$"), list("-+0123456789"))
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^(?:[-+]?(?:(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?|[0-9]+[eE][-+]?[0-9]+)"
               r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
    list("-+0123456789."))


def _check_depth(text: str, where: str) -> None:
    """Refuse deep nesting, too many nodes and aliases from the event stream, before composing
    (the parser keeps no call stack; the composer and the constructor recurse)."""
    depth = nodes = 0
    try:
        for event in yaml.parse(text, Loader=StrictLoader):
            if isinstance(event, (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                nodes += 1
                if nodes > MAX_NODES:
                    line = event.start_mark.line + 1 if event.start_mark else "?"
                    raise SpecError("<file>", f"expected at most {MAX_NODES:,} values, mappings and lists in a spec, "
                                              f"{where} has more (line {line})")
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    line = event.start_mark.line + 1 if event.start_mark else "?"
                    raise SpecError("<file>", f"expected at most {MAX_DEPTH} levels of nesting, {where} nests deeper (line {line})")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
            elif isinstance(event, yaml.AliasEvent):
                line = event.start_mark.line + 1 if event.start_mark else "?"
                raise SpecError("<file>", f"anchors and aliases (&name, *name) are not supported, {where} uses *{event.anchor} (line {line})")
    except yaml.YAMLError as err:
        raise SpecError("<file>", f"expected a valid YAML file, {where} is not: {err}") from None


def _check_integer(node: yaml.ScalarNode, path: str) -> None:
    """An integer scalar of at most :data:`MAX_INT_DIGITS` digits."""
    if node.tag == _INT_TAG and len(node.value.lstrip("+-")) > MAX_INT_DIGITS:
        raise SpecError(path or "<root>", f"expected a number of at most {MAX_INT_DIGITS} digits, got an integer "
                                          f"of {len(node.value.lstrip('+-')):,} digits (line {node.start_mark.line + 1})")


def _check_keys(root: yaml.Node) -> None:
    """Duplicate and non-scalar keys, with the YAML path of the mapping that holds them, and
    integers too long to convert."""
    stack = [(root, "")]
    while stack:
        node, path = stack.pop()
        if isinstance(node, yaml.ScalarNode):
            _check_integer(node, path)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((child, f"{path}[{i}]") for i, child in enumerate(node.value))
        elif isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            for key, value in node.value:
                if not isinstance(key, yaml.ScalarNode):
                    raise SpecError(path or "<root>", f"expected plain keys, got a {key.id} as a key (line {key.start_mark.line + 1})")
                sub = f"{path}.{key.value}" if path else key.value
                _check_integer(key, sub)
                if key.value == "<<" and key.tag == "tag:yaml.org,2002:merge":
                    raise SpecError(sub, "merge keys (<<) are not supported")
                line = key.start_mark.line + 1
                if key.value in seen:
                    raise SpecError(sub, f"duplicate key {key.value!r} (lines {seen[key.value]} and {line}); "
                                         "YAML would silently keep the last one")
                seen[key.value] = line
                stack.append((value, sub))


def loads(text: str, where: str = "the spec") -> object:
    """Parse YAML text strictly (see the module docstring); ``where`` names it in messages."""
    _check_depth(text, where)
    loader = StrictLoader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        _check_keys(root)
        return loader.construct_document(root)
    except yaml.YAMLError as err:
        raise SpecError("<file>", f"expected a valid YAML file, {where} is not: {err}") from None
    except SpecError:
        raise
    except ValueError as err:  # a scalar the constructor cannot convert (after the checks above: none known)
        raise SpecError("<file>", f"expected values YAML can convert, {where} has one that is not: {err}") from None
    finally:
        loader.dispose()


def load_file(path: str | Path) -> object:
    """Read and parse a spec file: a regular UTF-8 file of at most :data:`MAX_SPEC_BYTES`."""
    data = read_bytes(path, "<file>", "spec file", MAX_SPEC_BYTES)
    text = decode(data, path, "<file>", "spec file").removeprefix("\ufeff")
    return loads(text, repr(str(path)))
