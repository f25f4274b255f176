"""Loading a spec: the strict YAML file → validated, cross-checked :class:`Spec`.

Every problem with a spec raises :class:`ocp.errors.SpecError` whose message starts with the
YAML path (``phases[1].forces.arm2.z.end``) and says what was expected.  All checks run at load
time, in one pass, before any symbolic model is built: the models (:mod:`ocp.spec.model`, in
pydantic's strict mode), then the cross-field checks (:mod:`ocp.spec.checks`, including the
``collocation:`` section and the size budget).  Loading needs neither a method nor the compiled
bridge, except to check an arm's URDF.  See ``docs/spec.md`` for the schema in prose.
"""
from __future__ import annotations

import difflib
from pathlib import Path

from pydantic import ValidationError

from ocp.core import caches
from ocp.spec.checks import check_spec
from ocp.errors import SpecError
from ocp.spec.model import (  # noqa: F401 (re-exported)
    COORDS,
    POSITION_DIM,
    ROTATION_DIM,
    ArmSpec,
    CollocationSpec,
    ContactSpec,
    PhaseSpec,
    Space,
    Spec,
    as_array,
)
from ocp.core.profiles import Table
from ocp.core.yamlio import load_file

__all__ = ["Spec", "load", "parse", "with_collocation", "json_schema", "COORDS", "POSITION_DIM", "ROTATION_DIM",
           "as_array"]


@caches.memoize("spec.field_names", 1)
def _field_names() -> tuple[str, ...]:
    """Every key a spec file can use anywhere (for "did you mean")."""
    names, stack = set(), [Spec.model_json_schema()]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            names.update(node.get("properties", {}))
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return tuple(sorted(names))


def _unknown_key(key) -> str:
    near = difflib.get_close_matches(str(key), _field_names(), n=1, cutoff=0.7)
    return f"unknown key (did you mean {near[0]!r}?)" if near else "unknown key"


def _loc(loc, data, missing: bool = False) -> str:
    """The YAML path of a pydantic error location.

    pydantic puts union-branch tags (a profile's ``kind``, ``explicit`` for follower forces, ...)
    into ``loc``; they are not part of the YAML.  Walking the input alongside ``loc`` tells them
    apart from real keys, even when a user names a node like a tag.  Only a missing key is named
    although the input does not have it.
    """
    out, node = "", data
    for k, part in enumerate(loc):
        if isinstance(part, int) and isinstance(node, list) and 0 <= part < len(node):
            out, node = out + f"[{part}]", node[part]
        elif isinstance(node, dict) and part in node:
            out, node = out + ("." if out else "") + str(part), node[part]
        elif missing and k == len(loc) - 1 and isinstance(node, dict):
            out += ("." if out else "") + str(part)
        # anything else is a union tag: skip it
    return out


def _got(value) -> str:
    """`` (got …)`` for a scalar input, shortened; nothing for a mapping or a list."""
    if isinstance(value, (dict, list)) or value is None:
        return ""
    text = repr(value)
    return f" (got {text[:60]}…)" if len(text) > 60 else f" (got {text})"


def _message(e: dict) -> tuple[str, str]:
    """(what was expected, what was got) for one pydantic error."""
    got = e.get("input")
    msg, got_s = e["msg"].removeprefix("Value error, "), _got(got)
    if e["type"] == "extra_forbidden":
        msg = _unknown_key(e["loc"][-1])
    elif e["type"] in ("float_type", "int_type", "bool_type") and isinstance(got, (bool, str)):
        what = {"float_type": "a number", "int_type": "an integer", "bool_type": "true or false"}[e["type"]]
        msg = f"expected {what}, got {'a boolean' if isinstance(got, bool) else 'a string'}"
        if isinstance(got, str):
            msg += (" (yes/no/on/off are strings: write true or false)" if e["type"] == "bool_type" else
                    " (1:30, 0123, yes and dates are not numbers)")
    elif e["type"] == "missing":
        msg = "expected this key, it is missing"
    elif e["type"] == "union_tag_invalid":
        ctx = e["ctx"]
        msg, got_s = f"expected {ctx['discriminator'].strip(chr(39))} one of {ctx['expected_tags']}", f" (got {ctx['tag']!r})"
    elif e["type"] == "union_tag_not_found":
        msg = f"expected a key {e['ctx']['discriminator']} (which kind of entry this is)"
    return msg, got_s


def _from_validation(err: ValidationError, data) -> SpecError:
    """One SpecError for all of pydantic's errors: the first path named once, the alternatives a
    union tried at that path joined by "or", other paths after it."""
    by_path: dict[str, list[str]] = {}
    for e in err.errors():
        path = _loc(e["loc"], data, e["type"] == "missing") or "<root>"
        msg, got_s = _message(e)
        text = msg + got_s
        if text not in by_path.setdefault(path, []):
            by_path[path].append(text)
    (first, msgs), *others = by_path.items()
    return SpecError(first, "; ".join([" or ".join(msgs)] + [f"{p}: {' or '.join(m)}" for p, m in others]))


def parse(data: dict, base_dir: Path | str = ".", source: str = "") -> Spec:
    """Validate a spec given as a dict (already parsed YAML).

    Parameters
    ----------
    data : dict
        The spec, as YAML would give it.
    base_dir : path
        The folder that relative file names (URDF, tables) are relative to.
    source : str
        Where the spec came from (for messages and results).

    Raises
    ------
    SpecError
        The first problem, named by its YAML path.
    """
    if not isinstance(data, dict):
        raise SpecError("<root>", f"expected a mapping at the top level, got {type(data).__name__}")
    try:
        # strict: a boolean or a string is not a number (YAML's `mass: yes` / `mass: "25"`)
        spec = Spec.model_validate(data, strict=True)
    except ValidationError as err:
        raise _from_validation(err, data) from None
    spec._base_dir = Path(base_dir)
    spec._source = source
    _bind_tables(spec)
    check_spec(spec)
    return spec


def load(path: str | Path) -> Spec:
    """Read and validate a YAML spec file (see :mod:`ocp.core.yamlio` for what the reader refuses)."""
    path = Path(path)
    data = load_file(path)
    if data is None:
        raise SpecError("<root>", f"expected a mapping at the top level, {str(path)!r} is empty")
    return parse(data, path.parent, str(path))


def with_collocation(spec: Spec, **overrides) -> Spec:
    """The spec with ``collocation:`` entries replaced by ``overrides``, validated again as a whole.

    ``solver_options`` is merged key by key into the spec's; every other entry replaces the
    spec's.  This is the one gate for command-line overrides (``--solver``,
    ``--solver-option``, ...): they pass the same checks as the file.
    """
    data = spec.model_dump(mode="json")
    col = dict(data.get("collocation") or {})
    for key, value in overrides.items():
        if key == "solver_options":
            value = {**dict(col.get("solver_options") or {}), **dict(value)}
        col[key] = value
    data["collocation"] = col
    return parse(data, spec._base_dir, spec._source)


def _bind_tables(spec: Spec) -> None:
    """Give table profiles the spec's folder (they read CSV files relative to it)."""
    for ph in spec.phases:
        groups = [ph.trajectory] + (list(ph.forces.values()) if isinstance(ph.forces, dict) else [])
        groups += list((ph.positions or {}).values())
        for g in groups:
            for k, prof in g.given().items():
                if isinstance(prof, Table):
                    object.__setattr__(g, k, prof.bind(spec._base_dir))


def json_schema() -> dict:
    """The JSON Schema of a spec file."""
    return Spec.model_json_schema()
