"""``kind: connections``: one linear spring and damper between each contact and the object.

The deformation of connection i is the contact's pose in the object frame minus its unloaded
offset ρᵢ and angle φᵢ (:meth:`ocp.core.space.Space.deformation`), and

    V = ½ Σᵢ δᵢᵀ Cᵢ δᵢ,   dissipation ½ Σᵢ δ̇ᵢᵀ Dᵢ δ̇ᵢ

(docs/spec.md, ``kind: connections``).  The model is frame-invariant, so it ignores the
reference motion.  Its linearization at the unloaded state, ``K = Σ Bᵢᵀ Cᵢ Bᵢ``, is assembled
here by hand from the geometry, per space: the independent check of the CasADi model.
"""
from __future__ import annotations

from typing import Literal, Union

import casadi as ca
import numpy as np
from pydantic import Field

from ocp.core.rotations import np_rotvec_to_matrix, rotvec_to_matrix, skew
from ocp.core.schema import Matrixish, Name, Scalar, Strict
from ocp.elements.base import (DAMPING_UNITS, STIFFNESS_UNITS, ZERO_DAMPING, Element, Leaf, Nodes, as_array,
                               casadi_matrix, check_psd, matrix_leaf, vector_entry)
from ocp.errors import SpecError


class ConnectionSpec(Strict):
    """One spring/damper between a contact and the object (docs/spec.md, `kind: connections`)."""

    contact: Name
    stiffness: Matrixish = Field(description="C_i in the object frame: scalar (line), diagonal list or n×n")
    damping: Matrixish = 0.0
    offset: Union[Scalar, list[Scalar]] = Field(description="ρ_i: unloaded contact position in the object frame (m)")
    angle: Union[Scalar, list[Scalar]] = Field(0.0, description="φ_i: planar angle (rad) or spatial rotation vector")


# What a connection's angle φ must be, by the number of rotational coordinates of the space.
_ANGLE = {1: "one planar angle (rad)", 3: "a rotation vector of 3 values (rad)"}


def derived_pose(nodes: Nodes, conn, path: str) -> np.ndarray:
    """Unloaded contact pose implied by a connection's offset ρ and angle φ (object frame)."""
    space = nodes.space
    p0 = np.asarray(nodes.object_pose, dtype=float)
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


def connection_jacobian(nodes: Nodes, contact: str, poses) -> np.ndarray:
    """B_i = ∂δ_i/∂(twist increments of all nodes) at the unloaded state."""
    n, names = nodes.n, nodes.names
    i, o = names.index(contact), names.index(nodes.object)
    B = np.zeros((n, n * len(names)))
    ci, co = slice(n * i, n * i + n), slice(n * o, n * o + n)
    _JACOBIANS[nodes.space.name](B, ci, co, poses[nodes.object], poses[contact])
    return B


