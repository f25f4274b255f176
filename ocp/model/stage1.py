"""Stage 1 of the general motion: the coordinated quasi-static motion and its contact forces.

The book's two variants, chosen by the task's pole (the prescribed node):

- **object pole** (5.4.3, Steps 4–9).  The end-of-gripping loaded state ``Y^s`` is carried
  rigidly with the object (237), ``Y^{0s}``; its elastic forces rotate with it (238).  The load
  of every node in the transferred position is its gravity, its rotated end-of-gripping contact
  force and the dynamic force of the rigid motion (244): ``F̄_e = G + A_r F_c^s − F_d``, with
  ``F_d`` the inertial and damping forces of (115) on ``Y^{0s}`` — so the gravity correction
  ``(I − A_r) G`` displaces the nodes.  The quasi-static displacement from the transferred
  state (245) solves ``K_r Δ = F̄_e − A_r F_e^s`` for the contacts with the object held on its
  trajectory (``(y_e^0)_0 = (y_00^s)_0``) and the forces of the followers and of the object
  given — variant (222) in the rotated frame, ``K_r = A_r K A_rᵀ``.  The loaded coordinates
  (246) are ``Y^0 = Y^{0s} + Δ``, their rates by differentiation (Step 8), and the contact forces
  are Newton's law (115) of each contact on that motion (Step 9), with the elastic forces of
  (245): ``F_c = F_in(Y^0) + F_t(Y^0) + F̄_e − G``.
- **leader pole** (5.4.4, Steps 4–9).  The state is carried rigidly about the leader's contact
  (252); the elastic and contact forces that keep the node distances are ``F_e^{0s} = A_r F_e^s``
  (253) and ``F_c^{0s} = F_e^{0s} − G`` (254); the dynamic forces ``F_dc``, ``F_d0`` of the rigid
  motion come from (115) (Step 6).  With ``K_r`` split into the contacts' and the object's blocks
  (``b_r`` the contact–object block, ``d_r`` the object's; Step 7), the object's equation of
  (256), ``d_r y_0 = G_0 − F_d0 − F_e0^{0s}``, gives its displacement (Step 8), and the contacts'
  equation ``F_c = F_c^{0s} + F_dc + b_r y_0`` the contact forces (Step 9); the contacts keep
  their transferred positions.

``K`` is the linearization of the model's elastic forces at the unloaded state in twist
coordinates (the book's K; for a quadratic potential the elastic forces are exactly linear), and
``A_r`` acts on every node's twist and wrench (:meth:`Space.rotate_wrench`).  Increments are
applied with :meth:`Space.moved` (additive in line and planar space, as in (246)).

Everything is one CasADi Function of the end-of-gripping state and the pole's jet
``(P, Ṗ, P̈, P⃛, P⁗)``: the rates of the rigid motion and of ``Y^0`` are its total time
derivatives along that jet, exact for any profile (so the book's Step 3 sampling of the
trajectory, two points per linear part, is subsumed: every output sample is exact).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

JET = 5  # the pole's pose and its first four rates


def stage1_function(task, i: int, parametric: bool = False) -> ca.Function:
    """``stage1(Ys, Fs, jet, Ps[, theta]) -> (Y, dY, ddY, Fc, Fe)`` of phase ``i`` (see the module docstring).

    Inputs: ``Ys`` the stacked end-of-gripping poses of every node (internal order), ``Fs`` the
    followers' stacked end-of-gripping contact wrenches (world), ``jet`` the pole's pose and its
    first four rates (stacked, ``5 n``), ``Ps`` the pole's end-of-gripping pose (and ``theta``
    when ``parametric``).  Outputs: the quasi-static motion ``Y^0`` of every node and its rates,
    the contact wrenches of every contact (leader first) and the elastic wrenches of every node.
    """
    m, sp, n = task.model, task.space, task.n
    names, size = m.names, m.size
    system = task.system
    th = task.theta.symbol if parametric else None
    Ys, Fs = ca.SX.sym("Ys", size), ca.SX.sym("Fs", n * len(system.followers))
    jet = [ca.SX.sym(f"P{k}", n) for k in range(JET)]
    Ps = ca.SX.sym("Ps", n)
    P, dP = jet[0], jet[1]
    fn = _functions(task, th)

    def dt(e):  # total time derivative along the jet
        return sum(ca.jtimes(e, jet[k], jet[k + 1]) for k in range(JET - 1))

    def sl(nm):
        return m.slice(nm)

    # Step 4: the rigid transfer (237)/(252) and its rates
    Y0s = ca.vertcat(*[P if nm == task.prescribed else sp.transport(Ys[sl(nm)], Ps, P) for nm in names])
    dY0s = dt(Y0s)
    ddY0s = dt(dY0s)
    Rr = sp.relative_rotation(Ps, P)
    w = ca.SX.sym("w", n)
    A = ca.jacobian(sp.rotate_wrench(Rr, w), w)  # A_r on one node's wrench (or twist)
    Ar = ca.diagcat(*[A] * len(names))
    # (238)/(253): the elastic forces of the end of gripping, rotated
    Fe_s = fn["elastic"](Ys, Ps, Ps)
    Fe0s = Ar @ Fe_s
    # Step 6: the dynamic forces of the rigid motion, (244) / (115)
    Fd_rig = _dynamic(m, fn, system.damping, Y0s, dY0s, ddY0s, P, Ps, dP)
    G = fn["G"]
    Fc_s = ca.vertcat(ca.DM.zeros(n), Fs, ca.DM.zeros(n))  # leader's (unused), followers', object's (none)
    # Steps 5/7: the nodes whose forces are given (k) and those that move from the transfer (u)
    if system.conditions == "object":
        known, moved = list(system.followers) + [system.object], [system.leader, *system.followers]
    else:
        known = moved = [system.object]
    k, u = task.rows(known), task.rows(moved)
    F_target = G + Ar @ Fc_s - Fd_rig  # (244): gravity, rotated contact forces, dynamic forces
    K = fn["K"]
    Kku = K[k.tolist(), u.tolist()]
    C = _inverse(Kku, th, task)
    r = (F_target - Fe0s)[k.tolist()]
    du = Ar[u.tolist(), u.tolist()] @ (C @ (Ar[k.tolist(), k.tolist()].T @ r))  # (245) / (256) second row
    Y0 = ca.SX(Y0s)
    for j, nm in enumerate(moved):
        s = sl(nm)
        Y0[s] = sp.moved(Y0s[s], du[n * j:n * j + n])  # (246)
    delta = ca.SX.zeros(size)
    delta[u.tolist()] = du
    Fe0 = Fe0s + Ar @ (K @ (Ar.T @ delta))  # the elastic forces of (245)/(256): K_r y
    dY0 = dt(Y0)
    ddY0 = dt(dY0)
    nc = n * (len(names) - 1)
    if system.conditions == "object":  # Step 9: (115) on the quasi-static motion
        Fc = (_dynamic(m, fn, system.damping, Y0, dY0, ddY0, P, Ps, dP) + Fe0 - G)[:nc]
    else:  # Step 9: the first equation of (256), F_c = F_c^{0s} + F_dc + b_r y_0
        Fc = (Fe0 - G + Fd_rig)[:nc]
    ins = [Ys, Fs, ca.vertcat(*jet), Ps] + ([th] if parametric else [])
    labels = ["Ys", "Fs", "jet", "Ps"] + (["theta"] if parametric else [])
    return ca.Function(f"stage1_{i}", ins, [Y0, dY0, ddY0, Fc, Fe0], labels, ["Y", "dY", "ddY", "Fc", "Fe"])


def _inverse(Kku, th, task):
    """``Kku⁻¹``: numbers, or in the parameters two Newton–Schulz steps ``X ← X (2I − K X)`` from
    the inverse at the spec's numbers — exact there with its first three derivatives (what the
    sensitivities take), an error of ``(I − K X₀)⁴`` elsewhere, and no symbolic factorization of
    a matrix as large as the contacts' coordinates."""
    if not isinstance(Kku, ca.SX):
        return ca.DM(np.linalg.inv(np.asarray(Kku, float)))
    K0 = np.asarray(ca.evalf(ca.substitute(Kku, th, ca.DM(task.theta.values))), float)
    X = ca.SX(ca.DM(np.linalg.inv(K0)))
    eye = ca.DM.eye(K0.shape[0])
    for _ in range(2):
        X = X @ (2 * eye - Kku @ X)
    return X


