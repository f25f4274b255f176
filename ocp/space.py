"""The space of the node coordinates: ``line``, ``planar`` or ``spatial``, one object each.

A :class:`Space` owns everything that depends on the kind of motion: the coordinate names and
units, the position and rotation dimensions, node pose ↔ frame (p, R), composed orientations,
the rigid transport of a node pose about a pole (237), wrench rotation between the world and a
frame, twists of generalized rates, and an arm's task rows (which rows of a 6-D frame pose,
velocity, Jacobian or wrench (v; ω) the space uses) with the pose error of a frame against a
node pose.  Code outside this module asks the space, never ``space == "planar"``.

Conventions (README "Conventions"):

- ``line``: (z), the node frame's world z.
- ``planar``: (x, z, θ), θ the rotation about +y, ``R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]``
  on (x, z); as a frame in the world ``R_y(θ)`` at (x, ·, z).  Angles add exactly.
- ``spatial``: (x, y, z, a), a the rotation vector, ``R = exp([a]×)``; orientations compose
  (``R_to R_fromᵀ``), they are not added.
- Rates of rotational coordinates in a twist are world angular velocities; a wrench is (force;
  moment) at the node origin, world axes.

Every method takes numeric input (numpy, floats) and returns numpy, or takes CasADi input (SX,
MX, DM; numeric arguments next to it are promoted to DM) and returns a CasADi expression.
The instances are immutable: ``Space.of("planar")`` or ``SPACES["planar"]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import casadi as ca
import numpy as np

from . import rotations as rot

__all__ = ["Space", "SPACES", "COORDS", "POSITION_DIM", "ROTATION_DIM", "UNITS", "FRAME_ROWS"]

_CASADI = (ca.SX, ca.MX, ca.DM)

# Names of the rows of a 6-D frame quantity (v; ω) or (force; moment), world axes.
FRAME_ROWS = ("x", "y", "z", "rx", "ry", "rz")

# Unit of a column kind, (translational coordinate, rotational coordinate).
UNITS: Mapping[str, tuple[str, str]] = MappingProxyType({
    "Y": ("m", "rad"), "dY": ("m/s", "rad/s"), "ddY": ("m/s^2", "rad/s^2"), "F": ("N", "N*m"),
})


class _Numeric:
    """numpy twins of the operations the spaces need."""

    @staticmethod
    def vec(*parts) -> np.ndarray:
        return np.concatenate([np.atleast_1d(np.asarray(p, dtype=float)).ravel() for p in parts])

    eye = staticmethod(np.eye)
    atan2 = staticmethod(np.arctan2)
    exp = staticmethod(rot.np_rotvec_to_matrix)
    log = staticmethod(rot.np_matrix_to_rotvec)
    planar = staticmethod(rot.np_planar_matrix)
    left_jacobian = staticmethod(rot.np_left_jacobian)
    solve = staticmethod(np.linalg.solve)

    @staticmethod
    def rows(*rows) -> np.ndarray:
        return np.array(rows, dtype=float)

    @staticmethod
    def arg(x) -> np.ndarray:
        return np.asarray(x, dtype=float)


class _Symbolic:
    """CasADi versions of the same operations."""

    vec = staticmethod(ca.vertcat)
    eye = staticmethod(ca.DM.eye)
    atan2 = staticmethod(ca.atan2)
    exp = staticmethod(rot.rotvec_to_matrix)
    log = staticmethod(rot.matrix_to_rotvec)
    planar = staticmethod(rot.planar_matrix)
    left_jacobian = staticmethod(rot.left_jacobian)
    solve = staticmethod(ca.solve)

    @staticmethod
    def rows(*rows):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])

    @staticmethod
    def arg(x):
        if isinstance(x, _CASADI):
            return x
        return ca.DM(np.asarray(x, dtype=float))


def _ops(*xs):
    """The numeric or the symbolic operations, and the arguments converted for them."""
    ops = _Symbolic if any(isinstance(x, _CASADI) for x in xs) else _Numeric
    return ops, [ops.arg(x) for x in xs]


@dataclass(frozen=True, eq=False, repr=False)
class Space:
    """One kind of node motion (see the module docstring); get it with :meth:`of`.

    Attributes
    ----------
    name : {"line", "planar", "spatial"}
    coords : tuple of str
        Coordinate names, in order (``z``; ``x z ry``; ``x y z rx ry rz``).
    position_dim, rotation_dim : int
        Number of translational (m) and rotational (rad) coordinates.
    task_rows : tuple of int
        Rows of a 6-D frame quantity (v; ω), (force; moment) or a frame Jacobian that are the
        space's coordinates, in coordinate order.
    fixed_rows : tuple of int
        Further rows a node frame must keep at zero to stay in the space (planar: rotations
        about world x and z); the translation off the plane (planar y) is free.
    """

    name: str
    coords: tuple[str, ...]
    position_dim: int
    rotation_dim: int
    task_rows: tuple[int, ...]
    fixed_rows: tuple[int, ...]

    # ------------------------------------------------------------------ tables
    @staticmethod
    def of(name: str) -> "Space":
        """The space called ``name`` (ValueError for another name)."""
        try:
            return SPACES[name]
        except KeyError:
            raise ValueError(f"space: expected one of {tuple(SPACES)}, got {name!r}") from None

    def __repr__(self) -> str:
        return f"Space.of({self.name!r})"

    def __reduce__(self):  # keeps one instance per kind through pickling/copying
        return (Space.of, (self.name,))

    @property
    def n(self) -> int:
        """Number of coordinates of a node."""
        return len(self.coords)

    @property
    def vertical(self) -> int:
        """Index of the world z coordinate (gravity acts along −z)."""
        return self.coords.index("z")

    @property
    def rotational(self) -> tuple[bool, ...]:
        """Per coordinate: rotational (rad) rather than translational (m)."""
        return tuple(k >= self.position_dim for k in range(self.n))

    @property
    def constrained_rows(self) -> tuple[int, ...]:
        """``task_rows`` then ``fixed_rows``: the rows an arm's node frame must follow."""
        return self.task_rows + self.fixed_rows

    def units(self, kind: str) -> tuple[str, ...]:
        """Unit of each coordinate for a column kind ``Y``, ``dY``, ``ddY`` or ``F``."""
        pair = UNITS[kind]
        return tuple(pair[r] for r in self.rotational)

    # ------------------------------------------------------------------ 6-D rows
    def embed6(self, x):
        """Space coordinates of a twist or wrench → 6-D world (v; ω) / (force; moment).

        Numeric input may be (n,) or (N, n) (last axis); the other rows are zero.
        """
        if isinstance(x, _CASADI):
            out = ca.SX.zeros(6) if isinstance(x, ca.SX) else (
                ca.MX.zeros(6) if isinstance(x, ca.MX) else ca.DM.zeros(6))
            for k, row in enumerate(self.task_rows):
                out[row] = x[k]
            return out
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.n,):
            raise ValueError(f"expected {self.n} coordinates for space {self.name!r} in the last "
                             f"axis, got shape {x.shape}")
        out = np.zeros(x.shape[:-1] + (6,))
        out[..., list(self.task_rows)] = x
        return out

    def reduce6(self, x, rows: tuple[int, ...] | None = None):
        """Rows ``rows`` (default :attr:`task_rows`) of a 6-row quantity (first axis).

        Works on a 6-vector and on a 6 × nq frame Jacobian alike.
        """
        rows = list(self.task_rows if rows is None else rows)
        if isinstance(x, _CASADI):
            return x[rows, :]
        return np.asarray(x)[rows]

    # ------------------------------------------------------------------ poses
    def position(self, Y):
        """The translational coordinates of a node pose (m)."""
        return Y[: self.position_dim]

    def rotation(self, Y):
        """In-space rotation matrix of a node pose (1 × 1, 2 × 2 on (x, z), or 3 × 3)."""
        raise NotImplementedError

    def frame(self, Y):
        """Node pose → its frame in the world ``(p (3,), R (3, 3))``; unconstrained parts 0 / I."""
        raise NotImplementedError

    def pose_of_frame(self, p, R):
        """Frame in the world → node pose (inverse of :meth:`frame` on the space's rows).

        Numeric input may be batched: ``p`` (N, 3), ``R`` (N, 3, 3) → (N, n).
        """
        raise NotImplementedError

    def increment(self, Y_from, Y_to):
        """Increment taking ``Y_from`` to ``Y_to``: position difference, and the world rotation
        increment (planar: the angle difference; spatial: ``log(R_to R_fromᵀ)``)."""
        raise NotImplementedError

    def moved(self, Y, y):
        """``Y`` moved by an increment ``y`` (inverse of :meth:`increment`): positions add, the
        rotation increment is applied in the world (spatial ``exp(y_r) R``, planar angles add)."""
        raise NotImplementedError

    def deviation(self, Y, Y_ref):
        """Deviation of ``Y`` from ``Y_ref``: position difference, and the rotation of ``Y`` seen
        from ``Y_ref`` (spatial ``log(R_refᵀ R)``, planar the angle difference)."""
        ops, (Y, Y_ref) = _ops(Y, Y_ref)
        return Y - Y_ref

    def relative_rotation(self, P_from, P_to):
        """In-space rotation ``R_to R_fromᵀ`` of the motion taking pose ``P_from`` to ``P_to``."""
        raise NotImplementedError

    def transport(self, Y, P_from, P_to):
        """Rigid transfer (237) of a node pose ``Y`` by the motion taking the pole pose ``P_from``
        to ``P_to``: positions rotate about the pole, the orientation increment is applied."""
        raise NotImplementedError

    # ------------------------------------------------------------------ wrenches, rates
    def rotate_wrench(self, R, w):
        """World wrench of a wrench ``w`` (space coordinates) given in a frame of in-space
        rotation ``R``: forces and moments rotated, planar moment about y unchanged."""
        raise NotImplementedError

    def wrench_in_frame(self, R, w):
        """Inverse of :meth:`rotate_wrench`: a world wrench in the frame of rotation ``R``."""
        R = R if isinstance(R, _CASADI) else np.asarray(R, dtype=float)
        return self.rotate_wrench(R.T, w)

    def twist(self, Y, dY):
        """Generalized rates → world twist (v; ω) in space coordinates (spatial: ω = J_l(a) ȧ)."""
        return dY

    def rates(self, Y, nu):
        """World twist → generalized rates (inverse of :meth:`twist`)."""
        return nu

    # ------------------------------------------------------------------ arms
    def pose_error(self, p, R, Y):
        """Error of a frame ``(p, R)`` against the frame of node pose ``Y``, 6 rows (v; ω order).

        ``(p − p_t; 2 tan(φ/2) u)`` with ``φ u`` the rotation of ``E = R R_tᵀ`` (world axes;
        ``2 vee(E − Eᵀ) / (1 + tr E)``, twice the Gibbs vector): smooth, zero only at the target
        (``sin φ u`` would vanish half a turn away too), with derivative the angular Jacobian
        there.  Select the rows with :meth:`reduce6` (``constrained_rows`` for an arm).
        """
        ops, (p, R, Y) = _ops(p, R, Y)
        p_t, R_t = self.frame(Y)
        E = R @ R_t.T
        skew = ops.vec(E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1])
        tr = E[0, 0] + E[1, 1] + E[2, 2]
        return ops.vec(p - p_t, 2 * skew / (1 + tr))

    def pose_distance(self, p, R, Y) -> tuple[np.ndarray, float]:
        """Numeric distance of a frame from a node pose's frame, computed afresh.

        Returns
        -------
        position : numpy.ndarray
            Position error (m) in the translational rows the space fixes.
        angle : float
            Rotation angle (rad) of ``R R_tᵀ`` (0 in ``line``).
        """
        p, R = np.asarray(p, dtype=float).ravel(), np.asarray(R, dtype=float)
        p_t, R_t = self.frame(np.asarray(Y, dtype=float))
        rows = [r for r in self.task_rows if r < 3]
        if self.rotation_dim == 0:
            return (p - p_t)[rows], 0.0
        E = R @ R_t.T
        w = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        return (p - p_t)[rows], float(np.arctan2(np.linalg.norm(w), (np.trace(E) - 1) / 2))

    # ------------------------------------------------------------------ rigid motions
    def rigid_motions(self, p) -> np.ndarray:
        """n × n: columns the n rigid-body motions (twist coordinates, pole at the origin) of a
        node at pose ``p``, i.e. the node's increment for a unit twist of the whole body."""
        raise NotImplementedError


