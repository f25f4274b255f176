"""Prescribed contact positions and the object's support: which rows of a phase are equations.

A phase's equations are, by default, Newton's law of every follower and of the object
(:attr:`ocp.model.task.Task.eq_rows`).  A contact coordinate prescribed in the world frame
(``phases[i].positions``) is a known of that phase, like the prescribed node's pose, and its
force an unknown that its own Newton row gives (as the leader's is).  So that the unknowns keep
one layout through all phases (the collocation's NLP, the book's states carried from phase to
phase), the coordinate stays an unknown of the methods and its Newton row is *replaced* by its
*pin*, ``Y − X(t) = 0`` (or that equation's first or second time derivative, where the method
needs the row in the coordinate's rate: :meth:`PhaseRows.equations`).

With the object on its support (``object.support``, gripping phases) the object's row is not an
equation either (it gives the support's force, :meth:`PhaseRows.support`); its place is taken by
the leader's pins (``conditions: object``: the leader's position is given, checked at load) or by
the object's own pins at its unloaded pose (``conditions: leader``: the support holds it there), or,
under ``conditions: object``, by the leader's own row with its force given (``forces:`` of the leader).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class PhaseRows:
    """The equations of one phase.

    Attributes
    ----------
    slots : tuple of ("R" | "E" | "L", int)
        Per equation, in the order of ``Task.eq_rows``: Newton's row ``("R", gi)``, the pin
        ``("E", gi)`` of stacked coordinate ``gi``, or the leader's row with its prescribed force
        ``("L", gi)`` (a supported phase that gives the leader's force).
    pinned : tuple of int
        The stacked coordinates pinned in this phase (contacts' positions, the held object).
    forced : tuple of int
        The followers' pinned coordinates: their force is their Newton row.
    positions : dict contact -> ContactPosition
        The contacts' position signals (the phase's ``positions``).
    held : dict stacked index -> value
        The object's held coordinates (its unloaded pose) under leader conditions on a support.
    supported : bool
    """

    slots: tuple
    pinned: tuple
    forced: tuple
    positions: dict
    held: dict
    supported: bool
    leader_forced: bool = False

    @property
    def plain(self) -> bool:
        """Nothing pinned and no support: the equations are the Newton rows."""
        return not self.pinned and not self.supported

    def equations(self, R, E, FL=None):
        """The phase's equation rows from the Newton residual ``R``, the pins' residual ``E`` (both
        stacked over the nodes; ``E`` is ``Y − X`` or its rate at the row's level) and the leader's
        prescribed world wrench ``FL`` (the leader is the first node: its row ``gi`` is ``FL[gi]``'s)."""
        return ca.vertcat(*[R[gi] if kind == "R" else (E[gi] if kind == "E" else R[gi] - FL[gi])
                            for kind, gi in self.slots])

    def targets(self, names_slices, values: dict, k: int, size: int):
        """The stacked target ``X`` (its ``k``-th time derivative): each positioned contact's value
        ``values[contact]`` (n components) at its slice, the held object's pose (``k = 0``) or 0."""
        X = ca.SX.zeros(size)
        for nm, v in values.items():
            sl = names_slices(nm)
            for c in self.positions[nm].coords:
                X[sl.start + c] = v[c]
        for gi, val in self.held.items():
            X[gi] = val if k == 0 else 0.0
        return X

    def unforced(self, Fs, n: int):
        """``Fs`` with the pinned followers' coordinates zeroed: their rows then give their forces."""
        if not self.forced:
            return Fs
        out = ca.SX(Fs) if not isinstance(Fs, ca.MX) else Fs
        for gi in self.forced:
            out[gi - n] = 0
        return out

    def completed(self, R, Fs, n: int):
        """The followers' stacked wrenches ``Fs`` with each pinned coordinate's force from its row
        (``R`` computed with that force left out, so its row is the force)."""
        if not self.forced:
            return Fs
        out = ca.SX(Fs) if not isinstance(Fs, ca.MX) else Fs
        for gi in self.forced:
            out[gi - n] = R[gi]
        return out


def phase_rows(task, ph) -> PhaseRows:
    """The :class:`PhaseRows` of the system phase ``ph`` in ``task``."""
    system, model, n = task.system, task.model, task.n
    slots = [("R", int(gi)) for gi in task.eq_rows]
    pinned, forced = [], []
    for nm, pos in ph.positions.items():
        start = model.slice(nm).start
        for c in pos.coords:
            gi = start + c
            pinned.append(gi)
            if nm != system.leader:
                forced.append(gi)
                slots[slots.index(("R", gi))] = ("E", gi)
    held, kind = {}, "E"
    leader_forced = bool(ph.supported and system.leader in ph.signals)
    if ph.supported:
        obj = model.slice(system.object)
        if system.conditions == "object":  # the leader's pins (or its row with its force) take the object's rows
            new = [model.slice(system.leader).start + c for c in range(n)]
            kind = "L" if leader_forced else "E"
        else:  # the support holds the object at its unloaded pose
            new = list(range(obj.start, obj.stop))
            held = {gi: float(model.Yu[gi]) for gi in new}
            pinned += new
        for c, gi in enumerate(range(obj.start, obj.stop)):
            slots[slots.index(("R", gi))] = (kind, new[c])
    return PhaseRows(tuple(slots), tuple(sorted(pinned)), tuple(sorted(forced)), dict(ph.positions), held,
                     bool(ph.supported), leader_forced)


def leader_wrench(task, i: int, w, R0):
    """The leader's prescribed force of phase ``i`` in the world frame from its signal's value ``w``
    (object-frame forces rotate with the object, rotation ``R0``), or None when it has none."""
    if not task.rows_of[i].leader_forced:
        return None
    f = task.phases[i].forces[task.system.leader]
    return task.space.rotate_wrench(R0, w) if f.frame == "object" else w
