"""The elastic system, written once, symbolically in CasADi.

Nodes are stacked in the internal order (leader, followers, object); each has ``n`` generalized
coordinates (see :mod:`ocp.core.rotations` for the conventions).  Everything the methods need is a
named CasADi ``Function`` of the stacked pose ``Y``:

- ``potential(Y, P, Ps) -> V``: elastic energy, J.
- ``elastic(Y, P, Ps) -> Fe``: world wrench each node exerts on the network, ``∂V/∂ε`` for the
  node perturbations ε (translation, then world rotation increment); ``= ∂V/∂Y`` in line/planar.
- ``damping(Y, nu, P, Ps, dP) -> Fd``: damping wrench from ½ Σ δ̇ᵀ D δ̇ (nu: node twists).
- ``inertial(Y, nu, dnu) -> Fi``: ``W ν̇ + bias`` (Newton–Euler; zero for massless nodes).
- ``residual(Y, nu, dnu, Fc, P, Ps, dP) -> R``: ``Fi + Fe + Fd − G − col(Fc, 0)`` per node, with
  ``Fd`` only when the spec's ``damping`` puts it in the nominal; zero along any nominal (Newton's
  law of every node, the one place it is written: :mod:`ocp.model.task` assembles it from here).
- ``twist(Y, dY) -> nu`` and ``twist_dot(Y, dY, ddY) -> dnu``: generalized rates to world twists.

The potential ``V`` and the deformations its dissipation is written in are the spec's elastic
element's (:meth:`ocp.elements.base.Element.energy`); everything else here is the same for every
element.  ``P``/``Ps`` are the current and the start pose of the rigid reference that carries the
unloaded state of a *matrix* K in general motion (eqs. (237)–(238), the fictitious unloaded
state); ``dP`` its rate.  A connection potential is frame-invariant, so it ignores them.
``model.linear`` is the element's flag: False when its potential is not quadratic, so that the
book's linear statics no longer hold (:mod:`ocp.methods.book.newton_statics`).

With parameters ``theta`` (:func:`ocp.spec.parameters.parameters_of`), ``build`` also writes the
same system with those spec leaves as CasADi symbols: ``model.parametric[name]`` is the Function
``name`` with one trailing input ``theta``, ``model.parametric_G`` the gravity wrenches and
``model.parametric_Yu`` the unloaded poses, SX in ``theta.symbol``.  The numeric Functions stay
the spec's numbers (and their speed).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from ocp.core.space import Space
from ocp.elements.base import Element, Nodes
from ocp.errors import ModelError
from ocp.spec.parameters import Parameters


@dataclass(frozen=True)
class Plant:
    """What the elastic model is written from, read off a spec at its boundary
    (:func:`ocp.pipeline.plant_of`).

    Attributes
    ----------
    element : Element
        The elastic interconnection (:mod:`ocp.elements`): its potential and dissipation.
    nodes : Nodes
        What the element sees of the nodes (internal order, space, the object).
    masses : dict name -> (mass, inertia)
        kg and kg·m² (a (3, 3) array in space, a number in the plane; zero for a massless node).
    unloaded : dict name -> (n,) array
        The unloaded poses.
    K, D : arrays
        The element's hand-assembled linearization at the unloaded state (internal order).
    gravity : float
        m/s², along −z.
    damping : bool
        Damping forces enter Newton's law of the nominal.
    unloaded_theta : dict name -> SX, optional
        The unloaded poses in the parameters (with ``theta``).
    """

    element: Element
    nodes: Nodes
    masses: dict
    unloaded: dict
    K: np.ndarray
    D: np.ndarray
    gravity: float
    damping: bool
    unloaded_theta: dict | None = None

    @property
    def space(self) -> Space:
        return self.nodes.space


@dataclass(frozen=True)
class ElasticModel:
    """Immutable model of an elastic system (build with :func:`build`)."""

    space: Space
    names: tuple[str, ...]
    n: int
    Yu: np.ndarray  # unloaded poses, stacked
    K: np.ndarray  # linearized stiffness at the unloaded state (twist coordinates)
    D: np.ndarray
    G: np.ndarray  # gravity force per node, stacked
    functions: dict = field(default_factory=dict, repr=False)
    theta: Parameters | None = None
    parametric: dict = field(default_factory=dict, repr=False)  # name -> Function(..., theta)
    parametric_G: ca.SX | None = field(default=None, repr=False)  # gravity wrenches in theta.symbol
    parametric_Yu: ca.SX | None = field(default=None, repr=False)  # unloaded poses in theta.symbol
    linear: bool = True  # the element's potential is quadratic: the book's linear statics (217)-(230) hold

    @property
    def size(self) -> int:
        return self.n * len(self.names)

    def slice(self, name: str) -> slice:
        j = self.names.index(name)
        return slice(self.n * j, self.n * j + self.n)

    # the numeric Functions, by name (module docstring)
    potential = property(lambda self: self.functions["potential"], doc="``potential(Y, P, Ps) -> V``.")
    elastic = property(lambda self: self.functions["elastic"], doc="``elastic(Y, P, Ps) -> Fe``.")
    damping = property(lambda self: self.functions["damping"], doc="``damping(Y, nu, P, Ps, dP) -> Fd``.")
    inertial = property(lambda self: self.functions["inertial"], doc="``inertial(Y, nu, dnu) -> Fi``.")
    residual = property(lambda self: self.functions["residual"], doc="``residual(Y, nu, dnu, Fc, P, Ps, dP) -> R``.")
    twist = property(lambda self: self.functions["twist"], doc="``twist(Y, dY) -> nu``.")
    twist_dot = property(lambda self: self.functions["twist_dot"], doc="``twist_dot(Y, dY, ddY) -> dnu``.")
    object_rotation = property(lambda self: self.functions["object_rotation"],
                               doc="``object_rotation(Y0) -> R0`` (world rotation of the object, n_pos × n_pos).")

    def with_functions(self, functions: dict) -> ElasticModel:
        """A copy of this model whose numeric Functions are ``functions`` (the same names)."""
        if set(functions) != set(self.functions):
            raise ModelError(f"expected the Functions {sorted(self.functions)}, got {sorted(functions)}")
        return replace(self, functions=dict(functions))


def _object_rotation(space: Space, n: int) -> ca.Function:
    Y0 = ca.SX.sym("Y0", n)
    return ca.Function("object_rotation", [Y0], [space.rotation(Y0)], ["Y0"], ["R0"])


class _Numbers:
    """The plant's numbers the model is written in: numeric, or affine SX in ``theta`` where a parameter enters."""

    def __init__(self, plant: Plant, theta: Parameters | None):
        self.plant, self.theta, self.space = plant, theta, plant.space

    def get(self, key: tuple, numeric):
        return numeric if self.theta is None else self.theta.affine(key, numeric)

    def touches(self, key: tuple) -> bool:
        return self.theta is not None and self.theta.touches(key)

    def mass(self, name: str):
        return self.get(("mass", name), self.plant.masses[name][0])

    def gravity(self):
        return self.get(("gravity",), self.plant.gravity)


