"""Cross-field checks of a parsed spec, in one pass.  Each failure is a SpecError naming the YAML path.

The order matters only in that later checks may assume earlier ones passed: names, sizes,
the elastic system, phases, solvability, the ``collocation:`` section, the arms' URDFs (the
only check that needs the compiled bridge, imported then), and last the size budget, which
counts the arms' joints.
"""
from __future__ import annotations

import numpy as np

from ocp.spec.budget import check_budget
from ocp.spec.checks_collocation import check_collocation
from ocp.spec.checks_positions import check_positions, positioned, supported
from ocp.errors import SpecError
from ocp.spec.linear import block, nodes_of, stiffness_damping, unloaded_poses
from ocp.spec.reference import check_element, check_reference
from ocp.core.profiles import Signal, Table
from ocp.core.space import Space
from ocp.spec.model import COORDS, Spec, as_array

_TOL = 1e-9


def check_spec(spec: Spec) -> None:
    """Run every cross-field check; the first failure raises."""
    _names(spec)
    _sizes_and_masses(spec)
    poses = unloaded_poses(spec)
    check_element(spec)
    _elastic(spec, poses)
    _phases(spec)
    check_reference(spec)
    _solvability(spec, poses)
    check_collocation(spec)
    _sensitivity(spec)
    check_budget(spec, _arms(spec))


def _sensitivity(spec: Spec) -> None:
    """Every ``sensitivity.wrt`` path is a parameter (:func:`ocp.spec.parameters.parameters_of`)."""
    from ocp.spec.parameters import parameters_of

    for i, path in enumerate(spec.sensitivity.wrt):
        try:
            parameters_of(spec, [path])
        except SpecError as err:
            raise SpecError(f"sensitivity.wrt[{i}]", f"{path!r}: {err.message}") from None
    if len(set(spec.sensitivity.wrt)) != len(spec.sensitivity.wrt):
        raise SpecError("sensitivity.wrt", "expected each path once")


def _names(spec: Spec) -> None:
    seen = {spec.object.name: "object.name"}
    for i, c in enumerate(spec.contacts):
        if c.name in seen:
            raise SpecError(f"contacts[{i}].name", f"expected a unique node name, {c.name!r} is already used by {seen[c.name]}")
        seen[c.name] = f"contacts[{i}].name"
    if spec.leader not in spec.contact_names:
        raise SpecError("leader", f"expected one of the contacts {list(spec.contact_names)}, got {spec.leader!r}")
    spec.elastic.check_names(nodes_of(spec))


def _inertia(value, space: str, path: str) -> None:
    dim = Space.of(space).rotation_dim
    if dim == 0:
        if value is not None:
            raise SpecError(path, "a line system has no rotation; expected no inertia")
        return
    if value is None:
        raise SpecError(path, "expected an inertia (planar: I_yy; spatial: 3 diagonal values or 3×3), got none")
    I = as_array(value, dim, path, "inertia", allow_scalar=(dim == 1))
    if not np.allclose(I, I.T) or np.linalg.eigvalsh(I).min() <= 0:
        raise SpecError(path, "expected a symmetric positive definite inertia (kg·m²)")


def _sizes_and_masses(spec: Spec) -> None:
    n = spec.n
    if len(spec.object.pose) != n:
        raise SpecError("object.pose", f"expected {n} values {list(spec.coords)}, got {len(spec.object.pose)}")
    _inertia(spec.object.inertia, spec.space, "object.inertia")
    for i, c in enumerate(spec.contacts):
        if c.pose is not None and len(c.pose) != n:
            raise SpecError(f"contacts[{i}].pose", f"expected {n} values {list(spec.coords)}, got {len(c.pose)}")
        if c.mass > 0:
            _inertia(c.inertia, spec.space, f"contacts[{i}].inertia")
        elif c.inertia is not None:
            raise SpecError(f"contacts[{i}].inertia", "a massless contact (mass: 0) takes no inertia")


