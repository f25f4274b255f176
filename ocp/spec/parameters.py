"""Numeric leaves of a spec as CasADi parameters: what a nominal is differentiated in (or swept over).

A parameter is a number of the spec named by its YAML path (:mod:`ocp.spec.leaves`), e.g.
``object.mass``, ``elastic.connections[0].stiffness[2][2]`` or
``phases[1].trajectory.z.amplitude``.  :func:`parameters_of` checks each path and gathers them
into :class:`Parameters`, whose ``symbol`` (the column ``theta``) the model
(:func:`ocp.model.elastic.build`) and the signals (:mod:`ocp.spec.trajectory`) are then written in.

Every supported leaf enters one *quantity* of the spec affinely: a node's mass or inertia, a
connection's stiffness/damping matrix, offset or angle, the matrix K or D, the gravity, or one
number of a phase's pose/force profile.  So a quantity is
``q(θ) = q_spec + Σ_p (θ_p − v_p) E_p`` with ``E_p`` the pattern of leaf ``p`` in it (a unit
entry; both entries of an off-diagonal entry of a symmetric matrix, which stays symmetric); at
``θ = v`` it is exactly the spec's number.

Supported leaves (anything else is a :class:`~ocp.errors.SpecError` naming the path):

- ``gravity``; ``object.mass``, ``contacts[i].mass`` (a massive contact: a mass of 0 decides
  the structure, the node's differential order);
- ``object.inertia``, ``contacts[i].inertia`` (planar: the number; spatial: ``[r]`` of a
  diagonal list, ``[r][c]`` of a 3×3 matrix) of a massive node;
- the numbers of the spec's elastic element, as it declares them
  (:meth:`ocp.elements.base.Element.leaf`): for ``kind: connections``
  ``elastic.connections[k].stiffness`` / ``.damping``: the number (line), ``[r]`` of a diagonal
  list, ``[r][c]`` of a matrix; ``.offset`` / ``.offset[r]``; ``.angle`` (planar) /
  ``.angle[r]`` (spatial) — a contact pose given next to the offset follows it; for
  ``kind: matrix`` ``elastic.K[r][c]``, ``elastic.D[r][c]``;
- every number of a phase's profile: ``phases[i].trajectory.<coord>.<field>`` and
  ``phases[i].forces.<follower>.<coord>.<field>`` and ``phases[i].positions.<contact>.<coord>.<field>``
  with field one of value, start, end, base,
  offset, amplitude, period, phase (a bare number is a ``hold``: its path is the coordinate's).

With ``damping: true`` a damping entry of exactly 0 is refused (whether a coordinate's velocity
enters Newton's law is structure).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np

from ocp.elements import KINDS
from ocp.elements.base import matrix_leaf
from ocp.errors import SpecError
from ocp.spec.leaves import holder, leaf_value, parse_path
from ocp.spec.linear import nodes_of
from ocp.core.space import Space
from ocp.spec.model import Spec

#: The numeric fields of the profiles (a table has none).
PROFILE_FIELDS = {
    "hold": ("value",), "linear": ("start", "end"), "smoothstep": ("start", "end"),
    "exponential": ("base", "end"), "sine": ("offset", "amplitude", "period", "phase"), "table": (),
}
# the elements' leaves come from the registry, so a new element's reach this message too
_SUPPORTED = ("gravity, object.mass, contacts[i].mass, .inertia entries, "
              + ", ".join(cls.leaves for cls in KINDS.values() if cls.leaves)
              + ", or a number of a phase's trajectory/forces/positions profile")


@dataclass(frozen=True)
class Parameter:
    """One numeric leaf of the spec.

    Attributes
    ----------
    path : str
        Its YAML path, as given.
    value : float
        The spec's number (SI units).
    unit : str
        Unit code, as the nominal's columns write them (``kg``, ``N/m``, ``rad``...).
    kind : {"model", "signal"}
        ``model``: it enters the elastic model; ``signal``: a prescribed pose or force signal.
    """

    path: str
    value: float
    unit: str
    kind: str


@dataclass(frozen=True)
class Parameters:
    """The parameters of a nominal and their CasADi column ``theta`` (build with :func:`parameters_of`).

    ``targets[j]`` is ``(key, pattern)``: the quantity leaf ``j`` enters and its pattern there
    (see the module docstring).
    """

    items: tuple[Parameter, ...]
    symbol: ca.SX
    targets: tuple[tuple[tuple, np.ndarray], ...] = ()

    def __len__(self) -> int:
        return len(self.items)

    @property
    def paths(self) -> tuple[str, ...]:
        return tuple(p.path for p in self.items)

    @property
    def values(self) -> np.ndarray:
        """The spec's numbers, shape (len,)."""
        return np.array([p.value for p in self.items], dtype=float)

    @property
    def units(self) -> tuple[str, ...]:
        return tuple(p.unit for p in self.items)

    def terms(self, key: tuple) -> list[tuple[ca.SX, np.ndarray]]:
        """``(θ_j − v_j, E_j)`` of every parameter entering quantity ``key``."""
        return [(self.symbol[j] - self.items[j].value, E) for j, (k, E) in enumerate(self.targets) if k == key]

    def touches(self, key: tuple) -> bool:
        return any(k == key for k, _ in self.targets)

    def affine(self, key: tuple, numeric):
        """Quantity ``key`` in θ: ``numeric`` itself when no parameter enters it, else the SX
        ``numeric + Σ (θ_j − v_j) E_j`` (same shape; a 1-D array gives a column)."""
        terms = self.terms(key)
        if not terms:
            return numeric
        out = ca.SX(ca.DM(np.asarray(numeric, dtype=float)))
        for d, E in terms:
            out = out + d * ca.DM(np.asarray(E, dtype=float))
        return out

    def field(self, key: tuple):
        """The symbol of the profile number ``key`` (``("profile", phase, owner, coord, field)``), or None."""
        for j, (k, _) in enumerate(self.targets):
            if k == key:
                return self.symbol[j]
        return None


