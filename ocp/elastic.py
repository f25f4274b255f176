"""The elastic system, written once, symbolically in CasADi.

Nodes are stacked in the internal order (leader, followers, object); each has ``n`` generalized
coordinates (see :mod:`ocp.rotations` for the conventions).  Everything the methods need is a
named CasADi ``Function`` of the stacked pose ``Y``:

- ``potential(Y, P, Ps) -> V``: elastic energy, J.
- ``elastic(Y, P, Ps) -> Fe``: world wrench each node exerts on the network, ``∂V/∂ε`` for the
  node perturbations ε (translation, then world rotation increment); ``= ∂V/∂Y`` in line/planar.
- ``damping(Y, nu, P, Ps, dP) -> Fd``: damping wrench from ½ Σ δ̇ᵀ D δ̇ (nu: node twists).
- ``inertial(Y, nu, dnu) -> Fi``: ``W ν̇ + bias`` (Newton–Euler; zero for massless nodes).
- ``residual(Y, nu, dnu, Fc, P, Ps, dP) -> R``: ``Fi + Fe + Fd − G − col(Fc, 0)`` per node, with
  ``Fd`` only when the spec's ``damping`` puts it in the nominal; zero along any nominal (Newton's
  law of every node, the one place it is written: :mod:`ocp.task` assembles it from here).
- ``twist(Y, dY) -> nu`` and ``twist_dot(Y, dY, ddY) -> dnu``: generalized rates to world twists.

``P``/``Ps`` are the current and the start pose of the rigid reference that carries the unloaded
state of a *matrix* K in general motion (eqs. (237)–(238), the fictitious unloaded state); ``dP``
its rate.  The connection potential is frame-invariant, so it ignores them.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from .linear import connection_matrices, stiffness_damping, unloaded_poses
from .space import Space
from .spec import Spec, as_array


@dataclass(frozen=True)
class ElasticModel:
    """Immutable model of a spec's elastic system (build with :func:`build`)."""

    spec: Spec
    names: tuple[str, ...]
    n: int
    Yu: np.ndarray  # unloaded poses, stacked
    K: np.ndarray  # linearized stiffness at the unloaded state (twist coordinates)
    D: np.ndarray
    G: np.ndarray  # gravity force per node, stacked
    functions: dict = field(default_factory=dict, repr=False)

    @property
    def space(self) -> Space:
        """The :class:`~ocp.space.Space` of the nodes' coordinates."""
        return Space.of(self.spec.space)

    @property
    def size(self) -> int:
        return self.n * len(self.names)

    def slice(self, name: str) -> slice:
        j = self.names.index(name)
        return slice(self.n * j, self.n * j + self.n)

    def __getattr__(self, item):  # model.elastic, model.residual, ...
        fns = self.__dict__.get("functions", {})
        if item in fns:
            return fns[item]
        raise AttributeError(item)

    @cached_property
    def object_rotation(self) -> ca.Function:
        """``object_rotation(Y0) -> R0`` (world rotation of the object, n_pos × n_pos)."""
        Y0 = ca.SX.sym("Y0", self.n)
        R = self.space.rotation(Y0)
        return ca.Function("object_rotation", [Y0], [R], ["Y0"], ["R0"])


def _connection_deltas(spec: Spec, nodes: dict) -> list[tuple[ca.SX, np.ndarray, np.ndarray]]:
    """(δ_i, C_i, D_i) per connection, δ_i measured in the object frame (docs/method.md, 'One model for every method')."""
    space, out, obj = Space.of(spec.space), [], nodes[spec.object.name]
    for k, conn in enumerate(spec.elastic.connections):
        C, D = connection_matrices(spec, k)
        delta = space.deformation(obj, nodes[conn.contact], conn.offset, conn.angle)
        out.append((delta, C, D))
    return out


def _matrix_displacement(spec: Spec, nodes: dict, unloaded: dict, P, Ps):
    """y_r: displacements from the fictitious unloaded state carried by the reference P (237)."""
    space = Space.of(spec.space)
    return ca.vertcat(*[space.displacement(nodes[name], P, Ps, unloaded[name]) for name in spec.node_names])


def _mass_matrix(spec: Spec, name: str, o) -> ca.SX:
    """World-frame mass matrix of a node (n × n) at orientation ``o`` (see :meth:`Space.split`)."""
    if name == spec.object.name:
        m, inertia = spec.object.mass, spec.object.inertia
    else:
        c = spec.contact(name)
        m, inertia = c.mass, c.inertia
    space = Space.of(spec.space)
    if m == 0:  # a massless node carries no rotational inertia whatever the spec says
        inertia = np.zeros((3, 3)) if space.rotation_dim == 3 else 0.0
    elif space.rotation_dim == 3:
        inertia = as_array(inertia, 3, "inertia", "inertia", False)
    return space.mass_matrix(m, inertia, o)


