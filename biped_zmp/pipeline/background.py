"""A second process for the reproduction's steps that need nothing of the main process's
memory (their inputs are plain values and files under the output directory): with two
cores they run beside the main lane, and each writes its own result under the output
directory when done, so that an interrupted run keeps it.

:class:`Lane` runs its tasks one after another, in the order submitted, in one worker
process started from a fork server (a fresh process): forking the caller itself deadlocks
when a native thread pool it used holds a lock (Clarabel's solve after an earlier one in the
same process); :meth:`Pending.result` returns a task's value.  The server imports the
``preload`` modules once, as soon as the first task is queued (beside the caller's own
work), and every process it forks starts with them: the lane's worker, and the pools that
the caller's steps open later (they share the server, :func:`worker_context`).  Without a
worker (``enabled=False``, one core) a task runs in the calling process when its result is
asked for: the same functions on the same inputs, so the numbers are those of the parallel
run.  A task whose worker fails is run again in the calling process.
"""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import ProcessPoolExecutor

from threadpoolctl import threadpool_limits

from biped_zmp.util.processes import worker_context

__all__ = ["Lane", "Pending", "claim", "single_threaded_blas"]


def claim(claims_dir, name: str) -> bool:
    """Take the piece of work ``name`` for this process: True for the first process that
    asks (it creates ``claims_dir/name``, atomically), False for any later one.  Lets two
    processes share a list of independent pieces, each taking the next free one when it
    gets there, so that they finish at about the same time whatever each did before."""
    try:
        os.close(os.open(os.path.join(claims_dir, name), os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


@contextlib.contextmanager
def single_threaded_blas():
    """One BLAS thread in this process and in every process started meanwhile.

    The package's linear algebra is on matrices of a few dozen rows at most, where
    OpenBLAS's thread pool only adds synchronisation: on a loaded 2-core machine slycot's
    ``sb10ad`` (the H-infinity synthesis) took 3-5x longer with two threads than with one.
    """
    previous = os.environ.get("OPENBLAS_NUM_THREADS")
    os.environ["OPENBLAS_NUM_THREADS"] = "1"  # read by processes spawned meanwhile
    try:
        with threadpool_limits(limits=1, user_api="blas"):
            yield
    finally:
        if previous is None:
            os.environ.pop("OPENBLAS_NUM_THREADS", None)
        else:
            os.environ["OPENBLAS_NUM_THREADS"] = previous


class Pending:
    """One submitted task: its future in the worker, or the call itself (no worker)."""

    def __init__(self, name, future, call):
        self.name = name
        self._future = future
        self._call = call
        self._done = False
        self._value = None

    def result(self, note=None):
        """The task's value: waited for (worker), or computed now (no worker, or the worker
        failed: ``note`` is told why)."""
        if self._done:
            return self._value
        if self._future is not None:
            try:
                self._value = self._future.result()
            except Exception as error:  # noqa: BLE001 -- then run here, as without a worker
                if note is not None:
                    note(f"{self.name}: the background process failed ({error}); running it here")
                self._value = self._call()
        else:
            self._value = self._call()
        self._done = True
        return self._value


class Lane:
    """One worker process running the submitted tasks in order (``enabled``), or none;
    ``preload``: the modules its fork server imports before forking it (module docstring)."""

    def __init__(self, enabled: bool, preload: tuple = ()):
        self._pool = None
        if enabled:
            self._pool = ProcessPoolExecutor(1, mp_context=worker_context(tuple(preload)))

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def submit(self, name: str, fn, *args, **kwargs) -> Pending:
        """Queue ``fn(*args, **kwargs)`` (plain, picklable arguments)."""

        def call():
            return fn(*args, **kwargs)

        future = None if self._pool is None else self._pool.submit(fn, *args, **kwargs)
        return Pending(name, future, call)

    def close(self) -> None:
        """Stop the worker (tasks not started are dropped; a running one is left to end)."""
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
