"""The one entry point shared by the Python API and the CLI: spec → System → Task → method → nominal.

The spec's boundary: :func:`system_of` builds the :class:`~ocp.model.system.System` once, and
this module alone resolves a method's options from the spec (:func:`method_options`, through the
spec layer's validation gate).  Below it nothing reads the spec: load distribution hands its
choice back as a force schedule that the :class:`~ocp.model.task.Task` takes, the method solves
the task, and :func:`~ocp.results.acceptance.checked` checks the nominal against it and adds
the joints.
"""
from __future__ import annotations

from pathlib import Path

from ocp import methods
from ocp.core import progress
from ocp.model.elastic import build
from ocp.model.system import System, assemble
from ocp.model.task import Task
from ocp.results.acceptance import add_joints, checked
from ocp.results.nominal import Nominal, Status
from ocp.spec import Spec, load, with_collocation
from ocp.spec.parameters import Parameters

# checked and add_joints live in ocp.results.acceptance
__all__ = ["add_joints", "checked", "method_options", "node_sensitivities", "solve", "system_of"]

# The spec layer's validation gate of each section that holds a method's options
# (:attr:`ocp.methods.Method.options_section`): the section with overrides, validated with the spec.
_GATES = {"collocation": with_collocation}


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


def method_options(spec: Spec, method: methods.Method, overrides: dict):
    """The options ``method`` is handed: its spec section (``method.options_section``) with
    ``overrides`` applied and validated with the whole spec, the section as it is without
    overrides, None for a method without a section (``overrides`` are checked first).

    Raises
    ------
    SpecError
        An option the method does not take, or overrides the spec refuses.
    """
    method.check(overrides)
    section = method.options_section
    if section is None:
        return None
    return getattr(_GATES[section](spec, **overrides) if overrides else spec, section)


def _distributed(task: Task, method: methods.Method, options) -> tuple[Task, list[str], list[str]]:
    """The task with its ``forces: distributed`` phases' follower forces from :mod:`ocp.distribution`
    where the method asks for it (:meth:`ocp.methods.Method.distributes`: not the collocation's
    optimal mode, where the follower forces of motion phases are the NLP's own unknowns).

    Returns the task, notes for the nominal, and a message per phase whose written torques the
    second stage left above an effort limit (the nominal is then INACCURATE)."""
    system = task.system
    # the System's distributed phases without importing ocp.distribution (SciPy's interpolation)
    if not system.distributed or not method.distributes(options):
        return task, [], []
    from ocp.distribution import distributed_forces
    from ocp.distribution.horizon import TOL
    from ocp.methods.book import solve_book

    def book_with_joints(t: Task) -> Nominal:
        return add_joints(t.system, solve_book(t))

    with progress.stage("load distribution"):
        schedule, dists = distributed_forces(task, book_with_joints)
    notes, over = [], []
    for i, d in dists.items():
        name = system.phases[i].name
        active = sorted({lab for lab in d.labels if d.active(lab).any()})
        stage = (f"; {d.passes} whole-horizon passes, the written torques within their limits to "
                 f"{d.residual['torque_excess_relative']:.2g} relative" if d.passes else "")
        notes.append(f"phase {name!r}: forces distributed by {len(d.t)} QPs in {d.seconds:.3g} s "
                     f"(object equation {d.residual['object_equation_relative']:.2g} relative{stage}); "
                     f"active bounds: {', '.join(active) or 'none'}")
        if d.residual.get("torque_excess_relative", 0.0) > TOL:
            over.append(_excess_message(name, d))
    return task.with_forces(schedule), notes, over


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
        Overrides of the method's options (collocation: the fields of ``collocation:``, e.g.
        solver, intervals; the book takes none).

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
    opts = method_options(spec, m, options)
    with progress.stage("system"):
        system = system_of(spec)
    task, notes, over = _distributed(Task(system), m, opts)
    with progress.stage(m.name):
        nominal = m.solve(task, opts)
    if over and nominal.meta.status is Status.SOLVED:
        nominal = nominal.with_meta(status=Status.INACCURATE, messages=(*nominal.meta.messages, *over))
    return checked(task, nominal, m.name, notes, joints)


def node_sensitivities(spec: Spec | str | Path, method: str, theta: Parameters, **options):
    """The nominal of a spec without joints, and the derivatives of its node columns in the spec
    leaves ``theta`` (:func:`ocp.spec.parameters.parameters_of`), by the method's own
    differentiation (:meth:`ocp.methods.Method.sensitivities`).

    Returns
    -------
    (nominal, ∂columns/∂θ as (M, len(theta)) arrays by column, their units)

    Raises
    ------
    SpecError
        As :func:`solve`.
    ModelError, SolveError
    """
    m = methods.get(method)
    m.check(options)
    spec = load(spec) if not isinstance(spec, Spec) else spec
    opts = method_options(spec, m, options)
    return m.sensitivities(Task(system_of(spec, theta)), opts)
