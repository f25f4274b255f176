"""The nominal an export is made from: a result folder read through the checked reader.

An export reads nothing of a result folder but what :func:`ocp.results.nominal.read` reads after
:func:`ocp.results.folder_reader.read_verified` has checked the whole folder against its manifest.  A
failed run (``FAILED.json``) and a run without joints (``ocp solve --no-joints``) are refused
with one line: neither has the joint motions and torques a lab replays.
"""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from ocp.errors import OcpError
from ocp.results.folder_reader import NoRunError, Verified, read_verified
from ocp.core.names import is_name
from ocp.results.nominal import JOINT_KINDS, Nominal, read  # JOINT_KINDS: every joint's columns, q dq ddq tau
#: Largest time (s) a stamp holds: a signed 64-bit count of nanoseconds.
MAX_STAMP_NS = 2**63 - 1


class ExportError(OcpError):
    """A result folder or an output path that an export cannot use (exit 2 in the CLI)."""


@dataclasses.dataclass(frozen=True)
class Source:
    """A checked nominal with joints, and what an export says of where it came from.

    Attributes
    ----------
    folder : Path
        The result folder, resolved.
    nominal : Nominal
    checked : Verified
        The folder as checked (its ``summary.json`` record).
    arms : dict of str to tuple of str
        Joint names per arm, in column order (the contacts that have joints).
    """

    folder: Path
    nominal: Nominal
    checked: Verified
    arms: dict

    def joints(self, kind: str, arm: str) -> np.ndarray:
        """Array (N, n_joints) of ``kind`` in :data:`JOINT_KINDS` for ``arm``, columns in joint order
        (m or rad for q and its rates, N or N*m for tau)."""
        return np.column_stack([self.nominal[f"{kind}.{arm}.{j}"] for j in self.arms[arm]])

    def record(self) -> dict:
        """Where the export came from, for its head record: the folder, spec and method."""
        rec = self.checked.record
        spec = rec.get("spec") if isinstance(rec.get("spec"), dict) else {}
        return {"folder": str(self.folder), "method": self.nominal.meta.method,
                "spec_name": spec.get("name", rec.get("spec_name")),
                "spec_hash": spec.get("hash", rec.get("spec_hash")),
                "npz_sha256": self.checked.manifest.get("nominal.npz", {}).get("sha256")}


def arms_of(nominal: Nominal) -> dict[str, tuple[str, ...]]:
    """Joint names per arm from the ``q.<arm>.<joint>`` columns; every joint must also have its
    ``dq``, ``ddq`` and ``tau`` columns, and every name must be a name (it becomes a ROS topic).

    Raises
    ------
    ExportError
        If there is no joint column, or one of a joint's columns is missing.
    """
    arms: dict[str, list[str]] = {}
    for name in nominal.names("q."):
        _, arm, joint = name.split(".")
        arms.setdefault(arm, []).append(joint)
    if not arms:
        raise ExportError("expected a nominal with joints (q, dq, ddq, tau columns), got none: "
                          "solve again without --no-joints")
    for arm, joints in arms.items():
        bad = next((n for n in (arm, *joints) if not is_name(n)), None)
        if bad is not None:
            raise ExportError(f"expected arm and joint names that are identifiers, got {bad!r}")
        missing = [f"{k}.{arm}.{j}" for j in joints for k in JOINT_KINDS if f"{k}.{arm}.{j}" not in nominal.columns]
        if missing:
            raise ExportError(f"expected q, dq, ddq and tau for every joint, got no column {missing[0]!r}")
    return {arm: tuple(joints) for arm, joints in arms.items()}


def read_source(folder: str | os.PathLike) -> Source:
    """The nominal with joints in the result folder ``folder``, checked whole.

    Raises
    ------
    ExportError
        A failed run (its error is quoted), no run at all, or a run without joints.
    ocp.results.folder_reader.ManifestError
        A folder whose files do not match its manifest (the file is named).
    """
    folder = Path(folder)
    if not os.path.lexists(folder / "summary.json") and os.path.lexists(folder / "FAILED.json"):
        raise ExportError(f"{folder}: expected a solved run, got a failed one (FAILED.json): "
                          "nothing to export; solve again")
    try:
        checked = read_verified(folder, "summary.json")
    except NoRunError as err:
        raise ExportError(f"{err}: expected a result folder written by `ocp solve`") from None
    if "export" in checked.record:
        raise ExportError(f"{folder}: expected a result folder written by `ocp solve`, got an "
                          f"export ({checked.record['export']!r})")
    nominal = read(folder, checked)
    return Source(folder=Path(os.path.realpath(folder)), nominal=nominal, checked=checked,
                  arms=arms_of(nominal))


def stamps_ns(t: np.ndarray, start_ns: int = 0) -> list[int]:
    """Each time ``t`` (s) as integer nanoseconds after ``start_ns``, rounded to the nearest.

    Raises
    ------
    ExportError
        If a stamp would be negative or beyond a signed 64-bit count of nanoseconds.
    """
    ns = [start_ns + int(round(float(x) * 1e9)) for x in np.asarray(t, dtype=float)]
    if ns[0] < 0 or ns[-1] > MAX_STAMP_NS:
        raise ExportError(f"expected stamps in [0, 2^63) ns, got {ns[0]} to {ns[-1]} ns "
                          "(the nominal's times after --start)")
    return ns


def split_ns(ns: int) -> tuple[int, int]:
    """``(sec, nanosec)`` of a count of nanoseconds, as ``builtin_interfaces`` Time/Duration hold it."""
    return ns // 1_000_000_000, ns % 1_000_000_000
