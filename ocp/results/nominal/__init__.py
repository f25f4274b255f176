"""The nominal: a frozen, named, sampled result with units, and its CSV/NPZ/JSON files.

Every method (book, collocation) returns a :class:`Nominal`; compare, plots and the CLI read
nothing else.  Column names are the contract between modules:

- ``Y.<node>.<coord>``, ``dY.<node>.<coord>``, ``ddY.<node>.<coord>`` for every node
  (contacts first, object last), in m / rad and their time derivatives;
- ``F.<contact>.<coord>``: the world-frame force (N) or moment (N*m) that the contact applies
  to the elastic network;
- ``q.<arm>.<joint>``, ``dq.``, ``ddq.``, ``tau.<arm>.<joint>`` once kinematics are known.

A result folder holds one complete run or says it doesn't: :func:`write` and
:func:`write_failure` build the run in a private folder and swap it in whole
(:mod:`ocp.results.runfolder`), and ``summary.json`` lists every file with its SHA-256, which
:func:`read` checks.  Nothing is pickled.
"""
from __future__ import annotations

from ocp.results.runfolder import ManifestError, Run, atomic_path, verify, write_json  # noqa: F401 (re-exported)
from ocp.core.space import COORDS  # noqa: F401 (re-exported)
from ocp.results.nominal.files import (  # noqa: F401 (re-exported)
    csv_text,
    read,
    write,
    write_csv,
    write_failure,
    write_failure_files,
    write_files,
)
from ocp.results.nominal.meta import PRETTY_UNITS, Meta, Phase, Status, library_versions, with_unit  # noqa: F401
from ocp.results.nominal.result import FORMAT_VERSION, JOINT_KINDS, NODE_KINDS, ROTATIONAL, UNITS, Nominal  # noqa: F401 (re-exported)
