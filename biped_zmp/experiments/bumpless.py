"""Is a regulator switch bumpless?  Every switch of a run judged against its counterfactual.

For each switch of a scheduled run (Caballero et al. 2004, sec. 10, Fig. 27), the same run is
repeated with switching frozen from that switch on (the outgoing regulator stays on,
``ZmpControllerParams.freeze_region_from_s``): up to the switch both runs are the same run.
The speed and position set points and the ZMP of the 0.2 s after the switch are compared with
the counterfactual's, at the controller's own 0.9 ms sample, on every switch, none excluded.
:func:`evaluate_bumpless` returns a :class:`BumplessEvaluation`; :func:`compare_transfers`
one per transfer technique.  Readings: ``docs/bumpless.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from biped_zmp.controllers.outer_loop_params import BUMPLESS_TRANSFERS
from biped_zmp.design.chain import smart_gain_ratio
from biped_zmp.experiments.calibration_regulators import regulators_for_calibration
from biped_zmp.experiments.scenarios import scenario_to_config, static_zmp
from biped_zmp.model.calibrations import calibrated_prototype
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    build_cascade_diagram,
    default_outer_loop_params,
    default_regulator,
    outer_loop_controller,
)
from biped_zmp.simulation.kernel import simulate_cascade_kernel
from biped_zmp.util.validation import check_choice, check_positive, fail

__all__ = [
    "BUMPLESS_BACKENDS",
    "BumplessThresholds",
    "SwitchTrace",
    "SwitchJudgement",
    "BumplessEvaluation",
    "evaluate_bumpless",
    "compare_transfers",
    "THREE_REGION_OFFSETS_MOTOR_RAD",
    "three_region_e6_config",
    "scenario_case_config",
]

#: Run backends of :func:`evaluate_bumpless`.
BUMPLESS_BACKENDS = ("kernel", "drake")


@dataclass(frozen=True)
class BumplessThresholds:
    """What a bumpless switch must meet, in the ``window_s`` after it.

    * increments: the speed set point's largest sample-to-sample increment after the switch
      (its own sample included) at most ``increment_ratio_max`` times the larger of its largest
      increment in the window before the switch and the counterfactual's largest in the window
      after (increments below ``increment_floor_motor_rad_per_s`` count as that floor), times
      the incoming regulator's feedthrough over the outgoing one's (``|D_in / D_out|``, at
      least 1: a regulator with twice the high-frequency gain answers the same error
      increments twice as strongly): a switch may not step the set point more than twice what
      the loop steps it without one;
    * the step of the difference: ``s - s_cf`` may not step by more than the set point's own
      largest increment (the larger of the two references above, the same floor) plus
      ``|D_in - D_out|`` times the error's largest second difference in the window.  The
      transfer continues the output and its first difference for an error that keeps its last
      increment (a ramp), so the first difference after the switch misses by exactly ``(D_in -
      D_out)`` times the error's departure from that ramp, its second difference; the later
      steps of ``s - s_cf`` are those of two smooth set points, within the set point's own
      increments: the switch adds no step of its own;
    * speed: ``|s - s_cf|`` at most the inner loop's RMS speed-tracking error in the
      counterfactual's window (a difference the trunk motor cannot follow is not seen);
    * position: ``|gamma - gamma_cf|`` at most the inner loop's largest position-tracking
      error in the counterfactual's window, for the same reason;
    * ZMP: ``|zmp - zmp_cf|`` at most ``zmp_deviation_max`` (normalised, +-1 = foot edge):
      5 % of the 0.1 margin the paper's disturbance claims use.
    """

    window_s: float = 0.2
    increment_ratio_max: float = 2.0
    increment_floor_motor_rad_per_s: float = 0.01
    zmp_deviation_max: float = 0.005


@dataclass(frozen=True)
class SwitchTrace:
    """Both runs around one switch (``t`` [s] from ``window_s`` before to after it): speed
    [motor rad/s] and position [motor rad] set points and the measured ZMP."""

    t: np.ndarray
    speed: np.ndarray
    speed_counterfactual: np.ndarray
    position: np.ndarray
    position_counterfactual: np.ndarray
    zmp: np.ndarray
    zmp_counterfactual: np.ndarray


@dataclass(frozen=True)
class SwitchJudgement:
    """One switch against its counterfactual (speeds in motor rad/s, positions in motor rad,
    the ZMP normalised); thresholds and reasons in :class:`BumplessThresholds`."""

    time_s: float  # the first log sample with the incoming regulator in charge
    from_region: int
    to_region: int
    speed_at_switch: float
    at_speed_limit: bool  # the speed set point at its limit at the switch (reported, judged)
    increment_before: float  # largest |delta s| in the window before the switch
    increment_after: float  # largest |delta s| from the switch sample through the window
    counterfactual_increment_after: float
    difference_step: float  # largest |delta (s - s_cf)| in the window
    difference_step_after_s: float  # when it comes, after the switch sample [s]
    feedthrough_ratio: float  # |D_in / D_out| (inf without an outgoing feedthrough)
    feedthrough_step: float  # |D_in - D_out| * error_second_difference: the ramp's miss
    step_bound: float  # what difference_step may be (BumplessThresholds)
    error_increment: float  # the error's largest |delta e| in the window
    error_second_difference: float  # the error's largest |delta^2 e| in the window
    speed_deviation: float  # largest |s - s_cf|
    speed_tracking_rms: float  # the counterfactual's RMS |gamma_dot - s|
    position_deviation: float  # largest |gamma - gamma_cf|
    position_tracking_max: float  # the counterfactual's largest |gamma - gamma_ref|
    zmp_deviation: float  # largest |zmp - zmp_cf|
    increment_ok: bool
    step_ok: bool
    speed_ok: bool
    position_ok: bool
    zmp_ok: bool
    trace: SwitchTrace

    @property
    def passed(self) -> bool:
        """Every criterion met."""
        return (
            self.increment_ok
            and self.step_ok
            and self.speed_ok
            and self.position_ok
            and self.zmp_ok
        )

    @property
    def compared(self) -> bool:
        """Whether the window shows anything to judge: False when every compared value is
        exactly zero (both runs hold the speed set point at its limit through the window, so
        neither moves the set points or the ZMP apart): such a switch passes every criterion
        without testing one, and is reported as untested."""
        return any(
            v != 0.0
            for v in (
                self.increment_before,
                self.increment_after,
                self.counterfactual_increment_after,
                self.difference_step,
                self.speed_deviation,
                self.position_deviation,
                self.zmp_deviation,
            )
        )

    @property
    def increment_ratio(self) -> float:
        """``increment_after`` over the larger of the two reference increments."""
        ref = max(self.increment_before, self.counterfactual_increment_after)
        return self.increment_after / ref if ref > 0 else float("inf")


@dataclass(frozen=True)
class BumplessEvaluation:
    """Every switch of one run with one transfer technique."""

    transfer: str
    backend: str
    duration_s: float
    completed: bool
    thresholds: BumplessThresholds
    switches: tuple

    @property
    def judged(self) -> tuple:
        """The switches whose window shows something to compare (:attr:`SwitchJudgement.compared`)."""
        return tuple(s for s in self.switches if s.compared)

    @property
    def passed(self) -> bool:
        """At least one judged switch, and every judged one passed."""
        return bool(self.judged) and all(s.passed for s in self.judged)

    @property
    def largest_increment_after(self) -> float:
        """The largest speed increment after any switch [motor rad/s]."""
        return max((s.increment_after for s in self.switches), default=0.0)


def _simulate(config: CascadeConfig, duration_s: float, backend: str):
    if backend == "kernel":
        return simulate_cascade_kernel(config, duration_s)
    return build_cascade_diagram(config).simulate(duration_s)


def _with_outer(config: CascadeConfig, **changes) -> CascadeConfig:
    base = config.outer_loop or default_outer_loop_params(config.prototype)
    return dataclasses.replace(config, outer_loop=dataclasses.replace(base, **changes))


def _largest_step(x: np.ndarray) -> float:
    return float(np.max(np.abs(np.diff(x)))) if x.size > 1 else 0.0


def _judge(k, log, cf, n, th: BumplessThresholds, vlim: float, D, error) -> SwitchJudgement:
    t = log.t
    ref, ref_cf = log["trunk_motor_reference"], cf["trunk_motor_reference"]
    s, s_cf, g, g_cf = ref[1], ref_cf[1], ref[0], ref_cf[0]
    zmp, zmp_cf = log["zmp"][0], cf["zmp"][0]
    active = log["active_regulator"][0]
    if not np.array_equal(ref[:, :k], ref_cf[:, :k]):
        fail("counterfactual", "the same run as the switched one up to the switch", "diverged")
    after = slice(k, min(k + n + 1, t.size))
    floor = th.increment_floor_motor_rad_per_s
    before = _largest_step(s[max(k - 1 - n, 0) : k])
    inc_after = _largest_step(s[k - 1 : after.stop])
    inc_cf = _largest_step(s_cf[k - 1 : after.stop])
    diff_steps = np.abs(np.diff(s[k - 1 : after.stop] - s_cf[k - 1 : after.stop]))
    diff_at = int(np.argmax(diff_steps)) if diff_steps.size else 0
    diff_step = float(diff_steps[diff_at]) if diff_steps.size else 0.0
    d_out, d_in = abs(D[int(active[k - 1])]), abs(D[int(active[k])])
    ratio = d_in / d_out if d_out > 0 else float("inf")
    e_inc = _largest_step(error[k - 1 : after.stop])
    e_acc = _largest_step(np.diff(error[max(k - 2, 0) : after.stop]))
    fed = abs(D[int(active[k])] - D[int(active[k - 1])]) * e_acc
    step_bound = max(before, inc_cf, floor) + fed
    state_cf = cf["state"]  # gamma_2 is row 1, its speed row 5
    speed_rms = float(np.sqrt(np.mean((state_cf[5, after] - s_cf[after]) ** 2)))
    pos_max = float(np.max(np.abs(state_cf[1, after] - g_cf[after])))
    spd_dev = float(np.max(np.abs(s[after] - s_cf[after])))
    pos_dev = float(np.max(np.abs(g[after] - g_cf[after])))
    zmp_dev = float(np.max(np.abs(zmp[after] - zmp_cf[after])))
    window = slice(max(k - n, 0), after.stop)
    return SwitchJudgement(
        time_s=float(t[k]),
        from_region=int(active[k - 1]),
        to_region=int(active[k]),
        speed_at_switch=float(s[k]),
        at_speed_limit=bool(abs(s[k]) >= vlim * (1 - 1e-12)),
        increment_before=before,
        increment_after=inc_after,
        counterfactual_increment_after=inc_cf,
        difference_step=diff_step,
        difference_step_after_s=float(t[k + diff_at] - t[k]),
        feedthrough_ratio=ratio,
        feedthrough_step=fed,
        step_bound=step_bound,
        error_increment=e_inc,
        error_second_difference=e_acc,
        speed_deviation=spd_dev,
        speed_tracking_rms=speed_rms,
        position_deviation=pos_dev,
        position_tracking_max=pos_max,
        zmp_deviation=zmp_dev,
        increment_ok=inc_after
        <= th.increment_ratio_max * max(1.0, ratio) * max(before, inc_cf, floor),
        step_ok=diff_step <= step_bound,
        speed_ok=spd_dev <= speed_rms,
        position_ok=pos_dev <= pos_max,
        zmp_ok=zmp_dev <= th.zmp_deviation_max,
        trace=SwitchTrace(
            t=t[window].copy(),
            speed=s[window].copy(),
            speed_counterfactual=s_cf[window].copy(),
            position=g[window].copy(),
            position_counterfactual=g_cf[window].copy(),
            zmp=zmp[window].copy(),
            zmp_counterfactual=zmp_cf[window].copy(),
        ),
    )


def evaluate_bumpless(
    config: CascadeConfig,
    duration_s: float,
    *,
    transfer: str = "observability",
    backend: str = "kernel",
    thresholds: BumplessThresholds | None = None,
    reuse: bool = True,
) -> BumplessEvaluation:
    """Run ``config`` (a scheduled outer loop, logged at the controller's sample) with the
    ``transfer`` technique (:data:`~biped_zmp.controllers.outer_loop_params.BUMPLESS_TRANSFERS`)
    on ``backend``, then one counterfactual run per switch, and judge every switch.
    ``reuse``: return an evaluation of the same arguments kept from before (False: run afresh
    and keep nothing, for a caller that changes the law itself between calls)."""
    if not isinstance(config, CascadeConfig):
        fail("config", "a CascadeConfig", type(config).__name__)
    check_positive("duration_s", duration_s, unit="s")
    check_choice("transfer", transfer, BUMPLESS_TRANSFERS)
    check_choice("backend", backend, BUMPLESS_BACKENDS)
    th = BumplessThresholds() if thresholds is None else thresholds
    if not reuse:
        return _evaluate(config, duration_s, transfer, backend, th)
    # The claim and the figure of one experiment evaluate the same runs: kept for reuse.
    key = (repr(config), float(duration_s), transfer, backend, th)
    for entry_key, entry in _EVALUATIONS:
        if entry_key == key:
            return entry
    evaluation = _evaluate(config, duration_s, transfer, backend, th)
    _EVALUATIONS.insert(0, (key, evaluation))
    del _EVALUATIONS[_EVALUATIONS_KEPT:]
    return evaluation


_EVALUATIONS: list = []
_EVALUATIONS_KEPT = 6


def _evaluate(config, duration_s, transfer, backend, th) -> BumplessEvaluation:
    T = config.inner_loop.sample_period_s
    if abs(config.log_period_s - T) > 1e-12:
        fail(
            "CascadeConfig.log_period_s",
            f"the controller's sample {T} s (a switch's increment is seen sample by sample)",
            config.log_period_s,
        )
    switched = _with_outer(config, bumpless_transfer=transfer, freeze_region_from_s=None)
    outer = switched.outer_loop
    vlim = outer.speed_limit_motor_rad_per_s
    start = config.initial_trunk_motor_rad
    if start is None:
        start = config.prototype.trunk_smart.motor_angle_centre_rad
    D = [r.D for r in outer_loop_controller(switched, start).regulators]
    log = _simulate(switched, duration_s, backend)
    error = outer.error_sign * (config.zmp_reference - log["zmp"][0])
    active = log["active_regulator"][0]
    n = int(round(th.window_s / T))
    judgements = []
    for k in np.flatnonzero(np.diff(active)) + 1:
        # The update at t[k - 1] made the switch (a log sample holds the value computed at the
        # sample before): freeze from just before it.
        frozen = _with_outer(switched, freeze_region_from_s=max(float(log.t[k - 1]) - 0.25 * T, 0))
        cf = _simulate(frozen, duration_s, backend)
        judgements.append(_judge(int(k), log, cf, n, th, vlim, D, error))
    return BumplessEvaluation(
        transfer=transfer,
        backend=backend,
        duration_s=float(duration_s),
        completed=bool(log.outcome is None or log.outcome.completed),
        thresholds=th,
        switches=tuple(judgements),
    )


def compare_transfers(
    config: CascadeConfig,
    duration_s: float,
    *,
    transfers=BUMPLESS_TRANSFERS,
    backend: str = "kernel",
    thresholds: BumplessThresholds | None = None,
) -> tuple:
    """:func:`evaluate_bumpless` for each technique of ``transfers``, in that order."""
    return tuple(
        evaluate_bumpless(config, duration_s, transfer=tr, backend=backend, thresholds=thresholds)
        for tr in transfers
    )


#: The three-region run's operating points: distances of the trunk from its SMART centre
#: [motor rad], one regulator designed at each.
THREE_REGION_OFFSETS_MOTOR_RAD = (0.0, 125.0, 250.0)


def three_region_e6_config(params: PrototypeParams | None = None) -> CascadeConfig:
    """E6 with three regions: the trunk starts 250 motor rad out, 1 kg at the heel (-0.08 m)
    from 1 s to 5 s pulls it to the centre and its removal sends it back, through every
    region (9 s).  Region ``i`` runs eq. 16 divided by the SMART gain ratio at its point
    (:data:`THREE_REGION_OFFSETS_MOTOR_RAD`; the trunk's ZMP gain scales by that ratio to
    first order, :func:`biped_zmp.design.chain.smart_gain_ratio`), switched midway between
    the points (62.5 and 187.5 motor rad, 20 motor rad bands), logged at the 0.9 ms sample."""
    p = PrototypeParams() if params is None else params
    centre = p.trunk_smart.motor_angle_centre_rad
    start = centre + THREE_REGION_OFFSETS_MOTOR_RAD[-1]
    outer = default_outer_loop_params(
        p,
        switch_thresholds_motor_rad=(62.5, 187.5),
        switch_hysteresis_bands_motor_rad=(20.0, 20.0),
    )
    regulators = tuple(
        default_regulator() / smart_gain_ratio(centre + o, p)
        for o in THREE_REGION_OFFSETS_MOTOR_RAD
    )
    return CascadeConfig(
        prototype=p,
        outer_loop=outer,
        regulators=regulators,
        zmp_reference=float(static_zmp(p, p.ankle_smart.motor_angle_centre_rad, start)),
        foot_loads=[FootLoad(1.0, -0.08, 1.0, 5.0)],
        initial_trunk_motor_rad=start,
        log_period_s=outer.sample_period_s,
    )


def scenario_case_config(case, calibration: str) -> CascadeConfig:
    """The closed-loop configuration a claim's runs use for ``case`` under ``calibration``
    (its prototype and its regulators, as :func:`biped_zmp.experiments.runs.simulate_run`
    builds them)."""
    return regulators_for_calibration(
        scenario_to_config(case, params=calibrated_prototype(calibration)), calibration
    )
