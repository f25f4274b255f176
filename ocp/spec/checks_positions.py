"""Load-time checks of ``phases[i].positions`` and ``object.support`` (each a SpecError naming the YAML path).

Per coordinate a follower has either a force or a position.  The leader's position or its force
(one of the two) must be given in a supported gripping phase under ``conditions: object``, and
only there (the object's row gives the support's force, so it can no longer fix the leader: its
pose, every coordinate of it, or its force must be given).  The object's own pose is the trajectory (``conditions: object``) or
the support's (``conditions: leader``), never a position.
"""
from __future__ import annotations

from ocp.errors import SpecError
from ocp.spec.model import Spec


def supported(spec: Spec, i: int) -> bool:
    """Phase ``i`` rests the object on its support (``object.support`` and a gripping phase)."""
    return bool(spec.object.support) and spec.phases[i].kind == "gripping"


def forced(ph, name: str) -> set:
    """The coordinates of ``name`` whose force the phase gives (explicit forces only)."""
    if not isinstance(ph.forces, dict) or name not in ph.forces:
        return set()
    return set(ph.forces[name].given())


def check_positions(spec: Spec, i: int, check_profiles) -> None:
    """The positions of phase ``i``; ``check_profiles(group, path)`` checks a group's profiles."""
    ph, path = spec.phases[i], f"phases[{i}]"
    if spec.object.support and not any(p.kind == "gripping" for p in spec.phases):
        raise SpecError("object.support", "expected a gripping phase: the support holds the object through gripping")
    if supported(spec, i) and spec.conditions == "object":
        given = (ph.positions or {}).get(spec.leader)
        missing = [c for c in spec.coords if given is None or c not in given.given()]
        leader_forced = isinstance(ph.forces, dict) and spec.leader in ph.forces
        if leader_forced and given is not None:
            raise SpecError(f"{path}.positions.{spec.leader}", f"expected the leader {spec.leader!r}'s position or its "
                            f"force in a supported phase, not both (its force is given in {path}.forces)")
        if missing and not leader_forced:
            raise SpecError(f"{path}.positions", f"expected the leader {spec.leader!r}'s position in every coordinate "
                            f"{list(spec.coords)} (missing {missing}), or its force: in a supported phase under "
                            "conditions: object the object's row gives the support's force, so the leader's pose "
                            "or its force must be given")
    if not ph.positions:
        return
    if ph.forces == "distributed":
        raise SpecError(f"{path}.positions", "expected no positions in a 'distributed' phase (load distribution "
                        "chooses every follower force)")
    for name, group in ph.positions.items():
        where = f"{path}.positions.{name}"
        if name == spec.object.name:
            raise SpecError(where, "the object's pose is not a position: it is the trajectory (conditions: object) "
                            "or the support's (object.support)")
        if name not in spec.contact_names:
            raise SpecError(where, f"expected one of the contacts {list(spec.contact_names)}, got {name!r}")
        if name == spec.leader and not (supported(spec, i) and spec.conditions == "object"):
            raise SpecError(where, "expected positions of followers only: the leader's pose is the trajectory "
                            "(conditions: leader) or follows from the object's row (conditions: object); it is given "
                            "only in a supported gripping phase under conditions: object")
        check_profiles(group, where)
        if isinstance(ph.forces, dict) and name in ph.forces and ph.forces[name].frame == "object":
            raise SpecError(f"{path}.forces.{name}.frame", "expected frame: world for a contact with positions: its "
                            "positioned coordinates are world coordinates, and its other coordinates' forces too")
        for c in sorted(set(group.given()) & forced(ph, name)):
            raise SpecError(f"{where}.{c}", f"expected either a force or a position per coordinate: {name!r}'s {c} is "
                            f"also given in {path}.forces.{name}")


def positioned(ph, name: str) -> bool:
    """The phase gives a position of ``name``."""
    return bool(ph.positions) and name in ph.positions
