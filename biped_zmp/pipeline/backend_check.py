"""The cross-check of a kernel reproduction: one case per experiment also run on the Drake
diagram, its metrics compared with the kernel's under the tolerances the agreement tests
hold the kernel to (a margin within 1.5 %; a settling time where the Drake run's band edge
puts it, widened by the closed loop's ripple and one log sample of either grid)."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.runs import case_metrics, resolve_amplitude_rules, run_cases
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.model.calibrations import DEFAULT_CALIBRATION, calibrated_prototype
from biped_zmp.report.backend_check import BackendCheckRow

__all__ = [
    "MARGIN_RELATIVE_TOLERANCE",
    "ZMP_RIPPLE",
    "checked_case",
    "checked_set",
    "prefetch_drake_runs",
    "cross_check",
]

#: The kernel's margin against the diagram's, relative: the paths agree to roundoff until
#: the saturated relay loop amplifies it, and then only statistically (docs/kernel.md).
MARGIN_RELATIVE_TOLERANCE = 0.015
#: The closed loop's ripple of the measured ZMP (e1_load_steps.yaml: the band floor 0.002 is
#: about 4x it): a settling time is defined only to within it.
ZMP_RIPPLE = 0.0005
_SAMPLE_S = 0.0009


def checked_case(scenario_set):
    """The case of an experiment that is run on both backends: its shortest closed-loop
    case (the first of equal ones), so that the diagram's share stays small."""
    closed = [c for c in scenario_set.cases if "closed" in c.loops]
    return min(closed, key=lambda c: c.duration_s) if closed else None


def checked_set(picked):
    """One scenario set of the checked cases ``[(experiment name, case), ...]``, closed loop
    only (its settling band comes from the kernel's open loop; E1's sliding counterfactual
    stays on the kernel), named ``experiment__case``: the diagram's runs share one worker
    pool, and a run's cache key is its physics, not its name."""
    cases = [
        dataclasses.replace(
            c, name=f"{name}__{c.name}", open_loop_counterpart=False, sliding_counterpart=False
        )
        for name, c in picked
    ]
    return cases


def prefetch_drake_runs(names, out_dir, calibration: str = DEFAULT_CALIBRATION) -> int:
    """Run the checked case of each experiment in ``names`` on the Drake diagram into the
    run cache under ``out_dir`` (the amplitude rules resolved on the kernel, as
    ``run_experiment(..., backend="kernel")`` resolves them), so that :func:`cross_check`
    finds them there; the number of runs.  Meant for a process that is free while the
    reproduction does other work (two processes share them run by run:
    :func:`~biped_zmp.pipeline.reproduce.shared_drake_runs`)."""
    params = calibrated_prototype(calibration)
    picked, first = [], None
    for name in names:
        sset = load_scenario(name, params)
        sset, _ = resolve_amplitude_rules(sset, out_dir, None, 1, calibration, "kernel")
        case = checked_case(sset)
        if case is not None:
            picked.append((sset.name, case))
            first = first or sset
    if not picked:
        return 0
    together = dataclasses.replace(first, name="cross_check", cases=checked_set(picked))
    return len(run_cases(together, out_dir, None, 1, calibration, backend="drake"))


def _rows(name, case, kernel_metrics, drake_metrics, drake_log) -> list:
    mk, md = kernel_metrics, drake_metrics
    rows = []
    margin_k, margin_d = mk.margin, md.margin
    tol = MARGIN_RELATIVE_TOLERANCE * abs(margin_d) if margin_d is not None else None
    rows.append(
        BackendCheckRow(
            name,
            case.name,
            "closed",
            "stability margin",
            margin_k,
            margin_d,
            None if tol is None else margin_d - tol,
            None if tol is None else margin_d + tol,
            f"\u00b1{100 * MARGIN_RELATIVE_TOLERANCE:g} % of Drake",
            tol is not None and margin_k is not None and abs(margin_k - margin_d) <= tol,
        )
    )
    t, z = np.asarray(drake_log.t), np.asarray(drake_log["zmp"])[0]
    dt = max(case.log_period_s, _SAMPLE_S * math.ceil(case.log_period_s / _SAMPLE_S - 1e-9))
    for i, (ed, ek) in enumerate(zip(md.steps, mk.steps)):
        t0, t1 = ed.window_s
        zref = md.zmp_reference
        avg = ed.settling_average_s
        wide = M.settling_time(t, z, zref, ed.band + ZMP_RIPPLE, t0, t1, avg)
        narrow = M.settling_time(t, z, zref, ed.band - ZMP_RIPPLE, t0, t1, avg)
        ts = ek.settling_time_s
        if narrow is None or ts is None or wide is None:
            # Near "never settles": both must agree at the wide edge.
            low = high = None
            passed = (ts is None) <= (wide is None or narrow is None)
            text = "both settle, or neither, at the band \u00b1 ripple"
        else:
            low, high = wide - dt, narrow + dt
            passed = low - 1e-9 <= ts <= high + 1e-9
            text = (
                f"[{low:.3f}, {high:.3f}] s (band \u00b1 {ZMP_RIPPLE:g}, \u00b1 {dt * 1e3:.1f} ms)"
            )
        rows.append(
            BackendCheckRow(
                name,
                case.name,
                "closed",
                f"settling time, event {i + 1} ({ed.label}) [s]",
                ts,
                ed.settling_time_s,
                low,
                high,
                text,
                bool(passed),
            )
        )
    return rows


def cross_check(results, out_dir=None, progress=None, jobs: int = 1, calibration=None) -> dict:
    """Run :func:`checked_case` of each kernel :class:`ExperimentResult` in ``results`` on the
    Drake diagram (cached under ``out_dir`` as any run) and compare; the JSON-able section
    ``{"backend", "rows", "wall_s"}`` (rows: :class:`BackendCheckRow` dicts)."""
    t0 = time.perf_counter()
    picked = []
    for result in results:
        case = checked_case(result.scenario_set)
        if case is not None:
            picked.append((result, case))
    if not picked:
        return {"backend": "kernel", "rows": [], "wall_s": 0.0}
    cases = checked_set([(r.name, c) for r, c in picked])
    together = dataclasses.replace(picked[0][0].scenario_set, name="cross_check", cases=cases)
    kwargs = {} if calibration is None else {"calibration": calibration}
    drake = run_cases(together, out_dir, progress, jobs, backend="drake", **kwargs)
    rows = []
    for (result, case), renamed in zip(picked, cases):
        kernel_runs = {loop: result.runs[(case.name, loop)] for loop in case.loops}
        both = dict(kernel_runs, closed=drake[(renamed.name, "closed")])
        md = case_metrics(case, both).closed
        mk = result.metrics[case.name].closed
        rows += _rows(result.name, case, mk, md, drake[(renamed.name, "closed")].log)
    return {
        "backend": "kernel",
        "rows": [r.to_dict() for r in rows],
        "wall_s": time.perf_counter() - t0,
    }
