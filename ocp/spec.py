"""The YAML spec: frozen pydantic v2 models, loading, cross-field checks, JSON Schema.

Every problem with a spec raises :class:`ocp.errors.SpecError` whose message starts with the
YAML path (``phases[1].forces.arm2.z.end``) and says what was expected.  All checks run at load
time, before any symbolic model is built.  See ``docs/spec.md`` for the schema in prose.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Annotated, Literal, Optional, Union

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    ValidationError,
)

from .collocation.options import CollocationSpec
from .errors import SpecError
from .profiles import Profile, Table, _coerce

Space = Literal["line", "planar", "spatial"]
COORDS: dict[str, tuple[str, ...]] = {
    "line": ("z",),
    "planar": ("x", "z", "ry"),
    "spatial": ("x", "y", "z", "rx", "ry", "rz"),
}
POSITION_DIM = {"line": 1, "planar": 2, "spatial": 3}
ROTATION_DIM = {"line": 0, "planar": 1, "spatial": 3}

Scalar = Annotated[float, Field(allow_inf_nan=False)]
Matrixish = Union[Scalar, list[Scalar], list[list[Scalar]]]
ProfileField = Annotated[Optional[Profile], BeforeValidator(_coerce)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class ObjectSpec(Strict):
    """The manipulated object: its mass centre is node 0."""

    name: str = "object"
    mass: float = Field(gt=0, description="kg")
    inertia: Optional[Matrixish] = Field(
        None, description="planar: I_yy (kg·m²); spatial: [Ixx, Iyy, Izz] or 3×3, body frame at the MC"
    )
    pose: list[Scalar] = Field(description="unloaded pose Y^u_0, one value per coordinate (m, rad)")


class Placement(Strict):
    """A rigid placement: translation xyz (m) and URDF roll-pitch-yaw (rad)."""

    xyz: tuple[Scalar, Scalar, Scalar] = (0.0, 0.0, 0.0)
    rpy: tuple[Scalar, Scalar, Scalar] = (0.0, 0.0, 0.0)


class ArmLimits(Strict):
    position_lower: Optional[list[Scalar]] = None
    position_upper: Optional[list[Scalar]] = None
    velocity: Optional[list[Scalar]] = None
    effort: Optional[list[Scalar]] = None


class ArmSpec(Strict):
    """A manipulator from URDF whose tool frame carries a contact node."""

    urdf: str = Field(description="path relative to the spec file's folder")
    frame: str = Field(description="tool frame name in the URDF")
    base: Placement = Placement()
    tool_offset: Placement = Field(Placement(), description="node frame expressed in the tool frame")
    q_guess: Optional[list[Scalar]] = None
    limits: Optional[ArmLimits] = None


class ContactSpec(Strict):
    """A contact point CM_i: the end of a manipulator's elastic connection to the object."""

    name: str
    pose: Optional[list[Scalar]] = Field(
        None, description="unloaded pose; derived from the connection's offset when omitted"
    )
    mass: float = Field(0.0, ge=0, description="lumped connection mass, kg (0 = massless)")
    inertia: Optional[Matrixish] = None
    arm: Optional[ArmSpec] = None


class ConnectionSpec(Strict):
    """One spring/damper between a contact and the object (DESIGN section 2, variant b)."""

    contact: str
    stiffness: Matrixish = Field(description="C_i in the object frame: scalar (line), diagonal list or n×n")
    damping: Matrixish = 0.0
    offset: Union[Scalar, list[Scalar]] = Field(description="ρ_i: unloaded contact position in the object frame (m)")
    angle: Union[Scalar, list[Scalar]] = Field(0.0, description="φ_i: planar angle (rad) or spatial rotation vector")


class ConnectionsElastic(Strict):
    kind: Literal["connections"]
    connections: list[ConnectionSpec]


