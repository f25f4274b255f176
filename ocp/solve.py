"""The one entry point shared by the Python API and the CLI: spec → method → kinematics → nominal."""
from __future__ import annotations

import time
from pathlib import Path

from . import progress
from .columns import SCALES, equilibrium_residual
from .elastic import build
from .errors import SolveError
from .nominal import Nominal, Status
from .spec import Spec, load
from .task import Task

METHODS = ("book", "collocation")


def _method(name: str):
    if name == "book":
        from .book import solve_book

        return solve_book
    if name == "collocation":
        from .collocation import solve_collocation

        return solve_collocation
    raise ValueError(f"unknown method {name!r}; expected one of {METHODS}")


def add_joints(spec: Spec, nominal: Nominal) -> Nominal:
    """Inverse kinematics (258) and torques (259) for every contact that has an arm.

    A nominal that already carries every arm's joint columns (collocation with
    ``joint_space: true``: q, dq, ddq, tau of the NLP solution) is returned as it is.
    """
    arms = [c.name for c in spec.contacts if c.arm is not None]
    if not arms or all(nominal.names(f"q.{nm}.") for nm in arms):
        return nominal
    from .arms import joint_nominal_columns

    tic = time.perf_counter()
    cols, units, residuals = joint_nominal_columns(spec, nominal)
    out = nominal.with_columns(cols, units)
    return out.with_meta(
        timings={**nominal.meta.timings, "joints": time.perf_counter() - tic},
        residuals={**nominal.meta.residuals, **residuals},
    )


def _distribute(spec: Spec, method: str, options: dict) -> tuple[Spec, list[str], list[str]]:
    """``forces: distributed`` phases prescribed by :mod:`ocp.distribution` (not in the collocation's
    optimal mode, where the follower forces of motion phases are the NLP's own unknowns).

    Returns the prescribed spec, notes for the nominal, and a message per phase whose written
    torques the second stage left above an effort limit (the nominal is then INACCURATE)."""
    mode = options.get("mode", spec.collocation.mode)
    # ocp.distribution.distributed_phases without importing it (SciPy's interpolation): most specs have none
    if not any(ph.forces == "distributed" for ph in spec.phases) or (method == "collocation" and mode == "optimal"):
        return spec, [], []
    from .distribution import distributed_spec
    from .distribution_horizon import TOL

    def book_with_joints(s: Spec):
        from .book import solve_book

        model = build(s)
        return model, add_joints(s, solve_book(s, model=model))

    with progress.stage("load distribution"):
        out, dists = distributed_spec(spec, book_with_joints)
    notes, over = [], []
    for i, d in dists.items():
        active = sorted({lab for lab in d.labels if d.active(lab).any()})
        stage = (f"; {d.passes} whole-horizon passes, the written torques within their limits to "
                 f"{d.residual['torque_excess_relative']:.2g} relative" if d.passes else "")
        notes.append(f"phase {spec.phases[i].name!r}: forces distributed by {len(d.t)} QPs in {d.seconds:.3g} s "
                     f"(object equation {d.residual['object_equation_relative']:.2g} relative{stage}); "
                     f"active bounds: {', '.join(active) or 'none'}")
        if d.residual.get("torque_excess_relative", 0.0) > TOL:
            over.append(_excess_message(spec.phases[i].name, d))
    return out, notes, over


def _excess_message(phase: str, d) -> str:
    """The joint, time and size of the largest written torque past its limit in a distributed phase."""
    rel, joint, lim, t = d.worst_excess()
    return (f"phase {phase!r}: load distribution left the torque of {joint} {rel:.2g} relative above its "
            f"effort limit {lim:.4g} at t = {t:.4g} s (the second stage kept its best iterate)")


def solve(spec: Spec | str | Path, method: str = "book", joints: bool = True, **options) -> Nominal:
    """Compute the nominal of a spec.

    Parameters
    ----------
    spec : Spec or path
        A validated spec, or the path of a YAML file.
    method : {"book", "collocation"}
    joints : bool
        Add joint motions and torques for contacts with arms.
    **options
        Passed to the method (collocation: solver, intervals, ...).

    Raises
    ------
    SpecError, ModelError, SolveError
    """
    spec = load(spec) if not isinstance(spec, Spec) else spec
    spec, notes, over = _distribute(spec, method, options)
    with progress.stage(method):
        model = build(spec)
        nominal = _method(method)(spec, model=model, **options)
    if over and nominal.meta.status is Status.SOLVED:
        nominal = nominal.with_meta(status=Status.INACCURATE, messages=(*nominal.meta.messages, *over))
    return checked(spec, model, nominal, method, notes, joints)


def checked(spec: Spec, model, nominal: Nominal, method: str, notes=(), joints: bool = True) -> Nominal:
    """A method's nominal with Newton's law recomputed independently (``equilibrium_*`` residuals,
    refused above 1e-6 relative), the spec file recorded, and the joints added.

    Raises
    ------
    SolveError
        The nominal violates Newton's law (``partial`` holds it).
    """
    if notes:
        nominal = nominal.with_meta(messages=(*nominal.meta.messages, *notes))
    with progress.stage("Newton's law check"):
        res = equilibrium_residual(Task(model), nominal)
    nominal = nominal.with_meta(
        residuals={**nominal.meta.residuals,
                   **{k: v for k, v in res.items() if isinstance(v, float) and k not in SCALES}},
        scales={**nominal.meta.scales, **{k: res[k] for k in SCALES}},
        spec_file=str(Path(spec._source).resolve()) if getattr(spec, "_source", "") else "",
        messages=(*nominal.meta.messages, f"worst equilibrium residual at node {res['equilibrium_worst_node']!r}"),
    )
    # an inaccurate nominal (the mesh budget ran out) is a failure already: keep it whole, with joints
    if res["equilibrium_relative"] > 1e-6 and nominal.meta.status is not Status.INACCURATE:
        raise SolveError(
            f"{method}: the nominal violates Newton's law: worst residual {res['equilibrium_max']:.3g} "
            f"(relative {res['equilibrium_relative']:.3g}) at node {res['equilibrium_worst_node']!r}",
            partial=nominal,
        )
    return add_joints(spec, nominal) if joints else nominal
