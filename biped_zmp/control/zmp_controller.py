"""Outer loop: the H-infinity ZMP regulator with feedforward and regional scheduling.

Paper sections 7 (eqs. 16-17), 9 and 10.  One discrete Drake system,
:class:`ZmpHinfController`, turns the measured and reference ZMP (normalised, +-1 = foot
edge) and the ankle's reference speed into the trunk motor set point (position, speed,
acceleration) that the sliding-mode inner loop tracks.

Per sample ``k`` (period ``T``, default 0.9 ms, the paper's DSP rate, section 8)::

    e_k      = error_sign * (zmp_reference - zmp_measured)          [ZMP units]
    v_k      = R_a(z) e_k            speed share of the active regulator a   [motor rad/s]
    s_cmd    = K_FF * gamma_r1_dot_k + v_k                         (section 9)
    s_k      = clip(s_cmd, speed limit, travel limits)              [motor rad/s]
    gamma_k  = gamma_{k-1} + T s_{k-1}                              [motor rad]
    a_k      = (s_k - s_{k-1}) / T   (or 0, ``acceleration_output``) [motor rad/s^2]

Which transfer function is the speed regulator (eqs. 16 and 17)
---------------------------------------------------------------
Eq. 16 prints ``C_red(s) = K_red N_red / (s D_red)`` (a pole at 0, relative degree 1) and
eq. 17 writes the speed set point as ``s gamma_t = K_red N_red / D_red e``: the speed is
``s C_red e`` and the trunk *position* set point is ``C_red e``.  This is also the only reading
under which the printed design closes a stable loop: with eq. 9, the Du/De = 740/0.27 scaling
of eq. 11 and ``e = measured - reference``, ``s C_red`` as speed (position ``C_red e``) gives
closed-loop poles with real part <= -1.16, while using ``C_red`` itself as the speed
(an extra integrator) is unstable for either sign and either scaling.  So, by default
(``regulator_output="position"``), the given controller maps the error to the *position* set
point; the system realises the speed regulator ``R(s) = s C(s)`` (the pole at 0 cancels
exactly when the coefficient is exactly 0; C must be strictly proper) and the pole at 0 of C
becomes the explicit position accumulator below.  With ``regulator_output="speed"`` the given
controller is the speed regulator ``R(s)`` itself (proper).

Discretisation
--------------
``R(s)`` is discretised by Tustin (default, ``control.sample_system(method="tustin")``) or
zero-order hold (``"zoh"``).  Tustin keeps the frequency response closest over the loop band
(warping ``(w T/2)^2/3`` is 7e-4 relative at 100 rad/s); ZOH is exact for a sampled-and-held
error (its step response equals the continuous one at the samples).  Either maps a pole at 0
to z = 1 in exact arithmetic; to keep it *exactly* an integrator in floating point, a simple
pole of R(s) at the origin is split off by partial fractions (``R = k0/s + R1``) and realised as
an explicit accumulator with the diagonal entry 1.0 exactly (Tustin: ``x+ = x + T e``,
``y = k0 x + k0 T/2 e``; ZOH: ``y = k0 x``).  A pole *near* 0 (eq. 15's -0.02) stays a stable
pole at ``~exp(-0.02 T)``.  More than one pole of R(s) at the origin is rejected.

The position set point is the forward-Euler (rectangle) integral of the held speed set point,
``gamma_{k+1} = gamma_k + T s_k``: exactly the integral of the zero-order-held speed signal the
inner loop receives, so position and speed references are consistent.  It differs from a
Tustin discretisation of ``C(s) = R(s)/s`` by half a sample (0.45 ms, 0.03 deg of phase at
1 rad/s).  Because the output is computed in the update at ``t_k`` from the inputs at ``t_k``
and stored in discrete state, the regulator's Tustin/ZOH feedthrough ``D_d`` does not create a
direct feedthrough of the Drake system: outputs depend on discrete state only.

Anti-windup
-----------
The trunk position set point is clamped to ``[trunk_min_motor_rad, trunk_max_motor_rad]`` by
*conditional integration*: the speed is clipped to ``[(gamma_min - gamma_k)/T,
(gamma_max - gamma_k)/T]`` (and to +-``speed_limit_motor_rad_per_s``), so the position lands
exactly on a limit, stays there with speed 0 while the command points outward, and leaves it
at the first sample whose command points inward.  The regulators' internal states are kept
from winding up by *back-calculation (conditioning)*: whenever the applied speed differs from
the commanded one, the active regulator's state is corrected, ``x <- x + K (v_applied - v)``,
so that its output at this sample equals the applied regulator share
``v_applied = s_k - K_FF gamma_r1_dot``; then ``x+ = A_d x + B_d e``.  ``K = P C^T / (C P C^T)``
with P from the discrete Riccati equation of the regulator's (A_d, C_d) (Q = I, R = 1e-9 C C^T):
it matches the output exactly, and the construction checks that the conditioned iteration
``A_d (I - K C_d)`` is stable (spectral radius reported by
:meth:`DiscreteRegulator.conditioned_spectral_radius`).  A regulator with integral action
(a PI speed regulator) therefore leaves a limit one sample after the error reverses.  A
regulator whose high-frequency gain has the sign opposite to its DC gain (eq. 16: -4.015
against +3.0, the zero at +13) first pushes *further* outward after a reversal: that is its
linear response, not wind-up.

Scheduling and bumpless transfer (section 10, Fig. 27)
------------------------------------------------------
The region is decided on the position set point's distance from the trunk centre,
``d_k = |gamma_k - trunk_centre_motor_rad|``, with a band centred on the threshold: the centre
regulator ``C_red_C`` hands over to the end regulator ``C_red_E`` when
``d_k > threshold + hysteresis/2`` and takes over again when ``d_k < threshold - hysteresis/2``.
Default threshold 150 motor rad: ``cos(150/236) = 0.80``, where the SMART's dq/dgamma (and with
it the plant gain) has fallen 20 % from the centre (PAPER.md section 2 reading).

Both regulators run every sample on the same error.  The standby one is in *tracking mode*: it
is conditioned every sample (same K as above) so that its output equals the applied regulator
share.  At a switch the incoming regulator is conditioned to the outgoing one's (limited)
output *at that sample*, so the speed set point at the switch sample is exactly what the
outgoing regulator alone would have produced; afterwards the incoming regulator's own dynamics
take over.  The position is continuous by construction (|delta gamma| <= speed limit * T).
A regulator without state (a pure gain) cannot be conditioned; switching to it jumps by the
gain difference times the error.

Acceleration output
-------------------
``"backward_difference"`` (default) gives ``(s_k - s_{k-1})/T``, consistent with the speed.
The speed regulator of eq. 17 is biproper (high-frequency gain -4.015, Tustin ``D_d`` -3.77;
times Du/De = 2740 if the scaled design is used), so a *step* in the error steps the speed and
the difference is a one-sample impulse: 0.01 ZMP units -> about 100 motor rad/s -> 1.1e5
motor rad/s^2, which times the trunk's Psi_hat ~ 1.1e-3 V s^2/rad is ~130 V of feedforward
for one sample (the inner loop's amplifier clips it).  Clamping at a travel limit and the
speed limit give the same kind of impulse.  With a filtered ZMP (the hardware force-sensor
filter) the error has no steps and the difference is smooth.  ``"zero"`` drops the term; in
the loop band (about 1 rad/s) the acceleration is about the speed times 1 rad/s, so its
feedforward is worth ~0.1 V at most.

Feedforward (section 9): ``s_cmd = K_FF gamma_r1_dot + v`` with K_FF = 1.25; the position
integrates the total speed (feedforward included).

With ``zmp_loop_enabled=False`` the system holds the trunk set point at its initial value
(speed and acceleration 0, no feedforward), still reports the ZMP error, and accepts
``regulator_centre=None`` (see :meth:`ZmpHinfController.open_loop`).

Timing in a diagram: the update at ``t_k`` reads the inputs at ``t_k``; a system that updates at
the same instant (the 0.9 ms sliding-mode loop) reads this system's output from before that
update, i.e. the set point computed at ``t_{k-1}``, as a hardware cascade of two sampled loops
would.  Likewise a ``LogVectorOutput`` with period T records at ``t_k`` the value computed at
``t_{k-1}`` (Drake publishes before the discrete update of the same time).

Per-step cost (pydrake 1.51, measured by ``tests/test_zmp_controller.py::test_per_step_cost``,
regulators of order 5 and 1): the update callback about 17 us, one sample in a Simulator about
24 us (a C++ ``ZeroOrderHold`` alone: 1-2 us), i.e. under 3 % of real time at 0.9 ms.  Most of
it is pybind calls (three input ``Eval``, state reads and writes, about 1 us each); the
regulator algebra is two small ``np.dot`` calls into preallocated buffers.
"""