class ConnectionsElastic(Element):
    # one connection per contact; the element's interface: ocp.elements.base.Element
    kind: Literal["connections"]
    connections: list[ConnectionSpec]

    simulable = True
    leaves = "elastic.connections[k].stiffness/damping/offset/angle (entries)"

    # ---------------------------------------------------------------- the spec's checks
    def check_names(self, nodes: Nodes) -> None:
        conns, contacts = self.connections, list(nodes.contacts)
        for k, conn in enumerate(conns):
            if conn.contact not in contacts:
                raise SpecError(f"elastic.connections[{k}].contact", f"expected one of the contacts {contacts}, got {conn.contact!r}")
            first = next(j for j, cn in enumerate(conns) if cn.contact == conn.contact)
            if first != k:
                raise SpecError(
                    f"elastic.connections[{k}].contact",
                    f"expected exactly one connection per contact, {conn.contact!r} already has elastic.connections[{first}]",
                )
        for name in contacts:
            if not any(conn.contact == name for conn in conns):
                raise SpecError("elastic.connections", f"expected exactly one connection per contact, {name!r} has none")

    def unloaded(self, nodes: Nodes) -> dict[str, np.ndarray]:
        poses = {}
        for i, name in enumerate(nodes.contacts):
            k, conn = next((k, cn) for k, cn in enumerate(self.connections) if cn.contact == name)
            derived = derived_pose(nodes, conn, f"elastic.connections[{k}]")
            given = nodes.poses[name]
            if given is not None and not np.allclose(given, derived, rtol=0, atol=1e-9):
                raise SpecError(
                    f"contacts[{i}].pose",
                    f"expected the pose implied by the connection's offset/angle, {derived.tolist()}, got {list(given)}",
                )
            poses[name] = derived
        return poses

    def with_unloaded(self, nodes: Nodes, poses: dict) -> "ConnectionsElastic":
        # each connection's offset ρ and angle φ: its contact's pose in the object frame (the inverse
        # of derived_pose), so that the deformation vanishes at ``poses``
        space = nodes.space
        pos, rot = space.position_dim, space.rotation_dim
        obj = space.split(np.asarray(poses[nodes.object], dtype=float))
        conns = []
        for conn in self.connections:
            node = space.split(np.asarray(poses[conn.contact], dtype=float))
            rel = np.asarray(space.deformation(obj, node, np.zeros(pos), np.zeros(max(rot, 1))), dtype=float).ravel()
            offset = float(rel[0]) if pos == 1 else rel[:pos].tolist()
            angle = 0.0 if rot == 0 else (float(rel[pos]) if rot == 1 else rel[pos:].tolist())
            conns.append(conn.model_copy(update={"offset": offset, "angle": angle}))
        return self.model_copy(update={"connections": conns})

    def check(self, nodes: Nodes, poses: dict) -> None:
        for k in range(len(self.connections)):
            C, D = self.matrices(k, nodes.n)
            check_psd(C, f"elastic.connections[{k}].stiffness", "stiffness", definite=True)
            check_psd(D, f"elastic.connections[{k}].damping", "damping", definite=False)

    def path(self, contact: str, key: str) -> str:
        k = next(k for k, c in enumerate(self.connections) if c.contact == contact)
        return f"elastic.connections[{k}].{key}"

    def matrices(self, k: int, n: int):
        """(C_i, D_i) of connection ``k`` as n×n arrays (SpecError on bad shapes)."""
        conn = self.connections[k]
        path = f"elastic.connections[{k}]"
        scalar = n == 1  # one coordinate: a number is the 1 × 1 matrix
        C = as_array(conn.stiffness, n, f"{path}.stiffness", "stiffness", scalar)
        D = as_array(conn.damping, n, f"{path}.damping", "damping", scalar or conn.damping == 0.0)
        return C, D

    # ---------------------------------------------------------------- linearization
    def linearization(self, nodes: Nodes, poses: dict) -> tuple[np.ndarray, np.ndarray]:
        size = nodes.n * len(nodes.names)
        K, D = np.zeros((size, size)), np.zeros((size, size))
        for k, conn in enumerate(self.connections):
            C, Dc = self.matrices(k, nodes.n)
            B = connection_jacobian(nodes, conn.contact, poses)
            K += B.T @ C @ B
            D += B.T @ Dc @ B
        return K, D

    # ---------------------------------------------------------------- the model
    def energy(self, nodes: Nodes, Y: dict, unloaded: dict, P, Ps, num) -> tuple:
        terms = self.deformations(nodes, Y, num)
        V = sum(self.spring(k, d, C, num) for k, (d, C, _) in enumerate(terms))
        return V, [(d, Dc) for d, _, Dc in terms]

    def spring(self, k: int, delta, C, num):
        """The potential of connection ``k`` at deformation ``delta``: ``½ δᵀ C δ``."""
        return 0.5 * ca.dot(delta, ca.mtimes(casadi_matrix(C), delta))

    def deformations(self, nodes: Nodes, Y: dict, num) -> list[tuple]:
        """(δ_i, C_i, D_i) per connection, δ_i measured in the object frame (docs/method.md, 'One model for every method')."""
        space, out, obj = nodes.space, [], Y[nodes.object]
        for k, conn in enumerate(self.connections):
            C, D = self.matrices(k, nodes.n)
            C, D = num.get(("stiffness", k), C), num.get(("damping", k), D)
            node = Y[conn.contact]
            if num.touches(("offset", k)) or num.touches(("angle", k)):
                delta = self._parametric_deformation(nodes, k, obj, node, num)
            else:
                delta = space.deformation(obj, node, conn.offset, conn.angle)
            out.append((delta, C, D))
        return out

    def _parametric_deformation(self, nodes: Nodes, k: int, obj, node, num):
        """δ_k with a symbolic offset ρ or angle φ (``Space.deformation`` takes numbers).

        Its translational rows ``R0ᵀ(p − p0) − ρ`` are affine in ρ; its rotational rows are
        affine in φ with one rotational coordinate (``o − o0 − φ``); in space the relative
        rotation ``log(Φᵀ R0ᵀ R)`` is that of the node against the object frame turned by Φ.
        """
        space, conn = nodes.space, self.connections[k]
        pos, rdim = space.position_dim, space.rotation_dim
        rho0 = np.atleast_1d(np.asarray(conn.offset, dtype=float))
        phi0 = np.atleast_1d(np.asarray(conn.angle, dtype=float))[:rdim]
        rho, phi = num.get(("offset", k), rho0), num.get(("angle", k), phi0)
        base = space.deformation(obj, node, np.zeros(pos), conn.angle)
        parts = [base[:pos] - rho]
        if rdim == 1:
            parts.append(base[pos:] - (phi - phi0))
        elif rdim == 3:
            p0, R0 = obj
            turned = (p0, R0 @ rotvec_to_matrix(phi))
            parts.append(space.deformation(turned, node, np.zeros(pos), np.zeros(3))[pos:])
        return ca.vertcat(*parts)

    def unloaded_parametric(self, nodes: Nodes, theta) -> dict:
        space, out = nodes.space, {}
        p0 = np.asarray(nodes.object_pose, dtype=float)
        for k, conn in enumerate(self.connections):
            if theta.touches(("offset", k)) or theta.touches(("angle", k)):
                rho = theta.affine(("offset", k), np.atleast_1d(np.asarray(conn.offset, dtype=float)))
                phi = np.atleast_1d(np.asarray(conn.angle, dtype=float))[:space.rotation_dim]
                phi = theta.affine(("angle", k), phi)
                out[conn.contact] = space.compose(ca.DM(p0), ca.vertcat(rho, phi))
        return out

    # ---------------------------------------------------------------- parameters
    def leaf(self, path: str, tokens: tuple, value: float, nodes: Nodes, damping: bool) -> Leaf | None:
        if not (tokens[1] == "connections" and len(tokens) >= 4):
            return None
        space, n = nodes.space, nodes.n
        rot = space.rotational
        k, what = tokens[2], tokens[3]
        conn = self.connections[k]
        base = tokens[:4]
        where = f"elastic.connections[{k}].{what}"
        if what in ("stiffness", "damping"):
            if what == "damping" and damping and value == 0.0:
                raise SpecError(path, ZERO_DAMPING)
            E, idx = matrix_leaf(path, tokens, base, getattr(conn, what), n, n == 1, where)
            unit = (STIFFNESS_UNITS if what == "stiffness" else DAMPING_UNITS)[(rot[idx[0]], rot[idx[1]])]
            return Leaf(unit, (what, k), E, (what, k, idx))
        if what in ("offset", "angle"):
            dim = space.position_dim if what == "offset" else space.rotation_dim
            if dim == 0:
                raise SpecError(path, "a line system has no orientation: the angle enters nothing")
            E = vector_entry(path, np.asarray(getattr(conn, what), dtype=float), tokens[4:], dim, where)
            return Leaf("m" if what == "offset" else "rad", (what, k), E, (what, k, int(np.argmax(E))))
        return None

    # ---------------------------------------------------------------- outputs
    def offsets(self) -> list[np.ndarray]:
        return [np.atleast_1d(np.asarray(c.offset, dtype=float)) for c in self.connections]
