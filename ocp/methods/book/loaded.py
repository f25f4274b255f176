"""The unloaded state from a measured, loaded one: "the initial position of the elastic system
due to gravitational forces" and the contact forces already acting (section 5.4.1, after (230)).

A lab measures the gripped system, not its unloaded state.  Given the absolute coordinates Y^m
of every node at ``t_start`` under gravity and the start contact forces, the book obtains "the
absolute coordinates of the unloaded state ... by subtracting initial displacements from them":
Y^u = Y^m − y, with y the static displacement of the loaded state.  Of the book's three cases

1. rigid object, elastic tips: y_0 = 0 and the tips' displacement from (217) (here with the
   follower forces too, variant (222): y_0 = 0, F_e0 = G_0, F_es = G_s + F_s → y_v, y_s, F_ev);
2. elastic object on supports whose position is known: (217) extended by the supports'
   displacements, zero;
3. both elastic: as 2, with the connections' masses lumped at the nodes;

this tool's model (an object node joined to the contact nodes by elastic connections, or a K
over the nodes) takes case 1 under object conditions — the object's displacement is the known
fixed to zero — and the analogue of 2/3 under leader conditions, the leader's contact being the
support of known position: y_v = 0 with F_es = G_s + F_s and F_e0 = G_0 known, variant
(229)–(230).  Either fixes the rigid-body motion that det K = 0 leaves free.

The book's step is linear, with K at the unloaded state; here K is first taken at the measured
state (:func:`~ocp.methods.book.statics.solve_statics`), and the result is then refined so that
the model's own equilibrium from the derived state is the measured one (the equilibrium the
nominal starts from: :func:`~ocp.methods.book.newton_statics.newton_statics`, which is Newton on
the element's equations, and the exact statics of a nonlinear element): a fixed-point iteration
Y^u ← Y^u ⊕ (Y^m ⊖ Y^eq(Y^u)), whose step is near the identity because y depends on the geometry
only to second order.  For a linear element on the line it stops after the first check.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ocp.errors import ModelError
from ocp.methods.book.newton_statics import newton_statics
from ocp.methods.book.statics import solve_statics
from ocp.model.elastic import ElasticModel

_TOL = 1e-12  # m, rad: the derived state's equilibrium against the measured poses
_MAX_ITER = 30


@dataclass(frozen=True)
class LoadedReference:
    """The measured state and the unloaded state derived from it.

    Attributes
    ----------
    measured, unloaded : dict name -> (n,) array
        Every node's measured pose Y^m and derived unloaded pose Y^u (m, rad).
    displacement : dict name -> (n,) array
        y = Y^m ⊖ Y^u, twist increments (m, rad).
    forces : dict name -> (n,) array
        The elastic force F_e of every node at the measured state (N, N·m).
    fixed : str
        The node whose displacement is the known zero (the prescribed one).
    variant : str
        The book's statics variant of the knowns, "(222)" or "(229)-(230)".
    iterations : int
        Refinements the model's equilibrium took (0: the linear statics were exact).
    """

    measured: dict
    unloaded: dict
    displacement: dict
    forces: dict
    fixed: str
    variant: str
    iterations: int

    def record(self) -> dict:
        """JSON-ready: what summary.json holds under ``reference``."""
        def plain(d):
            return {k: np.asarray(v, float).tolist() for k, v in d.items()}
        return {"kind": "loaded", "fixed": self.fixed, "variant": self.variant, "iterations": self.iterations,
                "measured": plain(self.measured), "unloaded": plain(self.unloaded),
                "displacement": plain(self.displacement), "elastic_force": plain(self.forces)}

    def describe(self) -> str:
        """One line for a person: the derived unloaded poses."""
        poses = ", ".join(f"{k} {np.array2string(np.asarray(v), precision=9, separator=', ')}"
                          for k, v in self.unloaded.items())
        return (f"reference: loaded; unloaded state derived from the measured poses by statics {self.variant} "
                f"with y({self.fixed}) = 0: {poses}")


def unloaded_of_loaded(build: Callable[[dict], ElasticModel], measured: dict, fixed: str, obj: str,
                       forces: dict) -> LoadedReference:
    """The unloaded state whose static equilibrium under gravity and ``forces`` is ``measured``.

    Parameters
    ----------
    build : callable
        Unloaded poses (name -> (n,) array) -> the :class:`~ocp.model.elastic.ElasticModel` of
        the system with that unloaded state.
    measured : dict name -> (n,) array
        Every node's measured pose (m, rad).
    fixed : str
        The node whose displacement is zero (object conditions: the object; leader conditions:
        the leader).
    obj : str
        The object's node (hovering: F_e0 = G_0).
    forces : dict follower -> (n,) array
        The followers' world contact wrenches at the measured instant (N, N·m); the remaining
        contact's force is the unknown that balances them.

    Raises
    ------
    ModelError
        The choice of knowns is not a statics of the model (as :func:`solve_statics`), or the
        refinement does not converge.
    """
    model = build(measured)
    space, names, n = model.space, tuple(model.names), model.n
    known_F = {obj: model.G[model.slice(obj)], **{s: model.G[model.slice(s)] + np.asarray(f, float)
                                                   for s, f in forces.items()}}
    known_y = {fixed: np.zeros(n)}
    variant = "(222)" if fixed == obj else "(229)-(230)"
    first = solve_statics(model.K, names, n, known_y, known_F)  # the book's step, K at the measured state
    unloaded = {nm: np.asarray(space.moved(measured[nm], -first.node(nm)[0]), float).ravel() for nm in names}
    worst = np.inf
    for it in range(_MAX_ITER):
        model = build(unloaded)
        st = newton_statics(model, known_y, known_F)
        miss = {nm: np.asarray(space.increment(space.moved(unloaded[nm], st.node(nm)[0]), measured[nm]),
                               float).ravel() for nm in names}
        worst = max(float(np.abs(v).max()) for v in miss.values())
        if worst <= _TOL:
            y = {nm: np.asarray(space.increment(unloaded[nm], measured[nm]), float).ravel() for nm in names}
            return LoadedReference(measured={nm: np.asarray(measured[nm], float) for nm in names},
                                   unloaded=unloaded, displacement=y,
                                   forces={nm: st.node(nm)[1] for nm in names}, fixed=fixed, variant=variant,
                                   iterations=it)
        unloaded = {nm: np.asarray(space.moved(unloaded[nm], miss[nm]), float).ravel() for nm in names}
    raise ModelError(f"reference: loaded: the unloaded state whose equilibrium is the measured one was not found "
                     f"({_MAX_ITER} refinements, the equilibrium still {worst:.3g} m or rad from the measured poses)")