import dataclasses
import math
from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sla
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = [
    "REGULATOR_CENTRE",
    "REGULATOR_END",
    "TRUNK_REFERENCE_LAYOUT",
    "TrunkMotorReference",
    "ZmpControllerParams",
    "DiscreteRegulator",
    "speed_regulator_tf",
    "discretize_regulator",
    "ZmpHinfController",
    "paper_eq16_regulator",
]

#: ``active_regulator`` values.
REGULATOR_CENTRE = 0
REGULATOR_END = 1

#: Layout of ``trunk_motor_reference``: position [motor rad], speed [motor rad/s],
#: acceleration [motor rad/s^2] of the trunk motor set point (gamma_2 in the paper's model,
#: centre 270).  Same sign as the trunk motor angle.
TRUNK_REFERENCE_LAYOUT = ("gamma_t_rad", "gamma_t_dot_rad_per_s", "gamma_t_ddot_rad_per_s2")
TrunkMotorReference = namedview("TrunkMotorReference", list(TRUNK_REFERENCE_LAYOUT))

_DISCRETIZATIONS = ("tustin", "zoh")
_REGULATOR_OUTPUTS = ("position", "speed")
_ACCELERATION_OUTPUTS = ("backward_difference", "zero")


def _fail(name: str, allowed: str, value) -> None:
    raise ValueError(f"{name} = {value!r} is outside the allowed range: {allowed}")


