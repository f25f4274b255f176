"""The space of the node coordinates: ``line``, ``planar`` or ``spatial``, one object each.

A :class:`Space` owns everything that depends on the kind of motion: the coordinate names and
units, the position and rotation dimensions, node pose ↔ frame (p, R), composed orientations,
the rigid transport of a node pose about a pole (237), wrench rotation between the world and a
frame, twists of generalized rates, and an arm's task rows (which rows of a 6-D frame pose,
velocity, Jacobian or wrench (v; ω) the space uses) with the pose error of a frame against a
node pose.  Code outside this module asks the space, never ``space == "planar"``.

Conventions (README "Conventions"):

- ``line``: (z), the node frame's world z.
- ``planar``: (x, z, θ), θ the rotation about +y, ``R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]``
  on (x, z); as a frame in the world ``R_y(θ)`` at (x, ·, z).  Angles add exactly.
- ``spatial``: (x, y, z, a), a the rotation vector, ``R = exp([a]×)``; orientations compose
  (``R_to R_fromᵀ``), they are not added.
- Rates of rotational coordinates in a twist are world angular velocities; a wrench is (force;
  moment) at the node origin, world axes.

Every method takes numeric input (numpy, floats) and returns numpy, or takes CasADi input (SX,
MX, DM; numeric arguments next to it are promoted to DM) and returns a CasADi expression; the
node-pose methods of the elastic model (``split``, ``perturb``, ``matrix``, ``mass_matrix``)
build CasADi SX.  The instances are immutable: ``Space.of("planar")`` or ``SPACES["planar"]``.

Layout: :mod:`ocp.core.space.base` the interface and the shared tables, :mod:`ocp.core.space.kinds` the
three spaces, :mod:`ocp.core.space._ops` the numeric/symbolic twins they are written in.
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from ocp.core.space import kinds as _kinds  # noqa: F401  (creates the three instances)
from ocp.core.space.base import _REGISTRY, FRAME_ROWS, UNITS, Space

__all__ = ["Space", "SPACES", "COORDS", "POSITION_DIM", "ROTATION_DIM", "UNITS", "FRAME_ROWS"]

SPACES: Mapping[str, Space] = MappingProxyType(dict(_REGISTRY))
COORDS: Mapping[str, tuple[str, ...]] = MappingProxyType({k: s.coords for k, s in SPACES.items()})
POSITION_DIM: Mapping[str, int] = MappingProxyType({k: s.position_dim for k, s in SPACES.items()})
ROTATION_DIM: Mapping[str, int] = MappingProxyType({k: s.rotation_dim for k, s in SPACES.items()})
