"""Where the variants run: a local process pool or Dask distributed, behind one executor seam.

Both engines are a :class:`concurrent.futures.Executor` (Dask's through
``distributed.Client.get_executor``), so the sweep submits :func:`run_variant` and collects
futures the same way.  A task is plain data: the variant's spec data (a dict), the spec's
folder, the method and its settings, and where to keep the nominal; a worker parses it into a
spec itself, so no CasADi object is ever pickled.

Each worker process keeps what outlives one variant: the imports (CasADi, Pinocchio, the
methods), the compiled bridge's cached URDF models, a count of the variants it solved per
structure hash, so that a row says whether its worker was warm (``warm``: it had solved a
variant of the same structure before), and, for the collocation, the build of each structure
and its solved variants' solutions (:mod:`ocp.outputs.sweep.reuse`: ``reused`` says whether a variant
was re-solved on an earlier variant's build).
"""
from __future__ import annotations

import asyncio
import contextlib
import ctypes
import logging
import multiprocessing
import os
import signal
import sys
import time
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path
from typing import Iterator

import numpy as np

from ocp.errors import OcpError, SpecError

# per worker process: structure hash -> variants solved
_SOLVED: dict[str, int] = {}


_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Have the kernel kill this process when its parent dies, even by ``kill -9`` (Linux).

    ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: a worker blocked on its task pipe would otherwise
    outlive a killed sweep for good (each worker holds the pipe's other end too, so it never
    reads an end of file).  The parent may have died before the call: then this process has
    been handed to another one already, and it ends at once.  The multiprocessing resource
    tracker needs nothing of its own: it ends when the last holder of its pipe (the sweep and
    its workers) is gone.
    """
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:
        os._exit(1)


def _worker_start(parent: int) -> None:
    # Ctrl-C goes to the whole process group: the sweep (the parent) handles it once, the
    # workers must not each print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent)


def _failure(kind: str, err: BaseException) -> dict:
    status = getattr(err, "status", None)
    return {"status": status.value if status is not None else kind, "message": str(err)}


def run_variant(task: dict) -> dict:
    """Solve one variant in this worker and return its row (plain data).

    Parameters
    ----------
    task : dict
        ``data`` (the spec data), ``base_dir``, ``source``, ``method``, ``options`` (passed to
        the collocation), ``key``, ``structure``, ``paths`` (the swept leaves), ``values`` (this
        variant's, one per path), ``scales`` (each leaf's span over the sweep), and ``keep``: a
        folder to write the full nominal into, or None.

    Returns
    -------
    dict
        ``key``, ``status`` (``solved``, a solver status, ``failed``, ``invalid`` or ``error``),
        ``message``, ``iterations``, ``time`` and ``cpu`` (s, wall and this process's CPU time:
        parsing, the solve, the joints, the figures of merit), the
        residual, the figures of merit, ``warm``, ``reused``, ``build`` and ``solve`` (s, the
        collocation's build and set-up this variant paid, and its NLP solve), ``worker`` (pid), and ``t`` and ``tau``
        (the time grid and the torque columns, numpy arrays, for the envelope) when solved.
    """
    from ocp.pipeline import WorkerVariant
    from ocp.spec import parse

    tic, cpu = time.perf_counter(), time.process_time()
    structure = task["structure"]
    row = {"key": task["key"], "worker": os.getpid(), "warm": _SOLVED.get(structure, 0) > 0}
    try:
        variant = WorkerVariant(parse(task["data"], Path(task["base_dir"]), task.get("source", "")))
    except SpecError as err:
        return {**row, "status": "invalid", "message": str(err), "time": time.perf_counter() - tic,
                "cpu": time.process_time() - cpu}
    try:
        row.update(_solve(variant, task))
    except OcpError as err:  # SolveError, ModelError, an arm out of reach, ...
        row.update(_failure("failed", err))
    except Exception as err:  # noqa: BLE001 (a bug in one variant must not end the sweep)
        row.update({"status": "error", "message": f"unexpected {type(err).__name__}: {err}"})
    _SOLVED[structure] = _SOLVED.get(structure, 0) + 1
    row["time"], row["cpu"] = time.perf_counter() - tic, time.process_time() - cpu
    return row


def _solve(variant, task: dict) -> dict:
    from ocp.results.nominal import write
    from ocp.outputs.sweep.merit import figures_of_merit
    from ocp.outputs.sweep.reuse import require_solved, solve_variant

    from ocp import methods

    method = task["method"]
    if methods.get(method).reuses_builds:
        nom, how = solve_variant(variant, task)
    else:  # a method with no problem to build once (the book): each variant is its own solve
        nom = variant.solve(method)
        how = {"reused": False, "build": None, "solve": None}
    require_solved(nom, method)
    task_ = how.pop("task", None)  # the variant's numeric task, where the solve made one
    out = {
        "status": "solved", "message": "",
        "iterations": nom.meta.iterations,
        "residual": nom.meta.residuals.get("equilibrium_relative"),
        **how,
        **figures_of_merit(variant.task() if task_ is None else task_, nom),
        "t": np.array(nom.t),  # numpy arrays pickle as one buffer each
        "tau": {name: np.array(nom[name]) for name in nom.names("tau.")},
    }
    if task.get("keep"):
        write(nom, task["keep"])
    return out


# A worker is one process on one core: BLAS / OpenMP threads of their own would make the workers
# compete for the cores (set where the user has not chosen; Dask's nanny sets them for its workers)
THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def _one_thread_each() -> Iterator[None]:
    """The environment the pool's workers are spawned with: one BLAS / OpenMP thread each.

    The libraries read these variables when they load, which in a spawned worker is before any
    initializer runs, so they are set in this process while its workers start, then restored.
    """
    unset = [k for k in THREADS if k not in os.environ]
    os.environ.update({k: "1" for k in unset})
    try:
        yield
    finally:
        for k in unset:
            os.environ.pop(k, None)


def default_workers() -> int:
    """The number of cores this process may use."""
    with contextlib.suppress(AttributeError):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def executor(workers: int | None = None, scheduler: str | None = None,
             dask_local: bool = False) -> Iterator[tuple[Executor, str]]:
    """An executor for :func:`run_variant` and a line that names it.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default: the number of cores); with ``dask_local``, the
        LocalCluster's workers (one thread each).
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://HOST:PORT``): the variants run on its
        workers, which must import ``ocp`` and see the spec's files and the output folder.
    dask_local : bool
        Start a Dask LocalCluster on the loopback (worker processes) for this sweep.

    Raises
    ------
    OcpError
        Dask asked for but not installed, or the scheduler not reachable.
    """
    if scheduler is None and not dask_local:
        n = workers or default_workers()
        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no forked CasADi/BLAS state
        with _one_thread_each(), ProcessPoolExecutor(max_workers=n, mp_context=ctx, initializer=_worker_start,
                                                     initargs=(os.getpid(),)) as pool:
            try:
                yield pool, f"a local pool of {n} worker process{'es' if n > 1 else ''}"
            except BaseException:
                pool.shutdown(wait=True, cancel_futures=True)
                raise
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise OcpError("Dask is not installed: pip install 'ocp-nominals[dask]' "
                       "(or run without --scheduler/--dask)") from None
    cluster = client = None
    try:
        if dask_local:
            n = workers or default_workers()
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address=":0", silence_logs=logging.ERROR)
            client = Client(cluster)
            from ocp.outputs.sweep.dask_plugin import IgnoreCtrlC

            client.register_plugin(IgnoreCtrlC(), name="ocp-ignore-ctrl-c")
            where = f"a Dask LocalCluster of {n} worker process{'es' if n > 1 else ''} on the loopback"
        else:
            try:
                client = Client(scheduler, timeout="30s")
            except (OSError, TimeoutError) as err:
                raise OcpError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({err})") from None
            n = len(client.scheduler_info().get("workers", {}))
            where = f"the Dask scheduler {scheduler} ({n} worker{'s' if n != 1 else ''} now)"
        yield client.get_executor(pure=False), where
    except BaseException:
        _close_quietly(client, cluster)  # an interrupt: the comms it cuts are no news
        raise
    else:
        for part in (client, cluster):
            if part is not None:
                part.close()


DASK_LOGGERS = ("distributed", "tornado", "asyncio")
_CLOSE_TIMEOUT = 10.0  # s: closing a cluster cut short does not wait on workers that are gone


def _close_quietly(client, cluster) -> None:
    """Close a Dask client and cluster cut short (Ctrl-C): no CommClosedError, no traceback.

    Their loggers are silenced first, as closing a cluster whose workers were interrupted too
    logs every connection it finds closed.
    """
    try:
        from distributed.comm.core import CommClosedError
    except ImportError:  # pragma: no cover (distributed is imported when there is a client)
        CommClosedError = OSError  # noqa: N806
    for name in DASK_LOGGERS:
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    for part in (client, cluster):
        if part is None:
            continue
        with contextlib.suppress(CommClosedError, OSError, asyncio.CancelledError, TimeoutError,
                                 RuntimeError):
            part.close(timeout=_CLOSE_TIMEOUT)