def _dynamic(m, fn, damping: bool, Y, dY, ddY, P, Ps, dP):
    """Inertial (and, when the nominal has it, damping) wrenches of every node on a motion."""
    nu = m.twist(Y, dY)
    out = fn["inertial"](Y, nu, m.twist_dot(Y, dY, ddY))
    if damping:
        out = out + fn["damping"](Y, nu, P, Ps, dP)
    return out


def _functions(task, th):
    """The model's Functions Stage 1 uses (numeric, or in ``theta``), its gravity and its K."""
    m = task.model
    if th is None:
        fn = {nm: getattr(m, nm) for nm in ("elastic", "inertial", "damping")}
        fn["G"], Yu = ca.DM(m.G), ca.DM(m.Yu)
    else:
        fn = {nm: _with_theta(m.parametric[nm], th) for nm in ("elastic", "inertial", "damping")}
        fn["G"], Yu = task._gravity_fn(th), m.parametric_Yu
    fn["K"] = _stiffness(task, fn["elastic"], Yu)
    return fn


def _with_theta(f: ca.Function, th):
    """``f`` with its trailing ``theta`` input bound to ``th``."""
    return lambda *args: f(*args, th)


def _stiffness(task, elastic, Yu):
    """∂F_e/∂ε at the unloaded state (twist coordinates): the book's K (numbers, or SX in theta)."""
    m, sp = task.model, task.space
    eps = ca.SX.sym("eps", m.size)
    Y = ca.vertcat(*[Yu[m.slice(nm)] + sp.rates(Yu[m.slice(nm)], eps[m.slice(nm)]) for nm in m.names])
    Pu = Yu[m.slice(task.prescribed)]
    K = ca.substitute(ca.jacobian(elastic(Y, Pu, Pu), eps), eps, ca.DM.zeros(m.size))
    if task.theta is not None and not ca.depends_on(K, task.theta.symbol):
        K = ca.evalf(K)
    if isinstance(K, ca.SX) and not ca.symvar(K):
        K = ca.evalf(K)
    return K if isinstance(K, ca.SX) else ca.DM(K)


def jet_of(signal, t, theta=None):
    """The pole's jet (pose and its first four rates) at time ``t`` as one column."""
    if theta is None:
        return ca.vertcat(*[signal.symbolic(t, r) for r in range(JET)])
    return ca.vertcat(*[signal.parametric(t, r, theta) for r in range(JET)])
