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
import numpy as np

from ocp.core.space import Space
from ocp.model.elastic import Plant, build
from ocp.model.system import Node, Phase, System
from ocp.model.task import Task
from ocp.results.acceptance import add_joints, checked
from ocp.results.nominal import Nominal, Status
from ocp.results.stage1 import with_stage1
from ocp.spec import Spec, as_array, load, with_collocation
from ocp.spec.linear import nodes_of, stiffness_damping, unloaded_poses
from ocp.spec.parameters import Parameters
from ocp.spec.checks_positions import supported
from ocp.spec.trajectory import force_signals, grid, pose_signals, position_signals, unloaded_parametric

# checked and add_joints live in ocp.results.acceptance
__all__ = ["WorkerVariant", "add_joints", "checked", "loaded_reference", "method_options", "node_sensitivities",
           "plant_of", "solve", "system_of"]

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
    unloaded, reference = _reference(spec)
    plant = _plant(unloaded, theta)
    model = build(plant, theta)
    nodes = {nm: Node(nm, mass, inertia, plant.unloaded[nm]) for nm, (mass, inertia) in plant.masses.items()}
    poses, forces, positions = pose_signals(spec, theta), force_signals(spec, theta), position_signals(spec, theta)
    phases = tuple(
        Phase(i, ph.name, ph.kind, t0, t1, ph.forces if isinstance(ph.forces, str) else "prescribed", poses[i],
              forces[i] if isinstance(forces[i], dict) else {}, positions[i], supported(spec, i))
        for i, ((t0, t1), ph) in enumerate(zip(spec.phase_times(), spec.phases)))
    t, index = grid(spec)
    arms = {}
    if any(c.arm is not None for c in spec.contacts):
        from ocp.arms import load_arm  # the compiled bridge: only for specs with arms

        arms = {c.name: load_arm(c.name, c.arm, spec.base_dir, gravity=spec.gravity, yaml_path=f"contacts[{i}].arm")
                for i, c in enumerate(spec.contacts) if c.arm is not None}
    return System(name=spec.name, hash=spec.hash, space=model.space, names=spec.node_names, leader=spec.leader,
                  followers=spec.followers, object=spec.object.name, contacts=spec.contact_names,
                  conditions=spec.conditions, damping=spec.damping, gravity=float(spec.gravity), nodes=nodes,
                  phases=phases, t=t, index=tuple(index), model=model, arms=arms, base_dir=spec.base_dir,
                  source=str(getattr(spec, "_source", "") or ""), dt=float(spec.dt), distribution=spec.distribution,
                  element=plant.element, reference=reference)


def _masses(spec: Spec) -> dict:
    """name -> (mass, inertia) of every node, the inertia as the mass matrix takes it: a (3, 3)
    array in space, a number in the plane, zero for a massless node (whatever the spec says)."""
    rot = Space.of(spec.space).rotation_dim
    out = {}
    for name, m, inertia in [(spec.object.name, spec.object.mass, spec.object.inertia),
                             *((c.name, c.mass, c.inertia) for c in spec.contacts)]:
        if m == 0:
            inertia = np.zeros((3, 3)) if rot == 3 else 0.0
        elif rot == 3:
            inertia = as_array(inertia, 3, "inertia", "inertia", False)
        out[name] = (m, inertia)
    return out


def plant_of(spec: Spec, theta: Parameters | None = None) -> Plant:
    """What the elastic model is written from (:class:`~ocp.model.elastic.Plant`): the spec's
    element, nodes, masses, unloaded poses and hand-assembled K, D (with ``reference: loaded``,
    of the unloaded state derived from the measured poses)."""
    return _plant(_reference(spec)[0], theta)


def _reference(spec: Spec):
    """``(spec of the unloaded state, LoadedReference or None)``: the spec itself with
    ``reference: unloaded``; with ``loaded``, the spec of the unloaded state derived from its
    measured poses (:mod:`ocp.spec.reference`, :mod:`ocp.methods.book.loaded`)."""
    if spec.reference != "loaded":
        return spec, None
    from ocp.methods.book.loaded import unloaded_of_loaded
    from ocp.spec.reference import fixed_node, measured_poses, start_forces, unloaded_spec

    derived = unloaded_of_loaded(lambda poses: build(_plant(unloaded_spec(spec, poses))), measured_poses(spec),
                                 fixed_node(spec), spec.object.name, start_forces(spec))
    return unloaded_spec(spec, derived.unloaded), derived


def loaded_reference(spec: Spec):
    """The measured and the derived unloaded state of a ``reference: loaded`` spec
    (:class:`ocp.methods.book.loaded.LoadedReference`), None for an unloaded reference."""
    return _reference(spec)[1]


