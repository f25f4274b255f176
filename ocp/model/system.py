"""The system: everything a method needs of a spec, built once (:func:`ocp.pipeline.system_of`).

A :class:`System` holds the nodes in the internal order (leader, followers, object), their
masses and unloaded poses, the coordinate space, the phases with their prescribed pose and
follower-force signals, the output grid, the elastic model's named CasADi Functions
(:mod:`ocp.model.elastic`), the arms and the options of load distribution, loaded once.  Below
the spec package nothing reads a :class:`~ocp.spec.Spec`: the methods see a
:class:`~ocp.model.task.Task` of a System, the outputs read a System or a nominal.

``name`` and ``hash`` are the asking spec's: a nominal records them whatever its method or load
distribution did on the way (``ocp simulate`` and ``ocp animate`` recognize its spec by them).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ocp.core.profiles import Signal
from ocp.core.space import Space
from ocp.model.elastic import ElasticModel


@dataclass(frozen=True)
class Node:
    """One node of the elastic system: a contact point or the object.

    Attributes
    ----------
    mass : float
        kg (0: massless).
    inertia : float or (3, 3) array
        Rotational inertia about its centre, kg·m² (0 for a massless node).
    unloaded : (n,) array
        Its pose in the unloaded state (m, rad).
    """

    name: str
    mass: float
    inertia: object
    unloaded: np.ndarray


@dataclass(frozen=True)
class Phase:
    """One phase of the task as the spec states it.

    Attributes
    ----------
    kind : {"gripping", "motion"}
    forces : {"prescribed", "coordinated", "distributed"}
        Where the followers' forces come from: their signals, the book's Stage 1, or load
        distribution (:mod:`ocp.distribution`, whose schedule a :class:`~ocp.model.task.Task`
        then takes).
    pose : Signal
        The prescribed node's pose (m, rad).
    signals : dict follower -> FollowerForce
        The follower-force signals of a ``prescribed`` phase (empty otherwise).
    positions : dict contact -> ContactPosition
        The contacts' coordinates prescribed in the world frame (``phases[i].positions``): their
        forces on those coordinates are unknowns given by their Newton rows.
    supported : bool
        The object rests on its support (``object.support``, gripping phases): its row gives the
        support's force instead of being an equation.
    """

    index: int
    name: str
    kind: str
    t0: float
    t1: float
    forces: str
    pose: Signal
    signals: dict = field(default_factory=dict, repr=False)
    positions: dict = field(default_factory=dict, repr=False)
    supported: bool = False


@dataclass(frozen=True)
class System:
    """A cooperative system and its task, ready for a method (build with :func:`ocp.pipeline.system_of`)."""

    name: str
    hash: str
    space: Space
    names: tuple[str, ...]  # internal node order: leader, followers, object
    leader: str
    followers: tuple[str, ...]
    object: str
    contacts: tuple[str, ...]  # the spec's order
    conditions: str  # "object": the object's motion is prescribed; "leader": the leader's
    damping: bool  # damping forces enter the nominal
    gravity: float  # m/s², along −z
    nodes: dict  # name -> Node
    phases: tuple[Phase, ...]
    t: np.ndarray = field(repr=False)  # the output grid, s
    index: tuple = field(repr=False)  # per phase, the indices of its samples in ``t``
    model: ElasticModel = field(repr=False)
    arms: dict = field(default_factory=dict, repr=False)  # contact -> ocp.arms.Arm
    base_dir: Path = Path(".")  # the spec's folder (its URDFs and meshes)
    source: str = ""  # the spec file, when it came from one
    dt: float = 0.0  # the output step, s
    # the options of load distribution (ocp.spec.options.DistributionSpec: min_squeeze, weights)
    distribution: object = field(default=None, repr=False)
    element: object = field(default=None, repr=False)  # the elastic interconnection (ocp.elements.base.Element)
    # reference: loaded: the measured and the derived unloaded state (ocp.methods.book.loaded.LoadedReference)
    reference: object = field(default=None, repr=False)

    # ------------------------------------------------------------------ derived facts
    @property
    def n(self) -> int:
        """Coordinates per node."""
        return self.space.n

    @property
    def coords(self) -> tuple[str, ...]:
        return self.space.coords

    @property
    def theta(self):
        """The spec leaves written as CasADi parameters (:func:`ocp.spec.parameters.parameters_of`), or None."""
        return self.model.theta

    @property
    def t_start(self) -> float:
        return self.phases[0].t0

    @property
    def t_end(self) -> float:
        return self.phases[-1].t1

    def phase_times(self) -> list[tuple[float, float]]:
        return [(ph.t0, ph.t1) for ph in self.phases]

    @property
    def distributed(self) -> list[int]:
        """Indices of the phases whose follower forces load distribution sets."""
        return [ph.index for ph in self.phases if ph.forces == "distributed"]

    @property
    def armed(self) -> tuple[str, ...]:
        """The contacts that have an arm, in the spec's order."""
        return tuple(c for c in self.contacts if c in self.arms)

