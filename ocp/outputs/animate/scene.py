"""What an animation shows, as numbers: the scene of a nominal (and of a simulation) per sample.

The scene is computed once and drawn twice, by the HTML viewer and by the video writer, so
both show the same content.  Everything is in the world frame (m, z up):

- per arm and sample, the *link points*: the arm's base (URDF root frame placed by the spec's
  ``base``), every joint frame origin (Pinocchio's ``data.oMi`` after
  ``forwardKinematics``), the tool frame origin and the node (tool frame times the spec's
  ``tool_offset``); consecutive points are the links drawn;
- the node frame of every arm (position and rotation), marked as axes;
- the pose of every node, the object's drawn as an ellipsoid (:func:`object_shape`);
- the contact forces F (the force each contact applies to the elastic network, N), drawn as
  arrows from the contact, and the connections as lines from the object's mass centre to
  each contact.

``line`` and ``planar`` nominals live in the world x-z plane (y = 0): their nodes are placed
there and the viewers look at that plane.
"""
from __future__ import annotations

import dataclasses
import io

import numpy as np

from ocp.errors import ModelError, OcpError, SpecError
from ocp.model.system import System
from ocp.results.nominal import Nominal
from ocp.core.space import Space
from ocp.outputs.animate.chain import Chain

__all__ = ["Layer", "Scene", "build_scene", "object_shape", "pick_samples", "read_simulation"]


