"""The three spaces: line (z), planar (x, z, θ about +y), spatial (x, y, z, rotation vector)."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ocp.core import rotations as rot
from ocp.core.space._ops import CASADI, ops_of
from ocp.core.space.base import _REGISTRY, Space


def _symbolic(*xs) -> bool:
    return any(isinstance(x, CASADI) for x in xs)


@dataclass(frozen=True, eq=False, repr=False)
class _AddedAngles(Space):
    """Spaces whose orientation is at most one angle: increments and motions simply add."""

    def increment(self, Y_from, Y_to):
        ops, (Y_from, Y_to) = ops_of(Y_from, Y_to)
        return Y_to - Y_from

    def moved(self, Y, y):
        ops, (Y, y) = ops_of(Y, y)
        return Y + y


class _Line(_AddedAngles):
    def rotation(self, Y):
        ops, (Y,) = ops_of(Y)
        return ops.eye(1)

    def frame(self, Y):
        ops, (Y,) = ops_of(Y)
        return ops.vec(0, 0, Y[0]), ops.eye(3)

    def pose_of_frame(self, p, R):
        if _symbolic(p, R):
            return p[2]
        return np.asarray(p, dtype=float)[..., 2:3]

    def relative_rotation(self, P_from, P_to):
        ops, _ = ops_of(P_from, P_to)
        return ops.eye(1)

    def transport(self, Y, P_from, P_to):
        ops, (Y, P_from, P_to) = ops_of(Y, P_from, P_to)
        return Y + P_to - P_from  # this operation order keeps the nominals of the original transcription bit for bit

    def rotate_wrench(self, R, w):
        return w

    def split(self, Y):
        return Y[0], None

    def matrix(self, o):
        return ca.SX.eye(1)

    def perturb(self, node, eps):
        return node[0] + eps[0], None

    def compose(self, Y, local):
        ops, (Y, local) = ops_of(Y, local)
        return Y + local

    def deformation(self, frame, node, offset, angle):
        return node[0] - frame[0] - np.atleast_1d(np.asarray(offset, dtype=float))[0]

    def displacement(self, node, P, Ps, Yu):
        return node[0] - (P[0] - Ps[0]) - np.asarray(Yu, dtype=float)[0]

    def mass_matrix(self, mass, inertia, o):
        return ca.SX(mass)

    def rigid_motions(self, p) -> np.ndarray:
        return np.ones((1, 1))


@dataclass(frozen=True, eq=False, repr=False)
class _Planar(_AddedAngles):
    def rotation(self, Y):
        ops, (Y,) = ops_of(Y)
        return ops.planar(Y[2])

    def frame(self, Y):
        ops, (Y,) = ops_of(Y)
        c, s = ops.cos(Y[2]), ops.sin(Y[2])
        return ops.vec(Y[0], 0, Y[1]), ops.rows((c, 0, s), (0, 1, 0), (-s, 0, c))

    def pose_of_frame(self, p, R):
        if _symbolic(p, R):
            return ca.vertcat(p[0], p[2], ca.atan2(R[0, 2], R[0, 0]))
        p, R = np.asarray(p, dtype=float), np.asarray(R, dtype=float)
        return np.stack([p[..., 0], p[..., 2], np.arctan2(R[..., 0, 2], R[..., 0, 0])], axis=-1)

    def relative_rotation(self, P_from, P_to):
        ops, (P_from, P_to) = ops_of(P_from, P_to)
        return ops.planar(P_to[2] - P_from[2])

    def transport(self, Y, P_from, P_to):
        ops, (Y, P_from, P_to) = ops_of(Y, P_from, P_to)
        a = P_to[2] - P_from[2]
        return ops.vec(P_to[0:2] + ops.planar(a) @ (Y[0:2] - P_from[0:2]), Y[2] + a)

    def rotate_wrench(self, R, w):
        ops, (R, w) = ops_of(R, w)
        return ops.vec(R @ w[0:2], w[2])

    def split(self, Y):
        return Y[0:2], Y[2]

    def matrix(self, o):
        ops, (o,) = ops_of(o)
        return ops.planar(o)

    def perturb(self, node, eps):
        return node[0] + eps[0:2], node[1] + eps[2]

    def compose(self, Y, local):
        ops, (Y, local) = ops_of(Y, local)
        return ops.vec(Y[0:2] + ops.planar(Y[2]) @ local[0:2], Y[2] + local[2])

    def deformation(self, frame, node, offset, angle):
        (p0, o0), (p, o) = frame, node
        rho = np.atleast_1d(np.asarray(offset, dtype=float))
        ops, _ = ops_of(p, p0)
        R0 = ops.planar(o0)
        return ops.vec(R0.T @ (p - p0) - rho, o - o0 - float(np.atleast_1d(angle)[0]))

    def displacement(self, node, P, Ps, Yu):
        ops, (P, Ps) = ops_of(P, Ps)
        u = np.asarray(Yu, dtype=float)
        a = P[2] - Ps[2]
        pos = ops.planar(a).T @ (node[0] - P[0:2]) + Ps[0:2] - u[:2]
        return ops.vec(pos, node[1] - a - u[2])

    def mass_matrix(self, mass, inertia, o):
        return ca.SX(np.diag([mass, mass, float(np.asarray(inertia))]))

    def rigid_motions(self, p) -> np.ndarray:
        # a unit rotation about +y moves (x, z) by (z, −x)
        p = np.asarray(p, dtype=float)
        return np.array([[1.0, 0.0, p[1]], [0.0, 1.0, -p[0]], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False, repr=False)
class _Spatial(Space):
    def rotation(self, Y):
        ops, (Y,) = ops_of(Y)
        return ops.exp(Y[3:6])

    def frame(self, Y):
        ops, (Y,) = ops_of(Y)
        return Y[0:3], ops.exp(Y[3:6])

    def pose_of_frame(self, p, R):
        if _symbolic(p, R):
            return ca.vertcat(p, rot.matrix_to_rotvec(R))
        p, R = np.asarray(p, dtype=float), np.asarray(R, dtype=float)
        if p.ndim == 1:
            return np.concatenate([p, rot.np_matrix_to_rotvec(R)])
        a = np.array([rot.np_matrix_to_rotvec(r) for r in R.reshape(-1, 3, 3)])
        return np.concatenate([p, a.reshape(p.shape)], axis=-1)

    def increment(self, Y_from, Y_to):
        ops, (Y_from, Y_to) = ops_of(Y_from, Y_to)
        R = ops.exp(Y_to[3:6]) @ ops.exp(Y_from[3:6]).T
        return ops.vec(Y_to[0:3] - Y_from[0:3], ops.log(R))

    def moved(self, Y, y):
        ops, (Y, y) = ops_of(Y, y)
        return ops.vec(Y[0:3] + y[0:3], ops.log(ops.exp(y[3:6]) @ ops.exp(Y[3:6])))

    def deviation(self, Y, Y_ref):
        ops, (Y, Y_ref) = ops_of(Y, Y_ref)
        return ops.vec(Y[0:3] - Y_ref[0:3], ops.log(ops.exp(Y_ref[3:6]).T @ ops.exp(Y[3:6])))

    def relative_rotation(self, P_from, P_to):
        ops, (P_from, P_to) = ops_of(P_from, P_to)
        return ops.exp(P_to[3:6]) @ ops.exp(P_from[3:6]).T

    def transport(self, Y, P_from, P_to):
        ops, (Y, P_from, P_to) = ops_of(Y, P_from, P_to)
        Rr = ops.exp(P_to[3:6]) @ ops.exp(P_from[3:6]).T
        return ops.vec(P_to[0:3] + Rr @ (Y[0:3] - P_from[0:3]), ops.log(Rr @ ops.exp(Y[3:6])))

    def rotate_wrench(self, R, w):
        ops, (R, w) = ops_of(R, w)
        return ops.vec(R @ w[0:3], R @ w[3:6])

    def twist(self, Y, dY):
        ops, (Y, dY) = ops_of(Y, dY)
        return ops.vec(dY[0:3], ops.left_jacobian(Y[3:6]) @ dY[3:6])

    def rates(self, Y, nu):
        ops, (Y, nu) = ops_of(Y, nu)
        return ops.vec(nu[0:3], ops.solve(ops.left_jacobian(Y[3:6]), nu[3:6]))

    def split(self, Y):
        ops, (Y,) = ops_of(Y)
        return Y[0:3], ops.exp(Y[3:6])

    def matrix(self, o):
        return o

    def perturb(self, node, eps):
        ops, _ = ops_of(node[0], eps)
        return node[0] + eps[0:3], (ops.eye(3) + ops.skew(eps[3:6])) @ node[1]

    def compose(self, Y, local):
        ops, (Y, local) = ops_of(Y, local)
        R = ops.exp(Y[3:6])
        return ops.vec(Y[0:3] + R @ local[0:3], ops.log(R @ ops.exp(local[3:6])))

    def deformation(self, frame, node, offset, angle):
        (p0, R0), (p, R) = frame, node
        rho = np.atleast_1d(np.asarray(offset, dtype=float))
        ops, _ = ops_of(p, R, p0, R0)
        Phi = ops.exp(ops.arg(np.asarray(angle, dtype=float).reshape(3)))
        return ops.vec(R0.T @ (p - p0) - rho, ops.log(Phi.T @ R0.T @ R))

    def displacement(self, node, P, Ps, Yu):
        ops, (P, Ps) = ops_of(P, Ps)
        u = np.asarray(Yu, dtype=float)
        Rr = ops.exp(P[3:6]) @ ops.exp(Ps[3:6]).T
        pos = Rr.T @ (node[0] - P[0:3]) + Ps[0:3] - u[:3]
        return ops.vec(pos, ops.log(Rr.T @ node[1] @ ops.exp(ops.arg(u[3:])).T))

    def mass_matrix(self, mass, inertia, o):
        W = ca.SX.zeros(6, 6)
        W[:3, :3] = mass * np.eye(3)
        W[3:, 3:] = o @ np.asarray(inertia, dtype=float) @ o.T
        return W

    def inertial_wrench(self, W, nu, dnu):
        ops, (W, nu, dnu) = ops_of(W, nu, dnu)
        f = W @ dnu
        I = W[3:6, 3:6]
        if (ca.SX(I).is_zero() if isinstance(I, (ca.SX, ca.DM)) else not ops.symbolic and not np.any(I)):
            return f  # no rotational inertia (a massless node): no gyroscopic term
        w = nu[3:6]
        return ops.vec(f[0:3], f[3:6] + ops.cross(w, I @ w))

    def rigid_motions(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        out = np.eye(6)
        out[:3, 3:] = -rot.skew(p[:3])  # v = ω × p for a rotation about the origin
        return out


for _space in (
    _Line("line", ("z",), 1, 0, (2,), ()),
    _Planar("planar", ("x", "z", "ry"), 2, 1, (0, 2, 4), (3, 5)),
    _Spatial("spatial", ("x", "y", "z", "rx", "ry", "rz"), 3, 3, (0, 1, 2, 3, 4, 5), ()),
):
    _REGISTRY[_space.name] = _space
