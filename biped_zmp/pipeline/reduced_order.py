"""The models of Caballero et al. 2004, sec. 4, in the reproduction: eq. 2 against the full
prototype (closed-form and least-squares coefficients, the band where it holds, its error
along every experiment run) and the single-support impulse study. They give the
``reduced_order_model`` and ``single_support`` sections of ``metrics.json``.
"""

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from biped_zmp.controllers.inner_loop import SlidingModeController
from biped_zmp.design.single_support import (
    TRUNK_ACCELERATION_ZMP_BUDGET,
    deadbeat_inner_loop_gain_scale,
    trunk_acceleration_limit,
)
from biped_zmp.experiments.claims_single_support import single_support_claims
from biped_zmp.experiments.impulse_study import (
    PUSH_DURATIONS_S,
    ImpulseStudy,
    impulse_example_logs,
    inner_loop_rows,
    push_duration_table,
)
from biped_zmp.experiments.push_replan_study import HELD_OUT_DURATIONS_S, replan_check
from biped_zmp.experiments.scenarios import scenario_to_config
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.prototype import add_prototype, fix_unused_inputs_to_zero
from biped_zmp.model.reduced_order_zmp import trunk_eq2_coefficients
from biped_zmp.paper import equations as paper
from biped_zmp.report.figures import save_figure
from biped_zmp.report.reduced_order_report import eq2_figure
from biped_zmp.report.single_support_report import impulse_study_figure
from biped_zmp.simulation.single_support import SingleSupportConfig, TrunkPush
from biped_zmp.sysid.linearize import OperatingPoint, linearize_prototype
from biped_zmp.sysid.reduced_order import (
    eq2_on_run,
    eq2_transfer_function,
    fit_trunk_eq2,
    low_pass,
    uncertainty_ratio,
    validity_band,
)

__all__ = [
    "VALIDITY_TOLERANCE",
    "FIT_SINES",
    "trunk_sine_run",
    "fitted_eq2",
    "reduced_order_section",
    "held_out_checks",
    "single_support_study",
    "single_support_section",
    "EQ2_FIGURE_RUNS",
    "eq2_examples_figure",
]

#: eq. 2 "holds" where |G/P - 1| stays within this fraction of the linearized prototype.
VALIDITY_TOLERANCE = 0.2
#: Frequencies of the comparison: the band of eq. 10's cover (sec. 7.2).
OMEGA_RAD_S = np.logspace(-1, np.log10(30.0), 200)


#: The trunk set point of the fitting run: two sinusoids, so that the angle and the
#: acceleration are not proportional (a single sinusoid makes gamma_ddot = -w^2 gamma).
FIT_SINES = ((30.0, 1.0), (15.0, 3.0))  # (amplitude [motor rad], frequency [rad/s])


class _TrunkMultiSine(LeafSystem):
    """``motor_reference`` (value, rate, acceleration of both motors): the ankle held at
    its centre, the trunk at its centre plus a sum of sinusoids."""

    def __init__(self, centres, sines):
        super().__init__()
        self._centres, self._sines = tuple(centres), tuple(sines)
        self.DeclareVectorOutputPort("motor_reference", 6, self._calc_reference)

    def _calc_reference(self, context, output):
        """The reference at the context time."""
        t = context.get_time()
        value = sum(a * np.sin(w * t) for a, w in self._sines)
        rate = sum(a * w * np.cos(w * t) for a, w in self._sines)
        acceleration = sum(-a * w * w * np.sin(w * t) for a, w in self._sines)
        output.SetFromVector(
            [self._centres[0], self._centres[1] + value, 0.0, rate, 0.0, acceleration]
        )