def _is_real(x) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool)


def paper_eq16_regulator() -> ct.TransferFunction:
    """The paper's reduced sixth-order controller, eq. 16, as printed (unscaled).

    ``C_red(s) = -4.015 (s+2.98+-6.24j)(s+30)(s-13)(s+42.4) / (s (s+2.94)(s+1.47+-3.96j)
    (s+100.3+-100.3j))``.  Whether it needs the Du/De = 740/0.27 scaling of eq. 11 and which
    error sign it expects are decided elsewhere (PAPER.md section 5).
    """
    return ct.zpk([-2.98 + 6.24j, -2.98 - 6.24j, -30.0, 13.0, -42.4],
                  [0.0, -2.94, -1.47 + 3.96j, -1.47 - 3.96j, -100.3 + 100.3j, -100.3 - 100.3j],
                  -4.015)


@dataclass
class ZmpControllerParams:
    """Parameters of :class:`ZmpHinfController` (units in the field names).

    Parameters
    ----------
    sample_period_s : float
        Sample period T [s], > 0.  Default 0.9e-3, the paper's DSP sampling time (section 8).
    error_sign : int
        +1: ``e = zmp_reference - zmp_measured``; -1: ``e = zmp_measured - zmp_reference``.
        Default +1 (textbook).  Note: with eq. 9 as printed (negative DC gain) and eq. 16 as
        printed, the stable combination is -1 (module docstring).
    k_ff : float
        Feedforward gain K_FF from the ankle reference speed to the trunk speed set point
        [trunk motor rad per ankle motor rad], finite.  Default 1.25 (section 9).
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
    initial_trunk_motor_rad : float
        Initial trunk position set point [motor rad], within the limits.  Default 270.
    speed_limit_motor_rad_per_s : float
        Magnitude limit of the speed set point [motor rad/s], > 0.  Default 600 (a small DC
        motor's no-load speed, about 5700 rpm; an assumption, the paper prints none).
    zmp_loop_enabled : bool
        False: hold the trunk set point at ``initial_trunk_motor_rad`` with speed 0 (open loop).
    """

    sample_period_s: float = 0.9e-3
    error_sign: int = 1
    k_ff: float = 1.25
    regulator_output: str = "position"
    discretization: str = "tustin"
    acceleration_output: str = "backward_difference"
    trunk_min_motor_rad: float = 270.0 - 340.0
    trunk_max_motor_rad: float = 270.0 + 340.0
    trunk_centre_motor_rad: float = 270.0
    switch_threshold_motor_rad: float = 150.0
    switch_hysteresis_motor_rad: float = 20.0
    initial_trunk_motor_rad: float = 270.0
    speed_limit_motor_rad_per_s: float = 600.0
    zmp_loop_enabled: bool = True

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the first field outside its allowed range."""
        n = "ZmpControllerParams."
        finite = ("sample_period_s", "k_ff", "trunk_min_motor_rad", "trunk_max_motor_rad",
                  "trunk_centre_motor_rad", "switch_threshold_motor_rad",
                  "switch_hysteresis_motor_rad", "initial_trunk_motor_rad",
                  "speed_limit_motor_rad_per_s")
        for f in finite:
            v = getattr(self, f)
            if not (_is_real(v) and math.isfinite(v)):
                _fail(n + f, "a finite real number", v)
        if not self.sample_period_s > 0:
            _fail(n + "sample_period_s", "> 0 s", self.sample_period_s)
        if self.error_sign not in (1, -1) or isinstance(self.error_sign, bool):
            _fail(n + "error_sign", "+1 or -1", self.error_sign)
        if self.regulator_output not in _REGULATOR_OUTPUTS:
            _fail(n + "regulator_output", f"one of {_REGULATOR_OUTPUTS}", self.regulator_output)
        if self.discretization not in _DISCRETIZATIONS:
            _fail(n + "discretization", f"one of {_DISCRETIZATIONS}", self.discretization)
        if self.acceleration_output not in _ACCELERATION_OUTPUTS:
            _fail(n + "acceleration_output", f"one of {_ACCELERATION_OUTPUTS}",
                  self.acceleration_output)
        lo, hi = self.trunk_min_motor_rad, self.trunk_max_motor_rad
        if not lo < hi:
            _fail(n + "trunk_max_motor_rad", f"> trunk_min_motor_rad = {lo}", hi)
        if not lo < self.trunk_centre_motor_rad < hi:
            _fail(n + "trunk_centre_motor_rad", f"strictly inside ({lo}, {hi})",
                  self.trunk_centre_motor_rad)
        if not lo <= self.initial_trunk_motor_rad <= hi:
            _fail(n + "initial_trunk_motor_rad", f"within [{lo}, {hi}]",
                  self.initial_trunk_motor_rad)
        if not self.switch_threshold_motor_rad > 0:
            _fail(n + "switch_threshold_motor_rad", "> 0 motor rad",
                  self.switch_threshold_motor_rad)
        h = self.switch_hysteresis_motor_rad
        if not 0 <= h < 2 * self.switch_threshold_motor_rad:
            _fail(n + "switch_hysteresis_motor_rad",
                  f"0 <= value < 2 * switch_threshold_motor_rad = "
                  f"{2 * self.switch_threshold_motor_rad}", h)
        if not self.speed_limit_motor_rad_per_s > 0:
            _fail(n + "speed_limit_motor_rad_per_s", "> 0 motor rad/s",
                  self.speed_limit_motor_rad_per_s)
        if not isinstance(self.zmp_loop_enabled, (bool, np.bool_)):
            _fail(n + "zmp_loop_enabled", "True or False", self.zmp_loop_enabled)

    @property
    def switch_to_end_motor_rad(self) -> float:
        """Distance from the centre beyond which the end regulator takes over [motor rad]."""
        return self.switch_threshold_motor_rad + 0.5 * self.switch_hysteresis_motor_rad

    @property
    def switch_to_centre_motor_rad(self) -> float:
        """Distance from the centre below which the centre regulator takes over [motor rad]."""
        return self.switch_threshold_motor_rad - 0.5 * self.switch_hysteresis_motor_rad


# --------------------------------------------------------------------------------------------
# Plain-math core: validation, s-multiplication, integrator split, discretisation.
# --------------------------------------------------------------------------------------------

def _tf_coeffs(sys):
    num = np.atleast_1d(np.asarray(np.squeeze(sys.num[0][0]), dtype=float))
    den = np.atleast_1d(np.asarray(np.squeeze(sys.den[0][0]), dtype=float))
    return np.trim_zeros(num, "f") if np.any(num) else np.zeros(1), np.trim_zeros(den, "f")


def _validate_controller(sys, name: str) -> ct.TransferFunction:
    """Return a SISO continuous TransferFunction or raise ValueError naming ``name``."""
    if not isinstance(sys, (ct.TransferFunction, ct.StateSpace)):
        _fail(name, "a python-control TransferFunction or StateSpace", type(sys).__name__)
    if sys.ninputs != 1 or sys.noutputs != 1:
        _fail(name, "a SISO system (1 input, 1 output)", f"{sys.noutputs}x{sys.ninputs}")
    if not (sys.dt is None or sys.dt == 0):
        _fail(name, "a continuous-time system (dt = 0)", f"dt={sys.dt}")
    if isinstance(sys, ct.StateSpace):
        mats = (sys.A, sys.B, sys.C, sys.D)
        if not all(np.all(np.isfinite(m)) for m in mats):
            _fail(name, "finite state-space matrices", "non-finite entries")
        tf = ct.tf(sys)
        if sys.nstates > 0:
            tf = ct.minreal(tf, verbose=False)
    else:
        tf = sys
    num, den = _tf_coeffs(tf)
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))) or den.size == 0:
        _fail(name, "finite transfer-function coefficients", "non-finite or zero denominator")
    if num.size > den.size:
        _fail(name, "a proper system (numerator degree <= denominator degree)",
              f"degrees {num.size - 1}/{den.size - 1}")
    return ct.tf(num, den)


def _origin_poles(den: np.ndarray, rel_tol: float = 1e-9) -> int:
    """Number of trailing (near-)zero coefficients: poles at the origin (|p| < ~rel_tol)."""
    m = 0
    d = den
    while d.size > 1 and abs(d[-1]) <= rel_tol * abs(d[-2]):
        d = d[:-1]
        m += 1
    return m


def speed_regulator_tf(controller, regulator_output: str = "position",
                       name: str = "controller") -> ct.TransferFunction:
    """The continuous speed regulator R(s) (error -> trunk speed set point).

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        SISO, continuous, proper.
    regulator_output : {"position", "speed"}
        ``"position"``: ``controller`` maps the error to the position set point (eq. 16/17) and
        ``R = s C``; a pole of C at the origin is cancelled exactly.  C must be strictly proper.
        ``"speed"``: ``R = C``.
    name : str
        Name used in error messages.
    """
    tf = _validate_controller(controller, name)
    num, den = _tf_coeffs(tf)
    if regulator_output == "speed":
        return tf
    if regulator_output != "position":
        _fail("regulator_output", f"one of {_REGULATOR_OUTPUTS}", regulator_output)
    if not num.size < den.size:
        _fail(name, "strictly proper when regulator_output='position' (s*C must be proper)",
              f"degrees {num.size - 1}/{den.size - 1}")
    if _origin_poles(den) >= 1:
        return ct.tf(num, den[:-1])
    return ct.tf(np.append(num, 0.0), den)


@dataclass(frozen=True)
class DiscreteRegulator:
    """A discretised SISO speed regulator ``x+ = A x + B e``, ``v = C x + D e``.

    ``K`` is the conditioning (back-calculation) gain: ``x + K (v_target - v)`` has output
    ``v_target`` for the same error.  ``integrator_gain`` is k0 of the split-off pole at the
    origin (0 if none); its state is the last one.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    K: np.ndarray
    integrator_gain: float
    continuous: ct.TransferFunction
    sample_period_s: float
    method: str

    @property
    def order(self) -> int:
        return self.A.shape[0]

    def output(self, x, e: float) -> float:
        return float(self.C @ x + self.D * e)

    def conditioned_spectral_radius(self) -> float:
        """Spectral radius of ``A (I - K C)``: the state iteration while conditioned."""
        n = self.order
        if n == 0:
            return 0.0
        M = self.A @ (np.eye(n) - np.outer(self.K, self.C))
        return float(max(abs(np.linalg.eigvals(M))))

    def as_statespace(self) -> ct.StateSpace:
        return ct.ss(self.A, self.B.reshape(-1, 1), self.C.reshape(1, -1), [[self.D]],
                     self.sample_period_s)


