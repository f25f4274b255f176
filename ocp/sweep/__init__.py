"""Parameter sweeps: many nominals of one spec, on a local process pool or on Dask.

- :mod:`ocp.sweep.paths`: numeric-leaf paths on spec data (``elastic.connections[1].stiffness``);
- :mod:`ocp.sweep.plan`: grids, lists, their product or a Latin-hypercube / random sample of a
  box, as a lazy plan: each variant made, validated as a spec and hashed when it is reached;
- :mod:`ocp.sweep.limits`: the budget (variants, their rows' memory), integer leaves,
  ``--workers`` and ``--scheduler``, checked before anything is built or written;
- :mod:`ocp.sweep.engines`: the executor seam (ProcessPoolExecutor, Dask distributed) and the
  worker's :func:`~ocp.sweep.engines.run_variant`; workers that die with the sweep;
- :mod:`ocp.sweep.reuse`: a worker's collocation build per structure, re-solved for each
  variant from the nearest solved one (:mod:`ocp.collocation.reuse`);
- :mod:`ocp.sweep.merit`: the figures of merit of one nominal;
- :mod:`ocp.sweep.journal`: ``journal.jsonl``, append-only and fsynced per row, read line by line;
- :mod:`ocp.sweep.table`: ``sweep.csv`` / ``sweep.parquet``, the torque envelope;
- :mod:`ocp.sweep.figures`: figures of merit against each parameter, the envelope;
- :mod:`ocp.sweep.progress`: done / failed / remaining, rate, time left;
- :mod:`ocp.sweep.run`: :func:`sweep`, the whole of it.

See ``docs/sweep.md``.
"""
from .plan import Axis, Plan, Variant, parse_sample, parse_set, plan
from .run import SweepResult, sweep

__all__ = ["Axis", "Plan", "Variant", "SweepResult", "parse_sample", "parse_set", "plan", "sweep"]