def trunk_sine_run(
    params: PrototypeParams, sines=FIT_SINES, duration_s: float = 8.0, log_period_s: float = 0.9e-3
):
    """The full prototype under its sliding-mode inner loop, the trunk set point a sum of
    sinusoids about the centre (outer loop off): time, plant state and true ZMP, logged every
    sample."""
    builder = DiagramBuilder()
    systems = add_prototype(builder, params)
    fix_unused_inputs_to_zero(builder, systems)
    controller = builder.AddNamedSystem("sliding_mode_controller", SlidingModeController())
    centres = (params.ankle_smart.motor_angle_centre_rad, params.trunk_smart.motor_angle_centre_rad)
    reference = builder.AddNamedSystem("trunk_multi_sine", _TrunkMultiSine(centres, sines))
    builder.Connect(reference.get_output_port(), controller.GetInputPort("motor_reference"))
    builder.Connect(
        systems.plant.GetOutputPort("motor_state"), controller.GetInputPort("motor_state")
    )
    builder.Connect(
        controller.GetOutputPort("motor_voltage_V"), systems.plant.get_motor_voltage_input_port()
    )
    state = LogVectorOutput(systems.plant.GetOutputPort("state"), builder, log_period_s)
    zmp = LogVectorOutput(systems.plant.GetOutputPort("true_zmp"), builder, log_period_s)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    systems.set_rest_state(context)
    simulator.AdvanceTo(duration_s)
    state_log = state.FindLog(context)
    return (state_log.sample_times(), state_log.data(), zmp.FindLog(context).data()[0])


def fitted_eq2(params: PrototypeParams, band_rad_s: float, run=None):
    """Eq. 2 fitted by least squares to :func:`trunk_sine_run`, with the regressors and the
    ZMP low-passed at ``band_rad_s`` alike (the inner loop's chatter is outside eq. 2).
    ``run``: that run's ``(t, state, true ZMP)`` if already simulated (for ``params``)."""
    t, x, true_zmp = trunk_sine_run(params) if run is None else run

    def smooth(y):
        return low_pass(t, np.asarray(y, float), band_rad_s)

    return fit_trunk_eq2(t, smooth(x[1]), smooth(x[5]), smooth(true_zmp), skip_s=1.0)


def reduced_order_section(
    results,
    identify_metrics: dict | None = None,
    params: PrototypeParams | None = None,
    fit_run=None,
) -> dict:
    """The ``reduced_order_model`` section: coefficients, band, and the error per experiment.

    ``results`` are :class:`~biped_zmp.experiments.runs.ExperimentResult` objects; each run's
    logged plant state and true ZMP give eq. 2's error (raw, and in the band where eq. 2 holds).
    ``fit_run``: :func:`trunk_sine_run` of ``params`` if already simulated (it needs nothing
    else, so a second process can run it meanwhile).
    """
    params = PrototypeParams() if params is None else params
    centre = trunk_eq2_coefficients(params)
    end_trunk = params.trunk_smart.motor_angle_centre_rad + 250.0
    bands, inside = {}, {}
    for label, trunk in (("centre", params.trunk_smart.motor_angle_centre_rad), ("end", end_trunk)):
        linear = linearize_prototype(
            OperatingPoint(trunk_motor_rad=trunk), params=params
        ).trunk_to_zmp
        nominal = eq2_transfer_function(trunk_eq2_coefficients(params, trunk))
        bands[label] = validity_band(linear, nominal, OMEGA_RAD_S, tolerance=VALIDITY_TOLERANCE)
        inside[label] = float(
            uncertainty_ratio(linear, nominal, paper.uncertainty_weight_wg(), OMEGA_RAD_S).max()
        )
    band_edge = bands["centre"][1]
    fit = fitted_eq2(params, band_edge, fit_run)
    c3, _, minus_c0 = paper.G_P_NUM
    section = {
        "closed_form": {
            "alpha_0": centre.alpha_0,
            "alpha_1_per_motor_rad": centre.alpha_1,
            "alpha_2_per_motor_rad_s2": centre.alpha_2,
            "alpha_3_per_motor_rad_s2": centre.alpha_3,
            "alpha_3_over_alpha_1_s2": centre.alpha_3 / centre.alpha_1,
            "zero_rad_s": centre.zero_rad_s,
        },
        "least_squares": {
            "alpha_1_per_motor_rad": fit.coefficients.alpha_1,
            "alpha_3_per_motor_rad_s2": fit.coefficients.alpha_3,
            "alpha_3_over_alpha_1_s2": (fit.coefficients.alpha_3 / fit.coefficients.alpha_1),
            "zero_rad_s": fit.coefficients.zero_rad_s,
            "rms_residual": fit.rms_residual,
            "run": "trunk set point centre + "
            + " + ".join(f"{a:g} sin({w:g} t)" for a, w in FIT_SINES)
            + " motor rad, outer loop off",
        },
        "eq9_c3_over_c0_s2": c3 / -minus_c0,
        "validity_band_rad_s": {k: list(v) for k, v in bands.items()},
        "validity_tolerance": VALIDITY_TOLERANCE,
        "worst_over_eq10_bound": inside,
        "experiments": {},
    }
    if identify_metrics:
        fit = identify_metrics.get("nominal_fit") or {}
        identified = {k: (fit.get(k) or {}).get("fit") for k in ("c3", "c0")}
        if all(isinstance(v, (int, float)) for v in identified.values()):
            section["identified_c3_over_c0_s2"] = identified["c3"] / identified["c0"]
    for result in results:
        errors = []
        for (case_name, loop), record in sorted(result.runs.items()):
            case = next(c for c in result.scenario_set.cases if c.name == case_name)
            case_params = scenario_to_config(case).prototype
            log = record.log
            run = eq2_on_run(
                case_params,
                log.t,
                log["state"],
                log["true_zmp"],
                log["foot_loads"],
                band_rad_s=band_edge,
            )
            errors.append(
                {
                    "case": case_name,
                    "loop": loop,
                    "rms_error": run.rms_error,
                    "max_error": run.max_error,
                    "rms_error_in_band": run.rms_error_in_band,
                    "max_error_in_band": run.max_error_in_band,
                }
            )
        section["experiments"][result.name] = {
            "runs": errors,
            "rms_error": float(np.sqrt(np.mean([e["rms_error"] ** 2 for e in errors]))),
            "max_error": float(max(e["max_error"] for e in errors)),
            "rms_error_in_band": float(
                np.sqrt(np.mean([e["rms_error_in_band"] ** 2 for e in errors]))
            ),
            "max_error_in_band": float(max(e["max_error_in_band"] for e in errors)),
        }
    return section


