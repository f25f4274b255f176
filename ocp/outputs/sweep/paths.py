"""Numeric-leaf paths on spec data, as the sweep sets them (``elastic.connections[1].stiffness``).

Reading a leaf is :mod:`ocp.spec.leaves`', setting one (a new mapping, the input untouched) is
:mod:`ocp.spec.variants`': both spec-level, named here for the sweep's callers.
"""
from __future__ import annotations

from ocp.spec.leaves import get_leaf, leaf_value, parse_path
from ocp.spec.variants import set_leaf, without_leaves

__all__ = ["parse_path", "get_leaf", "leaf_value", "set_leaf", "without_leaves"]
