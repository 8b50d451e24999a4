"""Outer loop: the H-infinity ZMP regulator with feedforward and regional scheduling.

Caballero et al. 2004, sec. 7 (eqs. 16-17), secs. 9 and 10.  One discrete Drake system,
:class:`ZmpHinfController`, turns the measured and reference ZMP (normalised, +-1 = foot edge)
and the ankle's reference speed into the trunk motor set point (position, speed,
acceleration) that the sliding-mode inner loop tracks.  :func:`discretize_regulator` turns a
continuous regulator into the sampled speed regulator it runs
(:mod:`biped_zmp.controllers.discrete_regulator`, re-exported here).  Why the printed controller
maps the error to the trunk *position* set point is in ``docs/readings.md``, (d).
"""

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import control as ct
import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem

from biped_zmp.controllers.discrete_regulator import (
    DISCRETIZATIONS,
    REGULATOR_OUTPUTS,
    DiscreteRegulator,
    discretize_regulator,
    speed_regulator_tf,
)
from biped_zmp.paper.equations import (
    EQ16_GAIN,
    EQ16_POLES,
    EQ16_ZEROS,
    K_FF,
    MOTOR_CENTRE_RAD,
    SAMPLE_PERIOD_S,
)
from biped_zmp.util.validation import check_choice, fail, is_number