def _threshold(th) -> dict:
    return {
        "largest_survived_N_s": th.largest_survived_N_s,
        "first_failing_N_s": th.first_failing_N_s,
        "relative_bracket": th.relative_bracket,
        "runs": len(th.runs),
    }


def _replan_checks(rows, base: SingleSupportConfig) -> list:
    """A ``ReplanCheck`` per quasi-static push of ``rows`` (>= 1 s) whose inner loop alone
    tipped: the re-planning loop at that push's first failing impulse."""
    return [
        replan_check(row.open_loop, row.push_duration_s, row.run_duration_s, base=base)
        for row in rows
        if row.push_duration_s >= 1.0 and np.isfinite(row.open_loop.first_failing_N_s)
    ]


def held_out_checks(
    rel_tol: float = 0.02, backend: str = "kernel", base: SingleSupportConfig | None = None
) -> list:
    """The held-out durations' checks, which decide the claim: the inner loop alone's
    bisection there (the study's rule), then one ``ReplanCheck`` at its first failing impulse.
    They need nothing of the table, so they can run apart from it."""
    base = SingleSupportConfig() if base is None else base
    rows = inner_loop_rows(HELD_OUT_DURATIONS_S, rel_tol=rel_tol, backend=backend, base=base)
    return _replan_checks(rows, base)


def single_support_study(
    durations_s=PUSH_DURATIONS_S,
    rel_tol: float = 0.02,
    jobs: int = 2,
    backend: str = "kernel",
    base: SingleSupportConfig | None = None,
    held_out: list | None = None,
) -> tuple[list, list]:
    """The impulse study's typed results: the ``PushDurationRow`` per push duration (both
    loops' thresholds, the bounds) and a ``ReplanCheck`` per quasi-static push (>= 1 s): the
    re-planning loop at that push's first impulse the inner loop alone fails, by the study's
    own bisection (the compiled cascade), the table's then the held-out durations'.  ``base``
    is the configuration every run starts from (the default prototype and push when None);
    ``held_out``: :func:`held_out_checks` of the same arguments if already computed."""
    base = SingleSupportConfig() if base is None else base
    rows = push_duration_table(durations_s, rel_tol=rel_tol, jobs=jobs, backend=backend, base=base)
    if held_out is None:
        held_out = held_out_checks(rel_tol, backend, base)
    return rows, [*_replan_checks(rows, base), *held_out]


