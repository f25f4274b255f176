"""Numeric (numpy) and symbolic (CasADi) twins of the operations the spaces are written in.

A space method is written once against ``ops``; :func:`ops_of` picks the twin from its
arguments (any CasADi argument: symbolic, the numeric ones promoted to ``DM``).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.core import rotations as rot

CASADI = (ca.SX, ca.MX, ca.DM)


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
    cos, sin = staticmethod(np.cos), staticmethod(np.sin)
    cross = staticmethod(np.cross)
    skew = staticmethod(rot.skew)
    symbolic = False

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
    cos, sin = staticmethod(ca.cos), staticmethod(ca.sin)
    cross = staticmethod(ca.cross)
    skew = staticmethod(rot.skew)
    symbolic = True

    @staticmethod
    def rows(*rows):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])

    @staticmethod
    def arg(x):
        if isinstance(x, CASADI):
            return x
        return ca.DM(np.asarray(x, dtype=float))


def ops_of(*xs):
    """The numeric or the symbolic operations, and the arguments converted for them."""
    ops = _Symbolic if any(isinstance(x, CASADI) for x in xs) else _Numeric
    return ops, [ops.arg(x) for x in xs]