def _elastic(spec: Spec, poses) -> None:
    """The element's own checks: its matrices' sizes, symmetry and definiteness (:mod:`ocp.elements`)."""
    spec.elastic.check(nodes_of(spec), poses)


def _phases(spec: Spec) -> None:
    coords, t0 = COORDS[spec.space], spec.t_start
    seen_motion = False
    for i, ph in enumerate(spec.phases):
        path = f"phases[{i}]"
        if ph.t_end <= t0 + _TOL:
            raise SpecError(f"{path}.t_end", f"expected phase end times to increase, got {ph.t_end} after {t0}")
        steps = (ph.t_end - t0) / spec.dt
        if abs(steps - round(steps)) > 1e-6:
            raise SpecError(f"{path}.t_end", f"expected the phase duration {ph.t_end - t0:g} s to be a multiple of dt = {spec.dt:g} s")
        if ph.kind == "gripping" and seen_motion:
            raise SpecError(f"{path}.kind", "expected gripping phases before the motion phases")
        seen_motion |= ph.kind == "motion"
        if any(p.name == ph.name for p in spec.phases[:i]):
            raise SpecError(f"{path}.name", f"expected unique phase names, {ph.name!r} repeats")
        _profiles(ph.trajectory, coords, f"{path}.trajectory", t0, ph.t_end)
        check_positions(spec, i, lambda group, where, t0=t0, t1=ph.t_end: _profiles(group, coords, where, t0, t1))
        if ph.forces == "distributed":
            if ph.kind != "motion" or len(spec.contacts) < 3 or spec.conditions != "object":
                raise SpecError(f"{path}.forces", "'distributed' follower forces share the object's load among m >= 3 "
                                                  "contacts in a motion phase under conditions: object")
            if len(spec.distribution.weights) != spec.n:
                raise SpecError("distribution.weights", f"expected {spec.n} weights, one per coordinate {list(spec.coords)}")
        if ph.forces in ("coordinated", "distributed"):
            if ph.kind == "gripping" or i == 0:
                raise SpecError(f"{path}.forces", "'coordinated' follower forces come from the end-of-gripping state; expected explicit forces in gripping phases")
            if not any(p.kind == "gripping" for p in spec.phases[:i]):
                raise SpecError(f"{path}.forces", "'coordinated' follower forces come from the end-of-gripping state (Stage 1); "
                                                  "expected a gripping phase before this one")
        else:
            for name in ph.forces:
                if name == spec.leader and supported(spec, i) and spec.conditions == "object":
                    _profiles(ph.forces[name], coords, f"{path}.forces.{name}", t0, ph.t_end)
                    continue  # on a support the leader's force may be given instead of its position
                if name not in spec.followers:
                    what = "the leader's force follows from the conditions" if name == spec.leader else f"expected one of the followers {list(spec.followers)}"
                    raise SpecError(f"{path}.forces.{name}", f"not a follower: {what}")
            for name in spec.followers:
                if name not in ph.forces:
                    if positioned(ph, name):
                        continue  # its unforced coordinates are positioned or free of force
                    raise SpecError(f"{path}.forces", f"expected a force profile for every follower, {name!r} is missing")
                _profiles(ph.forces[name], coords, f"{path}.forces.{name}", t0, ph.t_end)
        t0 = ph.t_end
    _continuity(spec)


def _profiles(group, coords, path, t0, t1) -> None:
    for k, prof in group.given().items():
        if k not in coords:
            raise SpecError(f"{path}.{k}", f"coordinate {k!r} does not exist in this space; expected one of {list(coords)}")
        try:
            prof.check(t0, t1)
            if isinstance(prof, Table):
                prof.spline  # noqa: B018 - reads and validates the file
        except ValueError as err:
            raise SpecError(f"{path}.{k}", str(err)) from None