def single_support_section(
    out_dir,
    durations_s=PUSH_DURATIONS_S,
    rel_tol: float = 0.02,
    figure_duration_s: float = 4.0,
    jobs: int = 2,
    backend: str = "kernel",
    held_out: list | None = None,
) -> tuple[dict, list]:
    """The ``single_support`` section and its typed claims (sec. 4's quasi-static pushes,
    :func:`~biped_zmp.experiments.claims_single_support.single_support_claims`) from
    :func:`single_support_study`: the largest trunk push (half-sine) each loop survives
    without the foot rotating, per push duration, with the static authority bound, the
    re-planning check, and the figure of the thresholds' runs for the ``figure_duration_s``
    push (``jobs`` worker processes; ``backend`` "kernel": the compiled loop for the
    thresholds and the figure; "drake": the diagram throughout; ``held_out``: as for
    :func:`single_support_study`)."""
    rows, checks = single_support_study(durations_s, rel_tol, jobs, backend, held_out=held_out)
    durations = []
    for row in rows:
        durations.append(
            {
                "push_duration_s": row.push_duration_s,
                "run_duration_s": row.run_duration_s,
                "open_loop": _threshold(row.open_loop),
                "closed_loop": _threshold(row.closed_loop),
                "closed_over_open": row.closed_over_open,
                "static_bound_N_s": row.static_bound_N_s,
                "trajectory_bound_N_s": row.trajectory_bound_N_s,
                "fraction_of_trajectory_bound": dict(
                    zip(("open_loop", "closed_loop"), row.fraction_of_trajectory_bound)
                ),
            }
        )
    replanning = [{**dataclasses.asdict(c), "survived": c.survived} for c in checks]
    paths = []
    shown = [r for r in rows if r.push_duration_s == figure_duration_s] or rows[-1:]
    if shown:
        r = shown[0]
        study = ImpulseStudy(
            r.open_loop, r.closed_loop, r.push_duration_s, "half_sine", r.run_duration_s
        )
        base = SingleSupportConfig(push=TrunkPush(duration_s=r.push_duration_s))
        figure = impulse_study_figure(
            study, impulse_example_logs(study, base=base, backend=backend, jobs=jobs)
        )
        paths = save_figure(figure, Path(out_dir), "single_support_impulse")
    section = {
        "push": {"shape": "half_sine", "start_time_s": TrunkPush().start_time_s},
        "relative_tolerance": rel_tol,
        "backend": backend,
        "inner_loop_gain_scale": deadbeat_inner_loop_gain_scale(),
        "trunk_acceleration_zmp_budget": TRUNK_ACCELERATION_ZMP_BUDGET,
        "trunk_acceleration_limit_motor_rad_s2": trunk_acceleration_limit(),
        "heel_reach": rows[0].heel_reach if rows else None,
        "durations": durations,
        "replanning_check": replanning,
        "figures": [str(p) for p in paths],
    }
    # The claims from the same typed rows and checks (nothing read back from the dict).
    return section, single_support_claims(rows, checks)


#: The runs of the eq. 2 figure: a load step and a platform sinusoid.
EQ2_FIGURE_RUNS = (("e1_load_steps", "m1_front"), ("e3_platform_sinusoid", None))


def eq2_examples_figure(results, out_dir, band_rad_s: float) -> list[str]:
    """Eq. 2 against the true ZMP for one E1 and one E3 closed-loop run (those present in
    ``results``; None picks the experiment's first case). Returns the figure paths."""
    by_name = {r.name: r for r in results}
    runs, params = {}, {}
    for name, case_name in EQ2_FIGURE_RUNS:
        result = by_name.get(name)
        if result is None:
            continue
        case_name = (
            case_name if (case_name, "closed") in result.runs else next(iter(result.metrics))
        )
        label = f"{name} / {case_name}, closed loop"
        case = next(c for c in result.scenario_set.cases if c.name == case_name)
        runs[label] = result.log(case_name)
        params[label] = scenario_to_config(case).prototype
    if not runs:
        return []
    return [str(p) for p in eq2_figure(runs, out_dir, params, band_rad_s)]
