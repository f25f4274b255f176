"""The linearized elastic system at the unloaded state, in plain numpy.

This is the stiffness/damping matrix of the book's (217)–(230): ``K = Σ B_iᵀ C_i B_i`` for the
connection model, or the user's K reordered to the internal node order (leader, followers,
object).  It is assembled here by hand from the connection geometry, independently of the CasADi
model in :mod:`ocp.model.elastic`, whose Hessian at the unloaded state must equal it (a test).
Coordinates are the node "twist" coordinates: translations, then world rotation increments.
"""
from __future__ import annotations

import numpy as np

from ocp.errors import SpecError
from ocp.core.rotations import np_rotvec_to_matrix, skew
from ocp.core.space import Space
from ocp.spec.model import Spec, as_array


# What a connection's angle φ must be, by the number of rotational coordinates of the space.
_ANGLE = {1: "one planar angle (rad)", 3: "a rotation vector of 3 values (rad)"}


def derived_pose(spec: Spec, conn, path: str) -> np.ndarray:
    """Unloaded contact pose implied by a connection's offset ρ and angle φ (object frame)."""
    space = Space.of(spec.space)
    p0 = np.asarray(spec.object.pose, dtype=float)
    rho = np.atleast_1d(np.asarray(conn.offset, dtype=float))
    phi = np.atleast_1d(np.asarray(conn.angle, dtype=float))
    if rho.size != space.position_dim:
        raise SpecError(f"{path}.offset",
                        f"expected {space.position_dim} value(s) (object-frame offset, m), got {rho.size}")
    if space.rotation_dim == 0:
        if np.any(phi != 0):
            raise SpecError(f"{path}.angle", "a line system has no orientation; expected 0 or no angle")
        phi = phi[:0]
    elif phi.size != space.rotation_dim:
        raise SpecError(f"{path}.angle", f"expected {_ANGLE[space.rotation_dim]}, got {phi.size} value(s)")
    return space.compose(p0, np.r_[rho, phi])


def unloaded_poses(spec: Spec) -> dict[str, np.ndarray]:
    """Unloaded pose Y^u of every node (generalized coordinates), by name."""
    poses = {spec.object.name: np.asarray(spec.object.pose, dtype=float)}
    for i, c in enumerate(spec.contacts):
        if spec.elastic.kind == "connections":
            k, conn = next((k, cn) for k, cn in enumerate(spec.elastic.connections) if cn.contact == c.name)
            derived = derived_pose(spec, conn, f"elastic.connections[{k}]")
            if c.pose is not None and not np.allclose(c.pose, derived, rtol=0, atol=1e-9):
                raise SpecError(
                    f"contacts[{i}].pose",
                    f"expected the pose implied by the connection's offset/angle, {derived.tolist()}, got {list(c.pose)}",
                )
            poses[c.name] = derived
        else:
            poses[c.name] = np.asarray(c.pose, dtype=float)
    return poses


def rigid_basis(spec: Spec, poses: dict[str, np.ndarray]) -> np.ndarray:
    """Columns: the n rigid-body motions of the unloaded state (twist coordinates, pole at 0)."""
    space = Space.of(spec.space)
    return np.vstack([space.rigid_motions(poses[name]) for name in spec.node_names])


# B_i is written out by hand per space (not through ocp.core.space): it is the independent check of
# the CasADi model, whose Hessian at the unloaded state must equal Σ B_iᵀ C_i B_i (a test).
def _line_jacobian(B, ci, co, p0, pi) -> None:
    B[:, ci], B[:, co] = 1.0, -1.0


def _planar_jacobian(B, ci, co, p0, pi) -> None:
    c, s = np.cos(p0[2]), np.sin(p0[2])
    RT, dRT = np.array([[c, -s], [s, c]]), np.array([[-s, -c], [c, -s]])
    r = pi[:2] - p0[:2]
    B[:2, ci.start:ci.start + 2] = RT
    B[2, ci.start + 2] = 1.0
    B[:2, co.start:co.start + 2] = -RT
    B[:2, co.start + 2] = dRT @ r
    B[2, co.start + 2] = -1.0


def _spatial_jacobian(B, ci, co, p0, pi) -> None:
    R0 = np_rotvec_to_matrix(p0[3:])
    Phi = R0.T @ np_rotvec_to_matrix(pi[3:])
    r = pi[:3] - p0[:3]
    B[:3, ci.start:ci.start + 3] = R0.T
    B[3:, ci.start + 3:ci.stop] = Phi.T @ R0.T
    B[:3, co.start:co.start + 3] = -R0.T
    B[:3, co.start + 3:co.stop] = R0.T @ skew(r)
    B[3:, co.start + 3:co.stop] = -Phi.T @ R0.T


_JACOBIANS = {"line": _line_jacobian, "planar": _planar_jacobian, "spatial": _spatial_jacobian}


def connection_jacobian(spec: Spec, contact: str, poses) -> np.ndarray:
    """B_i = ∂δ_i/∂(twist increments of all nodes) at the unloaded state."""
    n, names = spec.n, spec.node_names
    i, o = names.index(contact), names.index(spec.object.name)
    B = np.zeros((n, n * len(names)))
    ci, co = slice(n * i, n * i + n), slice(n * o, n * o + n)
    _JACOBIANS[spec.space](B, ci, co, poses[spec.object.name], poses[contact])
    return B


def connection_matrices(spec: Spec, k: int):
    """(C_i, D_i) of connection ``k`` as n×n arrays (SpecError on bad shapes)."""
    conn, n = spec.elastic.connections[k], spec.n
    path = f"elastic.connections[{k}]"
    scalar = n == 1  # one coordinate: a number is the 1 × 1 matrix
    C = as_array(conn.stiffness, n, f"{path}.stiffness", "stiffness", scalar)
    D = as_array(conn.damping, n, f"{path}.damping", "damping", scalar or conn.damping == 0.0)
    return C, D


def stiffness_damping(spec: Spec, poses=None) -> tuple[np.ndarray, np.ndarray]:
    """K and D over all nodes in the internal order (leader, followers, object)."""
    poses = unloaded_poses(spec) if poses is None else poses
    n, names = spec.n, spec.node_names
    size = n * len(names)
    if spec.elastic.kind == "matrix":
        perm = np.concatenate([np.arange(n) + n * spec.elastic.order.index(nm) for nm in names])
        K = np.asarray(spec.elastic.K, dtype=float)[np.ix_(perm, perm)]
        D = np.zeros((size, size)) if spec.elastic.D is None else np.asarray(spec.elastic.D, float)[np.ix_(perm, perm)]
        return K, D
    K, D = np.zeros((size, size)), np.zeros((size, size))
    for k, conn in enumerate(spec.elastic.connections):
        C, Dc = connection_matrices(spec, k)
        B = connection_jacobian(spec, conn.contact, poses)
        K += B.T @ C @ B
        D += B.T @ Dc @ B
    return K, D


def block(M: np.ndarray, spec: Spec, rows, cols) -> np.ndarray:
    """Sub-block of a node matrix by node names (lists of names)."""
    n, names = spec.n, spec.node_names
    ri = np.concatenate([np.arange(n) + n * names.index(r) for r in rows])
    ci = np.concatenate([np.arange(n) + n * names.index(c) for c in cols])
    return M[np.ix_(ri, ci)]
