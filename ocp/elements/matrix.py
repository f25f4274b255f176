"""``kind: matrix``: the user's K (and D) over all nodes, e.g. condensed from a FEM model.

``V = ½ y_rᵀ K y_r`` with ``y_r`` the displacement from the fictitious unloaded state carried by
the reference motion ``Ps → P`` (eqs. (237)–(238)); the dissipation is ``½ ẏ_rᵀ D ẏ_r``.  K and
D are given in the order ``order`` and used in the internal one (leader, followers, object).
"""
from __future__ import annotations

from typing import Literal, Optional

import casadi as ca
import numpy as np

from ocp.core.schema import Name, Scalar
from ocp.elements.base import (DAMPING_UNITS, STIFFNESS_UNITS, ZERO_DAMPING, Element, Leaf, Nodes, casadi_matrix,
                               check_psd, rigid_basis, unit_entry)
from ocp.errors import SpecError


class MatrixElastic(Element):
    """Full K (and D) over the nodes, in the order ``order`` (docs/spec.md, `kind: matrix`)."""

    kind: Literal["matrix"]
    order: list[Name]
    K: list[list[Scalar]]
    D: Optional[list[list[Scalar]]] = None

    leaves = "elastic.K[r][c], elastic.D[r][c]"

    # ---------------------------------------------------------------- the spec's checks
    def unloaded(self, nodes: Nodes) -> dict[str, np.ndarray]:
        # every contact gives its pose (checked by ``check``, which names the one missing)
        return {name: np.asarray(nodes.poses[name], dtype=float) for name in nodes.contacts}

    def check(self, nodes: Nodes, poses: dict) -> None:
        n, names = nodes.n, nodes.names
        if sorted(self.order) != sorted(names) or len(self.order) != len(names):
            raise SpecError("elastic.order", f"expected every node once, {sorted(names)}, got {self.order}")
        for i, name in enumerate(nodes.contacts):
            if nodes.poses[name] is None:
                raise SpecError(f"contacts[{i}].pose", "a matrix elastic model needs every contact's unloaded pose")
        size = n * len(names)
        N = rigid_basis(nodes, poses)
        for key, M in (("K", self.K), ("D", self.D)):
            if M is None:
                continue
            rows = [len(r) for r in M]
            if len(M) != size or any(r != size for r in rows):
                raise SpecError(f"elastic.{key}", f"expected a {size}×{size} matrix (n = {n} coordinates × {len(names)} nodes), got {len(M)} rows of lengths {sorted(set(rows))}")
        K, D = self.linearization(nodes, poses)
        for key, M in (("K", K), ("D", D)):
            check_psd(M, f"elastic.{key}", key, definite=False)
            scale = max(np.abs(M).max(), 1.0)
            leak = np.abs(M @ N).max() / np.abs(N).max()
            if leak > 1e-8 * scale:
                raise SpecError(f"elastic.{key}", f"expected the rigid-body motions of the unloaded state in the null space of {key} (they cost nothing), max |{key}·N| = {leak:.3g}")
        rank = np.linalg.matrix_rank(K, tol=1e-9 * max(np.abs(K).max(), 1.0))
        if rank != size - n:
            raise SpecError("elastic.K", f"expected rank {size - n} (null space = the {n} rigid-body motions), got rank {rank}")

    def loaded_reference(self, nodes: Nodes) -> str:
        # K's null space is the rigid motions of the unloaded positions (checked at load); beyond
        # the line those depend on the positions a loaded reference derives only when solving
        if nodes.space.position_dim == 1:
            return ""
        return (f"kind: matrix takes a loaded reference only in space: line (in {nodes.space.name} K's null space, "
                "checked at load, is that of the unloaded positions, which a loaded reference derives); give "
                "the unloaded poses with reference: unloaded")

    def path(self, contact: str, key: str) -> str:
        return "elastic.D" if key == "damping" else "elastic.K"

    # ---------------------------------------------------------------- linearization
    def _perm(self, nodes: Nodes) -> np.ndarray:
        n = nodes.n
        return np.concatenate([np.arange(n) + n * self.order.index(nm) for nm in nodes.names])

    def linearization(self, nodes: Nodes, poses: dict) -> tuple[np.ndarray, np.ndarray]:
        size = nodes.n * len(nodes.names)
        perm = self._perm(nodes)
        K = np.asarray(self.K, dtype=float)[np.ix_(perm, perm)]
        D = np.zeros((size, size)) if self.D is None else np.asarray(self.D, float)[np.ix_(perm, perm)]
        return K, D

    # ---------------------------------------------------------------- the model
    def energy(self, nodes: Nodes, Y: dict, unloaded: dict, P, Ps, num) -> tuple:
        Km, Dm = self._symbolic_KD(nodes, *self.linearization(nodes, unloaded), num)
        # y_r: displacements from the fictitious unloaded state carried by the reference P (237)
        y = ca.vertcat(*[nodes.space.displacement(Y[name], P, Ps, unloaded[name]) for name in nodes.names])
        V = 0.5 * ca.dot(y, ca.mtimes(casadi_matrix(Km), y))
        return V, [(y, Dm)]

    def _symbolic_KD(self, nodes: Nodes, K: np.ndarray, D: np.ndarray, num):
        """K, D in the internal order, symbolic where a parameter enters."""
        if not (num.touches(("K",)) or num.touches(("D",))):
            return K, D
        perm = self._perm(nodes).tolist()
        Ks = num.get(("K",), np.asarray(self.K, dtype=float))
        Ds = num.get(("D",), np.zeros_like(K) if self.D is None else np.asarray(self.D, dtype=float))
        Ks = Ks[perm, perm] if isinstance(Ks, ca.SX) else K
        Ds = Ds[perm, perm] if isinstance(Ds, ca.SX) else D
        return Ks, Ds

    # ---------------------------------------------------------------- parameters
    def leaf(self, path: str, tokens: tuple, value: float, nodes: Nodes, damping: bool) -> Leaf | None:
        if not (tokens[1] in ("K", "D") and len(tokens) == 4):
            return None
        n, rot = nodes.n, nodes.space.rotational
        r, c = tokens[2], tokens[3]
        if tokens[1] == "D" and damping and value == 0.0:
            raise SpecError(path, ZERO_DAMPING)
        size = n * len(self.order)
        table = STIFFNESS_UNITS if tokens[1] == "K" else DAMPING_UNITS
        unit = table[(rot[r % n], rot[c % n])]
        E = unit_entry((size, size), (r, c), True)
        key = (tokens[1],)
        return Leaf(unit, key, E, (key, tuple(sorted((r, c)))))