def discretize_regulator(controller, sample_period_s: float, method: str = "tustin",
                         regulator_output: str = "position",
                         name: str = "controller") -> DiscreteRegulator:
    """Discretise a continuous regulator into a :class:`DiscreteRegulator`.

    See the module docstring for the choice of R(s), the integrator split and the
    conditioning gain.
    """
    if method not in _DISCRETIZATIONS:
        _fail("discretization", f"one of {_DISCRETIZATIONS}", method)
    R = speed_regulator_tf(controller, regulator_output, name)
    num, den = _tf_coeffs(R)
    T = float(sample_period_s)
    m = _origin_poles(den)
    if m > 1:
        _fail(name, "a speed regulator with at most one pole at the origin",
              f"{m} poles at the origin")
    k0 = 0.0
    if m == 1:
        d1 = den[:-1]
        k0 = float(num[-1] / d1[-1])
        full = np.zeros(den.size)
        full[den.size - num.size:] = num
        rest = full - k0 * np.concatenate(([0.0], d1))
        q = rest[:-1]  # (num - k0 d1) / s: the constant term of rest is zero by construction
        R1 = ct.tf(np.trim_zeros(q, "f") if np.any(q) else [0.0], d1)
    else:
        R1 = R
    n1, d1_ = _tf_coeffs(R1)
    if d1_.size == 1 or not np.any(n1):  # static gain (possibly 0)
        A1 = np.zeros((0, 0)); B1 = np.zeros(0); C1 = np.zeros(0)
        D1 = float(n1[-1] / d1_[0]) if (n1.size == 1 and d1_.size == 1) else 0.0
    else:
        ss1 = ct.tf2ss(R1)
        d = ct.sample_system(ss1, T, method=method)
        A1 = np.asarray(d.A, float); B1 = np.asarray(d.B, float).ravel()
        C1 = np.asarray(d.C, float).ravel(); D1 = float(np.asarray(d.D).ravel()[0])
    if m == 1:
        n = A1.shape[0]
        A = np.zeros((n + 1, n + 1)); A[:n, :n] = A1; A[n, n] = 1.0
        B = np.append(B1, T)
        C = np.append(C1, k0)
        D = D1 + (0.5 * k0 * T if method == "tustin" else 0.0)
    else:
        A, B, C, D = A1, B1, C1, D1
    K = _conditioning_gain(A, C, name)
    return DiscreteRegulator(A=A, B=B, C=C, D=D, K=K, integrator_gain=k0, continuous=R,
                             sample_period_s=T, method=method)


