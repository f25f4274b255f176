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
the object's own pins at its unloaded pose (``conditions: leader``: the support holds it there).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class PhaseRows:
    """The equations of one phase.

    Attributes
    ----------
    slots : tuple of ("R" | "E", int)
        Per equation, in the order of ``Task.eq_rows``: Newton's row ``("R", gi)`` or the pin
        ``("E", gi)`` of stacked coordinate ``gi``.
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

    @property
    def plain(self) -> bool:
        """Nothing pinned and no support: the equations are the Newton rows."""
        return not self.pinned and not self.supported

    def equations(self, R, E):
        """The phase's equation rows from the Newton residual ``R`` and the pins' residual ``E``
        (both stacked over the nodes; ``E`` is ``Y − X`` or its rate at the row's level)."""
        return ca.vertcat(*[(R if kind == "R" else E)[gi] for kind, gi in self.slots])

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
    held = {}
    if ph.supported:
        obj = model.slice(system.object)
        if system.conditions == "object":  # the leader's pins take the object's rows
            new = [model.slice(system.leader).start + c for c in range(n)]
        else:  # the support holds the object at its unloaded pose
            new = list(range(obj.start, obj.stop))
            held = {gi: float(model.Yu[gi]) for gi in new}
            pinned += new
        for c, gi in enumerate(range(obj.start, obj.stop)):
            slots[slots.index(("R", gi))] = ("E", new[c])
    return PhaseRows(tuple(slots), tuple(sorted(pinned)), tuple(sorted(forced)), dict(ph.positions), held,
                     bool(ph.supported))
