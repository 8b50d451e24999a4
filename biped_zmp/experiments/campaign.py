"""Monte Carlo campaigns over the true prototype: sampled prototypes
(:mod:`biped_zmp.experiments.campaign_sampling`) run on the chosen scenarios with the paper's
controller, which never sees the sample; per-run metrics appended to a results file
(:mod:`biped_zmp.experiments.campaign_results`) as each task returns; the summary in
:mod:`biped_zmp.experiments.campaign_summary`.

Tasks run on any ``concurrent.futures.Executor``: a local ``ProcessPoolExecutor`` (the
default), a Dask cluster (``dask.distributed.Client(...).get_executor()``) or
:class:`InlineExecutor` (this process, in order).  Each task runs a fixed chunk of sample ids
on the compiled loop (:mod:`biped_zmp.experiments.campaign_kernel`, the default: sensor
noise, the tipping monitor stops the run) or on the batched path
(:class:`biped_zmp.simulation.batch.BatchCascade`; falls found on its logged true ZMP), or
one sample on the Drake path, and hands back its records with their results-file lines
encoded, so that the process writing the file only writes.  The paths, the resume rules and
the metrics are described in ``docs/faults_and_campaigns.md``.

The public names of the set-up, metrics, sampling and summary modules are importable from
here too.
"""

from __future__ import annotations

import concurrent.futures as cf
import gc
import multiprocessing
import time
import warnings
from pathlib import Path

import numpy as np

from biped_zmp.experiments.campaign_compile import (
    CACHED,
    TO_COMPILE,
    compile_beside,
    metrics_route,
    watch_compiled_metrics,
)
from biped_zmp.experiments.campaign_kernel import kernel_records
from biped_zmp.experiments.campaign_metrics import run_metrics
from biped_zmp.experiments.campaign_results import (
    RESULTS_FORMAT_VERSION,
    append_lines,
    append_records,
    jsonable_line,
    read_results,
    run_record,
)
from biped_zmp.experiments.campaign_sampling import (
    CAMPAIGN_PATHS,
    SCENARIO_ALIASES,
    CampaignSpec,
    ParameterRanges,
    Sample,
    expand_scenarios,
    resolve_scenario,
    sample_prototypes,
)
from biped_zmp.experiments.campaign_setup import (
    BATCH_LOG_PERIOD_S,
    campaign_config,
    error_outcome,
    nominal_outer_loop,
    scenario_info,
    task_scenario,
)
from biped_zmp.experiments.campaign_summary import small_gain_prediction, summarize, trunk_zmp_model
from biped_zmp.simulation.batch import BatchCascade
from biped_zmp.simulation.cascade import build_cascade_diagram
from biped_zmp.simulation.monitors import RunOutcome
from biped_zmp.util.jsonio import to_jsonable
from biped_zmp.util.validation import check_int, fail

__all__ = [
    "BATCH_LOG_PERIOD_S",
    "InlineExecutor",
    "campaign_config",
    "run_metrics",
    "run_chunk",
    "run_campaign",
    # re-exported from campaign_setup, campaign_metrics, campaign_sampling, campaign_results
    # and campaign_summary
    "SCENARIO_ALIASES",
    "CAMPAIGN_PATHS",
    "ParameterRanges",
    "CampaignSpec",
    "Sample",
    "sample_prototypes",
    "resolve_scenario",
    "expand_scenarios",
    "read_results",
    "summarize",
    "trunk_zmp_model",
    "small_gain_prediction",
]


# ------------------------------------------------------------------------------------------
# Running one task.
# ------------------------------------------------------------------------------------------
def _post_hoc_outcome(t, true_zmp, signals, zmp_limit: float):
    """Outcome of a batched copy from its logs (first |true zmp| >= limit, first non-finite)."""
    bad = np.zeros(t.size, bool)
    for s in signals:
        bad |= ~np.all(np.isfinite(s.reshape(-1, t.size)), axis=0)
    tip = np.abs(np.where(np.isfinite(true_zmp), true_zmp, 0.0)) >= zmp_limit
    i_bad = int(np.argmax(bad)) if bad.any() else None
    i_tip = int(np.argmax(tip)) if tip.any() else None
    if i_bad is not None and (i_tip is None or i_bad <= i_tip):
        return RunOutcome(
            "numerical_failure",
            float(t[i_bad]),
            f"numerical failure: non-finite value in the batched copy's logs at "
            f"t = {t[i_bad]:.6f} s",
            "non_finite",
            "batch",
        )
    if i_tip is not None:
        z = float(true_zmp[i_tip])
        cause = "toe_edge" if z > 0 else "heel_edge"
        return RunOutcome(
            "tipped",
            float(t[i_tip]),
            f"tipped: {cause}: the true ZMP reached the "
            f"{'toe' if z > 0 else 'heel'} edge (zmp = {z:.4f}) at "
            f"t = {t[i_tip]:.6f} s (batched path, logged samples)",
            cause,
            "batch",
        )
    return RunOutcome("completed", float(t[-1]))