__all__ = [
    "REGULATOR_CENTRE",
    "REGULATOR_END",
    "TRUNK_REFERENCE_LAYOUT",
    "TrunkMotorReference",
    "ZmpControllerParams",
    "DiscreteRegulator",
    "speed_regulator_tf",
    "discretize_regulator",
    "OuterLoopConstants",
    "outer_loop_law",
    "RegionalLoopConstants",
    "region_of",
    "regional_outer_loop_law",
    "CORE_FUNCTIONS",
    "MAX_REGULATORS",
    "ZmpHinfController",
    "paper_eq16_regulator",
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


def paper_eq16_regulator() -> ct.TransferFunction:
    """The reduced sixth-order controller of eq. 16 as printed (scaled units, monic factors).

    ``C_red(s) = -4.015 (s+2.98+-6.24j)(s+30)(s-13)(s+42.4) / (s (s+2.94)(s+1.47+-3.96j)
    (s+100.3+-100.3j))`` (:data:`biped_zmp.paper.equations.EQ16_ZEROS` etc.).  On the unscaled
    plant it needs the factor :data:`~biped_zmp.paper.equations.DU_OVER_DE` of eq. 11 and the
    error sign :data:`~biped_zmp.paper.equations.ERROR_SIGN` (``docs/readings.md``).
    """
    return ct.zpk(list(EQ16_ZEROS), list(EQ16_POLES), EQ16_GAIN)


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


# --------------------------------------------------------------------------------------------
# The float core of one sample.
# --------------------------------------------------------------------------------------------
class OuterLoopConstants(NamedTuple):
    """What :func:`outer_loop_law` reads (:meth:`ZmpHinfController.core_constants`)."""

    T: float  # sample period [s]
    lo: float  # travel limits of the position set point [motor rad]
    hi: float
    centre: float  # trunk centre [motor rad]
    d_up: float  # centre -> end hand-over distance [motor rad]
    d_down: float  # end -> centre
    vlim: float  # speed limit [motor rad/s]
    scheduled: bool  # an end regulator exists
    has_states: bool  # the regulators have states (else pure gains)
    can_condition_centre: bool  # the regulator's state can be conditioned
    can_condition_end: bool


def outer_loop_law(O, g_prev, s_prev, prev_active, ff, v0, v1):
    """One sample's region, limited speed and conditioning (:class:`ZmpHinfController`).

    ``g_prev, s_prev``: last position and speed set points; ``prev_active``: the last region
    (0 centre, 1 end); ``ff``: the feedforward speed; ``v0, v1``: both regulators' outputs at
    this sample.  Returns ``(g, s, active, dv0, dv1)``: the new position and speed set points,
    the region, and the corrections of the two regulators' outputs (``x <- x + K dv``).
    """
    T = O.T
    g = g_prev + T * s_prev
    # Guard the accumulated position against roundoff past a limit.
    if g > O.hi:
        g = O.hi
    elif g < O.lo:
        g = O.lo

    active = prev_active
    if O.scheduled:
        d = abs(g - O.centre)
        if prev_active == REGULATOR_CENTRE:
            if d > O.d_up:
                active = REGULATOR_END
        elif d < O.d_down:
            active = REGULATOR_CENTRE
    v = v1 if prev_active else v0

    s_cmd = ff + v
    # Speed limit and travel limits (conditional integration).
    s_hi = (O.hi - g) / T
    s_lo = (O.lo - g) / T
    if s_hi > O.vlim:
        s_hi = O.vlim
    if s_lo < -O.vlim:
        s_lo = -O.vlim
    if s_cmd > s_hi:
        s = s_hi
    elif s_cmd < s_lo:
        s = s_lo
    else:
        s = s_cmd
    limited = s != s_cmd

    dv0 = 0.0
    dv1 = 0.0
    if O.has_states:
        # Conditioning: the standby regulator always tracks the applied share; the active
        # one when the limits changed its output or when it is the incoming one.
        v_applied = (s - ff) if limited else v
        if O.can_condition_centre and (active or limited or prev_active):
            dv0 = v_applied - v0
        if O.can_condition_end and (not active or limited or not prev_active):
            dv1 = v_applied - v1
    return g, s, active, dv0, dv1


#: The outer loop's core functions, for :func:`biped_zmp.util.scalar.rebind`.
CORE_FUNCTIONS = (outer_loop_law,)


class RegionalLoopConstants(NamedTuple):
    """What :func:`regional_outer_loop_law` reads (:meth:`ZmpHinfController.regional_constants`)."""

    T: float  # sample period [s]
    lo: float  # travel limits of the position set point [motor rad]
    hi: float
    centre: float  # trunk centre [motor rad]
    up: tuple  # per boundary: inner -> outer hand-over distance [motor rad]
    down: tuple  # per boundary: outer -> inner hand-over distance [motor rad]
    vlim: float  # speed limit [motor rad/s]
    has_states: bool  # the regulators have states (else pure gains)
    can_condition: tuple  # per regulator: its state can be conditioned


def region_of(up, down, prev_active: int, d: float) -> int:
    """The region after one sample at distance ``d`` from the centre, coming from
    ``prev_active``: outward past every boundary ``i`` with ``d > up[i]``, inward past every
    boundary with ``d < down[i]``.  With one boundary this is the centre/end rule of
    :func:`outer_loop_law`; non-overlapping bands make the two directions exclusive."""
    active = prev_active
    while active < len(up) and d > up[active]:
        active += 1
    while active > 0 and d < down[active - 1]:
        active -= 1
    return active


def regional_outer_loop_law(O, g_prev, s_prev, prev_active, ff, v):
    """:func:`outer_loop_law` for N regulators (``v``: their outputs at this sample).

    Returns ``(g, s, active, dv)``, ``dv`` one correction per regulator.  Every standby
    regulator tracks the applied share; the active one when the limits changed its output or
    when it is the incoming one.  With two regulators the numbers are those of
    :func:`outer_loop_law` (``tests/test_zmp_controller_regions.py``).
    """
    T = O.T
    g = g_prev + T * s_prev
    if g > O.hi:
        g = O.hi
    elif g < O.lo:
        g = O.lo
    active = region_of(O.up, O.down, prev_active, abs(g - O.centre))
    v_out = v[prev_active]  # the outgoing regulator sets the speed at the switch sample

    s_cmd = ff + v_out
    s_hi = (O.hi - g) / T
    s_lo = (O.lo - g) / T
    if s_hi > O.vlim:
        s_hi = O.vlim
    if s_lo < -O.vlim:
        s_lo = -O.vlim
    if s_cmd > s_hi:
        s = s_hi
    elif s_cmd < s_lo:
        s = s_lo
    else:
        s = s_cmd
    limited = s != s_cmd

    dv = [0.0] * len(v)
    if O.has_states:
        v_applied = (s - ff) if limited else v_out
        for j in range(len(v)):
            steady = j == active and j == prev_active and not limited
            if O.can_condition[j] and not steady:
                dv[j] = v_applied - v[j]
    return g, s, active, dv


# --------------------------------------------------------------------------------------------
# The Drake system.
# --------------------------------------------------------------------------------------------


class ZmpHinfController(LeafSystem):
    """Outer-loop H-infinity ZMP regulator with feedforward and centre/end scheduling.

    Discrete (period ``params.sample_period_s``); all outputs are discrete state, so the
    system has no direct feedthrough (Caballero et al. 2004, eqs. 16-17, secs. 9-10).

    .. pydrake_system::

        name: ZmpHinfController
        input_ports:
        - zmp
        - zmp_reference
        - ankle_reference_speed
        output_ports:
        - trunk_motor_reference
        - active_regulator
        - zmp_error

    Ports
    -----
    zmp : 1
        Measured ZMP, normalised to half the foot (+-1 = foot edge, positive toward the toes).
    zmp_reference : 1
        Reference ZMP, same units.
    ankle_reference_speed : 1
        The ankle motor's reference speed gamma_r1_dot [motor rad/s] (feedforward input).
        Optional: when unconnected it counts as 0.
    trunk_motor_reference : 3
        Trunk motor set point (``TRUNK_REFERENCE_LAYOUT``): gamma_t [motor rad],
        gamma_t_dot [motor rad/s], gamma_t_ddot [motor rad/s^2].
    active_regulator : 1
        0 = centre regulator C_red_C, 1 = end regulator C_red_E; with N regulators the
        region index 0..N-1, counted outward from the centre.
    zmp_error : 1
        The error the regulators saw at the last sample, ``error_sign (ref - measured)``.

    Parameters
    ----------
    regulator_centre : control.TransferFunction or control.StateSpace or None
        C_red_C: SISO, continuous, proper (strictly proper with ``regulator_output=
        "position"``).  None only when ``params.zmp_loop_enabled`` is False.
    regulator_end : control.TransferFunction or control.StateSpace or None
        C_red_E, same rules.  None: no scheduling (the centre regulator everywhere).
    params : ZmpControllerParams or None
        Defaults if None.
    regulators : sequence, optional
        Instead of the two above: one regulator per region, the centre's first (1 to
        :data:`MAX_REGULATORS`), switched at ``params.region_thresholds_motor_rad`` (one
        boundary fewer than regulators).  One or two regulators are exactly
        ``regulator_centre`` (and ``regulator_end``).  Each entry is a continuous controller
        (the rules above) or a :class:`DiscreteRegulator` at ``params.sample_period_s``
        (used as it is).

    Notes
    -----
    Per sample ``k`` (period ``T``, default 0.9 ms, the DSP rate of sec. 8)::

        e_k      = error_sign * (zmp_reference - zmp_measured)          [ZMP units]
        v_k      = R_a(z) e_k            speed share of the active regulator a   [motor rad/s]
        s_cmd    = K_FF * gamma_r1_dot_k + v_k                         (sec. 9)
        s_k      = clip(s_cmd, speed limit, travel limits)              [motor rad/s]
        gamma_k  = gamma_{k-1} + T s_{k-1}                              [motor rad]
        a_k      = (s_k - s_{k-1}) / T   (or 0, ``acceleration_output``) [motor rad/s^2]

    *Position.*  The position set point is the forward-Euler (rectangle) integral of the held
    speed set point: exactly the integral of the zero-order-held speed signal the inner loop
    receives, so position and speed references are consistent.  It differs from a Tustin
    discretisation of ``C(s) = R(s)/s`` by half a sample (0.45 ms, 0.03 deg of phase at
    1 rad/s).  Because the output is computed in the update at ``t_k`` from the inputs at
    ``t_k`` and stored in discrete state, the regulator's feedthrough ``D_d`` does not create
    a direct feedthrough of the Drake system.

    *Anti-windup.*  The position set point is clamped to ``[trunk_min_motor_rad,
    trunk_max_motor_rad]`` by conditional integration: the speed is clipped to
    ``[(gamma_min - gamma_k)/T, (gamma_max - gamma_k)/T]`` (and to
    +-``speed_limit_motor_rad_per_s``), so the position lands exactly on a limit, stays there
    with speed 0 while the command points outward, and leaves it at the first sample whose
    command points inward.  The regulators' states are kept from winding up by
    back-calculation (conditioning): whenever the applied speed differs from the commanded
    one, the active regulator's state is corrected, ``x <- x + K (v_applied - v)``, so that its
    output at this sample equals the applied regulator share
    ``v_applied = s_k - K_FF gamma_r1_dot``; then ``x+ = A_d x + B_d e``
    (:func:`discretize_regulator` for K).  A regulator with integral action (a PI speed
    regulator) therefore leaves a limit one sample after the error reverses.  A regulator
    whose high-frequency gain has the sign opposite to its DC gain (eq. 16: -4.015 against
    +3.0, the zero at +13) first pushes *further* outward after a reversal: that is its linear
    response, not wind-up.

    *Scheduling and bumpless transfer (sec. 10, Fig. 27).*  The region is decided on the
    position set point's distance from the trunk centre, ``d_k = |gamma_k -
    trunk_centre_motor_rad|``, with a band centred on the threshold: the centre regulator
    ``C_red_C`` hands over to the end regulator ``C_red_E`` when ``d_k > threshold +
    hysteresis/2`` and takes over again when ``d_k < threshold - hysteresis/2``.  The default
    threshold, 150 motor rad (``cos(150/236) = 0.80``), is where the SMART's dq/dgamma (and with
    it the plant gain) has fallen 20 % from the centre.  Both regulators run every sample on
    the same error; the standby one is in tracking mode, conditioned every sample (same K) so
    that its output equals the applied regulator share.  At a switch the incoming regulator is
    conditioned to the outgoing one's (limited) output *at that sample*, so the speed set
    point at the switch sample is exactly what the outgoing regulator alone would have
    produced; afterwards the incoming regulator's own dynamics take over.  The position is
    continuous by construction (|delta gamma| <= speed limit * T).  A regulator without state
    (a pure gain) cannot be conditioned; switching to it jumps by the gain difference times
    the error.  With N regulators (``regulators``) the same holds at every boundary
    ``i``: region ``i`` hands over to ``i + 1`` when ``d_k > t_i + h_i/2`` and region
    ``i + 1`` back to ``i`` when ``d_k < t_i - h_i/2`` (:func:`region_of`); every standby
    regulator tracks the applied share (:func:`regional_outer_loop_law`).

    *Acceleration output.*  ``"backward_difference"`` (default) gives ``(s_k - s_{k-1})/T``,
    consistent with the speed.  The speed regulator of eq. 17 is biproper (high-frequency gain
    -4.015, Tustin ``D_d`` -3.77; times Du/De = 2740 if the scaled design is used), so a
    *step* in the error steps the speed and the difference is a one-sample impulse: 0.01 ZMP
    units -> about 100 motor rad/s -> 1.1e5 motor rad/s^2, which times the trunk's Psi_hat
    ~ 1.1e-3 V s^2/rad is ~130 V of feedforward for one sample (the inner loop's amplifier
    clips it).  Clamping at a travel limit and the speed limit give the same kind of impulse.
    With a filtered ZMP (the hardware force-sensor filter) the error has no steps and the
    difference is smooth.  ``"zero"`` drops the term; in the loop band (about 1 rad/s) the
    acceleration is about the speed times 1 rad/s, so its feedforward is worth ~0.1 V at most.

    *Feedforward (sec. 9).*  ``s_cmd = K_FF gamma_r1_dot + v`` with K_FF = 1.25; the position
    integrates the total speed (feedforward included).  With ``zmp_loop_enabled=False`` the
    system holds the trunk set point at its initial value (speed and acceleration 0, no
    feedforward), still reports the ZMP error, and accepts ``regulator_centre=None``
    (:meth:`open_loop`).

    *Timing in a diagram.*  The update at ``t_k`` reads the inputs at ``t_k``; a system that
    updates at the same instant (the 0.9 ms sliding-mode loop) reads this system's output from
    before that update, i.e. the set point computed at ``t_{k-1}``, as a hardware cascade of
    two sampled loops would.  Likewise a ``LogVectorOutput`` with period T records at ``t_k``
    the value computed at ``t_{k-1}`` (Drake publishes before the discrete update of the same
    time).
    """

    def __init__(
        self,
        regulator_centre=None,
        regulator_end=None,
        params: ZmpControllerParams | None = None,
        *,
        regulators=None,
    ):
        super().__init__()
        if params is None:
            params = ZmpControllerParams()
        if not isinstance(params, ZmpControllerParams):
            fail("params", "a ZmpControllerParams", type(params).__name__)
        params.validate()
        params = dataclasses.replace(params)  # a private copy: later edits do not leak in
        self._params = params
        T = params.sample_period_s
        self._T = T
        if regulators is not None:
            if regulator_centre is not None or regulator_end is not None:
                fail(
                    "regulators",
                    "either regulators or regulator_centre/regulator_end, not both",
                    "both given",
                )
            if not (
                isinstance(regulators, (list, tuple)) and 1 <= len(regulators) <= MAX_REGULATORS
            ) or any(r is None for r in regulators):
                fail(
                    "regulators",
                    f"a list of 1 to {MAX_REGULATORS} controllers, innermost region first",
                    regulators,
                )
            if len(regulators) <= 2:  # the centre/end schedule, exactly as before
                regulator_centre = regulators[0]
                regulator_end = regulators[1] if len(regulators) == 2 else None
        regional = regulators is not None and len(regulators) > 2
        if regulator_centre is None and not regional and params.zmp_loop_enabled:
            fail("regulator_centre", "a controller when zmp_loop_enabled is True", None)
        if regional:
            slots = [
                self._discrete(r, f"regulators[{i}]", params) for i, r in enumerate(regulators)
            ]
        else:
            slots = [
                None if reg is None else self._discrete(reg, nm, params)
                for reg, nm in (
                    (regulator_centre, "regulator_centre"),
                    (regulator_end, "regulator_end"),
                )
            ]
        self._slots = slots
        self._regional = len(slots) > 2
        count = sum(r is not None for r in slots)
        boundaries = len(params.region_thresholds_motor_rad)
        if (count >= 2 and boundaries != count - 1) or (
            count == 1 and params.switch_thresholds_motor_rad is not None
        ):
            fail(
                "ZmpControllerParams.switch_thresholds_motor_rad",
                f"{max(count - 1, 0)} region boundaries for {count} regulator(s) "
                "(one fewer than the regulators)",
                list(params.region_thresholds_motor_rad),
            )
        self._reg_c = slots[0]
        self._reg_e = None if self._regional else slots[1]
        self._scheduled = count >= 2

        # Stacked regulator data: x_all = [x_0, x_1, ...] (centre/end: [x_C, x_E]).
        orders = [r.order if r is not None else 0 for r in slots]
        n = sum(orders)
        self._orders = orders
        self._nc, self._ne = orders[0], n - orders[0]
        k = len(slots)
        A = np.zeros((n, n))
        B = np.zeros(n)
        Cm = np.zeros((k, n))
        Dv = np.zeros(k)
        Km = np.zeros((n, k))
        offset = 0
        for j, r in enumerate(slots):
            sl = slice(offset, offset + orders[j])
            offset += orders[j]
            if r is None:
                continue
            A[sl, sl] = r.A
            B[sl] = r.B
            Cm[j, sl] = r.C
            Dv[j] = r.D
            Km[sl, j] = r.K
        self._A, self._B, self._Cm, self._Dv, self._Km = A, B, Cm, Dv, Km
        self._can_condition = tuple(bool(np.any(Km[:, j])) for j in range(k))
        # Per-step matrices: v = N [x; e];  x+ = M [x; e; dv]
        # (conditioning x + Km dv followed by A x + B e, in one product).
        self._N = np.ascontiguousarray(np.hstack([Cm, Dv.reshape(k, 1)]))
        self._M = np.ascontiguousarray(np.hstack([A, B.reshape(n, 1), A @ Km]))
        self._z = np.zeros(n + 1 + k)
        self._z_head = self._z[: n + 1]
        self._v = np.zeros(k)

        # Ports.
        self._meas_port = self.DeclareVectorInputPort("zmp", 1)
        self._ref_port = self.DeclareVectorInputPort("zmp_reference", 1)
        self._ankle_port = self.DeclareVectorInputPort("ankle_reference_speed", 1)

        # Discrete state groups: three output groups (C++ state output ports, no Python in
        # the output path) and one internal group [gamma_t, speed, active, x_C, x_E].
        g0 = params.initial_trunk_motor_rad
        a0 = float(self._initial_active(g0))
        self._trunk_index = self.DeclareDiscreteState(BasicVector(np.array([g0, 0.0, 0.0])))
        self._active_index = self.DeclareDiscreteState(BasicVector(np.array([a0])))
        self._error_index = self.DeclareDiscreteState(BasicVector(np.zeros(1)))
        self._int_index = self.DeclareDiscreteState(
            BasicVector(np.concatenate(([g0, 0.0, a0], np.zeros(n))))
        )

        self._trunk_port = self.DeclareStateOutputPort("trunk_motor_reference", self._trunk_index)
        self._active_port = self.DeclareStateOutputPort("active_regulator", self._active_index)
        self._error_port = self.DeclareStateOutputPort("zmp_error", self._error_index)

        self.DeclarePeriodicDiscreteUpdateEvent(T, 0.0, self._update)

        # Scalars cached for the per-step callback.
        self._sign = float(params.error_sign)
        self._kff = float(params.k_ff)
        self._lo, self._hi = params.trunk_min_motor_rad, params.trunk_max_motor_rad
        self._gc = params.trunk_centre_motor_rad
        self._d_up = params.switch_to_end_motor_rad
        self._d_down = params.switch_to_centre_motor_rad
        self._vlim = params.speed_limit_motor_rad_per_s
        self._accel = params.acceleration_output == "backward_difference"
        self._closed = bool(params.zmp_loop_enabled)
        self._core = None if self._regional else self.core_constants()
        self._regional_core = self.regional_constants()

    @staticmethod
    def _discrete(reg, name: str, params: ZmpControllerParams) -> DiscreteRegulator:
        """A continuous controller discretised as the params say, or a
        :class:`DiscreteRegulator` at the controller's period as it is."""
        T = params.sample_period_s
        if isinstance(reg, DiscreteRegulator):
            if abs(reg.sample_period_s - T) > 1e-12 * T:
                fail(
                    name,
                    f"a DiscreteRegulator sampled at the controller's period {T} s",
                    f"sample_period_s = {reg.sample_period_s}",
                )
            return reg
        return discretize_regulator(reg, T, params.discretization, params.regulator_output, name)

    def regulator_matrices(self):
        """``(N, M, Dv)``: the regulators' outputs ``[v_C, v_E] = N [x; e]`` (``Dv e``
        without states) and the state update ``x+ = M [x; e; dv_C; dv_E]``; with N
        regulators one row of ``N`` and one ``dv`` column of ``M`` per regulator."""
        return self._N, self._M, self._Dv

    @property
    def region_count(self) -> int:
        """Number of scheduled regions (1 without scheduling)."""
        return max(1, sum(r is not None for r in self._slots))

    def regional_constants(self) -> RegionalLoopConstants:
        """The constants of :func:`regional_outer_loop_law` (any number of regions)."""
        p = self._params
        scheduled = self._scheduled
        return RegionalLoopConstants(
            float(self._T),
            float(p.trunk_min_motor_rad),
            float(p.trunk_max_motor_rad),
            float(p.trunk_centre_motor_rad),
            tuple(float(d) for d in p.region_switch_up_motor_rad) if scheduled else (),
            tuple(float(d) for d in p.region_switch_down_motor_rad) if scheduled else (),
            float(p.speed_limit_motor_rad_per_s),
            bool(sum(self._orders)),
            tuple(self._can_condition),
        )

    def core_constants(self) -> OuterLoopConstants:
        """The constants of :func:`outer_loop_law` for this controller (centre/end only:
        with more regions, :meth:`regional_constants`)."""
        if self._regional:
            fail(
                "ZmpHinfController.core_constants",
                "a controller with at most 2 regulators (centre/end; outer_loop_law); "
                "use regional_constants",
                f"{self.region_count} regulators",
            )
        return OuterLoopConstants(
            float(self._T),
            float(self._lo),
            float(self._hi),
            float(self._gc),
            float(self._d_up),
            float(self._d_down),
            float(self._vlim),
            bool(self._scheduled),
            bool(self._nc + self._ne),
            bool(self._can_condition[0]),
            bool(self._can_condition[1]),
        )

    # ---- construction helpers ---------------------------------------------------------------
    @classmethod
    def open_loop(cls, params: ZmpControllerParams | None = None) -> "ZmpHinfController":
        """The same system with the ZMP loop off: trunk set point held, speed 0."""
        p = ZmpControllerParams() if params is None else params
        p = dataclasses.replace(p, zmp_loop_enabled=False)
        return cls(None, None, p)

    def initial_region(self, gamma: float) -> int:
        """The region a run starting at trunk set point ``gamma`` begins in."""
        return self._initial_active(gamma)

    def _initial_active(self, gamma: float) -> int:
        if not self._scheduled:
            return REGULATOR_CENTRE
        d = abs(gamma - self._params.trunk_centre_motor_rad)
        return sum(d > t for t in self._params.region_thresholds_motor_rad)

    def set_initial_state(self, context, trunk_motor_rad: float | None = None) -> None:
        """Reset ``context``: trunk set point at ``trunk_motor_rad`` (default the params'
        initial value), speed/acceleration/error 0, regulator states 0, region by position."""
        p = self._params
        g = p.initial_trunk_motor_rad if trunk_motor_rad is None else float(trunk_motor_rad)
        if not (math.isfinite(g) and p.trunk_min_motor_rad <= g <= p.trunk_max_motor_rad):
            fail(
                "trunk_motor_rad",
                f"within [{p.trunk_min_motor_rad}, {p.trunk_max_motor_rad}]",
                trunk_motor_rad,
            )
        a = float(self._initial_active(g))
        ds = context.get_mutable_discrete_state()
        ds.get_mutable_vector(self._trunk_index).SetFromVector(np.array([g, 0.0, 0.0]))
        ds.get_mutable_vector(self._active_index).SetFromVector(np.array([a]))
        ds.get_mutable_vector(self._error_index).SetFromVector(np.zeros(1))
        ds.get_mutable_vector(self._int_index).SetFromVector(
            np.concatenate(([g, 0.0, a], np.zeros(self._nc + self._ne)))
        )

    # ---- accessors --------------------------------------------------------------------------
    def get_zmp_measured_input_port(self):
        """Input port ``zmp``: the measured normalised ZMP."""
        return self._meas_port

    def get_zmp_reference_input_port(self):
        """Input port ``zmp_reference``."""
        return self._ref_port

    def get_ankle_reference_speed_input_port(self):
        """Input port ``ankle_reference_speed`` [motor rad/s] (optional)."""
        return self._ankle_port

    def get_trunk_motor_reference_output_port(self):
        """Output port ``trunk_motor_reference`` (3), layout :data:`TrunkMotorReference`."""
        return self._trunk_port

    def get_active_regulator_output_port(self):
        """Output port ``active_regulator``: REGULATOR_CENTRE or REGULATOR_END."""
        return self._active_port

    def get_zmp_error_output_port(self):
        """Output port ``zmp_error``: the error of the last sample."""
        return self._error_port

    @property
    def params(self) -> ZmpControllerParams:
        """A private copy of the parameters."""
        return self._params

    @property
    def regulator_centre(self) -> DiscreteRegulator | None:
        """The discretised centre speed regulator."""
        return self._reg_c

    @property
    def regulator_end(self) -> DiscreteRegulator | None:
        """The discretised end speed regulator (None without scheduling, or with more than
        two regions: :attr:`regulators`)."""
        return self._reg_e

    @property
    def regulators(self) -> tuple:
        """The discretised speed regulators, region 0 (the centre) first."""
        return tuple(r for r in self._slots if r is not None)

    def regulator_state_slices(self):
        """Slices of the regulators' states in the internal state group: (centre, end), or
        one per regulator with more than two regions."""
        if not self._regional:
            return slice(3, 3 + self._nc), slice(3 + self._nc, 3 + self._nc + self._ne)
        bounds = np.concatenate(([0], np.cumsum(self._orders))) + 3
        return tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]))

    def internal_state_index(self):
        """DiscreteStateIndex of the internal group ``[gamma_t, speed, active, x_C, x_E]``."""
        return self._int_index

    # ---- the per-step update ----------------------------------------------------------------
    def _update(self, context, discrete_state):
        """One sample: error, region, limited speed, conditioned regulator states."""
        e = self._sign * (self._ref_port.Eval(context)[0] - self._meas_port.Eval(context)[0])
        discrete_state.get_mutable_value(self._error_index)[0] = e
        if not self._closed:
            return
        xi = context.get_discrete_state(self._int_index).get_value()
        g_prev, s_prev, a_prev = xi[:3].tolist()
        T = self._T
        ap = self._ankle_port
        ff = self._kff * ap.Eval(context)[0] if ap.HasValue(context) else 0.0

        prev_active = int(a_prev)
        n = self._nc + self._ne
        z = self._z
        if self._regional:
            self._regional_update(discrete_state, xi, e, g_prev, s_prev, prev_active, ff, n)
            return
        if n:
            z[:n] = xi[3:]
            z[n] = e
            np.dot(self._N, self._z_head, out=self._v)
            v0, v1 = self._v.tolist()
        else:
            v0, v1 = (self._Dv * e).tolist()
        g, s, active, dv0, dv1 = outer_loop_law(self._core, g_prev, s_prev, prev_active, ff, v0, v1)

        new_int = discrete_state.get_mutable_value(self._int_index)
        if n:
            z[n + 1] = dv0
            z[n + 2] = dv1
            np.dot(self._M, z, out=new_int[3:])
        new_int[:3] = (g, s, float(active))

        acc = (s - s_prev) / T if self._accel else 0.0
        trunk = TrunkMotorReference(discrete_state.get_mutable_value(self._trunk_index))
        trunk.gamma_t_rad, trunk.gamma_t_dot_rad_per_s, trunk.gamma_t_ddot_rad_per_s2 = g, s, acc
        if active != prev_active:
            discrete_state.get_mutable_value(self._active_index)[0] = float(active)

    def _regional_update(self, discrete_state, xi, e, g_prev, s_prev, prev_active, ff, n):
        """The rest of :meth:`_update` with more than two regulators."""
        z = self._z
        if n:
            z[:n] = xi[3:]
            z[n] = e
            np.dot(self._N, self._z_head, out=self._v)
            v = self._v.tolist()
        else:
            v = (self._Dv * e).tolist()
        g, s, active, dv = regional_outer_loop_law(
            self._regional_core, g_prev, s_prev, prev_active, ff, v
        )
        new_int = discrete_state.get_mutable_value(self._int_index)
        if n:
            z[n + 1 :] = dv
            np.dot(self._M, z, out=new_int[3:])
        new_int[:3] = (g, s, float(active))
        acc = (s - s_prev) / self._T if self._accel else 0.0
        trunk = TrunkMotorReference(discrete_state.get_mutable_value(self._trunk_index))
        trunk.gamma_t_rad, trunk.gamma_t_dot_rad_per_s, trunk.gamma_t_ddot_rad_per_s2 = g, s, acc
        if active != prev_active:
            discrete_state.get_mutable_value(self._active_index)[0] = float(active)
