"""The input of the transcription (:mod:`ocp.methods.collocation.transcription`): a multi-phase
DAE as named path Functions, one :class:`PhaseDAE` per phase, gathered in a :class:`DAEProblem`."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import casadi as ca
import numpy as np

Label = tuple[str, str]  # (family, detail): ("object_mc", "coord=z")


@dataclass(frozen=True)
class PhaseDAE:
    """One phase ``[t0, t1]`` with ``intervals`` mesh intervals and its path Function.

    ``edges`` (s, increasing, from ``t0`` to ``t1``) gives a non-uniform mesh; then ``intervals``
    is derived from it (``len(edges) - 1``).  Without it the mesh is uniform.
    """

    name: str
    t0: float
    t1: float
    intervals: int
    path: ca.Function
    eq_labels: tuple[Label, ...]
    ineq_labels: tuple[Label, ...] = ()
    ineq_lb: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ineq_ub: np.ndarray = field(default_factory=lambda: np.zeros(0))
    # times (M,), theta -> (n_s, M): the phase's known signals (the path's ``s`` input) as numbers
    signals: Optional[Callable] = None
    # times (M,), theta -> (n_s, M, n_theta): their derivatives in theta (None: they do not depend on it)
    signal_jacobian: Optional[Callable] = None
    edges: Optional[np.ndarray] = None

    def __post_init__(self):
        if self.edges is None:
            return
        e = np.asarray(self.edges, dtype=float)
        scale = 1e-12 * max(1.0, abs(self.t0), abs(self.t1))
        if e.ndim != 1 or e.size < 2 or abs(e[0] - self.t0) > scale or abs(e[-1] - self.t1) > scale \
                or np.any(np.diff(e) <= 0):
            raise ValueError(f"phase {self.name!r}: expected increasing mesh edges from {self.t0} to {self.t1} s")
        e = e.copy()
        e[0], e[-1] = self.t0, self.t1
        e.flags.writeable = False
        object.__setattr__(self, "edges", e)
        object.__setattr__(self, "intervals", e.size - 1)

    @property
    def mesh_edges(self) -> np.ndarray:
        """The phase's mesh points (s), ``intervals + 1`` of them."""
        return self.edges if self.edges is not None else np.linspace(self.t0, self.t1, self.intervals + 1)

    @property
    def n_signals(self) -> int:
        return self.path.size1_in(5) if self.path.n_in() == 7 else 0


@dataclass(frozen=True)
class DAEProblem:
    """The phases, boundary conditions and guesses of a collocation problem."""

    p_labels: tuple[str, ...]
    phases: tuple[PhaseDAE, ...]
    initial: Optional[ca.Function] = None  # (t, p) -> eq at the start
    initial_labels: tuple[Label, ...] = ()
    final: Optional[ca.Function] = None  # (t, p) -> eq at the end
    final_labels: tuple[Label, ...] = ()
    guess: Optional[Callable[[np.ndarray], np.ndarray]] = None  # times (M,) -> (n_p, M)
    p_lb: Optional[np.ndarray] = None
    p_ub: Optional[np.ndarray] = None
    initial_signals: Optional[Callable] = None  # like PhaseDAE.signals, for ``initial(t, p, s, theta)``
    initial_signal_jacobian: Optional[Callable] = None
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))  # the paths' ``theta`` values

    @property
    def n_p(self) -> int:
        return len(self.p_labels)