def _conditioning_gain(A: np.ndarray, C: np.ndarray, name: str) -> np.ndarray:
    n = A.shape[0]
    if n == 0 or not np.any(C):
        return np.zeros(n)
    r = 1e-9 * float(C @ C)
    try:
        P = sla.solve_discrete_are(A.T, C.reshape(-1, 1), np.eye(n), np.array([[r]]))
    except (np.linalg.LinAlgError, ValueError):
        P = np.eye(n)
    K = P @ C / float(C @ P @ C)
    rho = max(abs(np.linalg.eigvals(A @ (np.eye(n) - np.outer(K, C)))))
    if not rho < 1.0 + 1e-9:
        K = C / float(C @ C)  # minimum-norm fallback
        rho = max(abs(np.linalg.eigvals(A @ (np.eye(n) - np.outer(K, C)))))
        if not rho < 1.0 + 1e-9:
            _fail(name, "a regulator whose conditioned iteration A(I - K C) is stable "
                  "(observable realisation)", f"spectral radius {rho:.6g}")
    return K


# --------------------------------------------------------------------------------------------
# The Drake system.
# --------------------------------------------------------------------------------------------

class ZmpHinfController(LeafSystem):
    """Outer-loop H-infinity ZMP regulator with feedforward and centre/end scheduling.

    Discrete (period ``params.sample_period_s``); all outputs are discrete state, so the
    system has no direct feedthrough.  Equations, discretisation, anti-windup and the
    bumpless-transfer scheme are in the module docstring (paper eqs. 16-17, sections 9-10).

    .. pydrake_system::

        name: ZmpHinfController
        input_ports:
        - zmp_measured
        - zmp_reference
        - ankle_reference_speed
        output_ports:
        - trunk_motor_reference
        - active_regulator
        - zmp_error

    Ports
    -----
    zmp_measured : 1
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
        0 = centre regulator C_red_C, 1 = end regulator C_red_E.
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
    """

    def __init__(self, regulator_centre, regulator_end=None,
                 params: ZmpControllerParams | None = None):
        super().__init__()
        if params is None:
            params = ZmpControllerParams()
        if not isinstance(params, ZmpControllerParams):
            _fail("params", "a ZmpControllerParams", type(params).__name__)
        params.validate()
        params = dataclasses.replace(params)  # a private copy: later edits do not leak in
        self._params = params
        T = params.sample_period_s
        self._T = T
        if regulator_centre is None and params.zmp_loop_enabled:
            _fail("regulator_centre", "a controller when zmp_loop_enabled is True", None)
        regs = []
        for reg, nm in ((regulator_centre, "regulator_centre"), (regulator_end, "regulator_end")):
            if reg is None:
                regs.append(None)
            else:
                regs.append(discretize_regulator(reg, T, params.discretization,
                                                 params.regulator_output, nm))
        self._reg_c, self._reg_e = regs
        self._scheduled = self._reg_e is not None

        # Stacked regulator data: x_all = [x_C, x_E].
        nc = self._reg_c.order if self._reg_c is not None else 0
        ne = self._reg_e.order if self._reg_e is not None else 0
        n = nc + ne
        self._nc, self._ne = nc, ne
        A = np.zeros((n, n)); B = np.zeros(n)
        Cm = np.zeros((2, n)); Dv = np.zeros(2); Km = np.zeros((n, 2))
        for j, (r, sl) in enumerate(((self._reg_c, slice(0, nc)), (self._reg_e, slice(nc, n)))):
            if r is None:
                continue
            A[sl, sl] = r.A; B[sl] = r.B; Cm[j, sl] = r.C; Dv[j] = r.D; Km[sl, j] = r.K
        self._A, self._B, self._Cm, self._Dv, self._Km = A, B, Cm, Dv, Km
        self._can_condition = (bool(np.any(Km[:, 0])), bool(np.any(Km[:, 1])))
        # Per-step matrices: [v_C, v_E] = N [x; e];  x+ = M [x; e; dv_C; dv_E]
        # (conditioning x + Km dv followed by A x + B e, in one product).
        self._N = np.ascontiguousarray(np.hstack([Cm, Dv.reshape(2, 1)]))
        self._M = np.ascontiguousarray(np.hstack([A, B.reshape(n, 1), A @ Km]))
        self._z = np.zeros(n + 3)
        self._z_head = self._z[: n + 1]
        self._v = np.zeros(2)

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
            BasicVector(np.concatenate(([g0, 0.0, a0], np.zeros(n)))))

        self._trunk_port = self.DeclareStateOutputPort("trunk_motor_reference",
                                                       self._trunk_index)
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

    # ---- construction helpers ---------------------------------------------------------------
    @classmethod
    def open_loop(cls, params: ZmpControllerParams | None = None) -> "ZmpHinfController":
        """The same system with the ZMP loop off: trunk set point held, speed 0."""
        p = ZmpControllerParams() if params is None else params
        p = dataclasses.replace(p, zmp_loop_enabled=False)
        return cls(None, None, p)

    def _initial_active(self, gamma: float) -> int:
        if not self._scheduled:
            return REGULATOR_CENTRE
        d = abs(gamma - self._params.trunk_centre_motor_rad)
        return REGULATOR_END if d > self._params.switch_threshold_motor_rad else REGULATOR_CENTRE

    def set_initial_state(self, context, trunk_motor_rad: float | None = None) -> None:
        """Reset ``context``: trunk set point at ``trunk_motor_rad`` (default the params'
        initial value), speed/acceleration/error 0, regulator states 0, region by position."""
        p = self._params
        g = p.initial_trunk_motor_rad if trunk_motor_rad is None else float(trunk_motor_rad)
        if not (math.isfinite(g) and p.trunk_min_motor_rad <= g <= p.trunk_max_motor_rad):
            _fail("trunk_motor_rad", f"within [{p.trunk_min_motor_rad}, "
                  f"{p.trunk_max_motor_rad}]", trunk_motor_rad)
        a = float(self._initial_active(g))
        ds = context.get_mutable_discrete_state()
        ds.get_mutable_vector(self._trunk_index).SetFromVector(np.array([g, 0.0, 0.0]))
        ds.get_mutable_vector(self._active_index).SetFromVector(np.array([a]))
        ds.get_mutable_vector(self._error_index).SetFromVector(np.zeros(1))
        ds.get_mutable_vector(self._int_index).SetFromVector(
            np.concatenate(([g, 0.0, a], np.zeros(self._nc + self._ne))))

    # ---- accessors --------------------------------------------------------------------------
    def get_zmp_measured_input_port(self):
        return self._meas_port

    def get_zmp_reference_input_port(self):
        return self._ref_port

    def get_ankle_reference_speed_input_port(self):
        return self._ankle_port

    def get_trunk_motor_reference_output_port(self):
        return self._trunk_port

    def get_active_regulator_output_port(self):
        return self._active_port

    def get_zmp_error_output_port(self):
        return self._error_port

    @property
    def params(self) -> ZmpControllerParams:
        return self._params

    @property
    def regulator_centre(self) -> DiscreteRegulator | None:
        """The discretised centre speed regulator."""
        return self._reg_c

    @property
    def regulator_end(self) -> DiscreteRegulator | None:
        """The discretised end speed regulator (None without scheduling)."""
        return self._reg_e

    def regulator_state_slices(self):
        """Slices of the centre and end regulator states in the internal state group."""
        return slice(3, 3 + self._nc), slice(3 + self._nc, 3 + self._nc + self._ne)

    def internal_state_index(self):
        """DiscreteStateIndex of the internal group ``[gamma_t, speed, active, x_C, x_E]``."""
        return self._int_index

    # ---- the per-step update ----------------------------------------------------------------
    def _update(self, context, discrete_state):
        e = self._sign * (self._ref_port.Eval(context)[0] - self._meas_port.Eval(context)[0])
        discrete_state.get_mutable_value(self._error_index)[0] = e
        if not self._closed:
            return
        xi = context.get_discrete_state(self._int_index).get_value()
        g_prev, s_prev, a_prev = xi[:3].tolist()
        T = self._T
        g = g_prev + T * s_prev
        # Guard the accumulated position against roundoff past a limit.
        if g > self._hi:
            g = self._hi
        elif g < self._lo:
            g = self._lo
        ap = self._ankle_port
        ff = self._kff * ap.Eval(context)[0] if ap.HasValue(context) else 0.0

        prev_active = int(a_prev)
        active = prev_active
        if self._scheduled:
            d = abs(g - self._gc)
            if prev_active == REGULATOR_CENTRE:
                if d > self._d_up:
                    active = REGULATOR_END
            elif d < self._d_down:
                active = REGULATOR_CENTRE

        n = self._nc + self._ne
        z = self._z
        if n:
            z[:n] = xi[3:]
            z[n] = e
            np.dot(self._N, self._z_head, out=self._v)
            v0, v1 = self._v.tolist()
        else:
            v0, v1 = (self._Dv * e).tolist()
        v = v1 if prev_active else v0

        s_cmd = ff + v
        # Speed limit and travel limits (conditional integration).
        s_hi = (self._hi - g) / T
        s_lo = (self._lo - g) / T
        if s_hi > self._vlim:
            s_hi = self._vlim
        if s_lo < -self._vlim:
            s_lo = -self._vlim
        if s_cmd > s_hi:
            s = s_hi
        elif s_cmd < s_lo:
            s = s_lo
        else:
            s = s_cmd
        limited = s != s_cmd

        new_int = discrete_state.get_mutable_value(self._int_index)
        if n:
            # Conditioning: the standby regulator always tracks the applied share; the active
            # one when the limits changed its output or when it is the incoming one.
            v_applied = (s - ff) if limited else v
            dv0 = 0.0
            dv1 = 0.0
            if self._can_condition[0] and (active or limited or prev_active):
                dv0 = v_applied - v0
            if self._can_condition[1] and (not active or limited or not prev_active):
                dv1 = v_applied - v1
            z[n + 1] = dv0
            z[n + 2] = dv1
            np.dot(self._M, z, out=new_int[3:])
        new_int[:3] = (g, s, float(active))

        acc = (s - s_prev) / T if self._accel else 0.0
        discrete_state.get_mutable_value(self._trunk_index)[:] = (g, s, acc)
        if active != prev_active:
            discrete_state.get_mutable_value(self._active_index)[0] = float(active)
