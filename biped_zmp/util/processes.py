"""The start method of the package's process pools: workers start from a fresh interpreter
(a fork server, else spawn), never as forks of the caller, which may run Drake's or numba's
threads (a forked child inherits their locks in whatever state the fork caught them; Python
3.12 warns).  The work a pool runs must then pickle and be importable.
"""

from __future__ import annotations

import multiprocessing
from multiprocessing.context import BaseContext

__all__ = ["worker_context"]


def worker_context(preload: tuple = ()) -> BaseContext:
    """The ``forkserver`` context where the platform has it, else ``spawn``.  ``preload``:
    modules the fork server imports once, so that its workers start with them, when this
    process's fork server is not running yet (one per process, started at its first pool).
    The server only imports: after importing the package's modules its only threads are
    OpenBLAS's idle pool, which OpenBLAS shuts down at a fork; no Drake or numba work runs
    in it.  Without a preload each worker imports Drake itself (seconds per worker)."""
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    if preload:
        context.set_forkserver_preload(list(preload))
    return context
