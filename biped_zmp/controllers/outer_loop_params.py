"""Parameters of the outer loop: :class:`ZmpControllerParams` and the set-point layout.

Caballero et al. 2004, secs. 7-10: sample period, error sign, feedforward gain, travel and
speed limits, the region boundaries with their hysteresis, and how the regulators hand over
(the bumpless transfer, :mod:`biped_zmp.controllers.bumpless_transfer`).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview

from biped_zmp.controllers.discrete_regulator import DISCRETIZATIONS, REGULATOR_OUTPUTS
from biped_zmp.paper.equations import K_FF, MOTOR_CENTRE_RAD, SAMPLE_PERIOD_S
from biped_zmp.util.validation import check_choice, fail, is_number

__all__ = [
    "REGULATOR_CENTRE",
    "REGULATOR_END",
    "MAX_REGULATORS",
    "TRUNK_REFERENCE_LAYOUT",
    "TrunkMotorReference",
    "BUMPLESS_TRANSFERS",
    "ZmpControllerParams",
]

#: ``active_regulator`` values of the centre/end schedule (with N regulators: 0..N-1,
#: counted outward from the centre).
REGULATOR_CENTRE = 0
REGULATOR_END = 1
#: Most regulators one :class:`ZmpHinfController` schedules.
MAX_REGULATORS = 16

#: Layout of ``trunk_motor_reference``: position [motor rad], speed [motor rad/s],
#: acceleration [motor rad/s^2] of the trunk motor set point (gamma_2 in the paper's model,
#: centre 270).  Same sign as the trunk motor angle.
TRUNK_REFERENCE_LAYOUT = ("gamma_t_rad", "gamma_t_dot_rad_per_s", "gamma_t_ddot_rad_per_s2")
TrunkMotorReference = namedview("TrunkMotorReference", list(TRUNK_REFERENCE_LAYOUT))

_ACCELERATION_OUTPUTS = ("backward_difference", "zero")

#: The trunk motor's centre gamma_c2 [motor rad] (sec. 8).
_TRUNK_CENTRE_MOTOR_RAD = MOTOR_CENTRE_RAD[1]


#: ``bumpless_transfer`` values: how an incoming regulator's state is set when it is switched
#: in (:class:`ZmpControllerParams`).
BUMPLESS_TRANSFERS = ("observability", "conditioning", "none")


@dataclass
class ZmpControllerParams:
    """Parameters of :class:`ZmpHinfController` (units in the field names).

    Parameters
    ----------
    sample_period_s : float
        Sample period T [s], > 0.  Default 0.9e-3, the DSP sampling time (sec. 8).
    error_sign : int
        +1: ``e = zmp_reference - zmp_measured``; -1: ``e = zmp_measured - zmp_reference``.
        Default +1 (textbook).  The printed controllers need
        :data:`biped_zmp.paper.equations.ERROR_SIGN` = -1 (with eq. 9's negative DC gain only
        that sign closes a stable loop; ``docs/readings.md``).
    k_ff : float
        Feedforward gain K_FF from the ankle reference speed to the trunk speed set point
        [trunk motor rad per ankle motor rad], finite.  Default 1.25 (sec. 9).
    regulator_output : str
        ``"position"`` (default; the given controller maps the error to the trunk position set
        point, as eq. 16/17 print it, and the speed regulator is ``s C(s)``) or ``"speed"`` (the
        given controller is the speed regulator).
    discretization : str
        ``"tustin"`` (default) or ``"zoh"``.
    acceleration_output : str
        ``"backward_difference"`` (default: ``(s_k - s_{k-1})/T``) or ``"zero"``.
    trunk_min_motor_rad, trunk_max_motor_rad : float
        Travel limits of the position set point for anti-windup [motor rad], min < max.
        Default 270 -+ 340: 30 motor rad inside the SMART toggle points 270 -+ 370.
    trunk_centre_motor_rad : float
        Trunk motor centre gamma_c [motor rad], strictly inside the limits.  Default 270.
    switch_threshold_motor_rad : float
        Centre/end region boundary on ``|gamma_t - gamma_c|`` [motor rad], > 0.  Default 150
        (``cos(150/236) = 0.80``).
    switch_hysteresis_motor_rad : float
        Width of the hysteresis band centred on the threshold [motor rad],
        0 <= width < 2 * threshold.  Default 20 (hand over to the end regulator beyond 160,
        back to the centre one below 140).
    switch_thresholds_motor_rad : tuple of float or None
        Region boundaries on ``|gamma_t - gamma_c|`` [motor rad] for N regulators: N - 1
        values, > 0, strictly increasing; region i lies between boundaries i - 1 and i.
        None (default): the single ``switch_threshold_motor_rad``.  When given, it replaces
        ``switch_threshold_motor_rad``.
    switch_hysteresis_bands_motor_rad : tuple of float or None
        Width of the hysteresis band of each boundary [motor rad], >= 0, one per boundary;
        neighbouring bands may not overlap and the first stays above 0.  None (default):
        ``switch_hysteresis_motor_rad`` at every boundary.
    initial_trunk_motor_rad : float
        Initial trunk position set point [motor rad], within the limits.  Default 270.
    speed_limit_motor_rad_per_s : float
        Magnitude limit of the speed set point [motor rad/s], > 0.  Default 600 (a small DC
        motor's no-load speed, about 5700 rpm; an assumption, the paper prints none).
    zmp_loop_enabled : bool
        False: hold the trunk set point at ``initial_trunk_motor_rad`` with speed 0 (open loop).
    bumpless_transfer : str
        How an incoming regulator's state is set at a switch.  ``"observability"`` (default):
        so that its output and its output's first difference continue the outgoing
        regulator's exactly, and its next outputs (error held) match the outgoing one's in
        least squares over ``bumpless_window_s`` (its observability matrix;
        :func:`biped_zmp.controllers.bumpless_transfer.transfer_map`); the standby regulators
        track the applied speed as with ``"conditioning"``, and while a set-point limit is
        active at the switch the incoming free response after the window is also pulled onto
        its tracked state's (:func:`~biped_zmp.controllers.bumpless_transfer.limited_transfer_map`).  ``"conditioning"``: every standby regulator runs in tracking
        mode, its state corrected each sample so that its output equals the applied one
        (back-calculation with its conditioning gain K); this matches the output at the switch
        but not its differences.  ``"none"``: the standby regulators run on the error
        uncorrected and are switched in as they are.
    bumpless_window_s : float
        The least-squares horizon of the ``"observability"`` transfer [s], at least two
        samples and at most 10 s.  Default 0.2 s: the window the transfer is judged on.
    freeze_region_from_s : float or None
        From this time on [s], >= 0, the region in force stays (no switching): the
        counterfactual run of a switch, where the outgoing regulator stays on.  None
        (default): switching throughout.
    """

    sample_period_s: float = SAMPLE_PERIOD_S
    error_sign: int = 1
    k_ff: float = K_FF
    regulator_output: str = "position"
    discretization: str = "tustin"
    acceleration_output: str = "backward_difference"
    # 30 motor rad inside the SMART toggle points, 270 -+ 370.
    trunk_min_motor_rad: float = _TRUNK_CENTRE_MOTOR_RAD - 340.0
    trunk_max_motor_rad: float = _TRUNK_CENTRE_MOTOR_RAD + 340.0
    trunk_centre_motor_rad: float = _TRUNK_CENTRE_MOTOR_RAD
    switch_threshold_motor_rad: float = 150.0
    switch_hysteresis_motor_rad: float = 20.0
    switch_thresholds_motor_rad: tuple | None = None
    switch_hysteresis_bands_motor_rad: tuple | None = None
    initial_trunk_motor_rad: float = _TRUNK_CENTRE_MOTOR_RAD
    speed_limit_motor_rad_per_s: float = 600.0
    zmp_loop_enabled: bool = True
    bumpless_transfer: str = "observability"
    bumpless_window_s: float = 0.2
    freeze_region_from_s: float | None = None

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the first field outside its allowed range."""
        n = "ZmpControllerParams."
        finite = (
            "sample_period_s",
            "k_ff",
            "trunk_min_motor_rad",
            "trunk_max_motor_rad",
            "trunk_centre_motor_rad",
            "switch_threshold_motor_rad",
            "switch_hysteresis_motor_rad",
            "initial_trunk_motor_rad",
            "speed_limit_motor_rad_per_s",
        )
        for f in finite:
            v = getattr(self, f)
            if not (is_number(v) and math.isfinite(v)):
                fail(n + f, "a finite real number", v)
        if not self.sample_period_s > 0:
            fail(n + "sample_period_s", "> 0 s", self.sample_period_s)
        if self.error_sign not in (1, -1) or isinstance(self.error_sign, bool):
            fail(n + "error_sign", "+1 or -1", self.error_sign)
        check_choice(n + "regulator_output", self.regulator_output, REGULATOR_OUTPUTS)
        check_choice(n + "discretization", self.discretization, DISCRETIZATIONS)
        check_choice(n + "acceleration_output", self.acceleration_output, _ACCELERATION_OUTPUTS)
        lo, hi = self.trunk_min_motor_rad, self.trunk_max_motor_rad
        if not lo < hi:
            fail(n + "trunk_max_motor_rad", f"> trunk_min_motor_rad = {lo}", hi)
        if not lo < self.trunk_centre_motor_rad < hi:
            fail(
                n + "trunk_centre_motor_rad",
                f"strictly inside ({lo}, {hi})",
                self.trunk_centre_motor_rad,
            )
        if not lo <= self.initial_trunk_motor_rad <= hi:
            fail(
                n + "initial_trunk_motor_rad", f"within [{lo}, {hi}]", self.initial_trunk_motor_rad
            )
        if not self.switch_threshold_motor_rad > 0:
            fail(n + "switch_threshold_motor_rad", "> 0 motor rad", self.switch_threshold_motor_rad)
        h = self.switch_hysteresis_motor_rad
        if not 0 <= h < 2 * self.switch_threshold_motor_rad:
            fail(
                n + "switch_hysteresis_motor_rad",
                f"0 <= value < 2 * switch_threshold_motor_rad = "
                f"{2 * self.switch_threshold_motor_rad}",
                h,
            )
        if not self.speed_limit_motor_rad_per_s > 0:
            fail(
                n + "speed_limit_motor_rad_per_s",
                "> 0 motor rad/s",
                self.speed_limit_motor_rad_per_s,
            )
        if not isinstance(self.zmp_loop_enabled, (bool, np.bool_)):
            fail(n + "zmp_loop_enabled", "True or False", self.zmp_loop_enabled)
        check_choice(n + "bumpless_transfer", self.bumpless_transfer, BUMPLESS_TRANSFERS)
        w = self.bumpless_window_s
        if not (is_number(w) and 2 * self.sample_period_s <= w <= 10.0):
            fail(
                n + "bumpless_window_s",
                f"a number of seconds in [2 * sample_period_s = {2 * self.sample_period_s:g}, 10]",
                w,
            )
        f = self.freeze_region_from_s
        if f is not None and not (is_number(f) and math.isfinite(f) and f >= 0):
            fail(n + "freeze_region_from_s", "None or a finite time >= 0 s", f)
        self._validate_regions(n)

    def _validate_regions(self, n: str) -> None:
        """The N-region boundaries: finite, increasing, bands not overlapping."""
        for name in ("switch_thresholds_motor_rad", "switch_hysteresis_bands_motor_rad"):
            value = getattr(self, name)
            if value is None:
                continue
            ok = (
                isinstance(value, (tuple, list, np.ndarray))
                and len(value) >= 1
                and all(is_number(v) and math.isfinite(v) for v in value)
            )
            if not ok:
                fail(n + name, "None or a non-empty sequence of finite numbers [motor rad]", value)
            setattr(self, name, tuple(float(v) for v in value))
        t = self.region_thresholds_motor_rad
        h = self.region_hysteresis_motor_rad
        if self.switch_thresholds_motor_rad is not None:
            if t[0] <= 0:
                fail(n + "switch_thresholds_motor_rad", "values > 0 motor rad", list(t))
            for i in range(1, len(t)):
                if not t[i] > t[i - 1]:
                    fail(
                        n + "switch_thresholds_motor_rad",
                        f"strictly increasing values (entry {i}, {t[i]:g}, is not above "
                        f"entry {i - 1}, {t[i - 1]:g})",
                        list(t),
                    )
        if self.switch_hysteresis_bands_motor_rad is not None:
            if len(h) != len(t):
                fail(
                    n + "switch_hysteresis_bands_motor_rad",
                    f"one width per region boundary ({len(t)}: switch_thresholds_motor_rad "
                    f"= {list(t)})",
                    list(h),
                )
            for i, width in enumerate(h):
                if width < 0:
                    fail(
                        n + "switch_hysteresis_bands_motor_rad",
                        f"widths >= 0 motor rad (entry {i} is {width:g})",
                        list(h),
                    )
        bands = (
            "switch_hysteresis_motor_rad"
            if self.switch_hysteresis_bands_motor_rad is None
            else "switch_hysteresis_bands_motor_rad"
        )
        if not t[0] - 0.5 * h[0] > 0:
            fail(
                n + bands,
                f"a first band below 2 * the first boundary = {2 * t[0]:g} motor rad",
                list(h),
            )
        for i in range(1, len(t)):
            top, bottom = t[i - 1] + 0.5 * h[i - 1], t[i] - 0.5 * h[i]
            if not top < bottom:
                fail(
                    n + bands,
                    f"bands that do not overlap: boundary {i - 1}'s band ends at {top:g} "
                    f"motor rad, boundary {i}'s starts at {bottom:g}",
                    list(h),
                )

    @property
    def region_thresholds_motor_rad(self) -> tuple:
        """The region boundaries on ``|gamma_t - gamma_c|`` [motor rad], increasing."""
        if self.switch_thresholds_motor_rad is None:
            return (self.switch_threshold_motor_rad,)
        return tuple(self.switch_thresholds_motor_rad)

    @property
    def region_hysteresis_motor_rad(self) -> tuple:
        """The hysteresis width of each boundary [motor rad]."""
        if self.switch_hysteresis_bands_motor_rad is None:
            return (self.switch_hysteresis_motor_rad,) * len(self.region_thresholds_motor_rad)
        return tuple(self.switch_hysteresis_bands_motor_rad)

    @property
    def region_switch_up_motor_rad(self) -> tuple:
        """Per boundary, the distance beyond which the outer region takes over [motor rad]."""
        return tuple(
            t + 0.5 * h
            for t, h in zip(self.region_thresholds_motor_rad, self.region_hysteresis_motor_rad)
        )

    @property
    def region_switch_down_motor_rad(self) -> tuple:
        """Per boundary, the distance below which the inner region takes over [motor rad]."""
        return tuple(
            t - 0.5 * h
            for t, h in zip(self.region_thresholds_motor_rad, self.region_hysteresis_motor_rad)
        )

    @property
    def switch_to_end_motor_rad(self) -> float:
        """Distance from the centre beyond which the end regulator takes over [motor rad]
        (the first boundary's with N regions)."""
        return self.region_switch_up_motor_rad[0]

    @property
    def switch_to_centre_motor_rad(self) -> float:
        """Distance from the centre below which the centre regulator takes over [motor rad]
        (the first boundary's with N regions)."""
        return self.region_switch_down_motor_rad[0]