def build(spec: Spec) -> ElasticModel:
    """Build the named CasADi Functions of the spec's elastic system."""
    n, names, space = spec.n, spec.node_names, Space.of(spec.space)
    unloaded = unloaded_poses(spec)
    Yu = np.concatenate([unloaded[nm] for nm in names])
    K, D = stiffness_damping(spec, unloaded)
    G = np.zeros(n * len(names))
    zdim = space.vertical  # index of z in a node's coordinates
    for j, nm in enumerate(names):
        mass = spec.object.mass if nm == spec.object.name else spec.contact(nm).mass
        G[n * j + zdim] = -mass * spec.gravity

    Y = ca.SX.sym("Y", n * len(names))
    eps = ca.SX.sym("eps", n * len(names))
    nu = ca.SX.sym("nu", n * len(names))
    P, Ps, dP = ca.SX.sym("P", n), ca.SX.sym("Ps", n), ca.SX.sym("dP", n)
    nodes = {nm: space.perturb(space.split(Y[n * j:n * j + n]), eps[n * j:n * j + n]) for j, nm in enumerate(names)}

    if spec.elastic.kind == "connections":
        terms = _connection_deltas(spec, nodes)
        V = sum(0.5 * ca.dot(d, ca.mtimes(ca.DM(C), d)) for d, C, _ in terms)
        deltas = [(d, Dc) for d, _, Dc in terms]
    else:
        y = _matrix_displacement(spec, nodes, unloaded, P, Ps)
        V = 0.5 * ca.dot(y, ca.mtimes(ca.DM(K), y))
        deltas = [(y, D)]
    zero = ca.DM.zeros(eps.shape)

    def at_rest(expr):
        return ca.substitute(expr, eps, zero)

    Fe = at_rest(ca.gradient(V, eps))
    Fd = 0
    for d, Dm in deltas:
        Jd = ca.jacobian(d, eps)
        ddot = Jd @ nu + ca.jacobian(d, P) @ dP
        Fd = Fd + Jd.T @ ca.mtimes(ca.DM(Dm), ddot)
    Fd = at_rest(Fd) if not isinstance(Fd, int) else ca.SX.zeros(n * len(names))
    V0 = at_rest(V)

    # kinematics: generalized rates -> world twists, and inertial wrenches (Newton-Euler)
    dY, ddY, dnu = ca.SX.sym("dY", Y.shape[0]), ca.SX.sym("ddY", Y.shape[0]), ca.SX.sym("dnu", Y.shape[0])
    tw, Fi = [], []
    for j, nm in enumerate(names):
        sl = slice(n * j, n * j + n)
        tw.append(space.twist(Y[sl], dY[sl]))
        W = _mass_matrix(spec, nm, space.split(Y[sl])[1])
        f = space.inertial_wrench(W, nu[sl], dnu[sl])
        Fi.append(f)
    twist = ca.vertcat(*tw)
    twist_dot = ca.jtimes(twist, Y, dY) + ca.jtimes(twist, dY, ddY)
    Fc = ca.SX.sym("Fc", n * (len(names) - 1))
    Fi = ca.vertcat(*Fi)
    R = Fi + Fe - G
    if spec.damping:
        R = R + Fd
    R = R - ca.vertcat(Fc, ca.SX.zeros(n))

    fns = {
        "potential": ca.Function("potential", [Y, P, Ps], [V0], ["Y", "P", "Ps"], ["V"]),
        "elastic": ca.Function("elastic", [Y, P, Ps], [Fe], ["Y", "P", "Ps"], ["Fe"]),
        "damping": ca.Function("damping", [Y, nu, P, Ps, dP], [Fd], ["Y", "nu", "P", "Ps", "dP"], ["Fd"]),
        "inertial": ca.Function("inertial", [Y, nu, dnu], [Fi], ["Y", "nu", "dnu"], ["Fi"]),
        "residual": ca.Function(
            "residual", [Y, nu, dnu, Fc, P, Ps, dP], [R], ["Y", "nu", "dnu", "Fc", "P", "Ps", "dP"], ["R"]
        ),
        "twist": ca.Function("twist", [Y, dY], [twist], ["Y", "dY"], ["nu"]),
        "twist_dot": ca.Function("twist_dot", [Y, dY, ddY], [twist_dot], ["Y", "dY", "ddY"], ["dnu"]),
    }
    return ElasticModel(spec=spec, names=names, n=n, Yu=Yu, K=K, D=D, G=G, functions=fns)
