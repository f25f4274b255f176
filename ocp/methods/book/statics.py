"""Statics at the end of gripping, eqs. (217)–(230), as one partitioned linear solve.

The elastic system in equilibrium satisfies ``K y = F_e`` with ``F_e = G + col(F_c, 0)``.  Every
variant of the book is one choice of *knowns*: for each node, its displacement ``y_j`` and/or its
elastic force ``F_ej``.  The unknowns are whatever is not given.  Because ``det K = 0`` (rigid
motions are free), a choice that leaves a rigid motion undetermined, or that gives too many or
too few knowns, is an error, never a least-squares guess.

The book's variants (object conditions 5.4.1, leader conditions 5.4.2):

====================  =====================================  ==========================
equations             knowns                                 unknowns
====================  =====================================  ==========================
(217)                 y_0 = 0, y_c                            F_ec, F_e0
(218)                 y_0 = 0, F_ec                           y_c, F_e0
(219), (221)          y_0 = 0, F_e0, y_s                      y_v, F_ec
(222)                 y_0 = 0, F_e0, F_es                     y_v, y_s, F_ev
(223)                 y_v, y_s, y_0                           F_e
(224), (225)          y_v, F_ec                               y_s, y_0, F_e0
(227), (228)          y_v, y_s, F_e0                          y_0, F_ec
(229), (230)          y_v, F_es, F_e0                         y_s, y_0, F_ev
====================  =====================================  ==========================
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocp.errors import ModelError


@dataclass(frozen=True)
class Statics:
    """Displacements ``y`` and elastic forces ``Fe`` of every node (stacked, internal order)."""

    y: np.ndarray
    Fe: np.ndarray
    names: tuple[str, ...]
    n: int

    def node(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        j = self.names.index(name)
        sl = slice(self.n * j, self.n * j + self.n)
        return self.y[sl], self.Fe[sl]


def solve_statics(K: np.ndarray, names, n: int, known_y: dict, known_F: dict, rcond: float = 1e-10) -> Statics:
    """Solve ``K y = F_e`` for the unknown parts.

    Parameters
    ----------
    K : (n·N, n·N) array
        Stiffness matrix over the nodes ``names`` (N/m, N·m/rad).
    names : sequence of str
        Node names in K's order.
    n : int
        Coordinates per node.
    known_y, known_F : dict name -> array (n,)
        Given displacements (m, rad) and elastic forces (N, N·m); a NaN entry is not given (a
        node with some coordinates' displacements and the others' forces known, as a contact
        with positions on some coordinates has).

    Raises
    ------
    ModelError
        Unknown node names; a count of knowns that does not match; a choice of knowns that
        leaves a rigid-body motion (or a force balance) undetermined.
    """
    names = tuple(names)
    size = n * len(names)
    for name in (*known_y, *known_F):
        if name not in names:
            raise ModelError(f"statics: unknown node {name!r}; nodes are {list(names)}")
    y, F = np.zeros(size), np.zeros(size)
    y_unknown, F_unknown = [], []
    for j, name in enumerate(names):
        sl = np.arange(n * j, n * j + n)
        vy = np.asarray(known_y[name], dtype=float).reshape(n) if name in known_y else np.full(n, np.nan)
        vF = np.asarray(known_F[name], dtype=float).reshape(n) if name in known_F else np.full(n, np.nan)
        y[sl], F[sl] = np.nan_to_num(vy), np.nan_to_num(vF)
        y_unknown.extend(sl[np.isnan(vy)])
        F_unknown.extend(sl[np.isnan(vF)])
    given = 2 * size - len(y_unknown) - len(F_unknown)
    if given != size:
        kind = "under" if given < size else "over"
        raise ModelError(
            f"statics: {kind}-determined choice of knowns: K y = F_e has {len(names)} node equations, "
            f"{len(names)} nodes × 2 quantities, so exactly {len(names)} node quantities must be given "
            f"(per coordinate: one of y, F_e); got {given / n:g} "
            f"(displacements of {sorted(known_y)}, forces of {sorted(known_F)})"
        )
    # unknowns u = (y_U, F_U):  K[:, U] y_U − I[:, F_U] F_U = F_known − K[:, known] y_known
    A = np.hstack([K[:, y_unknown], -np.eye(size)[:, F_unknown]])
    b = F - K @ y
    s = np.linalg.svd(A, compute_uv=False)
    if s.size == 0 or s.min() <= rcond * max(s.max(), 1.0):
        raise ModelError(
            "statics: the chosen knowns leave the system singular (det K = 0: a rigid-body motion or a "
            f"force balance is left undetermined); smallest singular value {s.min() if s.size else 0:.3g}. "
            f"Displacements given: {sorted(known_y)}, forces given: {sorted(known_F)}. "
            "Fix at least one node's displacement and do not prescribe every force."
        )
    u = np.linalg.solve(A, b)
    y[y_unknown] = u[: len(y_unknown)]
    F[F_unknown] = u[len(y_unknown):]
    return Statics(y=y, Fe=F, names=names, n=n)