def _mass_matrix(name: str, o, num: _Numbers) -> ca.SX:
    """World-frame mass matrix of a node (n × n) at orientation ``o`` (see :meth:`Space.split`).

    With parameters it is ``W + Σ (θ_j − v_j) W(E_j)``: the mass matrix is linear in the mass and
    in the inertia entries, and ``Space.mass_matrix`` gives each part.
    """
    m, inertia = num.plant.masses[name]
    space = num.space
    none = np.zeros((3, 3)) if space.rotation_dim == 3 else 0.0
    W = space.mass_matrix(m, inertia, o)
    if num.theta is not None:
        for d, _ in num.theta.terms(("mass", name)):
            W = W + d * space.mass_matrix(1.0, none, o)
        for d, E in num.theta.terms(("inertia", name)):
            W = W + d * space.mass_matrix(0.0, E if space.rotation_dim == 3 else float(E.ravel()[0]), o)
    return W


def build(plant: Plant, theta: Parameters | None = None) -> ElasticModel:
    """Build the named CasADi Functions of a plant's elastic system.

    Parameters
    ----------
    plant : Plant
    theta : Parameters, optional
        Spec leaves to write as symbols too (:func:`ocp.spec.parameters.parameters_of`; the plant
        then carries ``unloaded_theta``): the model also carries ``parametric``,
        ``parametric_G`` and ``parametric_Yu``.
    """
    nodes = plant.nodes
    n, names = nodes.space.n, nodes.names
    Yu = np.concatenate([plant.unloaded[nm] for nm in names])
    fns, G = _functions(plant, _Numbers(plant, None))
    common = dict(space=nodes.space, names=names, n=n, Yu=Yu, K=plant.K, D=plant.D,
                  G=np.asarray(G, dtype=float).ravel(), functions=fns, linear=plant.element.linear)
    if theta is None:
        return ElasticModel(**common)
    pfns, pG = _functions(plant, _Numbers(plant, theta))
    pY = plant.unloaded_theta
    return ElasticModel(**common, theta=theta, parametric=pfns, parametric_G=ca.SX(pG),
                        parametric_Yu=ca.vertcat(*[ca.SX(pY[nm]) for nm in names]))


