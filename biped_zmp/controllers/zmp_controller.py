"""Outer loop: the H-infinity ZMP regulator with feedforward and regional scheduling.

Caballero et al. 2004, sec. 7 (eqs. 16-17), secs. 9 and 10.  One discrete Drake system,
:class:`ZmpHinfController`, turns the measured and reference ZMP (normalised, +-1 = foot edge)
and the ankle's reference speed into the trunk motor set point (position, speed,
acceleration) that the sliding-mode inner loop tracks, by the one law of
:mod:`biped_zmp.controllers.outer_loop_law`.  Its parameters:
:mod:`biped_zmp.controllers.outer_loop_params`; the sampled regulators:
:mod:`biped_zmp.controllers.discrete_regulator` (both re-exported here).  Why the printed
controller maps the error to the trunk *position* set point is in ``docs/readings.md``, (d).
"""

import dataclasses
import math

import control as ct
import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from biped_zmp.controllers.discrete_regulator import (
    DiscreteRegulator,
    discretize_regulator,
    speed_regulator_tf,
)
from biped_zmp.controllers.outer_loop_law import (
    CORE_FUNCTIONS,
    OuterLoopConstants,
    outer_loop_constants,
    outer_loop_law,
    region_of,
)
from biped_zmp.controllers.outer_loop_params import (
    BUMPLESS_TRANSFERS,
    MAX_REGULATORS,
    REGULATOR_CENTRE,
    REGULATOR_END,
    TRUNK_REFERENCE_LAYOUT,
    TrunkMotorReference,
    ZmpControllerParams,
)
from biped_zmp.paper.equations import EQ16_GAIN, EQ16_POLES, EQ16_ZEROS
from biped_zmp.util.validation import fail

__all__ = [
    "REGULATOR_CENTRE",
    "REGULATOR_END",
    "TRUNK_REFERENCE_LAYOUT",
    "BUMPLESS_TRANSFERS",
    "TrunkMotorReference",
    "ZmpControllerParams",
    "DiscreteRegulator",
    "speed_regulator_tf",
    "discretize_regulator",
    "OuterLoopConstants",
    "outer_loop_law",
    "region_of",
    "CORE_FUNCTIONS",
    "MAX_REGULATORS",
    "ZmpHinfController",
    "paper_eq16_regulator",
]


def paper_eq16_regulator() -> ct.TransferFunction:
    """The reduced sixth-order controller of eq. 16 as printed (scaled units, monic factors).

    ``C_red(s) = -4.015 (s+2.98+-6.24j)(s+30)(s-13)(s+42.4) / (s (s+2.94)(s+1.47+-3.96j)
    (s+100.3+-100.3j))`` (:data:`biped_zmp.paper.equations.EQ16_ZEROS` etc.).  On the unscaled
    plant it needs the factor :data:`~biped_zmp.paper.equations.DU_OVER_DE` of eq. 11 and the
    error sign :data:`~biped_zmp.paper.equations.ERROR_SIGN` (``docs/readings.md``).
    """
    return ct.zpk(list(EQ16_ZEROS), list(EQ16_POLES), EQ16_GAIN)


