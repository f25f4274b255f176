"""The per-phase Functions of a transcription that do not depend on its mesh, kept across meshes."""
from __future__ import annotations

import casadi as ca

__all__ = ["IntervalFunctions"]


class IntervalFunctions:
    """The per-phase Functions a transcription makes that do not depend on its mesh (the interval
    Function, its Jacobian, Hessian and gradient), kept for the next transcription of the same
    phases on another mesh (an adaptive mesh's refinements).  Keys hold the objects they name
    (the phase's path Function, by identity), so a different phase is never mistaken for one seen."""

    def __init__(self):
        self._made: dict = {}

    @staticmethod
    def _hashable(key):
        return tuple(id(k) if isinstance(k, ca.Function) else k for k in key)

    def get(self, key: tuple, make):
        """``make()`` once per ``key`` (a tuple; CasADi Functions in it are compared by identity)."""
        k = self._hashable(key)
        if k not in self._made:
            self._made[k] = (make(), key)  # the key's objects live as long as their entry
        return self._made[k][0]

    def __len__(self) -> int:
        return len(self._made)