_PARAMETRIC = ("potential", "elastic", "damping", "inertial", "residual")


def _functions(plant: Plant, num: _Numbers):
    """The named Functions (numeric, or with a trailing ``theta`` input) and the gravity wrenches."""
    space, names = num.space, plant.nodes.names
    n = space.n
    symbolic = num.theta is not None
    size = n * len(names)
    zdim = space.vertical  # index of z in a node's coordinates
    if symbolic:
        G = ca.SX.zeros(size)
        for j, nm in enumerate(names):
            G[n * j + zdim] = -num.mass(nm) * num.gravity()
    else:
        G = np.zeros(size)
        for j, nm in enumerate(names):
            G[n * j + zdim] = -plant.masses[nm][0] * plant.gravity

    Y = ca.SX.sym("Y", size)
    eps = ca.SX.sym("eps", size)
    nu = ca.SX.sym("nu", size)
    P, Ps, dP = ca.SX.sym("P", n), ca.SX.sym("Ps", n), ca.SX.sym("dP", n)
    nodes = {nm: space.perturb(space.split(Y[n * j:n * j + n]), eps[n * j:n * j + n]) for j, nm in enumerate(names)}

    def mat(M):
        return M if isinstance(M, ca.SX) else ca.DM(M)

    # the element's potential and the deformations of its dissipation (ocp.elements)
    V, deltas = plant.element.energy(plant.nodes, nodes, plant.unloaded, P, Ps, num)
    zero = ca.DM.zeros(eps.shape)

    def at_rest(expr):
        return ca.substitute(expr, eps, zero)

    Fe = at_rest(ca.gradient(V, eps))
    Fd = 0
    for d, Dm in deltas:
        Jd = ca.jacobian(d, eps)
        ddot = Jd @ nu + ca.jacobian(d, P) @ dP
        Fd = Fd + Jd.T @ ca.mtimes(mat(Dm), ddot)
    Fd = at_rest(Fd) if not isinstance(Fd, int) else ca.SX.zeros(size)
    V0 = at_rest(V)

    # kinematics: generalized rates -> world twists, and inertial wrenches (Newton-Euler)
    dY, ddY, dnu = ca.SX.sym("dY", Y.shape[0]), ca.SX.sym("ddY", Y.shape[0]), ca.SX.sym("dnu", Y.shape[0])
    tw, Fi = [], []
    for j, nm in enumerate(names):
        sl = slice(n * j, n * j + n)
        tw.append(space.twist(Y[sl], dY[sl]))
        W = _mass_matrix(nm, space.split(Y[sl])[1], num)
        f = space.inertial_wrench(W, nu[sl], dnu[sl])
        Fi.append(f)
    twist = ca.vertcat(*tw)
    twist_dot = ca.jtimes(twist, Y, dY) + ca.jtimes(twist, dY, ddY)
    Fc = ca.SX.sym("Fc", n * (len(names) - 1))
    Fi = ca.vertcat(*Fi)
    R = Fi + Fe - G
    if plant.damping:
        R = R + Fd
    R = R - ca.vertcat(Fc, ca.SX.zeros(n))

    signatures = {
        "potential": ([Y, P, Ps], V0, ["Y", "P", "Ps"], "V"),
        "elastic": ([Y, P, Ps], Fe, ["Y", "P", "Ps"], "Fe"),
        "damping": ([Y, nu, P, Ps, dP], Fd, ["Y", "nu", "P", "Ps", "dP"], "Fd"),
        "inertial": ([Y, nu, dnu], Fi, ["Y", "nu", "dnu"], "Fi"),
        "residual": ([Y, nu, dnu, Fc, P, Ps, dP], R, ["Y", "nu", "dnu", "Fc", "P", "Ps", "dP"], "R"),
    }
    if symbolic:
        th = num.theta.symbol
        fns = {name: ca.Function(name, [*ins, th], [out], [*labels, "theta"], [oname])
               for name, (ins, out, labels, oname) in signatures.items()}
        return fns, G
    fns = {name: ca.Function(name, ins, [out], labels, [oname]) for name, (ins, out, labels, oname) in signatures.items()}
    fns["twist"] = ca.Function("twist", [Y, dY], [twist], ["Y", "dY"], ["nu"])
    fns["twist_dot"] = ca.Function("twist_dot", [Y, dY, ddY], [twist_dot], ["Y", "dY", "ddY"], ["dnu"])
    fns["object_rotation"] = _object_rotation(space, n)
    return fns, G
