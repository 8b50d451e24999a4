"""The closed loop compiled with numba: the Python entry points.

:func:`simulate_kernel` runs a :class:`~biped_zmp.simulation.cascade.CascadeConfig` on the
compiled loop and returns a :class:`KernelLog` (:func:`simulate_cascade_kernel`: a
``CascadeLog``); :func:`kernel_benchmark` measures it.  The parts: numba's cache and cores
(:mod:`~biped_zmp.simulation.kernel_compile`), the sources (``kernel_sources``), the set-up
(``kernel_setup``), the loop (``kernel_loop``, ``kernel_outer``), the log (``kernel_log``).
What is covered, the timings and the agreement with the Drake diagram: ``docs/kernel.md``.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from biped_zmp.model.disturbances import FootLoad
from biped_zmp.simulation.cascade import CascadeConfig, CascadeLog
from biped_zmp.simulation.kernel_batch import excitation_tuple, run_kernels
from biped_zmp.simulation.kernel_compile import NUMBA_CORE, NUMBA_MATH
from biped_zmp.simulation.kernel_log import KERNEL_SIGNALS, LOG_COLUMNS, KernelLog, run_outcome
from biped_zmp.simulation.kernel_loop import run_loop
from biped_zmp.simulation.kernel_setup import kernel_inputs, regulator_key
from biped_zmp.util.validation import check_positive, fail

__all__ = [
    "NUMBA_MATH",
    "NUMBA_CORE",
    "KERNEL_SIGNALS",
    "KernelLog",
    "kernel_inputs",
    "run_kernel",
    "run_kernels",
    "simulate_kernel",
    "simulate_cascade_kernel",
    "compile_kernel",
    "regulator_key",
    "kernel_benchmark",
]


def run_kernel(
    inputs: dict, duration_s: float, log_period_s: float, *, trunk_excitation=None
) -> KernelLog:
    """Run the compiled loop on :func:`kernel_inputs` for ``duration_s``, logging every
    ``round(log_period_s / T)`` samples (and at a stop).

    ``trunk_excitation``: ``(amplitude [motor rad], frequency [rad/s])`` replaces the trunk
    set point by ``centre + A sin(w t)`` (the initial trunk angle as centre) read at each
    sample, as the identification experiment's sinusoidal source (Caballero et al. 2004,
    sec. 7.1); the outer loop must be off (``closed_loop=False``).
    """
    check_positive("duration_s", duration_s, unit="s")
    check_positive("log_period_s", log_period_s, unit="s")
    a = inputs
    T = a["loop"][0]
    excite = excitation_tuple(a, trunk_excitation)
    steps = int(math.floor(duration_s / T + 1e-9))
    log_every = max(1, int(round(log_period_s / T)))
    log = np.empty((LOG_COLUMNS, steps // log_every + 2))
    rows, status, stop, cause, signal = run_loop(
        a["P"],
        a["S"],
        a["G"],
        a["E"],
        a["O"],
        a["n_reg"],
        a["loop"],
        a["profiles"],
        a["spline"],
        a["loads"],
        a["ankle"],
        excite,
        a["faults"],
        a["fault_noise"],
        a["X0"],
        a["trunk0"],
        a["active0"],
        steps,
        log_every,
        a["noise_std"],
        a["seed"],
        a["tipping"],
        a["guard"],
        log,
    )
    # Views of the log by signal (copies cost more than the run's Python set-up on 10 s).
    signals = {name: log[cols, :rows] for name, cols in KERNEL_SIGNALS.items()}
    return KernelLog(
        t=log[0, :rows], signals=signals, outcome=run_outcome(status, stop * T, cause, signal)
    )


def simulate_kernel(
    config: CascadeConfig, duration_s: float, *, seed: int | None = None
) -> KernelLog:
    """Run ``config`` for ``duration_s`` on the compiled loop (:func:`kernel_inputs`, then
    :func:`run_kernel` at ``config.log_period_s``).

    ``seed`` replaces ``config.noise_seed`` for the load-cell noise (numba's generator: the
    same statistics as the Drake diagram's RandomSource, not the same draws).  Load-cell
    faults run as the Drake diagram's injector; a fault response other than ``"none"`` is not
    supported (ValueError: use the Drake diagram).
    """
    if not isinstance(config, CascadeConfig):
        fail("config", "a CascadeConfig", type(config).__name__)
    check_positive("duration_s", duration_s, unit="s")
    inputs = kernel_inputs(config)
    if seed is not None:
        inputs["seed"] = int(seed)
    return run_kernel(inputs, duration_s, config.log_period_s)


def simulate_cascade_kernel(
    config: CascadeConfig, duration_s: float, *, seed: int | None = None
) -> CascadeLog:
    """:func:`simulate_kernel` as a :class:`~biped_zmp.simulation.cascade.CascadeLog`: the
    Drake diagram's signal names and shapes (``zmp``, ``true_zmp``, ``contact_valid``,
    ``state``, ``load_cell_forces``, ``motor_voltage_V``, ``sliding_variables``,
    ``trunk_motor_reference``, ``active_regulator``, ``platform_motion``, ``foot_loads``,
    ``ankle_reference``) every ``config.log_period_s`` (a whole number of 0.9 ms samples),
    and the run's outcome; what experiment metrics read from a run."""
    log = simulate_kernel(config, duration_s, seed=seed)
    return CascadeLog(t=log.t, signals=log.signals, outcome=log.outcome)


