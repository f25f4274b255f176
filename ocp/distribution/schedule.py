"""Load distribution's choice as the follower forces of a phase: the entry of a force schedule.

A :class:`~ocp.model.task.Task` takes the follower forces of its ``distributed`` phases as a
schedule ``{phase index: {follower: FollowerForce}}`` (``Task(system, forces=...)``,
``task.with_forces``).  Each follower's signal is a world-frame wrench whose coordinates are
C² cubic splines (not-a-knot) through the distribution's samples: a ``table`` profile of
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

__all__ = ["Samples", "follower_forces"]


class Samples(Table):
    """A ``table`` profile whose spline is given in memory (no file behind it)."""

    _given: object = PrivateAttr(default=None)

    @property
    def spline(self):
        return self._given

    @classmethod
    def through(cls, name: str, t: np.ndarray, v: np.ndarray) -> "Samples":
        """The C² cubic spline (not-a-knot) through ``v`` at the times ``t`` (s); ``name`` its column."""
        prof = cls.model_construct(kind="table", file="", column=name, time_column="t")
        prof._given = CubicSpline(t, v, bc_type="not-a-knot")
        return prof


def follower_forces(system: System, phase: int, dist) -> dict[str, FollowerForce]:
    """Phase ``phase``'s follower forces as ``dist`` (a :class:`~ocp.distribution.qp.Distribution`)
    chose them at its samples: per follower, a world-frame signal through them."""
    ph = system.phases[phase]
    return {f: FollowerForce(Signal([Samples.through(f"F.{f}.{c}", dist.t, dist.forces[f][:, j])
                                     for j, c in enumerate(system.coords)], ph.t0, ph.t1), "world")
            for f in system.followers}