def parameters_of(spec: Spec, paths: Sequence[str]) -> Parameters:
    """Check the leaves ``paths`` of ``spec`` and make them the parameters ``theta``.

    Raises
    ------
    SpecError
        Named the offending path: not a leaf of the spec, not a number, not a supported leaf
        (see the module docstring), a value that decides the structure, or a leaf given twice.
    """
    if spec.reference == "loaded" and len(paths):
        raise SpecError("reference", "expected reference: unloaded for parameters (sensitivities): with a loaded "
                        "reference the unloaded state is derived by a solve, whose derivatives are not taken")
    data = spec.model_dump(mode="python", warnings=False)
    items, targets, seen = [], [], {}
    for path in paths:
        tokens = parse_path(path)
        item, key, E, canonical = _classify(spec, data, path, tokens)
        if canonical in seen:
            raise SpecError(path, f"expected each leaf once; it is the same number as {seen[canonical]!r}")
        seen[canonical] = path
        items.append(item)
        targets.append((key, E))
    sym = ca.SX.sym("theta", len(items))
    return Parameters(items=tuple(items), symbol=sym, targets=tuple(targets))


# ---------------------------------------------------------------------------- classification

def _node(spec, tokens):
    if tokens[0] == "object":
        return spec.object.name, spec.object, "object"
    c = spec.contacts[tokens[1]]
    return c.name, c, f"contacts[{tokens[1]}]"