class MatrixElastic(Strict):
    """Full K (and D) over the nodes, in the order ``order`` (DESIGN section 2, variant a)."""

    kind: Literal["matrix"]
    order: list[str]
    K: list[list[Scalar]]
    D: Optional[list[list[Scalar]]] = None


Elastic = Annotated[Union[ConnectionsElastic, MatrixElastic], Field(discriminator="kind")]


class CoordProfiles(Strict):
    x: ProfileField = None
    y: ProfileField = None
    z: ProfileField = None
    rx: ProfileField = None
    ry: ProfileField = None
    rz: ProfileField = None

    def given(self) -> dict:
        return {k: getattr(self, k) for k in ("x", "y", "z", "rx", "ry", "rz") if getattr(self, k) is not None}


class ForceProfiles(CoordProfiles):
    """A follower's prescribed contact force; ``frame: object`` rotates it with the object."""

    frame: Literal["world", "object"] = "world"


def _forces_kind(v) -> str:
    return "coordinated" if isinstance(v, str) else "explicit"


# One branch per input type, so that a bad force profile reports only its own error (a plain
# union would also report "Input should be 'coordinated'" for every mistake inside the mapping).
Forces = Annotated[
    Union[
        Annotated[Literal["coordinated"], Tag("coordinated")],
        Annotated[dict[str, ForceProfiles], Tag("explicit")],
    ],
    Discriminator(_forces_kind),
]


class PhaseSpec(Strict):
    name: str
    kind: Literal["gripping", "motion"]
    t_end: float = Field(description="end time of the phase, s")
    trajectory: CoordProfiles = Field(
        CoordProfiles(), description="object (conditions: object) or leader (conditions: leader) pose; omitted coordinates hold"
    )
    forces: Forces = Field(
        description="follower forces (world-frame force/moment the contact applies to the network), or 'coordinated'"
    )


class Spec(Strict):
    """A cooperative system and its nominal task."""

    name: str
    description: str = ""
    space: Space
    gravity: float = Field(9.81, ge=0, description="m/s², acting along −z")
    object: ObjectSpec
    contacts: list[ContactSpec] = Field(min_length=2)
    leader: str
    elastic: Elastic
    conditions: Literal["object", "leader"]
    damping: bool = Field(False, description="damping forces enter the nominal")
    dt: float = Field(gt=0, description="output time step, s")
    t_start: Scalar = 0.0
    phases: list[PhaseSpec] = Field(min_length=1)
    collocation: CollocationSpec = CollocationSpec()
    _base_dir: Path = PrivateAttr(default=Path("."))
    _source: str = PrivateAttr(default="")

    # ----------------------------------------------------------------- derived facts
    @property
    def n(self) -> int:
        return len(COORDS[self.space])

    @property
    def coords(self) -> tuple[str, ...]:
        return COORDS[self.space]

    @property
    def base_dir(self) -> Path:
        return self._base_dir

    @property
    def contact_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts)

    @property
    def followers(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.contacts if c.name != self.leader)

    @property
    def node_names(self) -> tuple[str, ...]:
        """Internal node order: leader, followers (spec order), object (Y = col(Y_v, Y_s, Y_0))."""
        return (self.leader, *self.followers, self.object.name)

    def contact(self, name: str) -> ContactSpec:
        return next(c for c in self.contacts if c.name == name)

    def connection(self, name: str) -> ConnectionSpec:
        return next(c for c in self.elastic.connections if c.contact == name)

    def phase_times(self) -> list[tuple[float, float]]:
        t0, out = self.t_start, []
        for ph in self.phases:
            out.append((t0, ph.t_end))
            t0 = ph.t_end
        return out

    @property
    def t_end(self) -> float:
        return self.phases[-1].t_end

    @property
    def hash(self) -> str:
        """SHA-256 of the canonical JSON of the validated spec (and of any table files)."""
        h = hashlib.sha256(json.dumps(self.model_dump(mode="json"), sort_keys=True).encode())
        for ph in self.phases:
            for prof in _phase_profiles(ph):
                if isinstance(prof, Table):
                    h.update((self._base_dir / prof.file).read_bytes())
        return h.hexdigest()


