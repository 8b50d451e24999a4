"""A campaign task's runs on the compiled loop, one after another in this process: each run's
configuration from the scenario's (:func:`~biped_zmp.experiments.campaign_setup.
campaign_config`), its log written into one buffer the process keeps (a fresh 2.8 MB log
per 10 s run costs its allocation and its cold pages), its metrics compiled over that log
(:func:`~biped_zmp.experiments.campaign_metrics.log_metrics`) or by their Python reference
(:func:`~biped_zmp.experiments.campaign_metrics.run_metrics`, where the campaign did not
compile them: :mod:`biped_zmp.experiments.campaign_compile`).  A run's record is the one
``simulate_kernel`` and ``run_metrics`` give (``tests/test_campaign_batch.py``)."""

from __future__ import annotations

import math
import time

import numpy as np

from biped_zmp.experiments.campaign_compile import compiled_metrics_loaded
from biped_zmp.experiments.campaign_metrics import log_metrics, run_metrics
from biped_zmp.experiments.campaign_results import run_record
from biped_zmp.experiments.campaign_setup import campaign_config, error_outcome
from biped_zmp.simulation.kernel import kernel_inputs
from biped_zmp.simulation.kernel_batch import run_into
from biped_zmp.simulation.kernel_log import KERNEL_SIGNALS, LOG_COLUMNS, run_outcome

__all__ = ["kernel_records"]

_BUFFER: list = []
_ZMP = KERNEL_SIGNALS["zmp"].start
_TRUE_ZMP = KERNEL_SIGNALS["true_zmp"].start
_TRUNK_SET_POINT = KERNEL_SIGNALS["trunk_motor_reference"].start


def _log_buffer(samples: int) -> np.ndarray:
    """The process's log of at least ``samples`` rows (the loop writes only the rows it
    returns, and a run's metrics are read before the next run starts)."""
    if not _BUFFER or _BUFFER[0].shape[1] < samples:
        _BUFFER[:] = [np.empty((LOG_COLUMNS, samples))]
    return _BUFFER[0]


def _run(inputs: dict, duration_s: float, log_period_s: float):
    """``run_kernel``'s run into the process's log: ``(log, rows, outcome)``."""
    T = inputs["loop"][0]
    steps = int(math.floor(duration_s / T + 1e-9))
    log_every = max(1, int(round(log_period_s / T)))
    log = _log_buffer(steps // log_every + 2)
    rows, status, stop, cause, signal = run_into(inputs, steps, log_every, log)
    return log, rows, run_outcome(status, stop * T, cause, signal)


def kernel_records(
    spec, scenario_name, scenario, info, samples, duration_s, limits, compiled_metrics=True
) -> list:
    """The run records of ``samples`` on ``scenario`` for ``duration_s`` (the Drake path's
    configuration: noise, the tipping monitor at ``spec.zmp_limit``, the scenario's log
    period); a run whose set-up fails gets an error record.  ``compiled_metrics``: the
    metrics by :func:`log_metrics`; else by ``run_metrics`` (the same numbers) until a
    compile beside the workers has stored the compiled ones."""
    records = []
    for s in samples:
        compiled = compiled_metrics or compiled_metrics_loaded()
        metrics = log_metrics if compiled else run_metrics
        t0 = time.perf_counter()
        try:
            cfg = campaign_config(spec, scenario, s, batch=False)
            with np.errstate(all="ignore"):
                log, rows, outcome = _run(kernel_inputs(cfg), duration_s, cfg.log_period_s)
        except (ValueError, RuntimeError) as error:
            outcome = error_outcome(f"run failed: {error}")
            wall = time.perf_counter() - t0
            records.append(run_record(scenario_name, s, "kernel", outcome, {}, wall, str(error)))
            continue
        m = metrics(
            spec,
            info,
            log[0, :rows],
            log[_ZMP, :rows],
            log[_TRUE_ZMP, :rows],
            log[_TRUNK_SET_POINT, :rows],
            cfg.zmp_reference,
            limits,
            outcome,
        )
        wall = time.perf_counter() - t0
        records.append(run_record(scenario_name, s, "kernel", outcome, m, wall))
    return records
