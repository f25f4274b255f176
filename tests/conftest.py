"""Shared problem factories: the shipped specs, loaded once or as editable data.

The tests mirror the packages of ``ocp/`` (tests/core/, tests/methods/collocation/, ...); the
helpers beside this file (closed forms, source scans, collocation set-ups) and the test modules
that others reuse are importable by their names from every folder.
"""
from __future__ import annotations

import copy
import sys
from pathlib import Path

for _folder in sorted(p for p in Path(__file__).resolve().parent.rglob("*") if p.is_dir() and p.name != "__pycache__"):
    if str(_folder) not in sys.path:
        sys.path.append(str(_folder))

import pytest
import yaml

from ocp.spec import load, parse

MODELS = Path(__file__).resolve().parents[1] / "models"

_DATA: dict = {}
_SPECS: dict = {}


def spec_data(name: str) -> dict:
    """A fresh, editable copy of the YAML data of ``models/<name>.yaml``."""
    if name not in _DATA:
        _DATA[name] = yaml.safe_load((MODELS / f"{name}.yaml").read_text())
    return copy.deepcopy(_DATA[name])


def shipped_spec(name: str):
    """The validated spec ``models/<name>.yaml`` (immutable, loaded once per session)."""
    if name not in _SPECS:
        _SPECS[name] = load(MODELS / f"{name}.yaml")
    return _SPECS[name]


def modified_spec(name: str, base_dir=MODELS, **changes):
    """``models/<name>.yaml`` with top-level fields replaced by ``changes``, validated."""
    data = spec_data(name)
    data.update(changes)
    return parse(data, base_dir)


def book_leader_data(dt: float = 0.002) -> dict:
    """The book example under leader conditions: the leader held at z = 0.15 m for 1 s while the
    follower force rises by a septic smoothstep from −20 N to −100 N (the object is a massive,
    undamped second-order state; the follower is algebraic)."""
    data = spec_data("book_linear")
    data.update(conditions="leader", dt=dt, name="book_leader")
    data["phases"] = [{"name": "gripping", "kind": "gripping", "t_end": 1.0, "trajectory": {"z": 0.15},
                       "forces": {"arm2": {"z": {"kind": "smoothstep", "start": -20.0, "end": -100.0}}}}]
    return data


@pytest.fixture
def shipped():
    """``shipped(name)`` -> the validated shipped spec."""
    return shipped_spec


@pytest.fixture
def modified():
    """``modified(name, base_dir=MODELS, **changes)`` -> a validated variant of a shipped spec."""
    return modified_spec


@pytest.fixture
def data_of():
    """``data_of(name)`` -> editable YAML data of a shipped spec."""
    return spec_data


def matrix_data(name: str) -> dict:
    """The data of ``models/<name>.yaml`` with K, D given as matrices (``kind: matrix``: the
    connection model's linearization) and the contacts' unloaded poses written out."""
    from ocp.spec.linear import stiffness_damping, unloaded_poses

    spec = shipped_spec(name)
    K, D = stiffness_damping(spec)
    poses = unloaded_poses(spec)
    data = spec.model_dump(mode="json", warnings=False)
    data["elastic"] = {"kind": "matrix", "order": list(spec.node_names), "K": K.tolist(), "D": D.tolist()}
    for c in data["contacts"]:
        c["pose"] = poses[c["name"]].tolist()
    return data


def model_of(spec, theta=None):
    """The elastic model of a spec, as the pipeline builds it (:func:`ocp.pipeline.system_of`)."""
    from ocp.pipeline import system_of

    return system_of(spec, theta).model
