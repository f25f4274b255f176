"""The :class:`Space` interface and the tables every space shares (see :mod:`ocp.core.space`)."""
from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from ocp.core.space._ops import CASADI, ops_of

# Names of the rows of a 6-D frame quantity (v; ω) or (force; moment), world axes.
FRAME_ROWS = ("x", "y", "z", "rx", "ry", "rz")

# Unit of a column kind, (translational coordinate, rotational coordinate).
UNITS: Mapping[str, tuple[str, str]] = MappingProxyType({
    "Y": ("m", "rad"), "dY": ("m/s", "rad/s"), "ddY": ("m/s^2", "rad/s^2"), "F": ("N", "N*m"),
})


# The instances, by name (filled by :mod:`ocp.core.space.kinds`).
_REGISTRY: dict[str, "Space"] = {}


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
            return _REGISTRY[name]
        except KeyError:
            raise ValueError(f"space: expected one of {tuple(_REGISTRY)}, got {name!r}") from None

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
        if isinstance(x, CASADI):
            out = type(x).zeros(6)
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
        if isinstance(x, CASADI):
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
        ops, (Y, Y_ref) = ops_of(Y, Y_ref)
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
        R = R if isinstance(R, CASADI) else np.asarray(R, dtype=float)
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
        ops, (p, R, Y) = ops_of(p, R, Y)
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

    # ------------------------------------------------------------------ node poses (the elastic model)
    def split(self, Y):
        """Node pose → ``(p, o)``: position and the orientation in the form that composes
        exactly (line: None; planar: the angle θ; spatial: the 3 × 3 matrix)."""
        raise NotImplementedError

    def matrix(self, o):
        """In-space rotation matrix of an orientation ``o`` of :meth:`split`."""
        raise NotImplementedError

    def perturb(self, node, eps):
        """``node = (p, o)`` moved by a twist increment ``eps`` (translation, then world rotation)
        to first order, which is all that ∂/∂ε at ε = 0 needs."""
        raise NotImplementedError

    def compose(self, Y, local):
        """Pose of the frame ``local = (ρ, φ)`` given in the frame of ``Y``: ``(p + R ρ, R Φ)``
        (planar: ``θ + φ``; line: ``z + ρ``)."""
        raise NotImplementedError

    def deformation(self, frame, node, offset, angle):
        """Pose of ``node = (p, o)`` in the frame of ``frame = (p0, o0)``, minus ``(offset ρ,
        angle φ)``: ``(R0ᵀ (p − p0) − ρ, log(Φᵀ R0ᵀ R))`` (planar ``θ − θ0 − φ``); zero when
        ``node`` is :meth:`compose` of ``frame`` and ``(ρ, φ)``."""
        raise NotImplementedError

    def displacement(self, node, P, Ps, Yu):
        """Displacement of ``node = (p, o)`` from its unloaded pose ``Yu`` once the reference
        motion ``Ps → P`` is undone (237): ``(Rrᵀ (p − P_p) + Ps_p − Yu_p, log(Rrᵀ R R_uᵀ))`` with
        ``Rr`` = :meth:`relative_rotation` ``(Ps, P)`` (planar ``θ − Δθ − θ_u``)."""
        raise NotImplementedError

    def mass_matrix(self, mass, inertia, o):
        """World mass matrix (n × n) of a node of ``mass`` (kg) and ``inertia`` (kg·m²: planar
        I_yy, spatial the 3 × 3 body inertia at the mass centre) at orientation ``o``."""
        raise NotImplementedError

    def inertial_wrench(self, W, nu, dnu):
        """Newton–Euler: ``W ν̇ + (0; ω × I ω)``, the gyroscopic term present in spatial only."""
        return W @ dnu

    # ------------------------------------------------------------------ rigid motions
    def rigid_motions(self, p) -> np.ndarray:
        """n × n: columns the n rigid-body motions (twist coordinates, pole at the origin) of a
        node at pose ``p``, i.e. the node's increment for a unit twist of the whole body."""
        raise NotImplementedError