def run_chunk(
    spec: CampaignSpec, scenario_name: str, sample_ids, compiled_metrics: bool = True
) -> list:
    """Run one task: the given samples on one scenario.  Returns JSON-able run records.
    ``compiled_metrics``: a kernel run's metrics by the compiled loop (else by its Python
    reference, the same numbers: :mod:`biped_zmp.experiments.campaign_compile`)."""
    scenario = task_scenario(spec, scenario_name)
    duration = spec.duration_s if spec.duration_s is not None else scenario.duration_s
    info = scenario_info(scenario, duration)
    samples = sample_prototypes(spec, sample_ids)
    # The batched path has no sensor noise: noisy samples run on the Drake path.
    use_batch = spec.path == "batch"
    records = []
    outer = nominal_outer_loop(scenario)
    limits = (outer.trunk_min_motor_rad, outer.trunk_max_motor_rad)
    if spec.path in ("auto", "kernel"):
        # The Drake path's configuration (noise, the tipping monitor at zmp_limit, the
        # scenario's log period) on the compiled loop: the same outcome record.
        records = kernel_records(
            spec, scenario_name, scenario, info, samples, duration, limits, compiled_metrics
        )
    elif use_batch:
        t0 = time.perf_counter()
        configs, ok = [], []
        for s in samples:
            try:
                configs.append(campaign_config(spec, scenario, s, batch=True))
                ok.append(s)
            except (ValueError, RuntimeError) as error:
                records.append(
                    run_record(
                        scenario_name,
                        s,
                        "batch",
                        error_outcome(f"invalid sample: {error}"),
                        {},
                        0.0,
                        str(error),
                    )
                )
        if configs:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                log = BatchCascade(configs).simulate(duration)
            wall = (time.perf_counter() - t0) / len(configs)
            for i, (s, cfg) in enumerate(zip(ok, configs)):
                zmp = log["zmp"][i, 0]
                true = log["true_zmp"][i, 0]
                trunk = log["trunk_motor_reference"][i, 0]
                outcome = _post_hoc_outcome(
                    log.t,
                    true,
                    [log["state"][i], zmp, trunk, log["motor_voltage_V"][i]],
                    spec.zmp_limit,
                )
                m = run_metrics(
                    spec, info, log.t, zmp, true, trunk, cfg.zmp_reference, limits, outcome
                )
                records.append(run_record(scenario_name, s, "batch", outcome, m, wall))
    else:
        for s in samples:
            t0 = time.perf_counter()
            try:
                cfg = campaign_config(spec, scenario, s, batch=False)
                log = build_cascade_diagram(cfg).simulate(duration)
            except (ValueError, RuntimeError) as error:
                records.append(
                    run_record(
                        scenario_name,
                        s,
                        "drake",
                        error_outcome(f"run failed: {error}"),
                        {},
                        time.perf_counter() - t0,
                        str(error),
                    )
                )
                continue
            zmp, true, trunk = log["zmp"][0], log["true_zmp"][0], log["trunk_motor_reference"][0]
            m = run_metrics(
                spec, info, log.t, zmp, true, trunk, cfg.zmp_reference, limits, log.outcome
            )
            records.append(
                run_record(scenario_name, s, "drake", log.outcome, m, time.perf_counter() - t0)
            )
    records.sort(key=lambda r: r["sample_id"])
    return [to_jsonable(r) for r in records]


def _encoded_chunk(spec: CampaignSpec, scenario_name: str, sample_ids, compiled_metrics: bool):
    """What the executors run (a module-level function of picklable arguments): the task's
    records, each with its results-file line.  A worker encodes its own lines: in the process
    that writes the file they took about 0.3 ms per run, on a core the workers need."""
    records = run_chunk(spec, scenario_name, sample_ids, compiled_metrics)
    return [(r, jsonable_line(r)) for r in records]


# ------------------------------------------------------------------------------------------
# Executors and the campaign.
# ------------------------------------------------------------------------------------------
class InlineExecutor(cf.Executor):
    """Runs each task at ``submit`` in this process (an Executor for debugging, tests and
    ``--workers 1``)."""

    def submit(self, fn, /, *args, **kwargs):
        future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:  # noqa: BLE001 - delivered through the future
            future.set_exception(error)
        return future


def _worker_start(metrics_compiled=None) -> None:
    """A pool worker's start: what it inherited (the package, Drake, numpy: some 200,000
    objects) moves out of the cyclic garbage collector's reach.  A full collection over them
    came every hundred runs or so and cost about 1 ms per 10 s run; the runs' own garbage is
    still collected.  ``metrics_compiled``: the event set once the metrics' compile beside
    the workers is done (:mod:`biped_zmp.experiments.campaign_compile`)."""
    gc.freeze()
    if metrics_compiled is not None:
        watch_compiled_metrics(metrics_compiled)


