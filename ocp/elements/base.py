"""The interface every elastic element implements, and the helpers the elements share.

An element is the pydantic model of one member of the spec's ``elastic:`` union (its ``kind``)
and, as methods of that model, everything the layers above need of it: its load-time checks,
the unloaded poses it implies, its linearization at the unloaded state (the book's K and D),
its potential and dissipation in CasADi, its differentiable spec leaves and what the simulation
and the scene need.  The spec, the model and the outputs call these methods; none of them
compares a kind (docs/elements.md, "How to add an element").

Elements sit below the spec layer, so no method takes a spec: they see the nodes through
:class:`Nodes`, which :func:`ocp.spec.linear.nodes_of` builds.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from ocp.core.schema import Strict
from ocp.core.space import Space
from ocp.errors import SpecError

_TOL = 1e-9

#: Unit of a stiffness / damping entry by (row rotational, column rotational).
STIFFNESS_UNITS = {(False, False): "N/m", (False, True): "N/rad", (True, False): "N", (True, True): "N*m/rad"}
DAMPING_UNITS = {(False, False): "N*s/m", (False, True): "N*s/rad", (True, False): "N*s", (True, True): "N*m*s/rad"}


@dataclass(frozen=True)
class Nodes:
    """What an element sees of the system: the nodes, their space and the poses the spec gives.

    Attributes
    ----------
    space : Space
    names : tuple of str
        Internal node order: leader, followers (spec order), object.
    object : str
        The object's name.
    contacts : tuple of str
        The contacts in the spec's order (``contacts[i]`` in a YAML path).
    object_pose : (n,) array
        The object's unloaded pose.
    poses : dict contact -> list or None
        Each contact's ``pose`` as the spec gives it (None when omitted).
    """

    space: Space
    names: tuple[str, ...]
    object: str
    contacts: tuple[str, ...]
    object_pose: np.ndarray
    poses: dict

    @property
    def n(self) -> int:
        return self.space.n


@dataclass(frozen=True)
class Leaf:
    """One differentiable number of an element (see :mod:`ocp.spec.parameters`).

    ``key`` names the quantity it enters affinely, ``pattern`` is its pattern there (the
    quantity moves by ``(θ − v)·pattern``), ``canonical`` identifies the number (two paths of
    one number, e.g. ``K[1][5]`` and ``K[5][1]``, share it).
    """

    unit: str
    key: tuple
    pattern: np.ndarray
    canonical: tuple


class Element(Strict):
    """Base of the ``elastic:`` union's members; a subclass with a ``kind`` literal is an element.

    Class attributes
    ----------------
    linear : bool
        True when the potential is quadratic in displacements, so the book's linear statics
        (217)–(230) with the element's K hold; False makes the book solve its statics by Newton
        on the model (:mod:`ocp.methods.book.newton_statics`).
    simulable : bool
        True when the forces are those of the node poses alone (a frame-invariant potential,
        no reference motion): what ``ocp simulate`` integrates.
    leaves : str
        The differentiable leaves it offers, for the message that lists them.
    """

    linear: ClassVar[bool] = True
    simulable: ClassVar[bool] = False
    leaves: ClassVar[str] = ""

    # ---------------------------------------------------------------- the spec's checks
    def check_names(self, nodes: Nodes) -> None:
        """The node names it refers to (SpecError naming the YAML path)."""

    def unloaded(self, nodes: Nodes) -> dict[str, np.ndarray]:
        """The unloaded pose of every contact, by name."""
        raise NotImplementedError

    def check(self, nodes: Nodes, poses: dict) -> None:
        """Sizes, symmetry and definiteness of its matrices (after :meth:`check_names`)."""

    def with_unloaded(self, nodes: Nodes, poses: dict) -> "Element":
        """This element with the unloaded state ``poses`` (name -> pose) wherever it holds that
        state itself (a connection's offset and angle); itself when it reads the nodes' poses.
        What ``reference: loaded`` builds the model from (:mod:`ocp.spec.reference`)."""
        return self

    def loaded_reference(self, nodes: Nodes) -> str:
        """Why a measured, loaded state (``reference: loaded``) cannot define this element's
        unloaded state; "" when it can."""
        return ""

    def path(self, contact: str, key: str) -> str:
        """The YAML path to blame for a singular block of ``contact``'s ``stiffness`` / ``damping``."""
        raise NotImplementedError

    # ---------------------------------------------------------------- linearization
    def linearization(self, nodes: Nodes, poses: dict) -> tuple[np.ndarray, np.ndarray]:
        """K and D at the unloaded state ``poses``, internal node order, twist coordinates,
        assembled by hand (independently of :meth:`energy`, whose Hessian must equal it)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- the model
    def energy(self, nodes: Nodes, Y: dict, unloaded: dict, P, Ps, num) -> tuple:
        """``(V, [(δ, D), ...])``: the potential and the deformations the dissipation
        ``½ Σ δ̇ᵀ D δ̇`` is written in, CasADi expressions of the perturbed node poses ``Y``
        (name -> ``(p, o)``, :meth:`Space.perturb`) and of the reference ``P``, ``Ps``.

        ``num`` gives the numbers: ``num.get(key, value)`` is ``value``, or its affine
        expression in the parameters when a parameter enters quantity ``key`` (the keys of
        :meth:`leaf`); ``num.touches(key)`` says whether one does.
        """
        raise NotImplementedError

    def unloaded_parametric(self, nodes: Nodes, theta) -> dict:
        """The contacts whose unloaded pose moves with a parameter of ``theta`` (duck-typed
        :class:`ocp.spec.parameters.Parameters`): name -> pose as an SX in ``theta.symbol``."""
        return {}

    def leaf(self, path: str, tokens: tuple, value: float, nodes: Nodes, damping: bool) -> Leaf | None:
        """The :class:`Leaf` of the spec path ``elastic…`` (``tokens`` parsed), None when it is
        none of this element's; SpecError for one of its numbers that cannot be a parameter."""
        return None

    # ---------------------------------------------------------------- outputs
    def offsets(self) -> list[np.ndarray]:
        """The contacts' unloaded offsets from the object's mass centre it knows (m), for a scene's scale."""
        return []


# ------------------------------------------------------------------ shared helpers

def as_array(value, n: int, path: str, what: str, allow_scalar: bool) -> np.ndarray:
    """Scalar / diagonal list / full matrix → n×n array, or SpecError naming ``path``."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        if not allow_scalar and n > 1:
            raise SpecError(path, f"{what}: a scalar is ambiguous here (mixed units); expected a list of {n} or a {n}×{n} matrix")
        return float(a) * np.eye(n)
    if a.ndim == 1:
        if a.size != n:
            raise SpecError(path, f"{what}: expected {n} diagonal entries, got {a.size}")
        return np.diag(a)
    if a.shape != (n, n):
        raise SpecError(path, f"{what}: expected a {n}×{n} matrix, got {a.shape[0]}×{a.shape[1]}")
    return a


def check_psd(M: np.ndarray, path: str, what: str, definite: bool) -> None:
    """SpecError unless ``M`` is symmetric positive (semi)definite, to a tolerance relative to its size."""
    scale = max(np.abs(M).max(), 1.0)
    if not np.allclose(M, M.T, rtol=0, atol=_TOL * scale):
        raise SpecError(path, f"{what}: expected a symmetric matrix, max |M − Mᵀ| = {np.abs(M - M.T).max():.3g}")
    lo = np.linalg.eigvalsh(0.5 * (M + M.T)).min()
    if (definite and lo <= 0) or lo < -_TOL * scale:
        kind = "positive definite" if definite else "positive semidefinite"
        raise SpecError(path, f"{what}: expected {kind}, smallest eigenvalue {lo:.6g}")


def rigid_basis(nodes: Nodes, poses: dict) -> np.ndarray:
    """Columns: the n rigid-body motions of the unloaded state (twist coordinates, pole at 0)."""
    return np.vstack([nodes.space.rigid_motions(poses[name]) for name in nodes.names])


def unit_entry(shape: tuple, idx: tuple, symmetric: bool) -> np.ndarray:
    """A pattern with 1 at ``idx`` (and at its mirror when ``symmetric``)."""
    E = np.zeros(shape)
    E[idx] = 1.0
    if symmetric and len(idx) == 2:
        E[idx[::-1]] = 1.0
    return E


def matrix_leaf(path, tokens, base, value_raw, n, allow_scalar, what):
    """(pattern n×n, (r, c)) of a stiffness/damping/inertia leaf; ``base`` tokens name the quantity."""
    rest = tokens[len(base):]
    a = np.asarray(value_raw, dtype=float)
    if len(rest) == 0 and a.ndim == 0:
        if not allow_scalar:
            raise SpecError(path, f"expected an entry of {what} ([r] of a diagonal list, [r][c] of a matrix): "
                            "a scalar here is not one number of the model")
        return np.eye(n), (0, 0)
    if len(rest) == 1 and a.ndim == 1:
        r = rest[0]
        return unit_entry((n, n), (r, r), False), (r, r)
    if len(rest) == 2 and a.ndim == 2:
        r, c = rest
        return unit_entry((n, n), (r, c), True), tuple(sorted((r, c)))
    raise SpecError(path, f"expected {what} itself when a number, [r] of its diagonal list, or [r][c] of its matrix")


#: With ``damping: true`` a damping entry of exactly 0 cannot be a parameter.
ZERO_DAMPING = ("expected a nonzero damping entry: with damping: true a damping of exactly 0 decides "
                "whether a velocity enters Newton's law (the structure), so it cannot be a parameter")


def vector_entry(path: str, raw: np.ndarray, rest: tuple, dim: int, where: str, one: str = "") -> np.ndarray:
    """The unit vector of the entry a parameter path names in a per-coordinate leaf: the leaf
    itself when it is one number in a one-entry space (``one`` says which), else ``where[r]`` of its
    list (SpecError)."""
    if len(rest) == 0 and raw.ndim == 0 and dim == 1:
        r = 0
    elif len(rest) == 1 and raw.ndim == 1 and rest[0] < dim:
        r = rest[0]
    else:
        raise SpecError(path, f"expected {where} itself when one number{one}, or {where}[r] of its list")
    E = np.zeros(dim)
    E[r] = 1.0
    return E


def casadi_matrix(M):
    """A matrix for CasADi products: itself when symbolic, else a DM."""
    return M if isinstance(M, ca.SX) else ca.DM(M)
