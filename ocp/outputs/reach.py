"""Reachability of every arm along its task, before solving (``ocp reach``, ``ocp validate``).

The contact nodes' motion comes from the book method without joints (the object's prescribed
motion plus the elastic displacements: the same Y, dY, ddY a solve gives to the inverse
kinematics), on every ``stride``-th sample (and the last).  On those samples the project's own
inverse kinematics (258), :func:`ocp.arms.limited_inverse_kinematics` (the plain IK, the QP IK
where a limit is near), is run for every arm, and what it found is summed up:

- whether it converged at every sample, and else where it first failed (time, phase, and the
  pose error, m or rad, that Levenberg-Marquardt reaches there from the previous sample);
- the smallest distance of each joint to its position limits, min(q − lower, upper − q) (rad or
  m), with the time and the joint's value there;
- the smallest manipulability, Yoshikawa's w = √det(J Jᵀ) of the node frame's Jacobian on the
  space's task rows (√det(Jᵀ J) when there are more rows than joints), with its time;
- a ``q_guess``: the IK solution at the first sample, rounded to :data:`DECIMALS` decimals.

:func:`check_start` is the cheap part that ``ocp validate`` runs: the IK of every arm at the
start pose only (the book's linear statics at t = 0, which is its first sample).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocp.arms import Arm, inverse_kinematics, limit_violation, limited_inverse_kinematics
from ocp.arms.ik import _first_sample, _pose_residual, _random_configs, as_space, ik_kit
from ocp.arms.model import batch
from ocp.errors import ModelError, SpecError
from ocp.model.system import System
from ocp.model.task import Task
from ocp.results.nominal import Nominal

_ik = limited_inverse_kinematics  # the IK a solve runs: (IKResult, route)

__all__ = ["DECIMALS", "MAX_SAMPLES", "ArmReach", "Reach", "check_start", "manipulability",
           "reach", "start_poses", "strided"]

MAX_SAMPLES = 200  #: default most samples per arm (the stride is chosen to stay below)
DECIMALS = 6  #: decimals of a suggested q_guess (rad or m)
TOL = 1e-9  #: the IK's pose tolerance (m or rad), as :func:`ocp.arms.inverse_kinematics`'s default
STARTS = 8  #: further random starts of the start check, to tell a bad q_guess from a bad base


@dataclass(frozen=True)
class ArmReach:
    """What the inverse kinematics of one arm found along the strided samples.

    Attributes
    ----------
    name, path : str
        The arm's (contact's) name and its spec path, ``contacts[i].arm``.
    joint_names : tuple of str
    prismatic : tuple of bool
        Per joint: prismatic (m) rather than revolute (rad).
    lower, upper : numpy.ndarray, shape (nq,)
        Position limits (rad or m), the spec's overrides applied.
    t : numpy.ndarray, shape (K,)
        The samples the IK converged on (s): all of them, or those before the first failure.
    q : numpy.ndarray, shape (K, nq)
        Its joint positions there (rad or m).
    failure : tuple (t s, phase, residual m/rad, message) or None
        Where the IK first failed: the residual is the pose error that the IK's
        Levenberg-Marquardt start leaves there without limits (from the previous sample's q):
        > 0, out of reach by that much; about 0, reachable but the IK was stopped by a joint
        limit or a singularity, which the IK's message names.
    limit_distance, limit_time, limit_q : numpy.ndarray, shape (nq,)
        Per joint: the smallest min(q − lower, upper − q) over the samples (inf without finite
        limits), the time of it (s) and q there.
    manipulability : numpy.ndarray, shape (K,)
        Yoshikawa's w at each sample (module docstring; the units of the task rows).
    q_guess : list of float or None
        A ``q_guess`` for the spec: the IK at the first sample rounded to :data:`DECIMALS`
        decimals, or, when the arm does not reach its start pose from the spec's ``q_guess``, a
        configuration within the limits that reaches it (None when none does).
    """

    name: str
    path: str
    joint_names: tuple[str, ...]
    prismatic: tuple[bool, ...]
    lower: np.ndarray
    upper: np.ndarray
    t: np.ndarray
    q: np.ndarray
    failure: tuple[float, str, float, str] | None
    limit_distance: np.ndarray
    limit_time: np.ndarray
    limit_q: np.ndarray
    manipulability: np.ndarray
    q_guess: list[float] | None

    @property
    def reachable(self) -> bool:
        return self.failure is None

    @property
    def nearest_joint(self) -> int | None:
        """Index of the joint nearest to a limit, None without finite limits or samples."""
        d = self.limit_distance
        return int(np.argmin(d)) if d.size and np.isfinite(d).any() else None


@dataclass(frozen=True)
class Reach:
    """:func:`reach`'s report: one :class:`ArmReach` per arm and the samples they ran on."""

    arms: tuple[ArmReach, ...]
    total: int        # samples of the book's solve
    samples: int      # samples the IK ran on (each arm)
    stride: int
    gap: float        # largest time between two of those samples, s


def manipulability(arm: Arm, space, q) -> np.ndarray:
    """Yoshikawa's w = √det(J Jᵀ) (N,) of the node frame Jacobian's task rows at ``q`` (N, nq).

    J is ``arm.jacobian`` (world axes at the node origin) restricted to the space's coordinates
    (line: z; planar: x, z, ry; spatial: all six); with more rows than joints w = √det(Jᵀ J).
    Mixed units (m and rad per rad or m): compare it along a task, not across spaces.
    """
    space = as_space(space)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if not len(q):
        return np.zeros(0)
    (J,) = batch(arm.jacobian, q)
    J = J.reshape(len(q), 6, arm.nq)[:, list(space.task_rows), :]
    JT = np.swapaxes(J, 1, 2)
    gram = J @ JT if J.shape[1] <= J.shape[2] else JT @ J
    return np.sqrt(np.maximum(np.linalg.det(gram), 0.0))


def strided(n: int, stride: int | None = None, max_samples: int = MAX_SAMPLES) -> tuple[np.ndarray, int]:
    """Every ``stride``-th of ``n`` sample indices and the last; by default the smallest stride
    that keeps at most ``max_samples`` of them."""
    if stride is None:
        stride = max(1, int(np.ceil((n - 1) / max(max_samples - 1, 1))))
    idx = np.arange(0, n, stride)
    return (idx if idx[-1] == n - 1 else np.append(idx, n - 1)), stride


def _rounded(q) -> list[float]:
    return [float(v) + 0.0 for v in np.round(np.asarray(q, float), DECIMALS)]  # + 0.0: no -0.0


def _into_limits(arm: Arm, q: np.ndarray) -> np.ndarray:
    """``q`` with each revolute angle moved by whole turns into its limits where that is possible."""
    q = q.copy()
    lo, hi = arm.position_lower, arm.position_upper
    for j in np.flatnonzero(~np.asarray(arm.prismatic) & np.isfinite(lo)):
        turned = q[j] + 2 * np.pi * np.ceil((lo[j] - q[j]) / (2 * np.pi))
        if turned <= hi[j] and not lo[j] <= q[j] <= hi[j]:
            q[j] = turned
    return q


def _lm(arm: Arm, space, Y0: np.ndarray, q0: np.ndarray) -> tuple[float, np.ndarray, bool]:
    """From ``q0``, the IK's own Levenberg-Marquardt start (:mod:`ocp.arms.ik`): the pose error it
    reaches (m or rad), the configuration, and whether that one is within the position limits."""
    kit = ik_kit(arm, space)
    q = _into_limits(arm, _first_sample(arm, kit, np.asarray(Y0, float), np.asarray(q0, float).copy(), TOL))
    (e,) = batch(kit.error, q[None], np.asarray(Y0, float)[None])
    return float(_pose_residual(space, e)[0]), q, limit_violation(arm, q[None], 0 * q[None]) <= 1e-12


@dataclass(frozen=True)
class _Refusal:
    """Why an arm does not reach its start pose: the spec key to fix, the residual (m or rad), the
    message, and a configuration within the limits that reaches it (if one was found)."""

    key: str  # "q_guess" or "base"
    residual: float
    message: str
    q: np.ndarray | None


def _start_verdict(arm: Arm, space, t0: float, Y0: np.ndarray) -> _Refusal | None:
    """None when the IK reaches ``Y0`` at ``t0`` within the limits (the plain IK first; the QP IK
    only for a redundant arm whose posture-nearest solution leaves a limit), else why not.

    The QP IK is not run where it would fail (its failure costs seconds): when the plain IK does
    not converge within the limits from ``q_guess``, the IK's Levenberg-Marquardt start runs from
    ``q_guess`` and from :data:`STARTS` random configurations; one that ends on the pose within the
    limits means the ``q_guess`` is to blame, none means the ``base`` is.
    """
    z = np.zeros((1, space.n))
    try:
        ik = inverse_kinematics(arm, space, [t0], Y0[None], z, z)
        if limit_violation(arm, ik.q, 0 * ik.q) <= 1e-12:
            return None
        message = f"the solution from q_guess, {_vector(ik.q[0])}, leaves the position limits"
        if ik_kit(arm, space).redundant:
            limited_inverse_kinematics(arm, space, [t0], Y0[None], z, z)
            return None
    except ModelError as err:
        message = str(err)
    start = arm.q_guess if arm.q_guess is not None else arm.q_reference
    r_guess, _, _ = _lm(arm, space, Y0, start)
    best = np.inf
    for q0 in _random_configs(arm, STARTS, seed=1):
        r, q, inside = _lm(arm, space, Y0, q0)
        if r <= TOL and inside:
            return _Refusal("q_guess", r_guess, message, q)
        best = min(best, r)
    return _Refusal("base", min(best, r_guess), message, None)


def _arm_reach(arm: Arm, path: str, space, t, Y, dY, ddY, phase_of) -> ArmReach:
    """The IK of one arm on the samples ``t`` (module docstring): the start checked first
    (:func:`_start_verdict`), a later failure located by bisection over the prefixes of the
    samples (the IK runs sample after sample)."""
    failure, ok, suggestion = None, None, None
    refusal = _start_verdict(arm, space, float(t[0]), Y[0])
    if refusal is not None:
        suggestion = None if refusal.q is None else _rounded(refusal.q)
        hint = f"; from q_guess {_vector(suggestion)} it reaches it within the limits" if suggestion else ""
        failure, k_ok = (float(t[0]), phase_of(t[0]), refusal.residual, refusal.message + hint), 0
    else:
        try:
            ok = _ik(arm, space, t, Y, dY, ddY)
            k_ok = len(t)
        except ModelError as err:
            lo, hi, message = 0, len(t), str(err)  # prefix lo converges (0: trivially), hi does not
            while hi - lo > 1:
                mid = (lo + hi) // 2
                try:
                    ok, lo = _ik(arm, space, t[:mid], Y[:mid], dY[:mid], ddY[:mid]), mid
                except ModelError as err_mid:
                    hi, message = mid, str(err_mid)
            k = hi - 1
            seed = ok[0].q[-1] if ok is not None else (arm.q_guess if arm.q_guess is not None else arm.q_reference)
            residual, _, _ = _lm(arm, space, Y[k], seed)
            failure, k_ok = (float(t[k]), phase_of(t[k]), residual, message), lo
    q = ok[0].q[:k_ok] if ok is not None else np.zeros((0, arm.nq))
    tt = np.asarray(t[:k_ok], float)
    dist = np.minimum(q - arm.position_lower, arm.position_upper - q)
    if len(q):
        at, cols = np.argmin(dist, axis=0), np.arange(arm.nq)
        d_min, t_min, q_min = dist[at, cols], tt[at], q[at, cols]
        suggestion = _rounded(q[0])
    else:
        d_min = t_min = q_min = np.full(arm.nq, np.nan)
    return ArmReach(name=arm.name, path=path, joint_names=tuple(arm.joint_names),
                    prismatic=tuple(bool(p) for p in arm.prismatic),
                    lower=arm.position_lower, upper=arm.position_upper, t=tt, q=q, failure=failure,
                    limit_distance=d_min, limit_time=t_min, limit_q=q_min,
                    manipulability=manipulability(arm, space, q), q_guess=suggestion)


def _arms(system: System):
    """``(index, contact, Arm)`` of every contact with an arm (``index``: its place in the spec's
    ``contacts``)."""
    return [(i, name, system.arms[name]) for i, name in enumerate(system.contacts) if name in system.arms]


def reach(system: System, nominal: Nominal, stride: int | None = None, max_samples: int = MAX_SAMPLES) -> Reach:
    """The IK of every arm of ``system`` along the node motion of ``nominal`` (the book's, without
    joints: what a solve hands the inverse kinematics), on every ``stride``-th sample of its grid
    and the last (default stride: the smallest that keeps at most ``max_samples``)."""
    space = system.space
    task = Task(system)
    idx, stride = strided(len(nominal.t), stride, max_samples)
    t = np.asarray(nominal.t, float)[idx]

    def phase_of(time: float) -> str:
        return task.phases[int(task.phase_of([time])[0])].name

    arms = []
    for i, name, arm in _arms(system):
        Y, dY, ddY = (nominal.block(kind, name)[idx] for kind in ("Y", "dY", "ddY"))
        arms.append(_arm_reach(arm, f"contacts[{i}].arm", space, t, Y, dY, ddY, phase_of))
    gap = float(np.diff(t).max()) if len(t) > 1 else 0.0
    return Reach(arms=tuple(arms), total=len(nominal.t), samples=len(idx), stride=stride, gap=gap)


def start_poses(system: System) -> tuple[float, dict[str, np.ndarray]]:
    """The start time (s) and every contact's pose there (n,): the book's linear statics at the
    start (Steps 1–3, which its first sample is), the unloaded poses if those fail."""
    from ocp.methods.book.solver import statics_at_start

    model = system.model
    task = Task(system)
    t0 = float(task.phases[0].t0)
    try:
        statics = statics_at_start(task, t0)
    except ModelError:  # a solve reports it; the unloaded pose is close enough for this check
        statics = None
    out = {}
    for name in system.contacts:
        Yu = model.Yu[model.slice(name)]
        out[name] = Yu if statics is None else np.asarray(model.space.moved(Yu, statics.node(name)[0]), float).ravel()
    return t0, out


def _vector(x) -> str:
    return "[" + ", ".join(repr(v) for v in _rounded(np.ravel(x))) + "]"


def check_start(system: System) -> None:
    """Refuse a system one of whose arms cannot reach its start pose (the IK at t0 only: fast).

    Raises
    ------
    SpecError
        ``contacts[i].arm.q_guess`` when the arm reaches its start pose within its limits from
        one of :data:`STARTS` random configurations but not from ``q_guess``;
        ``contacts[i].arm.base`` when it reaches it from none (the pose is out of reach, or only
        beyond the limits, or singular there); the message names the arm and the residual
        (m or rad).
    """
    arms = _arms(system)
    if not arms:
        return
    space = system.space
    t0, poses = start_poses(system)
    for i, name, arm in arms:
        why = _start_verdict(arm, space, t0, poses[name])
        if why is None:
            continue
        path = f"contacts[{i}].arm.{why.key}"
        if why.key == "q_guess":
            given = (f"q_guess {_vector(arm.q_guess)}" if arm.q_guess is not None
                     else "the joint limits' mid-point (no q_guess)")
            raise SpecError(path, f"arm {name!r} does not reach its start pose at t = {t0:g} s from {given}: "
                                  f"{'only beyond its limits' if why.residual <= TOL else f'residual {why.residual:.3g} (m/rad)'}; "
                                  "expected a q_guess near a solution "
                                  f"within the limits, e.g. q_guess: {_vector(why.q)} (`ocp reach` suggests "
                                  f"one) ({why.message})")
        p_node = np.asarray(space.frame(poses[name])[0], float).ravel()
        far = float(np.linalg.norm(p_node - arm.base_translation))
        raise SpecError(path, f"arm {name!r} cannot reach its start pose at t = {t0:g} s, {far:.3g} m from "
                              f"its base: residual {why.residual:.3g} (m/rad) at best from q_guess and "
                              f"{STARTS} random starts within the limits; expected a base within the arm's "
                              f"reach ({why.message})")
