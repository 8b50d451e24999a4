"""``biped-zmp simulate``: one experiment end to end, its runs, figures, claims and metrics.

Also the controller files ``simulate --controller FILE`` reads and ``synthesize`` writes
(:func:`read_controller`, :func:`write_controller`), and the one wording of a settling time
every printout uses (:func:`settling_text`).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import control as ct
import numpy as np
import yaml

from biped_zmp.controllers.discrete_regulator import discretize_regulator
from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.design.hinf import unscaled_controller
from biped_zmp.experiments.bumpless import compare_transfers, scenario_case_config
from biped_zmp.experiments.results import ExperimentSummary, to_json
from biped_zmp.experiments.runs import (
    ExperimentResult,
    case_metrics,
    run_cases,
    run_experiment,
)
from biped_zmp.experiments.scenarios import ScenarioSet, load_scenario
from biped_zmp.model.calibrations import DEFAULT_CALIBRATION
from biped_zmp.report.bumpless_figures import bumpless_figure
from biped_zmp.report.experiment_figures import plot_experiment
from biped_zmp.util.jsonio import write_json
from biped_zmp.util.validation import fail
from biped_zmp.util.yaml_files import parse_yaml

__all__ = [
    "experiment_figures",
    "CONTROLLER_FORMS",
    "run_and_report",
    "settling_text",
    "format_band",
    "event_lines",
    "claim_lines",
    "read_controller",
    "write_controller",
]

#: ``form`` of a controller file: ``unscaled`` maps the ZMP error [normalised ZMP, measured
#: minus reference] to the trunk position set point [motor rad], as the cascade runs it;
#: ``scaled`` is a design on the scaled plant G_Pe as eqs. 15-16 are printed (Caballero et
#: al. 2004, sec. 7, eq. 11), multiplied by Du/De when read.
CONTROLLER_FORMS = ("unscaled", "scaled")


# ------------------------------------------------------------------------------------------
# Settling times, always with their band.
# ------------------------------------------------------------------------------------------
def format_band(band: float) -> str:
    """A settling band as printed: two significant digits (``0.02``, ``0.0029``)."""
    return f"{band:.2g}"


def settling_text(
    settling_time_s,
    band: float,
    *,
    window_end_s: float | None = None,
    final_deviation: float | None = None,
) -> str:
    """``'settling into +-0.02 of the reference: 0.92 s'``, the one wording of a settling time.

    ``settling_time_s`` is :func:`biped_zmp.experiments.metrics.settling_time`'s value (time
    from the event into the band for good); None (still outside at the end of the window)
    reads ``not settled by t = <window_end_s> s`` (the end of the window, absolute time) with
    the deviation left there.
    """
    head = f"settling into +-{format_band(band)} of the reference: "
    if settling_time_s is not None:
        return head + f"{settling_time_s:.2f} s"
    text = head + "not settled"
    if window_end_s is not None:
        text += f" by t = {window_end_s:.2f} s"
    if final_deviation is not None:
        text += f" ({final_deviation:+.4f} from it at the end)"
    return text


def event_lines(summary: ExperimentSummary) -> list[str]:
    """Per case and loop: the peak deviation, each step event's settling (band stated), the
    mean and amplitude for a periodic disturbance, and the limits the run hit."""
    lines = []
    for case, cm in summary.cases.items():
        for loop, m in cm.loops.items():
            a0, a1 = m.analysis_window_s
            lines.append(
                f"{case} / {loop} loop: peak |ZMP - reference| {m.margin:.4f} over "
                f"{a0:.2f}-{a1:.2f} s"
            )
            for ev in m.events:
                if ev.periodic:
                    lines.append(
                        f"    {ev.time_s:6.2f} s  {ev.label}: periodic, no settling time; mean "
                        f"ZMP - reference {m.mean_deviation:+.4f}, amplitude {m.amplitude:.4f}"
                    )
                    continue
                lines.append(
                    f"    {ev.time_s:6.2f} s  {ev.label}: "
                    + settling_text(
                        ev.settling_time_s,
                        ev.band,
                        window_end_s=ev.window_s[1],
                        final_deviation=ev.final_deviation,
                    )
                )
            hit = m.limits.named()
            if hit:
                lines.append("    limits hit: " + "; ".join(hit))
    return lines


def claim_lines(claims) -> list[str]:
    """``[PASS] E2.settling: <values>`` and, for a claim that does not pass, its reason."""
    lines = []
    for c in claims:
        tag = f" ({c.rescaled.split(':')[0]})" if c.rescaled else ""
        lines.append(f"[{c.verdict.upper()}] {c.id}{tag}: {c.summary}")
        if c.reason:
            lines.append(f"    {c.reason}")
    return lines


# ------------------------------------------------------------------------------------------
# Controller files.
# ------------------------------------------------------------------------------------------
def _matrix(label: str, key: str, value, rows=None, cols=None) -> np.ndarray:
    try:
        m = np.atleast_2d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        fail(f"{label}: {key}", "a matrix of numbers (list of rows)", value)
    if (
        m.ndim != 2
        or not np.all(np.isfinite(m))
        or (rows is not None and m.shape[0] != rows)
        or (cols is not None and m.shape[1] != cols)
    ):
        fail(f"{label}: {key}", f"a finite {rows or 'n'} x {cols or 'n'} matrix", value)
    return m


def _refuse_repeated_keys(pairs) -> dict:
    keys = [k for k, _ in pairs]
    repeated = sorted({k for k in keys if keys.count(k) > 1})
    if repeated:
        raise ValueError(f"key {repeated[0]!r} is given twice in one object (keep one)")
    return dict(pairs)


def read_controller(path) -> ct.StateSpace:
    """A SISO continuous controller from a JSON or YAML file, as the cascade runs it.

    The file holds either ``num`` and ``den`` (coefficients in descending powers of s) or
    ``A``, ``B``, ``C``, ``D`` (state space), and optionally ``form`` (one of
    :data:`CONTROLLER_FORMS`, default ``unscaled``).  The controller must be strictly proper
    (it gives the trunk *position* set point; eq. 16's form) with at most one pole at the
    origin; it is discretised as the outer loop would, so a file that cannot run is refused
    here with the file and the key in the message.
    """
    path = Path(path)
    label = f"controller file {str(path)!r}"
    if not path.is_file():
        fail("controller file", "an existing JSON or YAML file", str(path))
    try:
        text = path.read_text()
        data = (
            json.loads(text, object_pairs_hook=_refuse_repeated_keys)
            if path.suffix == ".json"
            else parse_yaml(text, label)  # refuses a key given twice, as JSON does here
        )
    except (OSError, ValueError, yaml.YAMLError) as error:
        why = " ".join(str(error).split()).removeprefix(f"{label}: ")
        raise ValueError(f"{label}: not valid JSON/YAML ({why})") from None
    if not isinstance(data, dict):
        fail(f"{label}: the top level", "a mapping with num/den or A/B/C/D", type(data).__name__)
    has_tf, has_ss = {"num", "den"} <= set(data), {"A", "B", "C", "D"} <= set(data)
    if has_tf == has_ss:
        fail(
            label,
            "exactly one of num + den (transfer function) or A + B + C + D (state space)",
            sorted(data),
        )
    form = data.get("form", "unscaled")
    if form not in CONTROLLER_FORMS:
        fail(f"{label}: form", f"one of {CONTROLLER_FORMS}", form)
    if has_tf:
        num = _matrix(label, "num", data["num"], rows=1).ravel()
        den = _matrix(label, "den", data["den"], rows=1).ravel()
        if den.size == 0 or den[0] == 0:
            fail(f"{label}: den", "at least one coefficient, the leading one nonzero", data["den"])
        if not np.any(num / den[0]):  # after the division ct.tf makes
            fail(f"{label}: num", "at least one nonzero coefficient", data["num"])
        if num.size >= den.size:
            fail(
                f"{label}: num, den",
                "a strictly proper transfer function (len(num) < len(den))",
                (data["num"], data["den"]),
            )
        system = ct.ss(ct.tf(num, den))
    else:
        A = _matrix(label, "A", data["A"])
        n = A.shape[0]
        A = _matrix(label, "A", data["A"], rows=n, cols=n)
        system = ct.ss(
            A,
            _matrix(label, "B", data["B"], rows=n, cols=1),
            _matrix(label, "C", data["C"], rows=1, cols=n),
            _matrix(label, "D", data["D"], rows=1, cols=1),
        )
        if system.D[0, 0] != 0:
            fail(f"{label}: D", "[[0]] (a strictly proper controller)", data["D"])
        if not np.any(ct.tf(system).num[0][0]):
            fail(f"{label}: A, B, C", "a controller that is not zero", "C (sI - A)^-1 B = 0")
    if form == "scaled":
        system = unscaled_controller(system)
    params = ZmpControllerParams()
    discretize_regulator(
        system, params.sample_period_s, params.discretization, params.regulator_output, label
    )
    return system


def write_controller(path, controller, *, description: str = "") -> Path:
    """Write a SISO continuous controller (unscaled form) as the JSON :func:`read_controller`
    reads: ``A``, ``B``, ``C``, ``D`` of its state space."""
    ss = ct.ss(controller)
    data = {
        "description": description,
        "form": "unscaled",
        "input": "ZMP error [normalised ZMP, measured - reference]",
        "output": "trunk position set point [motor rad]",
        "A": ss.A.tolist(),
        "B": ss.B.tolist(),
        "C": ss.C.tolist(),
        "D": ss.D.tolist(),
    }
    return write_json(path, data)


# ------------------------------------------------------------------------------------------
# Running an experiment.
# ------------------------------------------------------------------------------------------
def _run_with_regulator(
    sset: ScenarioSet, out_dir: Path, progress, jobs: int, regulator
) -> ExperimentResult:
    """Every case with ``regulator`` in the closed loop: :func:`run_cases` with its cache (the
    closed loops filed under the regulator's matrices, the open loops shared)."""
    t0 = time.perf_counter()
    runs = run_cases(sset, out_dir, progress, jobs, regulator=regulator)
    metrics = {
        c.name: case_metrics(c, {loop: runs[(c.name, loop)] for loop in c.loops})
        for c in sset.cases
    }
    return ExperimentResult(
        scenario_set=sset, runs=runs, metrics=metrics, claims=[], wall_s=time.perf_counter() - t0
    )


def experiment_figures(result, out_dir, calibration: str = DEFAULT_CALIBRATION) -> list:
    """Every figure of one experiment result (:func:`plot_experiment`), and for E6 the
    bumpless transfer against its counterfactual at every switch of the scheduled case
    (``bumpless_e6``; its evaluations are those E6.bumpless judged, reused)."""
    paths = list(plot_experiment(result, out_dir))
    sset = result.scenario_set
    if sset.experiment == "E6" and "scheduled" in {c.name for c in sset.cases}:
        case = sset.case("scheduled")
        evaluations = compare_transfers(scenario_case_config(case, calibration), case.duration_s)
        title = f"{sset.name} {case.name} ({calibration})"
        paths.extend(bumpless_figure(evaluations, out_dir, "bumpless_e6", title))
    return paths


def run_and_report(
    name, out_dir, progress=print, jobs: int = 1, *, regulator=None, backend: str = "drake"
) -> dict:
    """Run one experiment (a shipped name, a YAML file or a ScenarioSet), open and closed loop.

    The runs are cached under ``out_dir``; the figures (PNG and SVG, Caballero et al. 2004,
    Figs. 21-27 for E1-E6) and ``<name>_metrics.json`` are written into ``out_dir``; each
    claim's verdict and each event's settling time (with its band) are passed to
    ``progress`` (None: silent).  ``regulator`` (a python-control SISO system, unscaled,
    e.g. from :func:`read_controller`) replaces every case's closed-loop controller; the
    paper's claims are then not judged.  ``backend`` (``drake`` or ``kernel``,
    :data:`biped_zmp.experiments.runs.BACKENDS`) says where the runs are simulated.  Returns
    the typed summary (:class:`biped_zmp.experiments.results.ExperimentSummary`).
    """
    out_dir = Path(out_dir)
    if regulator is None:
        result = run_experiment(name, out_dir, progress, jobs, backend=backend)
    else:
        sset = name if isinstance(name, ScenarioSet) else load_scenario(name)
        sset = dataclasses.replace(sset, experiment="")
        result = _run_with_regulator(sset, out_dir, progress, jobs, regulator)
    figures = (
        experiment_figures(result, out_dir)
        if regulator is None
        else plot_experiment(result, out_dir)
    )
    summary = result.summary(backend if regulator is None else "drake", figures)
    metrics_path = write_json(
        out_dir / f"{result.name}_metrics.json",
        {"schema_version": summary.schema_version, **to_json(summary)},
    )
    if progress is not None:
        for line in event_lines(summary) + claim_lines(result.claims):
            progress(line)
        progress(f"wrote {len(summary.figures)} figure files (PNG and SVG) and {metrics_path}")
    return summary
