"""The prescribed signal vector ``s`` of a phase: its pieces and their order, written once.

A phase's NLP gets the known functions of time as numbers at its collocation points: the
prescribed pose and its first two rates, the end-of-gripping pose ``Ps`` (237), the followers'
force signals (in their own frames), the positioned contacts' targets and, in coordinated
phases, the pose's third and fourth rates (Stage 1 differentiates its quasi-static motion twice
more).  :func:`parts` names the pieces; :func:`rows` builds them in that order for any way of
evaluating a signal (numbers, symbols, or expressions of the model's parameters).
"""
from __future__ import annotations


def parts(dae, i: int) -> tuple[tuple[str, int], ...]:
    """(name, size) of the pieces of phase ``i``'s signal vector, in order."""
    n, ph = dae.model.n, dae.task.phases[i]
    out = [("P", n), ("dP", n), ("ddP", n), ("Ps", n)]
    out += [(f"W:{nm}", n) for nm in (ph.forces or {})]
    out += [(f"X:{nm}", n) for nm in dae.system.phases[i].positions]  # the contacts' positions
    if ph.source == "coordinated":
        out += [("d3P", n), ("d4P", n)]
    return tuple(out)


def rows(dae, i: int, value, Ps) -> list:
    """The pieces of phase ``i``'s signal vector in :func:`parts`' order: ``value(signal, r)`` is
    the ``r``-th time derivative of a :class:`~ocp.core.profiles.Signal`, ``Ps`` the
    end-of-gripping pose as the caller holds it."""
    ph = dae.task.phases[i]
    out = [value(ph.pose, r) for r in range(3)] + [Ps]
    out += [value(f.signal, 0) for f in (ph.forces or {}).values()]
    out += [value(x.signal, 0) for x in dae.system.phases[i].positions.values()]
    if ph.source == "coordinated":
        out += [value(ph.pose, r) for r in (3, 4)]
    return out
