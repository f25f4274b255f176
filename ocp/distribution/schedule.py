"""Load distribution's choice as the follower forces of a phase: the entry of a force schedule.

A :class:`~ocp.model.task.Task` takes the follower forces of its ``distributed`` phases as a
schedule ``{phase index: {follower: FollowerForce}}`` (``Task(system, forces=...)``,
``task.with_forces``).  Each follower's signal is a world-frame wrench whose coordinates are
C² cubic splines through the distribution's samples (not-a-knot, or clamped to zero rate at an end
where the whole-horizon stage holds the forces stationary, :mod:`ocp.distribution.smoothing`):
a ``table`` profile of
:mod:`ocp.core.profiles` whose spline is held in memory instead of read from a file, so that the
book and the collocation evaluate it, numerically and symbolically, as any table.
"""
from __future__ import annotations

import numpy as np
from pydantic import PrivateAttr
from scipy.interpolate import CubicSpline

from ocp.core.profiles import Signal, Table
from ocp.model.system import System
from ocp.spec.trajectory import FollowerForce

__all__ = ["Samples", "end_conditions", "follower_forces"]


def end_conditions(rest=(False, False), shape=()) -> tuple:
    """The splines' ``bc_type``: clamped (zero rate) at an end where ``rest`` says the forces are
    held stationary, not-a-knot elsewhere; ``shape``: that of one sample's values."""
    return tuple((1, np.zeros(shape)) if r else "not-a-knot" for r in rest)


class Samples(Table):
    """A ``table`` profile whose spline is given in memory (no file behind it)."""

    _given: object = PrivateAttr(default=None)

    @property
    def spline(self):
        return self._given

    @classmethod
    def through(cls, name: str, t: np.ndarray, v: np.ndarray, rest=(False, False)) -> "Samples":
        """The C² cubic spline through ``v`` at the times ``t`` (s), ends by :func:`end_conditions`;
        ``name`` its column."""
        prof = cls.model_construct(kind="table", file="", column=name, time_column="t")
        prof._given = CubicSpline(t, v, bc_type=end_conditions(rest))
        return prof


def follower_forces(system: System, phase: int, dist) -> dict[str, FollowerForce]:
    """Phase ``phase``'s follower forces as ``dist`` (a :class:`~ocp.distribution.qp.Distribution`)
    chose them at its samples: per follower, a world-frame signal through them."""
    ph = system.phases[phase]
    return {f: FollowerForce(Signal([Samples.through(f"F.{f}.{c}", dist.t, dist.forces[f][:, j], dist.rest)
                                     for j, c in enumerate(system.coords)], ph.t0, ph.t1), "world")
            for f in system.followers}
