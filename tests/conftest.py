"""Test-session settings: files-only matplotlib, one BLAS thread, and garbage collected on the
main thread."""

import gc
import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # before any test module imports matplotlib
# As the command line and reproduce run (biped_zmp.cli.main, pipeline.background): before any
# test module imports numpy. The designs' tests run 3x faster than with two threads.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture(autouse=True, scope="module")
def _collect_garbage_on_the_main_thread():
    """Collect reference cycles after each test module, on the main thread.

    Drake's Meshcat aborts the process when it is destroyed off the main thread
    (meshcat.cc ~Impl: ``IsThread(main_thread_id_)``).  A Meshcat left in a reference cycle
    by the visualization/report tests was collected by a ProcessPoolExecutor's manager
    thread in test_identification (``Fatal Python error: Aborted``, 1 run in 3).
    """
    yield
    gc.collect()