@dataclass(frozen=True, eq=False, repr=False)
class _Line(Space):
    def rotation(self, Y):
        ops, (Y,) = _ops(Y)
        return ops.eye(1)

    def frame(self, Y):
        ops, (Y,) = _ops(Y)
        return ops.vec(0, 0, Y[0]), ops.eye(3)

    def pose_of_frame(self, p, R):
        if isinstance(p, _CASADI) or isinstance(R, _CASADI):
            return p[2]
        return np.asarray(p, dtype=float)[..., 2:3]

    def increment(self, Y_from, Y_to):
        ops, (Y_from, Y_to) = _ops(Y_from, Y_to)
        return Y_to - Y_from

    def moved(self, Y, y):
        ops, (Y, y) = _ops(Y, y)
        return Y + y

    def relative_rotation(self, P_from, P_to):
        ops, _ = _ops(P_from, P_to)
        return ops.eye(1)

    def transport(self, Y, P_from, P_to):
        ops, (Y, P_from, P_to) = _ops(Y, P_from, P_to)
        return Y + (P_to - P_from)

    def rotate_wrench(self, R, w):
        return w

    def rigid_motions(self, p) -> np.ndarray:
        return np.ones((1, 1))


@dataclass(frozen=True, eq=False, repr=False)
class _Planar(Space):
    def rotation(self, Y):
        ops, (Y,) = _ops(Y)
        return ops.planar(Y[2])

    def frame(self, Y):
        ops, (Y,) = _ops(Y)
        c, s = (ca.cos(Y[2]), ca.sin(Y[2])) if ops is _Symbolic else (np.cos(Y[2]), np.sin(Y[2]))
        return ops.vec(Y[0], 0, Y[1]), ops.rows((c, 0, s), (0, 1, 0), (-s, 0, c))

    def pose_of_frame(self, p, R):
        if isinstance(p, _CASADI) or isinstance(R, _CASADI):
            return ca.vertcat(p[0], p[2], ca.atan2(R[0, 2], R[0, 0]))
        p, R = np.asarray(p, dtype=float), np.asarray(R, dtype=float)
        return np.stack([p[..., 0], p[..., 2], np.arctan2(R[..., 0, 2], R[..., 0, 0])], axis=-1)

    def increment(self, Y_from, Y_to):
        ops, (Y_from, Y_to) = _ops(Y_from, Y_to)
        return Y_to - Y_from

    def moved(self, Y, y):
        ops, (Y, y) = _ops(Y, y)
        return Y + y

    def relative_rotation(self, P_from, P_to):
        ops, (P_from, P_to) = _ops(P_from, P_to)
        return ops.planar(P_to[2] - P_from[2])

    def transport(self, Y, P_from, P_to):
        ops, (Y, P_from, P_to) = _ops(Y, P_from, P_to)
        a = P_to[2] - P_from[2]
        return ops.vec(P_to[0:2] + ops.planar(a) @ (Y[0:2] - P_from[0:2]), Y[2] + a)

    def rotate_wrench(self, R, w):
        ops, (R, w) = _ops(R, w)
        return ops.vec(R @ w[0:2], w[2])

    def rigid_motions(self, p) -> np.ndarray:
        # a unit rotation about +y moves (x, z) by (z, −x)
        p = np.asarray(p, dtype=float)
        return np.array([[1.0, 0.0, p[1]], [0.0, 1.0, -p[0]], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False, repr=False)
class _Spatial(Space):
    def rotation(self, Y):
        ops, (Y,) = _ops(Y)
        return ops.exp(Y[3:6])

    def frame(self, Y):
        ops, (Y,) = _ops(Y)
        return Y[0:3], ops.exp(Y[3:6])

    def pose_of_frame(self, p, R):
        if isinstance(p, _CASADI) or isinstance(R, _CASADI):
            return ca.vertcat(p, rot.matrix_to_rotvec(R))
        p, R = np.asarray(p, dtype=float), np.asarray(R, dtype=float)
        if p.ndim == 1:
            return np.concatenate([p, rot.np_matrix_to_rotvec(R)])
        a = np.array([rot.np_matrix_to_rotvec(r) for r in R.reshape(-1, 3, 3)])
        return np.concatenate([p, a.reshape(p.shape)], axis=-1)

    def increment(self, Y_from, Y_to):
        ops, (Y_from, Y_to) = _ops(Y_from, Y_to)
        R = ops.exp(Y_to[3:6]) @ ops.exp(Y_from[3:6]).T
        return ops.vec(Y_to[0:3] - Y_from[0:3], ops.log(R))

    def moved(self, Y, y):
        ops, (Y, y) = _ops(Y, y)
        return ops.vec(Y[0:3] + y[0:3], ops.log(ops.exp(y[3:6]) @ ops.exp(Y[3:6])))

    def deviation(self, Y, Y_ref):
        ops, (Y, Y_ref) = _ops(Y, Y_ref)
        return ops.vec(Y[0:3] - Y_ref[0:3], ops.log(ops.exp(Y_ref[3:6]).T @ ops.exp(Y[3:6])))

    def relative_rotation(self, P_from, P_to):
        ops, (P_from, P_to) = _ops(P_from, P_to)
        return ops.exp(P_to[3:6]) @ ops.exp(P_from[3:6]).T

    def transport(self, Y, P_from, P_to):
        ops, (Y, P_from, P_to) = _ops(Y, P_from, P_to)
        Rr = ops.exp(P_to[3:6]) @ ops.exp(P_from[3:6]).T
        return ops.vec(P_to[0:3] + Rr @ (Y[0:3] - P_from[0:3]), ops.log(Rr @ ops.exp(Y[3:6])))

    def rotate_wrench(self, R, w):
        ops, (R, w) = _ops(R, w)
        return ops.vec(R @ w[0:3], R @ w[3:6])

    def twist(self, Y, dY):
        ops, (Y, dY) = _ops(Y, dY)
        return ops.vec(dY[0:3], ops.left_jacobian(Y[3:6]) @ dY[3:6])

    def rates(self, Y, nu):
        ops, (Y, nu) = _ops(Y, nu)
        return ops.vec(nu[0:3], ops.solve(ops.left_jacobian(Y[3:6]), nu[3:6]))

    def rigid_motions(self, p) -> np.ndarray:
        p = np.asarray(p, dtype=float)
        out = np.eye(6)
        out[:3, 3:] = -rot.skew(p[:3])  # v = ω × p for a rotation about the origin
        return out


SPACES: Mapping[str, Space] = MappingProxyType({
    "line": _Line("line", ("z",), 1, 0, (2,), ()),
    "planar": _Planar("planar", ("x", "z", "ry"), 2, 1, (0, 2, 4), (3, 5)),
    "spatial": _Spatial("spatial", ("x", "y", "z", "rx", "ry", "rz"), 3, 3, (0, 1, 2, 3, 4, 5), ()),
})
COORDS: Mapping[str, tuple[str, ...]] = MappingProxyType({k: s.coords for k, s in SPACES.items()})
POSITION_DIM: Mapping[str, int] = MappingProxyType({k: s.position_dim for k, s in SPACES.items()})
ROTATION_DIM: Mapping[str, int] = MappingProxyType({k: s.rotation_dim for k, s in SPACES.items()})