def compile_kernel() -> float:
    """Compile (or load from the numba cache) the loop with a 10 ms run; the seconds it
    took.  Called before starting worker processes, so that they load one cache instead of
    each compiling."""
    t0 = time.perf_counter()
    simulate_kernel(_e1_config(), 0.01)
    return time.perf_counter() - t0


def _e1_config(log_period_s: float = 0.0009) -> CascadeConfig:
    return CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 1.0, 5.0)], log_period_s=log_period_s)


def _cold_compile_seconds() -> float:
    """First call of the kernel in a fresh process with an empty numba cache [s]."""
    # A subprocess: the only way to time numba's compile from nothing.
    script = (
        "import time; t0 = time.perf_counter();"
        "from biped_zmp.simulation import kernel as k;"
        "k.simulate_kernel(k._e1_config(), 0.01);"
        "print(time.perf_counter() - t0)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run(
            [sys.executable, "-c", script],
            env=env,
            check=True,
            capture_output=True,
            text=True,
            cwd=Path(__file__).parents[2],
        )
    return float(out.stdout.strip().splitlines()[-1])


def kernel_benchmark(duration_s: float = 20.0, *, cold: bool = True) -> dict:
    """Real-time factor of an E1 run (1 kg at the front from 1 s to 5 s) on one core, warm.

    Returns ``duration_s``; ``setup_s`` (:func:`kernel_inputs`: the resting point and the
    regulators' discretisation, in Python); ``loop_s`` and ``real_time_factor`` (simulated
    time over ``loop_s``, the compiled loop alone); ``total_real_time_factor`` (setup
    included); ``us_per_sample``; ``first_call_s`` (this process's first call: a cache load
    when the numba cache is warm) and, with ``cold``, ``cold_compile_s``
    (:func:`_cold_compile_seconds`).
    """
    check_positive("duration_s", duration_s, unit="s")
    config = _e1_config(log_period_s=0.005)
    t0 = time.perf_counter()
    inputs = kernel_inputs(config)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_kernel(inputs, 0.01, config.log_period_s)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    log = run_kernel(inputs, duration_s, config.log_period_s)
    loop = time.perf_counter() - t0
    samples = duration_s / config.inner_loop.sample_period_s
    result = {
        "duration_s": duration_s,
        "setup_s": setup,
        "loop_s": loop,
        "real_time_factor": duration_s / loop,
        "total_real_time_factor": duration_s / (loop + setup),
        "us_per_sample": 1e6 * loop / samples,
        "first_call_s": first,
        "completed": log.outcome.completed,
    }
    if cold:
        result["cold_compile_s"] = _cold_compile_seconds()
    return result