class ZmpHinfController(LeafSystem):
    """Outer-loop H-infinity ZMP regulator with feedforward and regional scheduling.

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
    trunk_centre_motor_rad|``, with a band centred on each threshold: region ``i`` hands over
    to ``i + 1`` when ``d_k > t_i + h_i/2`` and region ``i + 1`` back to ``i`` when ``d_k <
    t_i - h_i/2`` (:func:`~biped_zmp.controllers.outer_loop_law.region_of`).  The default
    centre/end threshold, 150 motor rad (``cos(150/236) = 0.80``), is where the SMART's
    dq/dgamma (and with it the plant gain) has fallen 20 % from the centre.  The outgoing
    regulator sets the speed at the switch sample.  With ``bumpless_transfer="observability"``
    (default) the incoming regulator's state is then set from the outgoing one's so that, with
    the error held, its output and first difference continue the outgoing one's exactly and
    its outputs over ``bumpless_window_s`` in least squares
    (:mod:`biped_zmp.controllers.bumpless_transfer`); the standby regulators track the applied
    speed (gain K) and, while a limit is active at the switch, the incoming free response after
    the window is also pulled onto its tracked state's, so that the outgoing regulator's
    wind-up is not carried into slow modes.  ``"conditioning"``: the standby regulators run in tracking mode, corrected every sample
    (gain K) so that their output equals the applied one; ``"none"``: they run uncorrected.
    The position is continuous by construction (|delta gamma| <= speed limit * T).  A
    regulator without state (a pure gain) cannot be initialised; switching to it jumps by the
    gain difference times the error.  ``freeze_region_from_s`` stops switching from a time on:
    the counterfactual run in which the outgoing regulator stays on.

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
            named = [(r, f"regulators[{i}]") for i, r in enumerate(regulators)]
        else:
            if regulator_centre is None and regulator_end is not None:
                fail("regulator_centre", "a controller when regulator_end is given", None)
            if regulator_centre is None and params.zmp_loop_enabled:
                fail("regulator_centre", "a controller when zmp_loop_enabled is True", None)
            named = [
                (r, nm)
                for r, nm in (
                    (regulator_centre, "regulator_centre"),
                    (regulator_end, "regulator_end"),
                )
                if r is not None
            ]
        self._regulators = tuple(self._discrete(r, nm, params) for r, nm in named)
        self._from_list = regulators is not None
        count = len(self._regulators)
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
        self._scheduled = count >= 2
        self._orders = [r.order for r in self._regulators]
        # A placeholder regulator-free constant set for the open loop (never stepped).
        self._law = outer_loop_constants(self._regulators or (_ZERO_GAIN,), params)
        n = int(self._law.n)  # the regulators' states, the law's previous error and its flag
        self._n_states = n
        # The per-sample update runs the law on the same constants as Python floats and lists:
        # the same IEEE operations as on numpy scalars (so the same bits), several times
        # cheaper per operation.
        self._law_floats = self._law._replace(
            **{k: v.tolist() for k, v in self._law._asdict().items() if isinstance(v, np.ndarray)}
        )
        self._work = [0.0] * int(self._law.m)

        # Ports.
        self._meas_port = self.DeclareVectorInputPort("zmp", 1)
        self._ref_port = self.DeclareVectorInputPort("zmp_reference", 1)
        self._ankle_port = self.DeclareVectorInputPort("ankle_reference_speed", 1)

        # Discrete state groups: three output groups (C++ state output ports, no Python in
        # the output path) and one internal group [gamma_t, speed, active, x_0, x_1, ...,
        # e_prev, flag]: zeros, so the law's first error increment is 0 (outer_loop_law).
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
        self._accel = params.acceleration_output == "backward_difference"
        self._closed = bool(params.zmp_loop_enabled)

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

    def law_constants(self) -> OuterLoopConstants:
        """What :func:`~biped_zmp.controllers.outer_loop_law.outer_loop_law` reads for this
        controller (every backend runs the law on these)."""
        return self._law

    @property
    def region_count(self) -> int:
        """Number of scheduled regions (1 without scheduling)."""
        return max(1, len(self._regulators))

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
            np.concatenate(([g, 0.0, a], np.zeros(self._n_states)))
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
        """Output port ``active_regulator``: the region index (REGULATOR_CENTRE or
        REGULATOR_END with two)."""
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
        return self._regulators[0] if self._regulators else None

    @property
    def regulator_end(self) -> DiscreteRegulator | None:
        """The discretised end speed regulator (None without scheduling, or with more than
        two regions: :attr:`regulators`)."""
        return self._regulators[1] if len(self._regulators) == 2 else None

    @property
    def regulators(self) -> tuple:
        """The discretised speed regulators, region 0 (the centre) first."""
        return self._regulators

    def regulator_state_slices(self):
        """Slices of the regulators' states in the internal state group, one per regulator
        (centre, end with two)."""
        bounds = np.concatenate(([0], np.cumsum(self._orders))) + 3
        return tuple(slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]))

    def internal_state_index(self):
        """DiscreteStateIndex of the internal group ``[gamma_t, speed, active, x_0, ...,
        e_prev, flag]`` (the flag: 1 once e_prev holds an error)."""
        return self._int_index

    # ---- the per-step update ----------------------------------------------------------------
    def _update(self, context, discrete_state):
        """One sample: error, then :func:`outer_loop_law`."""
        e = self._sign * float(self._ref_port.Eval(context)[0] - self._meas_port.Eval(context)[0])
        discrete_state.get_mutable_value(self._error_index)[0] = e
        if not self._closed:
            return
        # Drake hands the update the current discrete state to change (the region is left
        # as it is unless it switches): the internal group is read from there.
        internal = discrete_state.get_mutable_value(self._int_index)
        xi = internal.tolist()
        g_prev, s_prev, a_prev = xi[:3]
        ap = self._ankle_port
        ff = self._kff * float(ap.Eval(context)[0]) if ap.HasValue(context) else 0.0
        prev_active = int(a_prev)
        x_next = [0.0] * self._n_states
        g, s, active = outer_loop_law(
            self._law_floats,
            context.get_time(),
            g_prev,
            s_prev,
            prev_active,
            ff,
            e,
            xi[3:],
            x_next,
            self._work,
        )
        acc = (s - s_prev) / self._T if self._accel else 0.0
        # [gamma_t, speed, active, x_0, ...] and TRUNK_REFERENCE_LAYOUT.
        internal[:] = [g, s, float(active), *x_next]
        discrete_state.get_mutable_value(self._trunk_index)[:] = (g, s, acc)
        if active != prev_active:
            discrete_state.get_mutable_value(self._active_index)[0] = float(active)


#: The stand-in regulator of an open-loop controller's constants (a zero gain).
_ZERO_GAIN = DiscreteRegulator(
    A=np.zeros((0, 0)),
    B=np.zeros(0),
    C=np.zeros(0),
    D=0.0,
    K=np.zeros(0),
    integrator_gain=0.0,
    continuous=ct.tf([0.0], [1.0]),
    sample_period_s=1.0,
    method="tustin",
)
