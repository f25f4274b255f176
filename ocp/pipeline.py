"""The one entry point shared by the Python API and the CLI: spec → method → kinematics → nominal."""
from __future__ import annotations

from pathlib import Path

from ocp import methods
from ocp.core import progress
from ocp.model.elastic import build
from ocp.model.system import System, assemble
from ocp.results.acceptance import add_joints, checked
from ocp.results.nominal import Nominal, Status
from ocp.spec import Spec, load
from ocp.spec.parameters import Parameters

__all__ = ["add_joints", "checked", "solve", "system_of"]  # checked and add_joints live in ocp.results.acceptance


def system_of(spec: Spec, theta: Parameters | None = None) -> System:
    """The :class:`~ocp.model.system.System` of a spec, built once: its nodes, phases and signals,
    output grid, elastic model and arms (the spec's boundary: nothing below reads the spec).

    Parameters
    ----------
    theta : Parameters, optional
        Spec leaves written as CasADi parameters too (:func:`ocp.spec.parameters.parameters_of`):
        the model and the signals are then also parametric (sensitivities).
    """
    return assemble(spec, build(spec, theta))


def _distribute(spec: Spec, method: methods.Method, options: dict) -> tuple[Spec, list[str], list[str]]:
    """``forces: distributed`` phases prescribed by :mod:`ocp.distribution` where the method asks
    for it (:meth:`ocp.methods.Method.distributes`: not the collocation's optimal mode, where the
    follower forces of motion phases are the NLP's own unknowns).

    Returns the prescribed spec, notes for the nominal, and a message per phase whose written
    torques the second stage left above an effort limit (the nominal is then INACCURATE)."""
    # ocp.distribution.distributed_phases without importing it (SciPy's interpolation): most specs have none
    if not any(ph.forces == "distributed" for ph in spec.phases) or not method.distributes(spec, options):
        return spec, [], []
    from ocp.distribution import distributed_spec
    from ocp.distribution.horizon import TOL

    def book_with_joints(s: Spec):
        from ocp.methods.book import solve_book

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
    method : str
        A name of :func:`ocp.methods.names` ("book", "collocation").
    joints : bool
        Add joint motions and torques for contacts with arms.
    **options
        Passed to the method (collocation: the fields of ``collocation:``, e.g. solver,
        intervals; the book takes none).

    Raises
    ------
    SpecError
        An invalid spec, an unknown method, or an option the method does not take (named, with
        the method, before any work is done).
    ModelError, SolveError
    """
    m = methods.get(method)
    m.check(options)
    spec = load(spec) if not isinstance(spec, Spec) else spec
    spec, notes, over = _distribute(spec, m, options)
    with progress.stage(m.name):
        model = build(spec)
        nominal = m.solve(spec, model=model, **options)
    if over and nominal.meta.status is Status.SOLVED:
        nominal = nominal.with_meta(status=Status.INACCURATE, messages=(*nominal.meta.messages, *over))
    return checked(spec, model, nominal, m.name, notes, joints)

