"""A Dask worker plugin for the sweep's own LocalCluster (imported only when Dask runs one)."""
from __future__ import annotations

import signal
import threading

from distributed.diagnostics.plugin import WorkerPlugin


class IgnoreCtrlC(WorkerPlugin):
    """The cluster's worker processes ignore SIGINT.

    Ctrl-C reaches the whole process group, the cluster's worker processes too; each would end
    with a KeyboardInterrupt traceback while the sweep, which handles the interrupt, closes the
    cluster anyway.  The plugin runs in each worker's event loop, the main thread of a worker
    process (a worker in a thread of another process is left as it is).
    """

    def setup(self, worker) -> None:
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, signal.SIG_IGN)