def _classify(spec: Spec, data: dict, path: str, tokens: tuple):
    """(Parameter, quantity key, pattern, canonical id) of one path."""
    space = Space.of(spec.space)
    head = tokens[0]
    value = None
    if head == "phases":
        holder(data, tokens, path)  # every step exists; a bare hold's number is the coordinate's own path
    else:
        value = float(leaf_value(data, path))  # existence and numeric type, named errors

    if tokens == ("gravity",):
        return Parameter(path, value, "m/s^2", "model"), ("gravity",), np.ones(1), ("gravity",)

    if head in ("object", "contacts") and tokens[-1] == "mass" and len(tokens) == (2 if head == "object" else 3):
        name, node, where = _node(spec, tokens)
        if value == 0.0:
            raise SpecError(path, "expected a massive node: a mass of exactly 0 makes the node massless "
                            "(its differential order, the structure), so it cannot be a parameter")
        return Parameter(path, value, "kg", "model"), ("mass", name), np.ones(1), ("mass", name)

    if head in ("object", "contacts") and "inertia" in tokens:
        base = ("object", "inertia") if head == "object" else ("contacts", tokens[1], "inertia")
        if tokens[:len(base)] != base:
            raise SpecError(path, f"expected a differentiable leaf: {_SUPPORTED}")
        name, node, where = _node(spec, tokens)
        if space.rotation_dim == 0:
            raise SpecError(path, "a line system has no orientation: the inertia enters nothing")
        if node.mass == 0:
            raise SpecError(path, "expected the inertia of a massive node: a massless node carries none")
        if space.rotation_dim == 1:
            if len(tokens) != len(base):
                raise SpecError(path, "expected the planar inertia itself (one number, kg·m²)")
            return Parameter(path, value, "kg*m^2", "model"), ("inertia", name), np.ones(1), ("inertia", name)
        E, idx = matrix_leaf(path, tokens, base, node.inertia, 3, False, f"{where}.inertia")
        return Parameter(path, value, "kg*m^2", "model"), ("inertia", name), E, ("inertia", name, idx)

    if head == "elastic" and len(tokens) >= 2:
        return _elastic(spec, path, tokens, value, space)

    if head == "phases":
        return _profile(spec, data, path, tokens, value, space)

    raise SpecError(path, f"expected a differentiable leaf: {_SUPPORTED}")


def _elastic(spec, path, tokens, value, space):
    """A number of the spec's element: the element says which of its leaves it is (:meth:`ocp.elements.base.Element.leaf`)."""
    leaf = spec.elastic.leaf(path, tokens, value, nodes_of(spec), spec.damping)
    if leaf is None:
        raise SpecError(path, f"expected a differentiable leaf: {_SUPPORTED}")
    return Parameter(path, value, leaf.unit, "model"), leaf.key, leaf.pattern, leaf.canonical


def _profile(spec, data, path, tokens, value, space):
    """A number of a phase's pose (``trajectory``) or follower-force profile."""
    i = tokens[1] if len(tokens) > 1 and isinstance(tokens[1], int) else None
    if i is None or len(tokens) < 4 or tokens[2] not in ("trajectory", "forces", "positions"):
        raise SpecError(path, f"expected a differentiable leaf: {_SUPPORTED} "
                        "(a phase's name, kind, t_end or dt is structure)")
    if tokens[2] == "trajectory":
        owner, rest = "trajectory", tokens[3:]
        given = data["phases"][i]["trajectory"]
    else:
        group = data["phases"][i].get(tokens[2])
        if len(tokens) < 5 or not isinstance(group, dict):
            raise SpecError(path, f"expected phases[i].{tokens[2]}.<contact>.<coord>[.<field>] of explicit {tokens[2]}")
        given = group.get(tokens[3])
        if given is None:
            raise SpecError(path, f"phases[{i}].{tokens[2]} has no contact {tokens[3]!r}")
        owner = tokens[3] if tokens[2] == "forces" else f"positions:{tokens[3]}"
        rest = tokens[4:]
    coord = rest[0]
    if coord not in spec.coords:
        raise SpecError(path, f"expected a coordinate of the {spec.space} space, one of {list(spec.coords)}")
    prof = given.get(coord)
    if prof is None:
        raise SpecError(path, "expected a given profile: an omitted coordinate holds a value of another "
                        "phase (or zero force) and has no number of its own here")
    fields = PROFILE_FIELDS[prof["kind"]]
    if len(rest) == 1:
        if prof["kind"] != "hold":
            raise SpecError(path, f"expected one number of the {prof['kind']} profile: {path}.<field>, "
                            f"field one of {list(fields)}")
        field = "value"
    elif len(rest) == 2 and rest[1] in fields:
        field = rest[1]
    else:
        raise SpecError(path, f"expected a number of the {prof['kind']} profile: field one of {list(fields)}"
                        + (" (a table has none: its samples are a file)" if not fields else ""))
    value = float(prof[field])
    k = spec.coords.index(coord)
    kind = "Y" if owner == "trajectory" or tokens[2] == "positions" else "F"
    unit = "rad" if field == "phase" else ("s" if field == "period" else space.units(kind)[k])
    key = ("profile", i, owner, coord, field)
    return Parameter(path, value, unit, "signal"), key, np.ones(1), key
