"""What a campaign compiles, and when: the compiled loop before its workers start, the
metrics' loop only where it pays and never while the workers wait.  A kernel run's metrics
come from the compiled :func:`~biped_zmp.experiments.campaign_metrics.log_metrics` or from
its Python reference :func:`~biped_zmp.experiments.campaign_metrics.run_metrics` (the same
bits, ``tests/test_campaign_batch.py``), so a worker may take either for any run.  Loading
the compiled metrics from numba's cache takes a fraction of a second; compiling them takes
about 4 CPU-s, more than the Python reference adds to a campaign of fewer than about 5,300
runs.  A larger campaign on the process's own pool compiles them beside the workers, which
take the Python reference until numba's cache holds the compiled loop
(``docs/speed.md``, "Eighth round: the campaign's wall time")."""

from __future__ import annotations

import threading

from numba.core import event as numba_event

from biped_zmp.experiments.campaign_metrics import compile_metrics
from biped_zmp.simulation.kernel import compile_kernel

__all__ = [
    "METRICS_COMPILE_CPU_S",
    "PYTHON_METRICS_EXTRA_CPU_S",
    "CACHED",
    "PYTHON",
    "TO_COMPILE",
    "load_cached_metrics",
    "metrics_route",
    "compile_beside",
    "watch_compiled_metrics",
    "compiled_metrics_loaded",
]

#: CPU time of compiling the metrics' loop from nothing [s], and what the Python reference
#: adds to a 10 s E1 run's metrics against the compiled loop [s] (about 1.0 against 0.25
#: ms), both measured on the 2-core machine.
METRICS_COMPILE_CPU_S = 4.0
PYTHON_METRICS_EXTRA_CPU_S = 0.75e-3

#: :func:`metrics_route`'s answers: the compiled metrics are loaded; the Python reference
#: for every run; the compile pays but is not done yet.
CACHED, PYTHON, TO_COMPILE = "cached", "python", "to_compile"


class _NotCached(Exception):
    """numba was about to compile: the cache did not hold the function."""


class _RefuseCompile(numba_event.Listener):
    # numba announces a compile only after its cache missed; raising here stops it before any
    # work (the dispatcher's lock and counters are released by its context managers).
    def on_start(self, event):
        raise _NotCached

    def on_end(self, event):
        pass


def load_cached_metrics() -> bool:
    """Load the compiled metrics from numba's cache (or find them compiled in this process)
    without compiling: whether they are now loaded."""
    try:
        with numba_event.install_listener("numba:compile", _RefuseCompile()):
            compile_metrics()
    except _NotCached:
        return False
    return True


def metrics_route(n_runs: int, *, in_process: bool, beside: bool) -> str:
    """Before a campaign's ``n_runs`` kernel runs: compile (or load) the loop here unless the
    runs are ``in_process`` (they compile it at their first call), so that the workers load
    one cache instead of each compiling; then how the runs get their metrics: ``CACHED``
    (loaded from numba's cache, or compiled here now where the workers cannot watch a
    compile ``beside`` them), ``PYTHON`` (a compile would cost more than the Python
    reference adds to ``n_runs``) or ``TO_COMPILE`` (by :func:`compile_beside`)."""
    if not in_process:
        compile_kernel()
    if load_cached_metrics():
        return CACHED
    if n_runs * PYTHON_METRICS_EXTRA_CPU_S < METRICS_COMPILE_CPU_S:
        return PYTHON
    if not beside:
        compile_metrics()
        return CACHED
    return TO_COMPILE


def compile_beside(done) -> threading.Thread:
    """Compile the metrics in a thread of this process and then set ``done`` (a
    ``multiprocessing.Event`` the workers watch); the thread, started.  Start it after the
    workers are forked: a fork during the compile would copy numba's held compiler lock."""

    def compile_then_tell():
        try:
            compile_metrics()
        finally:
            done.set()

    thread = threading.Thread(target=compile_then_tell, name="metrics-compile", daemon=True)
    thread.start()
    return thread


# A worker's view: the pool's event, then whether this process loaded the compiled metrics.
_WATCHED: list = []
_LOADED: list = []


def watch_compiled_metrics(done) -> None:
    """A pool worker's start: the event :func:`compile_beside` sets (None: none)."""
    _WATCHED[:] = [] if done is None else [done]
    _LOADED.clear()


def compiled_metrics_loaded() -> bool:
    """Whether this worker takes the compiled metrics: once the watched compile is done, they
    are loaded from numba's cache (never compiled here: if the cache did not keep them, the
    runs stay on the Python reference)."""
    if not _LOADED:
        if not (_WATCHED and _WATCHED[0].is_set()):
            return False
        _LOADED.append(load_cached_metrics())
    return _LOADED[0]