@dataclasses.dataclass(frozen=True)
class Layer:
    """One motion drawn in the scene (the nominal, or a simulation of it).

    Attributes
    ----------
    name : str
        ``"nominal"`` or ``"simulation"``.
    links : dict of str to numpy.ndarray, shape (S, P, 3)
        Per arm, the link points (m) at each of the S samples (base, joints, tool, node).
    tool : dict of str to numpy.ndarray, shape (S, 4, 4)
        Per arm, the node frame in the world (homogeneous, m).
    nodes : dict of str to numpy.ndarray, shape (S, 4, 4)
        Per node (contacts, then the object), its frame in the world (homogeneous, m).
    meshes : dict of str to numpy.ndarray, shape (S, G, 4, 4)
        Per arm drawn with meshes, each mesh's placement in the world (m).
    """

    name: str
    links: dict
    tool: dict
    nodes: dict
    meshes: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class Scene:
    """Everything an animation draws, at S selected samples of the nominal.

    Attributes
    ----------
    name, space : str
        The spec's name and space.
    t : numpy.ndarray, shape (S,)
        Sample times (s), rows of the nominal's grid.
    rows : numpy.ndarray of int, shape (S,)
        Their row indices in the nominal.
    phase : tuple of str
        Phase name at each sample.
    layers : tuple of Layer
        The nominal first; a simulation, when given, second.
    forces : dict of str to numpy.ndarray, shape (S, 3)
        Per contact, the nominal's contact force in world axes (N).
    object_name : str
    object_axes : numpy.ndarray, shape (3, 3)
        Columns: the drawn ellipsoid's semi-axes (m) in the object frame.
    bases : dict of str to numpy.ndarray, shape (4, 4)
        Per arm, its URDF root frame in the world (the spec's ``base``).
    visuals : dict of str to ArmMeshes or None
        Per arm, its meshes (:class:`ocp.outputs.animate.meshes.ArmMeshes`), or None: drawn as sticks.
    notes : tuple of str
        Why an arm with visual geometry is drawn as sticks (meshes not found).
    """

    name: str
    space: str
    t: np.ndarray
    rows: np.ndarray
    phase: tuple
    layers: tuple
    forces: dict
    object_name: str
    object_axes: np.ndarray
    bases: dict = dataclasses.field(default_factory=dict)
    visuals: dict = dataclasses.field(default_factory=dict)
    notes: tuple = ()

    @property
    def contacts(self) -> tuple[str, ...]:
        return tuple(self.forces)

    @property
    def face_on(self) -> bool:
        """True when the motion stays in the world x-z plane (no y coordinate): seen from −y."""
        return "y" not in Space.of(self.space).coords

    @property
    def floor(self) -> float:
        """Height (m) of the drawn floor: z = 0, or the lowest base if one is below it."""
        return min([0.0] + [float(T[2, 3]) for T in self.bases.values()])

    def extent(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) corners (m) of the box holding every drawn point at every sample
        (the pedestals' feet on the floor included)."""
        pts = [p.reshape(-1, 3) for layer in self.layers for p in layer.links.values()]
        pts += [f[:, :3, 3] for layer in self.layers for f in layer.nodes.values()]
        pts += [np.array([[T[0, 3], T[1, 3], self.floor]]) for T in self.bases.values()]
        allp = np.concatenate(pts)
        return allp.min(axis=0), allp.max(axis=0)

    def size(self) -> float:
        """The largest side (m) of :meth:`extent`, at least 0.1 m."""
        lo, hi = self.extent()
        return max(float(np.max(hi - lo)), 0.1)

    def ghost_gap(self) -> float | None:
        """The largest distance (m) between a drawn point of the simulation and the same point
        of the nominal (link points, nodes), over samples; None without a simulation."""
        if len(self.layers) < 2:
            return None
        nom, sim = self.layers[0], self.layers[1]
        gaps = [np.linalg.norm(sim.links[a] - nom.links[a], axis=-1).max() for a in nom.links]
        gaps += [np.linalg.norm(sim.nodes[n][:, :3, 3] - nom.nodes[n][:, :3, 3], axis=-1).max() for n in nom.nodes]
        return float(max(gaps))

    def force_max(self) -> float:
        """The largest contact force (N) over contacts and samples."""
        return max((float(np.max(np.linalg.norm(f, axis=1))) for f in self.forces.values()), default=0.0)

    def force_scale(self) -> float:
        """Length of a force arrow per newton (m/N): the largest is drawn 0.3 :meth:`size` long."""
        fmax = self.force_max()
        return 0.3 * self.size() / fmax if fmax > 0 else 0.0


def pick_samples(t: np.ndarray, fps: float | None = None, samples: int | None = None) -> np.ndarray:
    """Rows of the grid ``t`` (s) to draw: ``samples`` rows evenly spread, or ``fps`` per second.

    Rows are taken from the grid, never interpolated, so that every drawn frame is a row of
    the nominal.  The first and the last row are always drawn.

    Raises
    ------
    OcpError
        ``samples`` < 2 or more than the grid has, or ``fps`` not positive.
    """
    n = len(t)
    if samples is None:
        if fps is None or not fps > 0:
            raise OcpError(f"--fps: expected a positive number of frames per second, got {fps}")
        samples = min(n, int(round((t[-1] - t[0]) * fps)) + 1)
    if not 2 <= samples <= n:
        raise OcpError(f"--samples: expected between 2 and {n} samples (the grid has {n} rows), got {samples}")
    return np.unique(np.round(np.linspace(0, n - 1, samples)).astype(int))


def object_shape(system: System) -> np.ndarray:
    """Semi-axes (m) of the drawn object, as the columns of a 3x3 matrix in the object frame.

    The system gives no shape, only the object's mass m and inertia I about its mass centre.  The drawn
    solid is the uniform ellipsoid of the same mass and inertia (its *equivalent ellipsoid*):
    along each principal axis, a_i^2 = 5 (tr I / 2 - I_i) / m.  A planar spec gives only I_yy:
    the sphere with that inertia is drawn.  Without inertia, a sphere of 0.6 times the mean
    distance of the contacts' unloaded positions (0.05 m when they coincide).
    """
    obj = system.nodes[system.object]
    inertia = obj.inertia
    if inertia is None:
        return np.eye(3) * _fallback_radius(system)
    arr = np.asarray(inertia, dtype=float)
    if arr.ndim == 0:
        I = np.eye(3) * float(arr)
    elif arr.ndim == 1:
        I = np.diag(arr)
    else:
        I = 0.5 * (arr + arr.T)
    moments, axes = np.linalg.eigh(I)
    # A physical inertia satisfies the triangle inequality; clip so a degenerate one still draws.
    sq = 5.0 * np.clip(0.5 * moments.sum() - moments, 0.0, None) / obj.mass
    radii = np.sqrt(np.maximum(sq, (0.02 * max(np.sqrt(sq.max()), 0.05)) ** 2))
    return axes * radii


def _fallback_radius(system: System) -> float:
    offsets = [np.linalg.norm(o) for o in system.element.offsets()]  # the element's (ocp.elements)
    mean = float(np.mean(offsets)) if offsets else 0.0
    return 0.6 * mean if mean > 0 else 0.05


def _frames(space: str, Y: np.ndarray) -> np.ndarray:
    """World frames (S, 4, 4) of node poses Y (S, n) in ``space`` (see the README conventions)."""
    sp = Space.of(space)
    T = np.tile(np.eye(4), (Y.shape[0], 1, 1))
    for k, y in enumerate(Y):
        T[k, :3, 3], T[k, :3, :3] = sp.frame(y)
    return T


def _world_forces(space: str, F: np.ndarray) -> np.ndarray:
    """The translational part (S, 3) of contact wrenches F (S, n), N, world axes."""
    return Space.of(space).embed6(F)[:, :3]


def _arm_layer(name: str, chains: dict, q_of, node_frames: dict) -> Layer:
    links, tool, meshes = {}, {}, {}
    for arm, chain in chains.items():
        per = [chain.at(qk) for qk in q_of(arm, chain.arm)]
        links[arm] = np.array([p for p, _, _ in per])
        tool[arm] = np.array([T for _, T, _ in per])
        if chain.visual is not None:
            meshes[arm] = np.array([M for _, _, M in per])
    return Layer(name=name, links=links, tool=tool, nodes=node_frames, meshes=meshes)


#: Largest ``simulation.csv`` read (a row of a spatial three-arm simulation is about 2 kB).
MAX_SIMULATION_BYTES = 4 * 1024 ** 3


def read_simulation(checked, nominal: Nominal) -> dict | None:
    """The columns of the ``simulation.csv`` (written by ``ocp simulate``) that the checked
    result folder ``checked`` (:class:`ocp.results.folder_reader.Verified`) lists, or None.

    Raises
    ------
    ModelError
        If the file is not a table of numbers under a header, or its grid is not the nominal's.
        (A simulation of an earlier nominal on the same grid cannot be told apart: simulate
        again after solving again.)  The message never quotes the file.
    """
    name = "simulation.csv"
    if not checked.has(name):
        return None
    path = checked.folder / name
    text = checked.text(name, MAX_SIMULATION_BYTES)
    header, _, body = text.partition("\n")
    names = header.split(",")
    try:
        table = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)
    except ValueError:
        table = None
    if table is None or table.shape[1] != len(names) or len(set(names)) != len(names) or "t" not in names:
        raise ModelError(f"{path}: expected a header and rows of comma-separated numbers, one per "
                         "column; run `ocp simulate` again")
    cols = {n: table[:, k] for k, n in enumerate(names)}
    if cols["t"].shape != nominal.t.shape or not np.allclose(cols["t"], nominal.t, rtol=0, atol=1e-12):
        raise ModelError(f"{path}: its time grid is not the nominal's; run `ocp simulate` again")
    return cols


