"""``reference: loaded``: the spec's poses are measured under load; the spec side of deriving the
unloaded state from them (docs/method.md, "The unloaded state from a measured, loaded one").

With ``reference: loaded`` everything that defines the unloaded state of a spec written with
``reference: unloaded`` — ``object.pose``, ``contacts[i].pose`` and the element's own unloaded
geometry (a connection's ``offset`` and ``angle``, :func:`ocp.spec.linear.unloaded_poses`) —
gives the absolute coordinates *measured* at ``t_start``, with the system gripped under gravity
and the first phase's follower forces.  This module reads those poses and the knowns of the
statics that relate them to the unloaded state (:func:`measured_poses`, :func:`fixed_node`,
:func:`start_forces`), checks at load what a loaded reference needs (:func:`check_reference`)
and writes the spec of a derived unloaded state (:func:`unloaded_spec`); the statics themselves
are the book's (:mod:`ocp.methods.book.loaded`, called by :mod:`ocp.pipeline`).

The trajectories stay the loaded spec's own: they are written in the measured frame, and the
prescribed node's unloaded pose is its measured one (its displacement is the known fixed to
zero), so a held coordinate holds what the user measured.
"""
from __future__ import annotations

import numpy as np

from ocp.errors import SpecError
from ocp.spec.linear import nodes_of, unloaded_poses
from ocp.spec.model import Spec

_TOL = 1e-9


def measured_poses(spec: Spec) -> dict[str, np.ndarray]:
    """The measured pose of every node of a loaded spec, by name (what its poses say)."""
    return unloaded_poses(spec)


def fixed_node(spec: Spec) -> str:
    """The node whose displacement from the unloaded state is zero: the prescribed one (object
    conditions: the object, y_0 = 0; leader conditions: the leader, y_v = 0)."""
    return spec.object.name if spec.conditions == "object" else spec.leader


def start_forces(spec: Spec) -> dict[str, np.ndarray]:
    """Every follower's contact wrench at ``t_start`` in the world frame (N, N·m): the first
    phase's force signal, an object-frame one rotated by the object's measured rotation."""
    from ocp.spec.trajectory import force_signals

    space = nodes_of(spec).space
    R0 = np.asarray(space.rotation(np.asarray(spec.object.pose, dtype=float)), dtype=float)
    out = {}
    for name, ff in force_signals(spec)[0].items():
        w = ff.signal.evaluate([spec.t_start])[0]
        if ff.frame == "object":
            w = np.asarray(space.rotate_wrench(R0, w), dtype=float).ravel()
        out[name] = np.asarray(w, dtype=float)
    return out


def check_element(spec: Spec) -> None:
    """At load, before the element's own checks: an element whose unloaded state a measured one
    can define (:meth:`ocp.elements.base.Element.loaded_reference`), SpecError at ``reference``."""
    why = spec.elastic.loaded_reference(nodes_of(spec)) if spec.reference == "loaded" else ""
    if why:
        raise SpecError("reference", why)


def check_reference(spec: Spec) -> None:
    """At load, after the phases' checks (SpecError naming the path): with ``reference: loaded``,
    the prescribed node starts at its measured pose and the first phase prescribes the follower
    forces."""
    if spec.reference != "loaded":
        return
    first = spec.phases[0]
    for key in ("positions",):  # a follower position at the start is a known the statics here do not take
        if getattr(first, key, None):
            raise SpecError(f"phases[0].{key}", "expected follower forces in the first phase with reference: "
                            "loaded (the measured state is related to the unloaded one by the start forces)")
    if getattr(spec.object, "support", None):
        raise SpecError("object.support", "expected no support with reference: loaded (the derived unloaded "
                        "state takes the object hovering, F_e0 = G_0, at t_start)")
    from ocp.spec.trajectory import pose_signals

    name = fixed_node(spec)
    measured = measured_poses(spec)[name]
    start = pose_signals(spec)[0].evaluate([spec.t_start])[0]
    for k, c in enumerate(spec.coords):
        if abs(start[k] - measured[k]) > _TOL:
            raise SpecError(f"phases[0].trajectory.{c}",
                            f"expected the {spec.conditions} pose to start at its measured pose with reference: loaded "
                            f"({measured[k]:.9g}, the state the poses were measured in), got {start[k]:.9g}")


def unloaded_spec(spec: Spec, poses: dict) -> Spec:
    """The spec with the unloaded state ``poses`` (name -> pose) and ``reference: unloaded``:
    its object and contact poses (a contact's only where the spec gives one) and its element's
    own unloaded geometry (:meth:`ocp.elements.base.Element.with_unloaded`).  Not validated again;
    the trajectories of the loaded spec are what the system takes (module docstring)."""
    obj = spec.object.model_copy(update={"pose": np.asarray(poses[spec.object.name], dtype=float).tolist()})
    contacts = [c.model_copy(update={"pose": None if c.pose is None else np.asarray(poses[c.name], float).tolist()})
                for c in spec.contacts]
    out = spec.model_copy(update={"object": obj, "contacts": contacts, "reference": "unloaded"})
    return out.model_copy(update={"elastic": spec.elastic.with_unloaded(nodes_of(out), poses)})
