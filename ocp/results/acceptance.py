"""What every method's nominal goes through before anyone sees it: Newton's law recomputed
independently of the method, the spec file recorded, the arms' joints added, all from the
:class:`~ocp.model.task.Task` and its :class:`~ocp.model.system.System`, and its smoothness
measured (:mod:`ocp.results.smoothness`): a nominal a controller cannot track is not ``solved``.

It sits in the results layer, below the methods, so that each method's own sensitivity code
(:mod:`ocp.methods.book.sensitivity`, :mod:`ocp.methods.collocation.sensitivity`) checks its nominal exactly as
``ocp solve`` (:mod:`ocp.pipeline`) checks one.
"""
from __future__ import annotations

import time
from pathlib import Path

from ocp.core import progress
from ocp.results.columns import SCALES, equilibrium_residual, newton_rows
from ocp.errors import SolveError
from ocp.model.system import System
from ocp.model.task import Task
from ocp.results.nominal import Nominal, Status
from ocp.results.smoothness import measure, verdict
from ocp.results.support import support_force, with_support

__all__ = ["add_joints", "checked", "contained", "smooth"]


def add_joints(system: System, nominal: Nominal) -> Nominal:
    """Inverse kinematics (258) and torques (259) for every contact of ``system`` that has an arm.

    A nominal that already carries every arm's joint columns (collocation with
    ``joint_space: true``: q, dq, ddq, tau of the NLP solution) is returned as it is.
    """
    arms = system.armed
    if not arms or all(nominal.names(f"q.{nm}.") for nm in arms):
        return nominal
    from ocp.arms import joint_nominal_columns

    tic = time.perf_counter()
    cols, units, residuals = joint_nominal_columns(system, nominal)
    out = nominal.with_columns(cols, units)
    return out.with_meta(
        timings={**nominal.meta.timings, "joints": time.perf_counter() - tic},
        residuals={**nominal.meta.residuals, **residuals},
    )


def checked(task: Task, nominal: Nominal, method: str, notes=(), joints: bool = True) -> Nominal:
    """A method's nominal of ``task`` with Newton's law recomputed independently (``equilibrium_*``
    residuals, refused above 1e-6 relative), the spec file recorded (``system.source``), ``notes``
    added to its messages, and the joints added.

    Raises
    ------
    SolveError
        The nominal violates Newton's law (``partial`` holds it).
    """
    if notes:
        nominal = nominal.with_meta(messages=(*nominal.meta.messages, *notes))
    with progress.stage("Newton's law check"):
        res = equilibrium_residual(task, nominal)
    if any(ph.supported for ph in task.system.phases):
        nominal = with_support(task, nominal, support_force(task, nominal, newton_rows(task, nominal)), res["force_scale"])
    nominal = nominal.with_meta(
        residuals={**nominal.meta.residuals,
                   **{k: v for k, v in res.items() if isinstance(v, float) and k not in SCALES}},
        scales={**nominal.meta.scales, **{k: res[k] for k in SCALES}},
        spec_file=str(Path(task.system.source).resolve()) if task.system.source else "",
        messages=(*nominal.meta.messages, f"worst equilibrium residual at node {res['equilibrium_worst_node']!r}"),
    )
    # an inaccurate nominal (the mesh budget ran out) is a failure already: keep it whole, with joints
    if res["equilibrium_relative"] > 1e-6 and nominal.meta.status is not Status.INACCURATE:
        raise SolveError(
            f"{method}: the nominal violates Newton's law: worst residual {res['equilibrium_max']:.3g} "
            f"(relative {res['equilibrium_relative']:.3g}) at node {res['equilibrium_worst_node']!r}",
            partial=nominal,
        )
    nominal = add_joints(task.system, nominal) if joints else nominal
    return smooth(contained(task.system, nominal))


def contained(system: System, nominal: Nominal) -> Nominal:
    """Under leader conditions (the object's displacement free), the nominal with the object's
    MC checked against the figure of the contact points at every sample
    (:mod:`ocp.results.containment`): ``containment_outside`` (m) in its residuals, and a solved
    nominal whose MC leaves the figure by more than the margin ``inaccurate``, with the message
    naming the time and distance.  Other conditions prescribe the object: returned as it is."""
    if system.conditions != "leader" or len(system.contacts) < 2:
        return nominal
    from ocp.results.containment import containment, message

    pos = system.space.position_dim
    found = containment(nominal.t, nominal.block("Y", system.object)[:, :pos],
                        [nominal.block("Y", c)[:, :pos] for c in system.contacts])
    note = message(found, system.object)
    status = Status.INACCURATE if note and nominal.meta.status is Status.SOLVED else nominal.meta.status
    return nominal.with_meta(status=status, messages=(*nominal.meta.messages, *([note] if note else [])),
                             residuals={**nominal.meta.residuals, "containment_outside": found["outside"]})


def smooth(nominal: Nominal) -> Nominal:
    """The nominal with its smoothness measured (:mod:`ocp.results.smoothness`: ``smoothness_rate``,
    ``smoothness_chatter`` in its residuals); a solved nominal beyond a tolerance is
    ``inaccurate``, with the column and time named: it is not one a controller can track."""
    m = measure(nominal)
    found = verdict(m)
    status = Status.INACCURATE if found and nominal.meta.status is Status.SOLVED else nominal.meta.status
    return nominal.with_meta(status=status, messages=(*nominal.meta.messages, *found),
                             residuals={**nominal.meta.residuals, "smoothness_rate": m["rate"],
                                        "smoothness_chatter": m["chatter"]})
