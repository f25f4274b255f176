"""The ``collocation:`` section of a spec: kept here for old imports only.

The models live with the other spec models, in :mod:`ocp.spec_model`; import them from
:mod:`ocp.spec` (``from ocp.spec import CollocationSpec``).  This module will be removed.
"""
from __future__ import annotations

from ..spec_model import CollocationSpec, ForceBound, JointLimits, ObjectiveSpec

__all__ = ["CollocationSpec", "ForceBound", "JointLimits", "ObjectiveSpec"]
