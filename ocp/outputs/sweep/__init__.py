"""Parameter sweeps: many nominals of one spec, on a local process pool or on Dask.

The plan is made at the spec's boundary: :mod:`ocp.spec.axes` (the ``--set`` axes, the sample,
the variant budget and the integer leaves, :func:`parse_set` and :func:`parse_sample` named
here too), :mod:`ocp.spec.variants` (grids, lists, their product or a Latin-hypercube / random
sample of a box, a variant's data and key) and :mod:`ocp.cli.plan` (the lazy plan: each variant
made, validated as a spec and hashed when it is reached).  This package runs a plan's variants
and reads what they return:

- :mod:`ocp.outputs.sweep.paths`: numeric-leaf paths on spec data (``elastic.connections[1].stiffness``);
- :mod:`ocp.outputs.sweep.limits`: ``--workers`` and ``--scheduler``, checked before anything is
  built or written;
- :mod:`ocp.outputs.sweep.engines`: the executor seam (ProcessPoolExecutor, Dask distributed) and the
  worker's :func:`~ocp.outputs.sweep.engines.run_variant`; workers that die with the sweep;
- :mod:`ocp.outputs.sweep.reuse`: a worker's collocation build per structure, re-solved for each
  variant from the nearest solved one (:mod:`ocp.methods.collocation.reuse`);
- :mod:`ocp.outputs.sweep.merit`: the figures of merit of one nominal;
- :mod:`ocp.outputs.sweep.journal`: ``journal.jsonl``, append-only and fsynced per row, read line by line;
- :mod:`ocp.outputs.sweep.table`: ``sweep.csv`` / ``sweep.parquet``, the torque envelope;
- :mod:`ocp.outputs.sweep.figures`: figures of merit against each parameter, the envelope;
- :mod:`ocp.outputs.sweep.progress`: done / failed / remaining, rate, time left;
- :mod:`ocp.outputs.sweep.run`: :func:`sweep`, the whole of it.

See ``docs/sweep.md``.
"""
from ocp.outputs.sweep.run import SweepResult, sweep
from ocp.spec.axes import Axis, parse_sample, parse_set
from ocp.spec.variants import Variant

__all__ = ["Axis", "Variant", "SweepResult", "parse_sample", "parse_set", "sweep"]
