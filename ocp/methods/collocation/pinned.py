"""A phase's equation rows with prescribed positions and a support (:mod:`ocp.model.pins`), written
on the collocation's signals: the contacts' positions are the signal parts ``X:<contact>``
(:meth:`ocp.methods.collocation.problem.ElasticDAE.signal_parts`), the leader's force on a
support ``W:<leader>``."""
from __future__ import annotations

from ocp.model.pins import leader_wrench


def newton_rows(dae, i: int, s, Y, dY, ddY, Fs, E=None):
    """(R, equations, Fs) of phase ``i``: Newton's balance with the pinned coordinates' forces left
    out, the phase's equation rows (:class:`ocp.model.pins.PhaseRows`; the pins ``E``, default
    ``Y − X`` on the positions) and the followers' forces with the pinned ones from their rows."""
    task = dae.task
    rows, n = task.rows_of[i], dae.model.n
    Fs = rows.unforced(Fs, n)
    R = task.balance(Y, dY, ddY, Fs, *dae.reference(i, s), **dae._kw)
    if rows.plain:
        return R, R[dae.L.eq_rows.tolist()], Fs
    if E is None:
        E = Y - targets(dae, i, s, 0)
    FL = leader_wrench(task, i, dae._signals(i, s).get(f"W:{dae.system.leader}"), dae.object_R(Y))
    return R, rows.equations(R, E, FL), rows.completed(R, Fs, n)


def targets(dae, i: int, s, k: int = 0):
    """Phase ``i``'s stacked pin targets (their ``k``-th rate, ``s`` the signals' ``k``-th rate)."""
    sig = dae._signals(i, s)
    return dae.task.targets_from(i, {nm[2:]: v for nm, v in sig.items() if nm.startswith("X:")}, k)