def _phase_profiles(ph: PhaseSpec):
    yield from ph.trajectory.given().values()
    if isinstance(ph.forces, dict):
        for fp in ph.forces.values():
            yield from fp.given().values()


# --------------------------------------------------------------------------- loading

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


def _from_validation(err: ValidationError, data) -> SpecError:
    msgs, first = [], None
    for e in err.errors():
        path = _loc(e["loc"], data, e["type"] == "missing") or "<root>"
        first = first or path
        got = e.get("input")
        got_s = "" if isinstance(got, (dict, list)) or got is None else f" (got {got!r})"
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "extra_forbidden":
            msg = "unknown key"
        elif e["type"] == "missing":
            msg = "expected this key, it is missing"
        elif e["type"] == "union_tag_invalid":
            ctx = e["ctx"]
            msg, got_s = f"expected {ctx['discriminator'].strip(chr(39))} one of {ctx['expected_tags']}", f" (got {ctx['tag']!r})"
        elif e["type"] == "union_tag_not_found":
            msg = f"expected a key {e['ctx']['discriminator']} (which kind of entry this is)"
        msgs.append(f"{path}: {msg}{got_s}")
    return SpecError(first, "; ".join(msgs) if len(msgs) > 1 else msgs[0].split(": ", 1)[1])


def parse(data: dict, base_dir: Path | str = ".", source: str = "") -> Spec:
    """Validate a spec given as a dict (already parsed YAML).  Raises SpecError."""
    if not isinstance(data, dict):
        raise SpecError("<root>", f"expected a mapping at the top level, got {type(data).__name__}")
    try:
        spec = Spec.model_validate(data)
    except ValidationError as err:
        raise _from_validation(err, data) from None
    spec._base_dir = Path(base_dir)
    spec._source = source
    _bind_tables(spec)
    from .checks import check_spec  # cross-field checks: a module of their own

    check_spec(spec)
    return spec


def load(path: str | Path) -> Spec:
    """Read and validate a YAML spec file."""
    path = Path(path)
    if not path.is_file():
        raise SpecError("<file>", f"expected an existing spec file, {str(path)!r} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise SpecError("<file>", f"expected a valid YAML file, {str(path)!r} is not: {err}") from None
    if data is None:
        raise SpecError("<root>", f"expected a mapping at the top level, {str(path)!r} is empty")
    return parse(data, path.parent, str(path))


def _bind_tables(spec: Spec) -> None:
    """Give table profiles the spec's folder (they read CSV files relative to it)."""
    for ph in spec.phases:
        groups = [ph.trajectory] + (list(ph.forces.values()) if isinstance(ph.forces, dict) else [])
        for g in groups:
            for k, prof in g.given().items():
                if isinstance(prof, Table):
                    object.__setattr__(g, k, prof.bind(spec._base_dir))


def json_schema() -> dict:
    """The JSON Schema of a spec file."""
    return Spec.model_json_schema()


def as_array(value, n: int, path: str, what: str, allow_scalar: bool) -> np.ndarray:
    """Scalar / diagonal list / full matrix → n×n array, or SpecError naming ``path``."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        if not allow_scalar and n > 1:
            raise SpecError(path, f"{what}: a scalar is ambiguous here (mixed units); expected a list of {n} or a {n}×{n} matrix")
        return float(a) * np.eye(n)
    if a.ndim == 1:
        if a.size != n:
            raise SpecError(path, f"{what}: expected {n} diagonal entries, got {a.size}")
        return np.diag(a)
    if a.shape != (n, n):
        raise SpecError(path, f"{what}: expected a {n}×{n} matrix, got {a.shape[0]}×{a.shape[1]}")
    return a
