"""``kind: hardening``: connections whose springs stiffen as they deform (a cubic spring law).

The same connections as ``kind: connections`` (:mod:`ocp.elements.connections`: one per contact,
the deformation δᵢ of the contact in the object frame), each with a cubic stiffness k₃ per
coordinate of δᵢ besides its C_i:

    V = Σᵢ [ ½ δᵢᵀ Cᵢ δᵢ + ¼ Σ_r k₃ᵢᵣ δᵢᵣ⁴ ],   dissipation ½ Σᵢ δ̇ᵢᵀ Dᵢ δ̇ᵢ,

so on the line a static force F deforms connection i by the real root of ``cᵢ δ + k₃ᵢ δ³ = F``.
k₃ = 0 is the linear connection.  The quartic term has no Hessian at δ = 0, so the
linearization at the unloaded state is the connections' ``K = Σ Bᵢᵀ Cᵢ Bᵢ``; but the potential
is not quadratic, so the element is not ``linear`` and the book solves its statics by Newton on
the model.  docs/elements.md, "The hardening connection".
"""
from __future__ import annotations

from typing import Literal, Union

import casadi as ca
import numpy as np
from pydantic import Field

from ocp.core.schema import Scalar
from ocp.elements.base import Leaf, Nodes, vector_entry
from ocp.elements.connections import ConnectionsElastic, ConnectionSpec
from ocp.errors import SpecError

_CUBIC_UNITS = {False: "N/m^3", True: "N*m/rad^3"}


class HardeningConnectionSpec(ConnectionSpec):
    """A connection with a cubic spring law (docs/spec.md, `kind: hardening`)."""

    cubic: Union[Scalar, list[Scalar]] = Field(
        description="k₃ per coordinate of δ_i in the object frame, ≥ 0: a number (line) or a list of n values "
                    "(N/m³, N·m/rad³); 0 is the linear connection")


class HardeningElastic(ConnectionsElastic):
    # the connections' geometry, linearization and damping; a quartic term in the potential
    kind: Literal["hardening"]
    connections: list[HardeningConnectionSpec]

    linear = False
    leaves = "elastic.connections[k].cubic (entries)"

    def cubic(self, k: int, n: int) -> np.ndarray:
        """k₃ of connection ``k``, one value per coordinate (SpecError on a bad size or sign)."""
        path = f"elastic.connections[{k}].cubic"
        a = np.asarray(self.connections[k].cubic, dtype=float)
        if a.ndim == 0:
            if n > 1 and a != 0.0:
                raise SpecError(path, f"cubic: a number is ambiguous here (mixed units); expected a list of {n} values")
            a = np.full(n, float(a))
        elif a.ndim != 1 or a.size != n:
            raise SpecError(path, f"cubic: expected {n} value(s), one per coordinate of the deformation, got {a.size}")
        if np.any(a < 0):
            raise SpecError(path, f"cubic: expected values ≥ 0 (a hardening spring), got {a.tolist()}")
        return a

    def check(self, nodes: Nodes, poses: dict) -> None:
        super().check(nodes, poses)
        for k in range(len(self.connections)):
            self.cubic(k, nodes.n)

    def spring(self, k: int, delta, C, num):
        """``½ δᵀ C δ + ¼ Σ_r k₃_r δ_r⁴`` (k₃ symbolic where a parameter enters)."""
        k3 = num.get(("cubic", k), self.cubic(k, delta.shape[0]))
        k3 = k3 if isinstance(k3, ca.SX) else ca.DM(k3)
        return super().spring(k, delta, C, num) + 0.25 * ca.dot(k3, delta ** 4)

    def leaf(self, path: str, tokens: tuple, value: float, nodes: Nodes, damping: bool) -> Leaf | None:
        if not (tokens[1] == "connections" and len(tokens) >= 4 and tokens[3] == "cubic"):
            return super().leaf(path, tokens, value, nodes, damping)
        k, n, where = tokens[2], nodes.n, f"elastic.connections[{tokens[2]}].cubic"
        E = vector_entry(path, np.asarray(self.connections[k].cubic, dtype=float), tokens[4:], n, where, " (line)")
        r = int(np.argmax(E))
        return Leaf(_CUBIC_UNITS[nodes.space.rotational[r]], ("cubic", k), E, ("cubic", k, r))