def _continuity(spec: Spec) -> None:
    """Prescribed poses must not jump at phase boundaries (forces may, positions may not)."""
    from ocp.spec.trajectory import pose_signals

    sigs = pose_signals(spec)
    for i in range(1, len(sigs)):
        t = spec.phases[i - 1].t_end
        a, b = sigs[i - 1].evaluate([t])[0], sigs[i].evaluate([t])[0]
        for k, c in enumerate(spec.coords):
            if abs(a[k] - b[k]) > 1e-9:
                raise SpecError(
                    f"phases[{i}].trajectory.{c}",
                    f"expected the {spec.conditions} pose to start where phase {spec.phases[i - 1].name!r} ends ({a[k]:.9g}), got {b[k]:.9g}",
                )


def _solvability(spec: Spec, poses) -> None:
    """The blocks the book's algorithms invert must be nonsingular (eqs. (235), (241))."""
    K, D = stiffness_damping(spec, poses)
    obj, lead = spec.object.name, spec.leader
    conn_path = spec.elastic.path  # the YAML path of a contact's stiffness/damping in the element

    def smin(M):
        return np.linalg.svd(M, compute_uv=False).min() if M.size else np.inf

    if spec.conditions == "object":
        if spec.damping:
            Dcv = block(D, spec, [obj], [lead])
            s = smin(Dcv)
            if s <= _TOL * max(np.abs(D).max(), 1.0):
                raise SpecError(
                    conn_path(lead, "damping"),
                    f"the leader {lead!r} has a singular damping block D_cv (smallest singular value {s:.3g}); "
                    "with damping: true and conditions: object its motion comes from the damped object constraint (235), which needs D_cv nonsingular",
                )
        else:
            s = smin(block(K, spec, [obj], [lead]))
            if s <= _TOL * max(np.abs(K).max(), 1.0):
                raise SpecError(
                    conn_path(lead, "stiffness"),
                    f"the leader {lead!r} has a singular stiffness block c_v (smallest singular value {s:.3g}); the holonomic object constraint (241) needs it nonsingular",
                )
    if spec.damping:
        for name in spec.followers:
            if spec.contact(name).mass == 0:
                s = smin(block(D, spec, [name], [name]))
                if s <= _TOL * max(np.abs(D).max(), 1.0):
                    raise SpecError(
                        conn_path(name, "damping"),
                        f"the massless follower {name!r} has a singular damping block (smallest singular value {s:.3g}); with damping: true its motion is a first-order ODE that needs it nonsingular",
                    )


def _arms(spec: Spec) -> int:
    """Check every arm against its URDF; the number of joints of all arms together."""
    arms = [(i, c) for i, c in enumerate(spec.contacts) if c.arm is not None]
    if not arms:
        return 0
    from ocp.arms import load_arm  # needs the compiled bridge: an install without it fails here, loudly
    from ocp.arms.robots import arm_urdf
    from ocp.core.names import NAME_RULE, is_name

    total = 0
    for i, c in arms:
        arm = load_arm(c.name, c.arm, spec.base_dir, gravity=spec.gravity, yaml_path=f"contacts[{i}].arm")
        # the joints name columns (q.<arm>.<joint>) like any node: the same rule
        bad = [j for j in arm.joint_names if not is_name(j)]
        if bad:
            where = arm_urdf(c.arm, spec.base_dir, f"contacts[{i}].arm").yaml_path  # .urdf or .robot
            raise SpecError(where, f"joint {bad[0]!r} of the URDF breaks the name rule (joint names "
                                   f"become columns q.{c.name}.<joint>): expected {NAME_RULE}")
        _joint_rows(spec, i, c.name, arm.nq)
        total += arm.nq
    return total


def _joint_rows(spec: Spec, i: int, name: str, nq: int) -> None:
    """An arm in the NLP (joint_space) must be able to follow its contact's n coordinates."""
    opts = spec.collocation
    if not opts.joint_space:
        return
    if nq < spec.n:
        raise SpecError(f"contacts[{i}].arm", f"arm {name!r} has {nq} joints, but its closure (258) in {spec.space!r} has "
                                              f"at least {spec.n} rows: with collocation.joint_space it cannot follow the contact")
    # more joints than closure rows is fine: the posture term resolves the redundancy
    # (docs/method.md, "Redundant arms in joint space")
