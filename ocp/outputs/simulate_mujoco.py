"""Forward simulation in MuJoCo: an independent rigid-body engine for the realizability check.

:mod:`ocp.outputs.simulate` integrates the arms with Pinocchio's ABA, the library that also produced the
nominal torques, so an error in the torque convention (259) — ``τ = H q̈ + h + Jᵀ F``, ``F`` the
wrench the arm's tip applies to the network — would cancel out there.  Here the same arms are
built by MuJoCo from the same URDF files, and MuJoCo integrates them:

- each arm is the URDF as MuJoCo reads it (visuals and collisions dropped, fixed links kept so
  the tool frame is a body), attached at its spec ``base`` placement, with a site at the tool
  frame times ``tool_offset`` (the contact node); joint damping, armature, friction, springs and
  limits are zero or off, and every constraint (contacts included) is disabled;
- the object is a body with the spec's mass and inertia at its origin, on slide/hinge joints in
  ``line`` (z) and ``planar`` (x, z, θ about +y) so it cannot leave the space, free in
  ``spatial``;
- the contacts are massless and algebraic (the arm's tip *is* the contact node); the network's
  wrenches are :func:`ocp.outputs.simulate.network_forces` — the very Function the Pinocchio simulation
  evaluates — at the sites' and the object's poses (and twists, for damping), applied each RK4
  stage (``mjcb_control``) as ``qfrc_applied`` via ``mj_applyFT``: ``−F_i`` on arm ``i`` at its
  site, ``−F_0`` on the object;
- the joint torques are the nominal's (or :func:`ocp.outputs.simulate.torque_profile`), linear between
  samples, plus the same joint PD, added to ``qfrc_applied``; gravity is the spec's.

MuJoCo's RK4 runs at ``h = dt / substeps``, step ends on the nominal's samples (where the inputs
have their kinks), so it is fourth order and differs from the CVODES (tolerance 1e-11) solution
of :mod:`ocp.outputs.simulate` by O(h⁴).

MuJoCo's control callback is process-wide: run one MuJoCo simulation at a time per process
(the previous callback is restored afterwards).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ocp.model.elastic import ElasticModel
from ocp.model.system import System
from ocp.errors import ModelError, OcpError, SolveError, SpecError
from ocp.core.input_files import read_text
from ocp.results.nominal import Nominal
from ocp.outputs.simulate import Simulation, _check, network_forces, torque_profile
from ocp.core.space import Space
from ocp.spec import as_array

INSTALL_HINT = "install it with: pip install 'ocp-nominals[sim]' (or pip install mujoco==4.2.0)"


def import_mujoco():
    """The ``mujoco`` module, or :class:`OcpError` (the CLI's exit 2) saying how to install it (an optional extra)."""
    try:
        import mujoco
    except ImportError:
        raise OcpError(f"simulate --engine mujoco needs the mujoco package; {INSTALL_HINT}") from None
    return mujoco


def _quat(mujoco, R) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _arm_spec(mujoco, urdf: Path, where: str):
    """The URDF as an MjSpec: without visuals and collisions (no meshes, no contacts), fixed links kept."""
    try:
        root = ET.fromstring(read_text(urdf, where, "URDF file"))
    except ET.ParseError as err:
        raise SpecError(where, f"{urdf}: not valid XML: {err}") from None
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for e in link.findall(tag):
                link.remove(e)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", fusestatic="false", discardvisual="true", inertiafromgeom="false")
    try:
        return mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    except ValueError as err:  # MuJoCo's parser message
        raise SpecError(where, f"MuJoCo cannot read {urdf}: {err}") from None


def build_model(system: System, substeps: int):
    """The MuJoCo world of the system: its arms at their bases (each from its own URDF file),
    tool sites, the object on its joints.

    Returns ``(MjModel, layout)``; ``layout`` holds per arm its qpos/dof addresses (in the
    order of ``arm.joint_names``) and site id, and the object's qpos/dof addresses and body id.
    """
    mujoco = import_mujoco()
    space, arms = system.space, system.arms
    world = mujoco.MjSpec()
    world.option.gravity = [0.0, 0.0, -float(system.gravity)]
    world.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    world.option.timestep = float(system.dt) / substeps
    off = mujoco.mjtDisableBit
    for flag in ("mjDSBL_CONSTRAINT", "mjDSBL_CONTACT", "mjDSBL_LIMIT", "mjDSBL_EQUALITY",
                 "mjDSBL_FRICTIONLOSS", "mjDSBL_SPRING", "mjDSBL_DAMPER", "mjDSBL_AUTORESET"):
        world.option.disableflags |= int(getattr(off, flag))
    for i, name in enumerate(system.contacts):
        arm = arms[name]
        key = arm.urdf.yaml_path.rsplit(".", 1)[-1]  # urdf, or robot: the spec key that named the file
        sub = _arm_spec(mujoco, arm.urdf.path, f"contacts[{i}].arm.{key}")
        for j in sub.joints:
            j.damping = np.zeros_like(np.asarray(j.damping, dtype=float)) if np.ndim(j.damping) else 0.0
            j.armature, j.frictionloss, j.limited = 0.0, 0.0, mujoco.mjtLimited.mjLIMITED_FALSE
            j.stiffness = np.zeros_like(np.asarray(j.stiffness, dtype=float)) if np.ndim(j.stiffness) else 0.0
        frame_name = arm.bridge.frame
        tool = next((b for b in sub.bodies if b.name == frame_name), None)
        if tool is None:
            raise SpecError(f"contacts[{i}].arm.frame", f"MuJoCo's reading of the URDF has no link named {frame_name!r}")
        tool.add_site(name="ocp_node", pos=arm.tool_translation, quat=_quat(mujoco, arm.tool_rotation))
        frame = world.worldbody.add_frame(pos=arm.base_translation, quat=_quat(mujoco, arm.base_rotation))
        frame.attach_body(sub.worldbody.first_body(), f"ocp_arm{i}/", "")
    body = world.worldbody.add_body(name="ocp_object")
    obj = system.nodes[system.object]
    mass, inertia = float(obj.mass), obj.inertia
    body.mass = mass
    if space.rotation_dim == 3:
        body.fullinertia = _full(as_array(inertia, 3, "inertia", "inertia", False))
    else:  # only the hinge's axis (or none) moves: the other moments are irrelevant, but positive
        body.inertia = [max(float(np.ravel(inertia)[0]) if inertia is not None else 0.0, 1e-6)] * 3
    body.explicitinertial = True
    if space.rotation_dim == 3:
        body.add_freejoint(name="ocp_object_free")
    else:
        axes = {"x": [1, 0, 0], "y": [0, 1, 0], "z": [0, 0, 1]}
        for k, coord in enumerate(system.coords[:space.position_dim]):
            body.add_joint(name=f"ocp_object_{coord}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axes[coord])
        if space.rotation_dim == 1:
            body.add_joint(name="ocp_object_ry", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0])
    try:
        model = world.compile()
    except ValueError as err:  # MuJoCo's compiler message
        raise ModelError(f"simulate --engine mujoco: MuJoCo cannot build the model: {err}") from None
    layout = {"arms": {}, "object": {}}
    for i, name in enumerate(system.contacts):
        ids = [model.joint(f"ocp_arm{i}/{joint}").id for joint in arms[name].joint_names]
        layout["arms"][name] = {"qpos": model.jnt_qposadr[ids], "dof": model.jnt_dofadr[ids],
                                "site": model.site(f"ocp_arm{i}/ocp_node").id}
    ob = model.body("ocp_object").id
    j0 = model.body_jntadr[ob]
    layout["object"] = {"body": ob, "qpos": int(model.jnt_qposadr[j0]), "dof": int(model.jnt_dofadr[j0])}
    return model, layout


def _full(inertia: np.ndarray) -> list:
    """(Ixx, Iyy, Izz, Ixy, Ixz, Iyz) of a 3 × 3 inertia (kg·m²), MuJoCo's ``fullinertia``."""
    I = np.asarray(inertia, dtype=float)
    return [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


class _StageForces:
    """The network's wrenches on the bodies from the nodes' MuJoCo frames, one fast call a stage.

    ``x`` (nodes × 18): per node (arm sites in the model's order, then the object) its origin
    (3, m), its rotation matrix row by row (9, MuJoCo's ``xmat``) and its velocity (ω; v) (6,
    rad/s, m/s, world axes).  Calling returns (nodes × 6): ``−(force; moment)`` that the
    network's force law ``F(Y, nu)`` (:func:`ocp.outputs.simulate.network_forces`) puts on each body at
    its node, N and N·m, world axes.  The node poses are written as CasADi expressions
    (``Space.pose_of_frame``) and evaluated through a CasADi buffer: the Python overhead of a
    Function call would dominate the stage otherwise.
    """

    def __init__(self, model: ElasticModel, forces, nodes: int):
        import casadi as ca

        space, n = model.space, model.n
        xs = ca.SX.sym("x", 18, nodes)
        Ys, nus = [], []
        for j in range(nodes):
            R = ca.reshape(xs[3:12, j], 3, 3).T  # row-major xmat
            Ys.append(space.pose_of_frame(xs[0:3, j], R))
            nus.append(space.reduce6(ca.vertcat(xs[15:18, j], xs[12:15, j])))
        F = forces(ca.vertcat(*Ys), ca.vertcat(*nus))
        W = ca.horzcat(*[-space.embed6(F[n * j:n * j + n]) for j in range(nodes)])
        self._fn = ca.Function("stage_forces", [xs], [W])
        self.x = np.zeros((nodes, 18))  # C order: rows are CasADi's columns
        self._W = np.zeros((nodes, 6))
        self._buf, self._eval = self._fn.buffer()
        self._buf.set_arg(0, memoryview(self.x))
        self._buf.set_res(0, memoryview(self._W))

    def __call__(self) -> np.ndarray:
        self._eval()
        return self._W


def _object_state(mujoco, space: Space, Y0: np.ndarray, dY0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The object's (qpos, qvel) in MuJoCo from its node pose and rates (m, rad; m/s, rad/s)."""
    if space.rotation_dim != 3:  # slide/hinge joints: the coordinates themselves (angles add)
        return Y0.copy(), dY0.copy()
    p, R = space.frame(Y0)
    nu = np.asarray(space.twist(Y0, dY0), dtype=float).ravel()  # world (v; ω)
    return np.concatenate([p, _quat(mujoco, R)]), np.concatenate([nu[:3], np.asarray(R).T @ nu[3:]])


def simulate(system: System, nominal: Nominal, kp: float = 0.0, kd: float = 0.0, damping: bool | None = None,
             torque_points: int | None = None, substeps: int = 4, t_end: float | None = None,
             torque_sign: float = 1.0) -> Simulation:
    """Simulate the arms and the object of ``system`` under the nominal torques in MuJoCo (RK4).

    Parameters
    ----------
    system : System
        The nominal's system (:func:`ocp.pipeline.system_of`).
    kp, kd, damping, torque_points
        As in :func:`ocp.outputs.simulate.simulate` (joint PD gains, connection damping, torque profile).
    substeps : int
        RK4 steps per nominal sample interval: ``h = dt / substeps`` (s).
    t_end : float, optional
        Simulate the samples ``t <= t_end`` only (s); default: the whole nominal.
    torque_sign : float
        Factor on the feed-forward torques (1: the nominal's).  ``-1`` applies ``τ`` with the
        wrong sign, which a realizability check must catch (used by the tests).

    Returns
    -------
    Simulation
        On the nominal's samples (up to ``t_end``), deviations from the nominal as in
        :mod:`ocp.outputs.simulate`.
    """
    mujoco = import_mujoco()
    _check(system, nominal)
    if int(substeps) < 1:
        raise ValueError(f"substeps: expected an integer >= 1, got {substeps}")
    model = system.model
    damping = system.damping if damping is None else damping
    space = system.space
    arms = {name: system.arms[name] for name in system.contacts}
    t_all = nominal.t
    N = t_all.size if t_end is None else int(np.searchsorted(t_all, t_end, side="right"))
    if N < 2:
        raise ValueError(f"t_end: {t_end} s leaves fewer than 2 samples of the nominal")
    t = t_all[:N]
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-9, atol=0.0):
        raise ModelError("simulate --engine mujoco: the nominal's samples must be equally spaced")
    mj, lay = build_model(system, int(substeps))
    mj.opt.timestep = float(dt[0]) / int(substeps)  # the nominal's own step (as written)
    data = mujoco.MjData(mj)
    series = {kind: np.column_stack([nominal[c.replace("tau.", f"{kind}.", 1)] for a in arms
                                     for c in nominal.names(f"tau.{a}.")]) for kind in ("tau", "q", "dq")}
    series["tau"] = torque_sign * torque_profile(nominal, series["tau"], torque_points)
    series = {k: np.ascontiguousarray(v[:N]) for k, v in series.items()}
    dofs = np.concatenate([lay["arms"][a]["dof"] for a in arms])
    qadr = np.concatenate([lay["arms"][a]["qpos"] for a in arms])
    sites = [lay["arms"][name]["site"] for name in model.names[:-1]]
    ob, oq, ov = lay["object"]["body"], lay["object"]["qpos"], lay["object"]["dof"]
    stage = _StageForces(model, network_forces(model, damping), len(sites) + 1)
    Y0, dY0 = nominal.block("Y", system.object)[0], nominal.block("dY", system.object)[0]
    qo, vo = _object_state(mujoco, space, Y0, dY0)
    data.qpos[qadr], data.qvel[dofs] = series["q"][0], series["dq"][0]
    data.qpos[oq:oq + qo.size], data.qvel[ov:ov + vo.size] = qo, vo
    data.time = float(t[0])
    failures, x = [], stage.x
    kinds = [mujoco.mjtObj.mjOBJ_SITE] * len(sites) + [mujoco.mjtObj.mjOBJ_BODY]
    ids = [*sites, ob]
    bodies = [int(mj.site_bodyid[i]) for i in sites] + [ob]

    def apply(m, d):  # every RK4 stage: the stage's state and time
        try:
            s = min(max((d.time - t[0]) / dt[0], 0.0), N - 1.0)
            k = min(int(s), N - 2)
            w = s - k
            tau = (1 - w) * series["tau"][k] + w * series["tau"][k + 1]
            if kp or kd:
                tau = tau + kp * ((1 - w) * series["q"][k] + w * series["q"][k + 1] - d.qpos[qadr]) \
                    + kd * ((1 - w) * series["dq"][k] + w * series["dq"][k + 1] - d.qvel[dofs])
            for j, (kind, i) in enumerate(zip(kinds, ids)):
                if kind == mujoco.mjtObj.mjOBJ_SITE:
                    x[j, 0:3], x[j, 3:12] = d.site_xpos[i], d.site_xmat[i]
                else:
                    x[j, 0:3], x[j, 3:12] = d.xpos[i], d.xmat[i]
                if damping:
                    mujoco.mj_objectVelocity(m, d, kind, i, x[j, 12:18], 0)  # (ω; v), world axes
            W = stage()  # rows: −(force; moment) each node receives, world axes, at the node
            d.qfrc_applied[:] = 0.0
            d.qfrc_applied[dofs] = tau
            for j, body in enumerate(bodies):  # arms: −F_i at the tip (259); object: −F_0 at its origin
                mujoco.mj_applyFT(m, d, W[j, :3], W[j, 3:], x[j, 0:3], body, d.qfrc_applied)
        except Exception as err:  # noqa: BLE001  (a callback must not raise into C: report after the step)
            failures.append(err)

    q_out, dq_out = np.empty((N, qadr.size)), np.empty((N, dofs.size))
    frames = {name: (np.empty((N, 3)), np.empty((N, 3, 3))) for name in model.names}

    def record(i: int):
        mujoco.mj_kinematics(mj, data)
        q_out[i], dq_out[i] = data.qpos[qadr], data.qvel[dofs]
        for name, site in zip(model.names[:-1], sites):
            frames[name][0][i], frames[name][1][i] = data.site_xpos[site], data.site_xmat[site].reshape(3, 3)
        frames[system.object][0][i] = data.xpos[ob]
        frames[system.object][1][i] = data.xmat[ob].reshape(3, 3)

    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(apply)
    try:
        record(0)
        for i in range(1, N):
            for _ in range(int(substeps)):
                mujoco.mj_step(mj, data)
            data.time = float(t[i])  # no drift of the step count against the samples
            if failures:
                raise SolveError(f"simulate --engine mujoco: the force callback failed: {failures[0]}")
            if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
                raise SolveError(f"simulate --engine mujoco: the simulation diverged to non-finite values at "
                                 f"t = {t[i]:g} s; explicit RK4 at h = {mj.opt.timestep:g} s is unstable "
                                 "for stiff PD gains or connections: raise --substeps")
            record(i)
    finally:
        mujoco.set_mjcb_control(previous)
    out_q, out_dq, k = {}, {}, 0
    for a, arm in arms.items():
        out_q[a], out_dq[a] = q_out[:, k:k + arm.nq], dq_out[:, k:k + arm.nq]
        k += arm.nq
    Ysim = {name: space.pose_of_frame(*frames[name]) for name in model.names}
    dev = {}
    for a in arms:
        qn = np.column_stack([nominal[c] for c in nominal.names(f"q.{a}.")])[:N]
        dev[f"q.{a}"] = float(np.abs(out_q[a] - qn).max())
    for name, Ys in Ysim.items():
        dev[f"Y.{name}"] = float(np.abs(Ys - nominal.block("Y", name)[:N]).max())
    return Simulation(t=t, q=out_q, dq=out_dq, Y=Ysim, deviation=dev, stabilized=bool(kp or kd))


def difference(a: Simulation, b: Simulation) -> dict:
    """Largest |a − b| per arm (``q.<arm>``, rad or m) and node (``Y.<node>``), on their common samples."""
    N = min(a.t.size, b.t.size)
    out = {f"q.{arm}": float(np.abs(a.q[arm][:N] - b.q[arm][:N]).max()) for arm in a.q}
    out.update({f"Y.{node}": float(np.abs(a.Y[node][:N] - b.Y[node][:N]).max()) for node in a.Y})
    return out


STEM = "simulation_mujoco"  # the files of this engine, next to the Pinocchio engine's simulation.*


def write(sim: Simulation, reference: Simulation, nominal: Nominal, out_dir, kp: float, kd: float,
          torque_points: int | None, tolerance: float, substeps: int) -> dict:
    """``simulation_mujoco.csv`` / ``.json`` / ``.png``: as :func:`ocp.outputs.simulate.write`, plus the engine.

    The JSON records ``"engine": "mujoco"``, the RK4 step (``substeps``, ``timestep`` s) and
    ``max_difference_from_pinocchio`` (largest |MuJoCo − Pinocchio| per ``q.<arm>`` and
    ``Y.<node>``, m or rad) next to the deviations from the nominal.  Named apart from the
    Pinocchio engine's ``simulation.*`` so both sit in one run folder.
    """
    import shutil
    import tempfile

    from ocp.outputs.simulation_figure import write_simulation_figure
    from ocp.outputs.report import simulation_mode
    from ocp.outputs.simulate import write as write_simulation

    h = float(nominal.t[1] - nominal.t[0]) / substeps
    extra = {"integrator": "MuJoCo RK4", "substeps": substeps, "timestep": h,
             "max_difference_from_pinocchio": difference(sim, reference)}
    paths = write_simulation(sim, nominal, out_dir, kp, kd, torque_points, tolerance, engine="mujoco",
                             stem=STEM, extra=extra)
    with tempfile.TemporaryDirectory() as tmp:  # the figure's own name is simulation.png: the other engine's
        png = write_simulation_figure(nominal, sim, tmp, f"MuJoCo, {simulation_mode(kp, kd, torque_points)}",
                                      tolerance=tolerance)
        paths["png"] = Path(shutil.move(png, Path(out_dir) / f"{STEM}.png"))
    return paths


def comparison_lines(sim: Simulation, reference: Simulation) -> list[str]:
    """What ``ocp simulate --engine mujoco`` prints on the two engines' agreement (m or rad)."""
    diff = difference(sim, reference)
    width = max(len(k) for k in diff)
    return [f"  max |{k:<{width}} mujoco - pinocchio|  {v:.3g}" for k, v in diff.items()]
