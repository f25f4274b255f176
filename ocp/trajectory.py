"""Per-phase signals of a spec: the prescribed pose (object or leader) and the follower forces.

Omitted pose coordinates hold the value the previous phase ended with (the unloaded pose in
the first phase).  Omitted force coordinates are zero.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .profiles import Hold, Signal
from .spec_model import Spec


def _start_pose(spec: Spec) -> np.ndarray:
    from .linear import unloaded_poses

    name = spec.object.name if spec.conditions == "object" else spec.leader
    if spec.conditions == "object":
        return np.asarray(spec.object.pose, dtype=float)
    return unloaded_poses(spec)[name]


def pose_signals(spec: Spec) -> list[Signal]:
    """Signal of the prescribed pose (n components) for every phase."""
    current = _start_pose(spec)
    out = []
    for (t0, t1), ph in zip(spec.phase_times(), spec.phases):
        given = ph.trajectory.given()
        profs = [given.get(c, Hold(value=float(current[k]))) for k, c in enumerate(spec.coords)]
        sig = Signal(profs, t0, t1)
        out.append(sig)
        current = sig.evaluate([t1])[0]
    return out


@dataclass(frozen=True)
class FollowerForce:
    signal: Signal
    frame: str  # "world" or "object"


def force_signals(spec: Spec) -> list[dict[str, FollowerForce] | str]:
    """Per phase: follower name -> FollowerForce, or the string 'coordinated'.

    A ``distributed`` phase reads as ``coordinated``: the motion its load distribution starts from
    (:mod:`ocp.distribution` then prescribes its forces).
    """
    out = []
    for (t0, t1), ph in zip(spec.phase_times(), spec.phases):
        if ph.forces in ("coordinated", "distributed"):
            out.append("coordinated")
            continue
        phase = {}
        for name, fp in ph.forces.items():
            given = fp.given()
            profs = [given.get(c, Hold(value=0.0)) for c in spec.coords]
            phase[name] = FollowerForce(Signal(profs, t0, t1), fp.frame)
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
