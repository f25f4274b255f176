"""Where each unknown of the collocation sits in the polynomial vector ``p = (Y, V, F, q, C)``.

- ``Y``: every unknown coordinate of the task, with the task's differential order: second order
  (then ``V`` is its velocity, ``dY/dt = V``), first order, or algebraic (no fake masses: an
  algebraic coordinate is a polynomial pinned at collocation points; with Radau its continuity
  is consistent because τ_d = 1).
- ``F``: free follower forces (optimal mode only), world frame, continuous in time.
- ``q``: the arms' joint positions (``joint_space: true``, see :mod:`.joints`); in optimal mode
  with ``dq``, their velocities: a second-order state like a node's ``Y``, ``V`` (:meth:`Layout.joint_motion`).
- ``C``: the end-of-gripping follower poses and forces (feasibility mode with ``forces:
  coordinated``): equal to the followers' state during gripping phases, constant (dC/dt = 0) in
  motion phases, so a coordinated phase's forces are functions of the NLP's end-of-gripping
  state, stage by stage (fatrop's structure holds).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ocp.model.system import System
from ocp.model.task import Task
from ocp.methods.collocation.joints import JointSpace
from ocp.spec.checks_collocation import free_flags
from ocp.spec.options import CollocationSpec


def free_phases(system: System, opts: CollocationSpec) -> list[bool]:
    """Per phase of the system: are the follower forces free unknowns of the NLP?  The spec
    checks' rule (:func:`ocp.spec.checks_collocation.free_flags`) on the system's phases."""
    return free_flags(system.phases, opts)


@dataclass
class Layout:
    """The blocks of ``p`` and their labels, from the task and the options."""

    task: Task
    opts: CollocationSpec

    @property
    def system(self) -> System:
        return self.task.system

    @property
    def model(self):
        return self.task.model

    # ------------------------------------------------------------------ nodes (from the task)
    @property
    def prescribed(self) -> str:
        return self.task.prescribed

    @property
    def unknown(self) -> tuple[str, ...]:
        return self.task.unknown

    @property
    def eq_nodes(self) -> tuple[str, ...]:
        return self.task.eq_nodes

    @property
    def y_index(self) -> np.ndarray:
        return self.task.y_index

    @property
    def eq_rows(self) -> np.ndarray:
        return self.task.eq_rows

    @property
    def order(self) -> np.ndarray:
        return self.task.order

    # ------------------------------------------------------------------ p layout
    @property
    def n_u(self) -> int:
        return len(self.y_index)

    @cached_property
    def n2(self) -> int:
        return int(np.sum(self.order == 2))

    @cached_property
    def free(self) -> list[bool]:
        return [ph.source == "free" for ph in self.task.phases]

    @cached_property
    def coordinated(self) -> list[bool]:
        return [ph.source == "coordinated" for ph in self.task.phases]

    @property
    def n_f(self) -> int:
        return self.model.n * len(self.system.followers) if any(self.free) else 0

    @property
    def n_c(self) -> int:
        # every node's pose and the followers' forces: what Stage 1 carries (ocp.model.stage1)
        return self.model.n * (len(self.model.names) + len(self.system.followers)) if any(self.coordinated) else 0

    @cached_property
    def joints(self) -> JointSpace | None:
        return JointSpace(self.system, self.opts) if self.opts.joint_space else None

    @property
    def n_q(self) -> int:
        return self.joints.n_q if self.joints is not None else 0

    @property
    def n_p(self) -> int:
        return self.n_u + self.n2 + self.n_f + self.n_q + self.n_dq + self.n_c

    @property
    def n_dq(self) -> int:
        """Joint velocity states: optimal mode only (see :mod:`.joints`)."""
        return self.n_q if self.opts.mode == "optimal" else 0

    def joint_motion(self, p, dp, ddp):
        """(q, q̇, q̈) from the polynomials' values and rates at a point: q̇ = dq, q̈ = its rate
        where ``dq`` is a state (optimal mode), else the q polynomial's derivatives."""
        if self.n_dq:
            return p[self.sQ], p[self.sDQ], dp[self.sDQ]
        return p[self.sQ], dp[self.sQ], ddp[self.sQ]

    @property
    def sY(self) -> slice:
        return slice(0, self.n_u)

    @property
    def sV(self) -> slice:
        return slice(self.n_u, self.n_u + self.n2)

    @property
    def sF(self) -> slice:
        return slice(self.n_u + self.n2, self.n_u + self.n2 + self.n_f)

    @property
    def sQ(self) -> slice:
        return slice(self.sF.stop, self.sF.stop + self.n_q)

    @property
    def sDQ(self) -> slice:
        return slice(self.sQ.stop, self.sQ.stop + self.n_dq)

    @property
    def sC(self) -> slice:
        return slice(self.sDQ.stop, self.n_p)

    # ------------------------------------------------------------------ labels
    def coord_label(self, gi: int) -> tuple[str, str]:
        n = self.model.n
        return self.model.names[gi // n], self.system.coords[gi % n]

    @cached_property
    def p_labels(self) -> tuple[str, ...]:
        lab = [f"Y.{nm}.{c}" for nm, c in map(self.coord_label, self.y_index)]
        lab += [f"V.{nm}.{c}" for nm, c in map(self.coord_label, self.y_index[self.order == 2])]
        if self.n_f:
            lab += [f"F.{nm}.{c}" for nm in self.system.followers for c in self.system.coords]
        if self.n_q:
            lab += list(self.joints.labels)
        if self.n_dq:
            lab += ["d" + q for q in self.joints.labels]
        if self.n_c:
            lab += [f"C.{k}.{nm}.{c}" for k, nm in self.c_nodes for c in self.system.coords]
        return tuple(lab)

    def c_labels(self, family: str):
        return [(family, f"node={nm}, coord={c}, of={k}") for k, nm in self.c_nodes for c in self.system.coords]

    @property
    def c_nodes(self) -> list[tuple[str, str]]:
        """The C block's pieces in order: ("Y", node) for every node, then ("F", follower)."""
        return [("Y", nm) for nm in self.model.names] + [("F", nm) for nm in self.system.followers]

    def family(self, node: str) -> str:
        return "object_mc" if node == self.system.object else f"contact_{node}"
