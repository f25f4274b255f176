"""What the optimal mode in joint space adds to the collocation's NLP besides its objective
(docs/method.md, "The optimal mode in joint space"): the joint limits as bounds of the q and q̇
unknowns, the terminal rows of rest, and the record of the choices in summary.json.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ocp.methods.collocation.objectives import JointAcceleration

# The prescribed motion counts as at rest at the end below this rate and acceleration (m/s, rad/s, m/s², rad/s²).
REST = 1e-9


def variable_bounds(dae) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(lower, upper) of every polynomial of ``p`` (n_p,) of the :class:`~.problem.ElasticDAE`
    ``dae``: in optimal mode the joint position limits on q and the velocity limits on q̇
    (:meth:`.joints.JointSpace.bounds`), ±inf elsewhere; (None, None) when nothing is bounded."""
    L = dae.L
    if not L.n_dq:
        return None, None
    lb, ub = np.full(L.n_p, -np.inf), np.full(L.n_p, np.inf)
    lb[L.sQ], ub[L.sQ] = L.joints.bounds("position")
    lb[L.sDQ], ub[L.sDQ] = L.joints.bounds("velocity")
    if not (np.any(np.isfinite(lb)) or np.any(np.isfinite(ub))):
        return None, None
    return lb, ub


def rests_at_end(dae) -> bool:
    """Terminal rows of rest (:func:`final_function`): optimal mode with joint_space (q̇ a state),
    ``end_at_rest`` not false, the last phase's follower forces free (they bring the nodes to rest),
    the prescribed motion at rest at the end (its rate and acceleration zero) and some follower with
    an arm or a second-order node (something to hold)."""
    L = dae.L
    if not L.n_dq or dae.opts.end_at_rest is False or not L.free[-1]:
        return False
    ph, t1 = dae.task.phases[-1], dae.system.t_end
    moving = max(float(np.abs(ph.pose.evaluate([t1], r)).max()) for r in (1, 2))
    return moving <= REST and final_function(dae)[0].size1_out(0) > 0


def final_function(dae) -> tuple[ca.Function, tuple]:
    """``final(t, p) -> eq``: at the end the followers' joint velocities q̇ and the velocities V of
    their second-order contact nodes are zero, with labels.  Their forces are the free ones, so the
    rows ask the forces to be stationary at the end.  The leader's are left to follow: its force is
    the object's balance, so its rates at the end are the prescribed motion's (zero in the
    continuous problem); rows on them too would ask the polynomials to interpolate the prescribed
    acceleration with a zero slope at the end, which the mesh's interpolation error forbids, and
    the free forces were bent out of shape to meet them (docs/method.md)."""
    L = dae.L
    followers = set(dae.system.followers)
    t, p = ca.SX.sym("t"), ca.SX.sym("p", L.n_p)
    o2 = [(k, nm, c) for k, (nm, c) in enumerate(map(L.coord_label, L.y_index[L.order == 2])) if nm in followers]
    rows = [p[L.sV][k] for k, _, _ in o2]
    labels = [("final_velocity", f"node={nm}, coord={c}") for _, nm, c in o2]
    for s in L.joints.slots:
        if s.contact in followers:
            rows.append(L.joints.q_of(s, p[L.sDQ]))
            labels += [("final_joint_velocity", f"arm={s.contact}, joint={j}") for j in s.arm.joint_names]
    eq = ca.vertcat(*rows) if rows else ca.SX(0, 1)
    return ca.Function("final", [t, p], [eq], ["t", "p"], ["eq"]), tuple(labels)


def nlp_choices(dae) -> dict:
    """What the optimal mode chose beyond the spec's objective (``meta.mesh["nlp"]`` in summary.json):
    ``guess`` ('book': the book nominal interpolated, 'equilibrium': the start equilibrium carried),
    ``regularization`` (the weight of ∫ |q̈|², :class:`~.objectives.JointAcceleration`; 0: none),
    ``end`` ('rest': the terminal rows of :func:`final_function`; 'free': none)."""
    term = dae.objective.terms.get(JointAcceleration.name)
    return {"guess": "book" if dae.start_nominal is not None else "equilibrium",
            "regularization": term.weight if term is not None else 0.0,
            "end": "rest" if rests_at_end(dae) else "free"}