def _tasks(spec: CampaignSpec, done: set) -> list:
    """``(scenario, sample ids)`` still to run.  Kernel and batched chunks are fixed id ranges
    (a resumed chunk reruns with the same copies; runs already in the file are not appended
    again); Drake-path runs are independent, one task each, so each is appended as soon as it
    finishes."""
    drake_ids = set(range(spec.n_samples)) if spec.path == "drake" else set()
    tasks = []
    for scen in spec.scenarios:
        for lo in range(0, spec.n_samples, spec.chunk_size):
            ids = list(range(lo, min(lo + spec.chunk_size, spec.n_samples)))
            if all(i in drake_ids for i in ids):
                tasks.extend((scen, [i]) for i in ids if (scen, i) not in done)
            elif any((scen, i) not in done for i in ids):
                tasks.append((scen, ids))
    return tasks


def run_campaign(
    spec: CampaignSpec,
    results_path,
    executor=None,
    *,
    max_workers: int | None = None,
    progress=None,
) -> dict:
    """Run (or resume) a campaign, appending each finished run to ``results_path``.

    Parameters
    ----------
    spec : CampaignSpec
    results_path : path-like
        JSON-lines results file (created with its header; resumed if it exists).
    executor : concurrent.futures.Executor, optional
        Where tasks run.  None: a ``ProcessPoolExecutor(max_workers)`` made and shut down
        here.  A Dask cluster: ``distributed.Client(...).get_executor()``.
    max_workers : int, optional
        For the default pool (default: the machine's cores).
    progress : callable, optional
        Called as ``progress(n_done, n_total, records)`` after each task.

    Returns
    -------
    dict
        ``{"results_path", "n_total", "n_before", "n_run", "n_done"}``.
    """
    if not isinstance(spec, CampaignSpec):
        fail("spec", "a CampaignSpec", type(spec).__name__)
    if max_workers is not None:
        check_int("max_workers", max_workers, 1, allowed="an integer >= 1 or None")
    if (
        executor is not None
        and not isinstance(executor, cf.Executor)
        and not hasattr(executor, "submit")
    ):
        fail("executor", "a concurrent.futures.Executor or None", executor)
    for name in spec.scenarios:  # fail early (here, not in a worker) on a bad name
        resolve_scenario(name)
    path = Path(results_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header, runs = read_results(path, repair=True)
    if header is not None and header.get("fingerprint") != spec.fingerprint:
        raise ValueError(
            f"results file {str(path)!r} belongs to another campaign (spec "
            f"fingerprint {header.get('fingerprint')} != {spec.fingerprint}); "
            "allowed range: the same spec, or a new file"
        )
    if header is None and runs:
        raise ValueError(
            f"results file {str(path)!r} has runs but no campaign header; "
            "allowed range: a file written by run_campaign"
        )
    n_total = spec.n_samples * len(spec.scenarios)
    wanted = {(s, i) for s in spec.scenarios for i in range(spec.n_samples)}
    done = {k for k in runs if k in wanted}
    n_before = len(done)
    tasks = _tasks(spec, done)
    own = executor is None and tasks
    route = CACHED
    if tasks and spec.path in ("auto", "kernel"):
        route = metrics_route(
            sum(len(ids) for _, ids in tasks),
            in_process=isinstance(executor, InlineExecutor),
            beside=bool(own),  # only this process's own workers can watch its compile
        )
    metrics_compiled = multiprocessing.Event() if route == TO_COMPILE else None
    if own:
        executor = cf.ProcessPoolExecutor(
            max_workers=max_workers, initializer=_worker_start, initargs=(metrics_compiled,)
        )
    compiler = None
    n_run = 0
    try:
        with open(path, "a", encoding="utf-8") as fh:
            if header is None:
                append_records(
                    fh,
                    [
                        {
                            "type": "campaign",
                            "version": RESULTS_FORMAT_VERSION,
                            "fingerprint": spec.fingerprint,
                            "spec": spec.to_dict(),
                            "created_unix_s": round(time.time(), 3),
                        }
                    ],
                )
            futures = [
                executor.submit(_encoded_chunk, spec, scen, ids, route == CACHED)
                for scen, ids in tasks
            ]
            if metrics_compiled is not None:  # the workers are forked: compile beside them
                compiler = compile_beside(metrics_compiled)
            for future in cf.as_completed(futures):
                new = [
                    (r, line)
                    for r, line in future.result()
                    if (r["scenario"], r["sample_id"]) not in done
                ]
                records = [r for r, _ in new]
                append_lines(fh, [line for _, line in new])
                done.update((r["scenario"], r["sample_id"]) for r in records)
                n_run += len(records)
                if progress is not None:
                    progress(len(done), n_total, records)
        if compiler is not None:
            compiler.join()  # nothing left running once the campaign returns
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    return {
        "results_path": str(path),
        "n_total": n_total,
        "n_before": n_before,
        "n_run": n_run,
        "n_done": len(done),
    }
