"""The start method of the package's process pools: workers start from a fresh interpreter
(a fork server, else spawn), never as forks of the caller, which may run Drake's or numba's
threads (a forked child inherits their locks in whatever state the fork caught them; Python
3.12 warns).  The work a pool runs must then pickle and be importable.
"""

from __future__ import annotations

import multiprocessing
from multiprocessing.context import BaseContext

__all__ = ["worker_context"]


def worker_context() -> BaseContext:
    """The ``forkserver`` context where the platform has it, else ``spawn``."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
