"""Per-phase signals of a spec: the prescribed pose (object or leader), the follower forces and
the contacts' prescribed positions.

Omitted pose coordinates hold the value the previous phase ended with (the unloaded pose in
the first phase).  Omitted force coordinates are zero.

With parameters ``theta`` (:func:`ocp.spec.parameters.parameters_of`) the signals can also be read
as expressions of ``theta`` (:meth:`ocp.core.profiles.Signal.parametric`): a profile's numbers that
are parameters become their symbols, and a held coordinate holds the previous phase's end as
an expression of that phase's parameters.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.errors import SpecError
from ocp.spec.linear import nodes_of, unloaded_poses
from ocp.spec.parameters import Parameters
from ocp.core.profiles import Hold, Signal
from ocp.spec.model import Spec


def unloaded_parametric(spec: Spec, theta: Parameters) -> dict:
    """Unloaded pose of every node, by name: an SX in ``theta.symbol`` for a contact whose
    unloaded pose moves with a parameter (a connection's offset or angle: the pose they imply,
    :meth:`ocp.elements.base.Element.unloaded_parametric`), else the numbers of
    :func:`ocp.spec.linear.unloaded_poses`."""
    out = dict(unloaded_poses(spec))
    out.update(spec.elastic.unloaded_parametric(nodes_of(spec), theta))
    return out


def _start_pose(spec: Spec, theta: Parameters | None = None):
    name = spec.object.name if spec.conditions == "object" else spec.leader
    if spec.conditions == "object":
        return np.asarray(spec.object.pose, dtype=float)
    return (unloaded_poses(spec) if theta is None else unloaded_parametric(spec, theta))[name]


def pose_signals(spec: Spec, theta: Parameters | None = None) -> list[Signal]:
    """Signal of the prescribed pose (n components) for every phase.

    With ``theta``, each signal is also parametric (:meth:`ocp.core.profiles.Signal.parametric`).
    """
    current = _start_pose(spec)
    current_theta = None if theta is None else ca.SX(_start_pose(spec, theta))
    out = []
    for i, ((t0, t1), ph) in enumerate(zip(spec.phase_times(), spec.phases)):
        given = ph.trajectory.given()
        profs = [given.get(c, Hold(value=float(current[k]))) for k, c in enumerate(spec.coords)]
        if theta is None:
            sig = Signal(profs, t0, t1)
        else:
            fields = [_fields(theta, i, "trajectory", c, given[c]) if c in given else {"value": current_theta[k]}
                      for k, c in enumerate(spec.coords)]
            sig = Signal(profs, t0, t1, theta.symbol, fields)
            if out:
                _continuous(spec, theta, i, out[-1].parametric(t0, 0) - sig.parametric(t0, 0))
            current_theta = sig.parametric(t1, 0)
        out.append(sig)
        current = sig.evaluate([t1])[0]
    return out


def _continuous(spec: Spec, theta: Parameters, i: int, jump) -> None:
    """A parameter must keep the pose continuous at the start of phase ``i`` (as the spec's
    load check asks of its numbers): the jump's derivative in it must vanish."""
    J = np.asarray(ca.Function("J", [theta.symbol], [ca.jacobian(jump, theta.symbol)])(theta.values))
    for j in np.flatnonzero(np.any(np.abs(J) > 1e-12, axis=0)):
        k = int(np.flatnonzero(np.abs(J[:, j]) > 1e-12)[0])
        raise SpecError(theta.items[j].path,
                        f"expected a leaf that keeps the {spec.conditions} pose continuous: moving it alone makes "
                        f"{spec.coords[k]} jump where phase {spec.phases[i].name!r} starts (a held coordinate "
                        "follows the previous phase, an explicit start does not)")


def _fields(theta: Parameters, i: int, owner: str, coord: str, profile) -> dict:
    """The numbers of one given profile that are parameters: field -> symbol."""
    out = {}
    for name in type(profile).model_fields:
        sym = theta.field(("profile", i, owner, coord, name))
        if sym is not None:
            out[name] = sym
    return out


@dataclass(frozen=True)
class FollowerForce:
    signal: Signal
    frame: str  # "world" or "object"


def force_signals(spec: Spec, theta: Parameters | None = None) -> list[dict[str, FollowerForce] | str]:
    """Per phase: follower name -> FollowerForce, or the string 'coordinated'.

    A ``distributed`` phase reads as ``coordinated``: the motion its load distribution starts from
    (:mod:`ocp.distribution` then prescribes its forces).  With ``theta``, each signal is also
    parametric.
    """
    out = []
    for i, ((t0, t1), ph) in enumerate(zip(spec.phase_times(), spec.phases)):
        if ph.forces in ("coordinated", "distributed"):
            out.append("coordinated")
            continue
        phase = {}
        for name, fp in ph.forces.items():
            given = fp.given()
            profs = [given.get(c, Hold(value=0.0)) for c in spec.coords]
            if theta is None:
                sig = Signal(profs, t0, t1)
            else:
                fields = [_fields(theta, i, name, c, given[c]) if c in given else {} for c in spec.coords]
                sig = Signal(profs, t0, t1, theta.symbol, fields)
            phase[name] = FollowerForce(sig, fp.frame)
        out.append(phase)
    return out


@dataclass(frozen=True)
class ContactPosition:
    """A contact's prescribed world coordinates in one phase (``phases[i].positions``)."""

    signal: Signal  # n components; a coordinate not in ``coords`` reads 0 and enters nothing
    coords: tuple[int, ...]  # the positioned coordinates' indices


def position_signals(spec: Spec, theta: Parameters | None = None) -> list[dict[str, ContactPosition]]:
    """Per phase: contact name -> its prescribed coordinates (empty where the phase gives none).

    With ``theta``, each signal is also parametric (its numbers' owner is ``positions:<contact>``).
    """
    out = []
    for i, ((t0, t1), ph) in enumerate(zip(spec.phase_times(), spec.phases)):
        phase = {}
        for name, cp in (ph.positions or {}).items():
            given = cp.given()
            profs = [given.get(c, Hold(value=0.0)) for c in spec.coords]
            if theta is None:
                sig = Signal(profs, t0, t1)
            else:
                fields = [_fields(theta, i, f"positions:{name}", c, given[c]) if c in given else {} for c in spec.coords]
                sig = Signal(profs, t0, t1, theta.symbol, fields)
            phase[name] = ContactPosition(sig, tuple(k for k, c in enumerate(spec.coords) if c in given))
        out.append(phase)
    return out


def grid(spec: Spec) -> tuple[np.ndarray, list[np.ndarray]]:
    """The output time grid and, per phase, the indices of its samples.

    Every phase boundary is a grid point; it belongs to the phase that ends there (the first
    sample of a later phase is its own start only for the first phase).
    """
    pieces, index, k = [], [], 0
    for i, (t0, t1) in enumerate(spec.phase_times()):
        steps = int(round((t1 - t0) / spec.dt))
        t = t0 + spec.dt * np.arange(steps + 1)
        t[-1] = t1
        if i > 0:
            t = t[1:]
        pieces.append(t)
        index.append(np.arange(k, k + t.size) if i == 0 else np.arange(k - 1, k + t.size))
        k += t.size
    return np.concatenate(pieces), index