def build_scene(system: System, nominal: Nominal, rows: np.ndarray, simulation: dict | None = None) -> Scene:
    """The scene of ``nominal`` of ``system`` (and of ``simulation`` columns, if given) at grid ``rows``.

    Raises
    ------
    SpecError
        The nominal was computed from another spec than the system's, or a contact has no arm.
    ModelError
        The nominal lacks the joint columns of an arm (solved with ``--no-joints``).
    """
    if nominal.meta.spec_hash and nominal.meta.spec_hash != system.hash:
        raise SpecError("<file>", f"the nominal was computed from another spec (hash "
                                  f"{nominal.meta.spec_hash[:12]}, this one {system.hash[:12]})")
    rows = np.asarray(rows, dtype=int)
    space = system.space.name
    chains = {}
    for k, name in enumerate(system.contacts):
        if name not in system.arms:
            raise SpecError(f"contacts[{k}].arm", "expected an arm to animate; this contact has none")
        if not nominal.names(f"q.{name}."):
            raise ModelError(f"animate: the nominal has no joint columns for arm {name!r} "
                             "(solve without --no-joints)")
        chains[name] = Chain(system.arms[name])
    coords = nominal.coords

    def node_frames(col):
        return {n: _frames(space, np.column_stack([col(n, c)[rows] for c in coords]))
                for n in nominal.nodes}

    layers = [_arm_layer(
        "nominal", chains,
        lambda a, arm: np.column_stack([nominal[f"q.{a}.{j}"][rows] for j in arm.joint_names]),
        node_frames(lambda n, c: nominal[f"Y.{n}.{c}"]))]
    if simulation is not None:
        need = [f"q.{a}.{j}" for a, ch in chains.items() for j in ch.arm.joint_names]
        need += [f"Y.{n}.{c}" for n in nominal.nodes for c in coords]
        missing = [n for n in need if n not in simulation]
        if missing:
            raise ModelError(f"animate: simulation.csv lacks the column {missing[0]!r} "
                             f"({len(missing)} missing); run `ocp simulate` again")
        layers.append(_arm_layer(
            "simulation", chains,
            lambda a, arm: np.column_stack([simulation[f"q.{a}.{j}"][rows] for j in arm.joint_names]),
            node_frames(lambda n, c: simulation[f"Y.{n}.{c}"])))
    forces = {c: _world_forces(space, np.column_stack([nominal[f"F.{c}.{k}"][rows] for k in coords]))
              for c in nominal.contacts}
    phase = tuple(_phase_at(nominal, float(t)) for t in nominal.t[rows])
    return Scene(name=system.name, space=space, t=np.array(nominal.t[rows]), rows=rows,
                 phase=phase, layers=tuple(layers), forces=forces,
                 object_name=nominal.nodes[-1], object_axes=object_shape(system),
                 bases={a: ch.base for a, ch in chains.items()},
                 visuals={a: ch.visual for a, ch in chains.items()},
                 notes=tuple(ch.note for ch in chains.values() if ch.note))


def _phase_at(nominal: Nominal, t: float) -> str:
    # At a boundary the phase that starts there is named (the motion starts at its first row).
    for p in reversed(nominal.phases):
        if t >= p.t_start - 1e-12:
            return p.name
    return nominal.phases[0].name