def _plant(spec: Spec, theta: Parameters | None = None) -> Plant:
    unloaded = unloaded_poses(spec)
    K, D = stiffness_damping(spec, unloaded)
    return Plant(element=spec.elastic, nodes=nodes_of(spec), masses=_masses(spec), unloaded=unloaded, K=K, D=D,
                 gravity=float(spec.gravity), damping=spec.damping,
                 unloaded_theta=None if theta is None else unloaded_parametric(spec, theta))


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


def _book_with_joints(task: Task) -> Nominal:
    """The book nominal of ``task`` with its arms' joints: what load distribution and the optimal
    mode's initial guess start from."""
    from ocp.methods.book import solve_book

    return add_joints(task.system, solve_book(task))


def _distributed(task: Task, method: methods.Method, options) -> tuple[Task, list[str], list[str], dict]:
    """The task with its ``forces: distributed`` phases' follower forces from :mod:`ocp.distribution`
    where the method asks for it (:meth:`ocp.methods.Method.distributes`: not the collocation's
    optimal mode, where the follower forces of motion phases are the NLP's own unknowns).

    Returns the task, notes for the nominal, a message per phase whose written torques the
    second stage left above an effort limit (the nominal is then INACCURATE), and the
    whole-horizon stage's record per phase that ran it (``meta.distribution``)."""
    system = task.system
    # the System's distributed phases without importing ocp.distribution (SciPy's interpolation)
    if not system.distributed or not method.distributes(options):
        return task, [], [], {}
    from ocp.distribution import distributed_forces
    from ocp.distribution.horizon import TOL

    with progress.stage("load distribution"):
        schedule, dists = distributed_forces(task, _book_with_joints)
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
    record = {system.phases[i].name: d.stage for i, d in dists.items() if d.stage}
    return task.with_forces(schedule), notes, over, record


def _book_guess(task: Task, method: methods.Method, options) -> tuple[Nominal | None, list[str]]:
    """The book nominal of ``task`` with joints, where the method starts from it
    (:meth:`ocp.methods.Method.starts_from_book`: the collocation's optimal mode in joint space);
    for ``forces: distributed`` phases with the load distribution's forces (the optimal mode itself
    does not distribute).  None, and a note, where the book method cannot solve the task: the method
    then starts from its own guess."""
    if not method.starts_from_book(options):
        return None, []
    from ocp.errors import ModelError, SolveError

    with progress.stage("initial guess"):
        try:
            t = task
            if task.system.distributed:
                from ocp.distribution import distributed_forces

                schedule, _ = distributed_forces(task, _book_with_joints)
                t = task.with_forces(schedule)
            return _book_with_joints(t), []
        except (ModelError, SolveError) as err:
            note = (f"initial guess: the book nominal failed ({str(err).splitlines()[0]}); the collocation "
                    "started from the start equilibrium")
            return None, [note]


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
    task, notes, over, record = _distributed(Task(system), m, opts)
    guess, guess_notes = _book_guess(task, m, opts)
    with progress.stage(m.name):
        nominal = m.solve(task, opts, guess=guess) if guess is not None else m.solve(task, opts)
    notes = [*notes, *guess_notes]
    if record:
        nominal = nominal.with_meta(distribution=record)
    if over and nominal.meta.status is Status.SOLVED:
        nominal = nominal.with_meta(status=Status.INACCURATE, messages=(*nominal.meta.messages, *over))
    if system.reference is not None:  # the run reports the measured and the derived unloaded state
        nominal = nominal.with_meta(reference=system.reference.record())
        notes = [*notes, system.reference.describe()]
    nominal = checked(task, nominal, m.name, notes, joints)
    return with_stage1(task, nominal) if nominal.meta.status.ok else nominal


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


class WorkerVariant:
    """One variant of a sweep, as its worker solves it: the spec stays here, the sweep
    (:mod:`ocp.outputs.sweep`) asks for Tasks, options and nominals.  The plan's record of a
    variant (its index, values, hash and key) is :class:`ocp.spec.variants.Variant`.

    Parameters
    ----------
    spec : Spec
        The variant, validated.
    """

    def __init__(self, spec: Spec):
        self._spec = spec

    @property
    def distributed(self) -> bool:
        """Whether some phase has ``forces: distributed`` (load distribution runs before the method)."""
        return any(ph.forces == "distributed" for ph in self._spec.phases)

    def solve(self, method: str, **options) -> Nominal:
        """The variant's own nominal (:func:`solve`)."""
        return solve(self._spec, method=method, **options)

    def options(self, method: str, overrides: dict):
        """The method's options for this variant (:func:`method_options`)."""
        return method_options(self._spec, methods.get(method), overrides)

    def task(self, paths=()) -> Task:
        """The variant's Task; with ``paths``, of a system whose spec leaves ``paths`` are CasADi
        parameters (SpecError: a leaf that changes the structure)."""
        if not paths:
            return Task(system_of(self._spec))
        from ocp.spec.parameters import parameters_of

        return Task(system_of(self._spec, parameters_of(self._spec, list(paths))))
