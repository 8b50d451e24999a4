"""Monte Carlo campaigns over the true prototype: sampled prototypes
(:mod:`biped_zmp.experiments.campaign_sampling`) run on the chosen scenarios with the paper's
controller, which never sees the sample; per-run metrics appended to a results file
(:mod:`biped_zmp.experiments.campaign_results`) as each task returns; the summary in
:mod:`biped_zmp.experiments.campaign_summary`.

Tasks run on any ``concurrent.futures.Executor``: a local ``ProcessPoolExecutor`` (the
default), a Dask cluster (``dask.distributed.Client(...).get_executor()``) or
:class:`InlineExecutor` (this process, in order).  Each task runs a fixed chunk of sample ids
on the compiled loop (:mod:`biped_zmp.simulation.kernel`, the default: sensor noise, the
tipping monitor stops the run) or on the batched path
(:class:`biped_zmp.simulation.batch.BatchCascade`; falls found on its logged true ZMP), or
one sample on the Drake path.  The paths, the resume rules and the metrics are described in
``docs/faults_and_campaigns.md``.

The public names of the sampling and summary modules are importable from here too.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import gc
import time
import warnings
from pathlib import Path

import numpy as np

from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.campaign_results import (
    RESULTS_FORMAT_VERSION,
    append_records,
    read_results,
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
from biped_zmp.experiments.campaign_summary import small_gain_prediction, summarize, trunk_zmp_model
from biped_zmp.experiments.run_metrics import SETTLING_AVERAGE_S
from biped_zmp.experiments.scenarios import outer_loop_params, scenario_events, scenario_to_config
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.batch import BatchCascade
from biped_zmp.simulation.cascade import build_cascade_diagram
from biped_zmp.simulation.kernel import compile_kernel, simulate_kernel
from biped_zmp.simulation.monitors import RunOutcome, TippingParams
from biped_zmp.util.jsonio import to_jsonable
from biped_zmp.util.validation import check_int, fail

__all__ = [
    "BATCH_LOG_PERIOD_S",
    "InlineExecutor",
    "campaign_config",
    "run_metrics",
    "run_chunk",
    "run_campaign",
    # re-exported from campaign_sampling, campaign_results and campaign_summary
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

#: Log period of the batched path [s]: one inner-loop sample, so that the post-hoc tipping
#: instant has the Drake witness' resolution on the default fixed-step path.
BATCH_LOG_PERIOD_S = 0.9e-3


# ------------------------------------------------------------------------------------------
# Configurations and metrics of one run.
# ------------------------------------------------------------------------------------------
# The nominal outer loop by K_FF, and the scenarios by name, built once per process: a task
# of 25 runs on the kernel otherwise spends a fifth of its time rebuilding them.
_OUTER_LOOPS: dict = {}
_SCENARIOS: dict = {}


def _nominal_outer_loop(scenario):
    # The controller's travel limits come from the nominal prototype (it never reads the
    # sample), the same for every copy of a batch.
    key = repr(scenario.k_ff)
    if key not in _OUTER_LOOPS:
        _OUTER_LOOPS[key] = outer_loop_params(PrototypeParams(), scenario.k_ff)
    return _OUTER_LOOPS[key]


def _scenario(spec: CampaignSpec, name: str):
    """The scenario of a task, parsed once per campaign and process."""
    key = (spec.fingerprint, name)
    if key not in _SCENARIOS:
        if len(_SCENARIOS) > 16:
            _SCENARIOS.clear()
        _SCENARIOS[key] = resolve_scenario(name)[1]
    return _SCENARIOS[key]


def campaign_config(spec: CampaignSpec, scenario, sample: Sample, *, batch: bool):
    """The closed-loop :class:`~biped_zmp.simulation.cascade.CascadeConfig` of one run.

    On the batched path (``batch``) the log period is one inner-loop sample and there is no
    sensor noise; on the Drake path the tipping monitor stops at ``spec.zmp_limit``."""
    cfg = scenario_to_config(scenario, closed_loop=True, params=sample.prototype)
    changes = {
        "outer_loop": _nominal_outer_loop(scenario),
        "force_noise_std_N": float(sample.force_noise_std_N),
        "noise_seed": int(sample.noise_seed),
    }
    if batch:
        changes["log_period_s"] = BATCH_LOG_PERIOD_S
        changes["force_noise_std_N"] = 0.0
    else:
        changes["tipping"] = TippingParams(zmp_limit=spec.zmp_limit)
    return dataclasses.replace(cfg, **changes)


def _scenario_info(scenario, duration_s: float) -> dict:
    events = [e["time_s"] for e in scenario_events(scenario)]
    d = scenario.disturbances
    freq = None
    if d.platform_sinusoids:
        freq = d.platform_sinusoids[0].frequency_hz
    elif d.ankle_sinusoid is not None:
        freq = d.ankle_sinusoid.frequency_hz
    t_event = events[0] if events else 0.0
    later = [e for e in events if e > t_event + 1e-9]
    m = scenario.metrics
    return {
        "t_event": t_event,
        "t_next": later[0] if later else None,
        "period_s": None if freq is None else 1.0 / freq,
        "analysis_start": m.analysis_start_s if m.analysis_start_s is not None else t_event,
        "analysis_end": m.analysis_end_s,
        "duration_s": duration_s,
    }


def run_metrics(
    spec: CampaignSpec, info: dict, t, zmp, true_zmp, trunk_pos, ref: float, trunk_limits, outcome
) -> dict:
    """Metrics of one run on the samples up to ``outcome.time_s``
    (``docs/faults_and_campaigns.md``); settling times into ``spec.settling_band``, which the
    record states."""
    t = np.asarray(t, float)
    keep = t <= outcome.time_s + 1e-12 if not outcome.completed else np.ones(t.size, bool)
    t, zmp, true_zmp, trunk_pos = t[keep], zmp[keep], true_zmp[keep], trunk_pos[keep]
    out = {
        "fell": outcome.tipped,
        "numerical_failure": outcome.status == "numerical_failure",
        "stable": False,
        "settling_time_s": None,
        "margin": None,
        "true_margin": None,
        "final_abs_error": None,
        "trunk_at_limit_s": None,
        "settling_band": spec.settling_band,
    }
    if t.size < 2:
        return out
    finite = bool(
        np.all(np.isfinite(zmp))
        and np.all(np.isfinite(true_zmp))
        and np.all(np.isfinite(trunk_pos))
    )
    if not finite:
        out["numerical_failure"] = True
        return out
    a0 = info["analysis_start"]
    a1 = info["analysis_end"]
    if (a1 is not None and a1 <= t[0]) or a0 > t[-1]:
        a0, a1 = None, None
    out["margin"] = M.stability_margin(t, zmp, ref, a0, a1)
    out["true_margin"] = M.stability_margin(t, true_zmp, ref, a0, a1)
    out["final_abs_error"] = float(abs(zmp[-1] - ref))
    t_ev, t_next = info["t_event"], info["t_next"]
    if info["period_s"] is not None:
        y = M.running_mean(t, zmp, info["period_s"])
        start = t_ev + info["period_s"]
        m = np.isfinite(y)
        if np.any(m & (t >= start)):
            out["settling_time_s"] = _shift(
                M.settling_time(t[m], y[m], ref, spec.settling_band, start, t_next), start - t_ev
            )
    elif t[-1] > t_ev:
        # The experiments' definition: on the ZMP averaged over the chatter (run_metrics).
        out["settling_time_s"] = M.settling_time(
            t, zmp, ref, spec.settling_band, t_ev, t_next, SETTLING_AVERAGE_S
        )
    w = spec.stability_window_s
    lo, hi = trunk_limits
    last = t >= t[-1] - w
    prev = (t >= t[-1] - 2 * w) & ~last
    peak_last = float(np.max(np.abs(zmp[last] - ref)))
    peak_prev = float(np.max(np.abs(zmp[prev] - ref))) if prev.any() else peak_last
    pinned = M.time_at_limits(t[last], trunk_pos[last], lo, hi, tol=1.0)
    out["trunk_at_limit_s"] = pinned
    out["stable"] = bool(
        outcome.completed
        and peak_last < spec.stability_bound
        and peak_last <= 1.5 * peak_prev + 0.01
        and pinned <= 0.5 * w
    )
    return out


def _shift(value, offset):
    return None if value is None else float(value + offset)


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


def _record(scenario_name, sample, path, outcome, metrics, wall_s, error=None):
    return {
        "type": "run",
        "scenario": scenario_name,
        "sample_id": int(sample.sample_id),
        "path": path,
        "factors": sample.factors,
        "outcome": outcome.to_dict(),
        "metrics": metrics,
        "error": error,
        "wall_s": round(float(wall_s), 3),
    }


def _error_outcome(message):
    return RunOutcome("numerical_failure", 0.0, message, "error", "")


def run_chunk(spec: CampaignSpec, scenario_name: str, sample_ids) -> list:
    """Run one task: the given samples on one scenario.  Returns JSON-able run records.

    Picklable (a module-level function of picklable arguments): what the executors run.
    """
    scenario = _scenario(spec, scenario_name)
    duration = spec.duration_s if spec.duration_s is not None else scenario.duration_s
    info = _scenario_info(scenario, duration)
    samples = sample_prototypes(spec, sample_ids)
    # The batched path has no sensor noise: noisy samples run on the Drake path.
    use_batch = spec.path == "batch"
    records = []
    outer = _nominal_outer_loop(scenario)
    limits = (outer.trunk_min_motor_rad, outer.trunk_max_motor_rad)
    if spec.path in ("auto", "kernel"):
        # The Drake path's configuration (noise, the tipping monitor at zmp_limit, the
        # scenario's log period) on the compiled loop: the same outcome record.
        for s in samples:
            t0 = time.perf_counter()
            try:
                cfg = campaign_config(spec, scenario, s, batch=False)
                with np.errstate(all="ignore"):
                    log = simulate_kernel(cfg, duration)
            except (ValueError, RuntimeError) as error:
                records.append(
                    _record(
                        scenario_name,
                        s,
                        "kernel",
                        _error_outcome(f"run failed: {error}"),
                        {},
                        time.perf_counter() - t0,
                        str(error),
                    )
                )
                continue
            m = run_metrics(
                spec,
                info,
                log.t,
                log.zmp,
                log.true_zmp,
                log.trunk_reference[0],
                cfg.zmp_reference,
                limits,
                log.outcome,
            )
            records.append(
                _record(scenario_name, s, "kernel", log.outcome, m, time.perf_counter() - t0)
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
                    _record(
                        scenario_name,
                        s,
                        "batch",
                        _error_outcome(f"invalid sample: {error}"),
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
                records.append(_record(scenario_name, s, "batch", outcome, m, wall))
    else:
        for s in samples:
            t0 = time.perf_counter()
            try:
                cfg = campaign_config(spec, scenario, s, batch=False)
                log = build_cascade_diagram(cfg).simulate(duration)
            except (ValueError, RuntimeError) as error:
                records.append(
                    _record(
                        scenario_name,
                        s,
                        "drake",
                        _error_outcome(f"run failed: {error}"),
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
                _record(scenario_name, s, "drake", log.outcome, m, time.perf_counter() - t0)
            )
    records.sort(key=lambda r: r["sample_id"])
    return [to_jsonable(r) for r in records]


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


def _worker_start() -> None:
    """A pool worker's start: what it inherited (the package, Drake, numpy: some 200,000
    objects) moves out of the cyclic garbage collector's reach.  A full collection over them
    came every hundred runs or so and cost about 1 ms per 10 s run; the runs' own garbage is
    still collected."""
    gc.freeze()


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
    if tasks and spec.path in ("auto", "kernel") and not isinstance(executor, InlineExecutor):
        # Compiled (or loaded) once here, before the workers start: they load its cache
        # instead of each compiling.
        compile_kernel()
    if own:
        executor = cf.ProcessPoolExecutor(max_workers=max_workers, initializer=_worker_start)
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
            futures = [executor.submit(run_chunk, spec, scen, ids) for scen, ids in tasks]
            for future in cf.as_completed(futures):
                records = [
                    r for r in future.result() if (r["scenario"], r["sample_id"]) not in done
                ]
                append_records(fh, records)
                done.update((r["scenario"], r["sample_id"]) for r in records)
                n_run += len(records)
                if progress is not None:
                    progress(len(done), n_total, records)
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
