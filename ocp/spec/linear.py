"""The linearized elastic system at the unloaded state, in plain numpy: the spec's side of it.

This is the stiffness/damping matrix of the book's (217)–(230), in the internal node order
(leader, followers, object).  The spec's element (:mod:`ocp.elements`) assembles it by hand,
independently of the CasADi model in :mod:`ocp.model.elastic`, whose Hessian at the unloaded
state must equal it (a test); this module hands the element the spec's nodes
(:func:`nodes_of`).  Coordinates are the node "twist" coordinates: translations, then world
rotation increments.
"""
from __future__ import annotations

import numpy as np

from ocp.core.space import Space
from ocp.elements.base import Nodes
from ocp.elements.base import rigid_basis as _rigid_basis
from ocp.spec.model import Spec


def nodes_of(spec: Spec) -> Nodes:
    """What the spec's element sees of its nodes (:class:`ocp.elements.base.Nodes`)."""
    return Nodes(space=Space.of(spec.space), names=spec.node_names, object=spec.object.name,
                 contacts=spec.contact_names, object_pose=np.asarray(spec.object.pose, dtype=float),
                 poses={c.name: c.pose for c in spec.contacts})


def unloaded_poses(spec: Spec) -> dict[str, np.ndarray]:
    """Unloaded pose Y^u of every node (generalized coordinates), by name."""
    poses = {spec.object.name: np.asarray(spec.object.pose, dtype=float)}
    poses.update(spec.elastic.unloaded(nodes_of(spec)))
    return poses


def rigid_basis(spec: Spec, poses: dict[str, np.ndarray]) -> np.ndarray:
    """Columns: the n rigid-body motions of the unloaded state (twist coordinates, pole at 0)."""
    return _rigid_basis(nodes_of(spec), poses)


def stiffness_damping(spec: Spec, poses=None) -> tuple[np.ndarray, np.ndarray]:
    """K and D over all nodes in the internal order (leader, followers, object)."""
    poses = unloaded_poses(spec) if poses is None else poses
    return spec.elastic.linearization(nodes_of(spec), poses)


def block(M: np.ndarray, spec: Spec, rows, cols) -> np.ndarray:
    """Sub-block of a node matrix by node names (lists of names)."""
    n, names = spec.n, spec.node_names
    ri = np.concatenate([np.arange(n) + n * names.index(r) for r in rows])
    ci = np.concatenate([np.arange(n) + n * names.index(c) for c in cols])
    return M[np.ix_(ri, ci)]
