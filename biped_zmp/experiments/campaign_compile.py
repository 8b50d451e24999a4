"""What a campaign compiles before its workers start: the compiled loop, and the metrics'
loop only where it pays.  A kernel run's metrics come from the compiled
:func:`~biped_zmp.experiments.campaign_metrics.log_metrics` or from its Python reference
:func:`~biped_zmp.experiments.campaign_metrics.run_metrics` (the same bits,
``tests/test_campaign_batch.py``).  Loading the compiled metrics from numba's cache takes a
fraction of a second; compiling them takes about 10 CPU-s in this process while the workers
wait, more than the Python reference adds to a campaign of fewer than about 14,000 runs
(``docs/speed.md``, "Eighth round: the campaign's wall time")."""

from __future__ import annotations

from numba.core import event as numba_event

from biped_zmp.experiments.campaign_metrics import compile_metrics
from biped_zmp.simulation.kernel import compile_kernel

__all__ = [
    "METRICS_COMPILE_CPU_S",
    "PYTHON_METRICS_EXTRA_CPU_S",
    "load_cached_metrics",
    "prepare_kernel_runs",
]

#: CPU time of compiling the metrics' loop from nothing [s], and what the Python reference
#: adds to a 10 s E1 run's metrics against the compiled loop [s] (0.95 against 0.24 ms),
#: both measured on the 2-core machine.
METRICS_COMPILE_CPU_S = 10.0
PYTHON_METRICS_EXTRA_CPU_S = 0.7e-3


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


def prepare_kernel_runs(n_runs: int, *, in_process: bool) -> bool:
    """Before a campaign's ``n_runs`` kernel runs: compile (or load) the loop here unless the
    runs are ``in_process`` (they compile it at their first call), so that the workers load
    one cache instead of each compiling; then whether the runs take the compiled metrics.
    They do when numba's cache holds them, or when ``n_runs`` is large enough for the
    compile (done here) to cost less than the Python reference would add."""
    if not in_process:
        compile_kernel()
    if load_cached_metrics():
        return True
    if n_runs * PYTHON_METRICS_EXTRA_CPU_S < METRICS_COMPILE_CPU_S:
        return False
    compile_metrics()
    return True
