"""Sensitivities of a nominal: ∂(column)/∂(parameter) on the time grid, for both methods.

A parameter is a numeric leaf of the spec (:mod:`ocp.spec.parameters`: masses, inertias, stiffness
and damping entries, offsets, angles, gravity, profile numbers), made the model's CasADi
parameter ``theta`` instead of a number.  The derivatives come from the same graph the nominal
comes from, never from re-solves:

- collocation: the implicit-function theorem on the solved NLP (:mod:`ocp.methods.collocation.sensitivity`);
- book: its own steps differentiated (:mod:`ocp.methods.book.sensitivity`: statics, the integrator's
  forward sensitivities, the algebraic Newton solves);
- each reached through its registry entry (:meth:`ocp.methods.Method.sensitivities`);
- joints and torques of both: the inverse kinematics and the torques linearized at the
  nominal (:mod:`ocp.outputs.sensitivity.joints`).

This package computes from a nominal and its node derivatives: the joints' derivatives and the
:class:`Sensitivity` that ranks them.  Solving a spec's nominal with its derivatives is the
boundary's (:func:`ocp.cli.sensitivity.sensitivities`, which ``ocp sensitivity`` runs).

``δp`` is the uncertainty a parameter is shown with: ``delta`` times its value (``delta`` itself,
in SI units, for a parameter whose value is 0).  The summary ranks, per parameter, the largest
``|∂τ/∂p| · δp`` of every joint: which uncertainty matters most.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocp.results.nominal.meta import PRETTY_UNITS
from ocp.spec.parameters import Parameters

__all__ = ["Sensitivity", "delta_of", "ratio_unit"]


def delta_of(parameters: Parameters, delta: float) -> np.ndarray:
    """``δp`` per parameter: ``delta · |value|``, or ``delta`` (SI) where the value is 0."""
    v = np.abs(parameters.values)
    return np.where(v > 0, delta * v, delta)


def ratio_unit(num: str, den: str) -> str:
    """Unit code of ``∂(num)/∂(den)``, e.g. ``N/kg``, ``m/(N/m)``."""
    num = "1" if num in ("", "1") else num
    if den in ("", "1"):
        return num
    return f"{num}/({den})" if "/" in den or "*" in den else f"{num}/{den}"


@dataclass(frozen=True)
class Sensitivity:
    """∂(column)/∂(parameter) of one nominal.

    Attributes
    ----------
    t : (M,) array
        The nominal's time grid (s).
    parameters : Parameters
    delta : (k,) array
        ``δp`` of each parameter (its unit).
    columns : dict column -> (M, k) array
        ``columns[c][:, j] = ∂c/∂p_j``.
    units : dict column -> unit code
        The column's own unit (the derivative's is :meth:`unit`).
    method : str
    """

    t: np.ndarray
    parameters: Parameters
    delta: np.ndarray
    columns: dict
    units: dict
    method: str
    timings: dict = field(default_factory=dict)

    def unit(self, column: str, j: int) -> str:
        return ratio_unit(self.units[column], self.parameters.items[j].unit)

    def name(self, column: str, j: int) -> str:
        """The CSV column of ``∂column/∂p_j``: ``d(F.arm1.z)/d(object.mass)``."""
        return f"d({column})/d({self.parameters.items[j].path})"

    def table(self) -> dict:
        """Every ``∂c/∂p`` as a named column (parameters outer, nominal columns inner)."""
        return {self.name(c, j): self.columns[c][:, j] for j in range(len(self.parameters)) for c in self.columns}

    def torque_effects(self) -> dict:
        """Per parameter path, per torque column: max over time of ``|∂τ/∂p| · δp`` (N·m or N)."""
        out = {}
        for j, p in enumerate(self.parameters.items):
            out[p.path] = {c: float(np.max(np.abs(v[:, j])) * self.delta[j])
                           for c, v in self.columns.items() if c.startswith("tau.")}
        return out

    def summary(self) -> dict:
        """What ``summary.json`` records: parameters, δp, the torque effects ranked, the units."""
        effects = self.torque_effects()
        ranking = sorted(((max(v.values()) if v else 0.0, path) for path, v in effects.items()), reverse=True)
        return {
            "method": self.method,
            "parameters": [{"path": p.path, "value": p.value, "unit": p.unit, "kind": p.kind, "delta": float(d)}
                           for p, d in zip(self.parameters.items, self.delta)],
            "largest_torque_effect": effects,
            "ranking": [{"path": path, "largest_torque_effect": v} for v, path in ranking],
            "columns": [{"name": self.name(c, j), "unit": self.unit(c, j)}
                        for j in range(len(self.parameters)) for c in self.columns],
            "timings": self.timings,
        }

    def lines(self) -> list[str]:
        """The ranking in words, for the terminal."""
        out = []
        for path, effects in self.torque_effects().items():
            if not effects:
                continue
            col, v = max(effects.items(), key=lambda kv: kv[1])
            unit = PRETTY_UNITS.get(self.units[col], self.units[col])
            j = self.parameters.paths.index(path)
            out.append(f"  {path} ± {self.delta[j]:.3g} {PRETTY_UNITS.get(self.parameters.items[j].unit, self.parameters.items[j].unit)}"
                       f": largest torque change {v:.3g} {unit} ({col})")
        return out
