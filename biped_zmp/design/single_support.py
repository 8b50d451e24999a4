"""The single-support cascade's design (Caballero et al. 2004, sec. 4): the servo model and
the regulator's plant, the outer-loop regulator, the inner loop's gain on the sampled loop and
the trunk set point's acceleration limit.

* The inner loop's E_RK (sec. 8 prints 0.22 V s/rad for the compliant double-support
  prototype) is scaled to the stiffest value at which the sampled linear loop of the rigid
  single-support robot has no sign-alternating mode: its fastest eigenvalue is deadbeat
  (:func:`deadbeat_inner_loop_gain_scale`).
* The trunk set point's acceleration is limited so that eq. 2's alpha_3 term moves the ZMP by
  at most a stated share of the half-foot (:func:`trunk_acceleration_limit`).

Numbers and choices: ``docs/single_support.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import control as ct
import numpy as np
from pydrake.systems.primitives import Linearize
from scipy.linalg import expm
from scipy.optimize import brentq

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.design.chain import ReducedRegulatorDesign, design_regulator
from biped_zmp.design.weights import MixedSensitivityWeights, PerformanceWeightParameters
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.model.single_support import FLAT, SingleSupportPlant
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import trunk_eq2
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_number, check_positive

__all__ = [
    "TRUNK_ACCELERATION_ZMP_BUDGET",
    "sampled_inner_loop_eigenvalues",
    "inner_loop_spectral_radius",
    "deadbeat_inner_loop_gain_scale",
    "single_support_inner_loop_gains",
    "trunk_acceleration_limit",
    "ServoModel",
    "servo_model",
    "design_plant",
    "design_single_support_regulator",
]

#: The share of the half-foot that the trunk's acceleration may move the ZMP by (eq. 2's
#: alpha_3 times the set point's acceleration limit): small against the push it balances.
TRUNK_ACCELERATION_ZMP_BUDGET = 0.1


def sampled_inner_loop_eigenvalues(
    params: SingleSupportParams | None = None,
    gains: SlidingModeGains | None = None,
    swing_gains: SlidingModeGains | None = None,
) -> np.ndarray:
    """Eigenvalues of the linear sampled inner loop on the flat-foot robot at rest.

    The controllers' linear part inside the boundary layer,
    ``U = -E_RK (k_l + k_s / s_a) (Lambda e + e_dot)``, zero-order held at the sample period,
    on the three motors coupled through the robot (``servo_model``'s voltage model); the
    swing hip runs on the first channel's gains.
    """
    gains = single_support_inner_loop_gains(params) if gains is None else gains
    swing_gains = gains if swing_gains is None else swing_gains
    sys = servo_model(params).voltage_model
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    kv = gains.linear_speed_gain_V_s_per_rad() + swing_gains.linear_speed_gain_V_s_per_rad()[:1]
    lam = tuple(gains.lam) + tuple(swing_gains.lam[:1])
    K = np.hstack([np.diag(kv) @ np.diag(lam), np.diag(kv)])
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    phi = expm(aug * gains.sample_period_s)
    return np.linalg.eigvals(phi[:n, :n] - phi[:n, n:] @ K)


def inner_loop_spectral_radius(
    params: SingleSupportParams | None = None,
    gains: SlidingModeGains | None = None,
    swing_gains: SlidingModeGains | None = None,
) -> float:
    """Spectral radius of :func:`sampled_inner_loop_eigenvalues`."""
    return float(np.max(np.abs(sampled_inner_loop_eigenvalues(params, gains, swing_gains))))


def _scaled_printed_gains(scale: float) -> SlidingModeGains:
    printed = SlidingModeGains()
    return dataclasses.replace(printed, e_rk=tuple(scale * e for e in printed.e_rk))


@lru_cache(maxsize=8)
def deadbeat_inner_loop_gain_scale(params: SingleSupportParams | None = None) -> float:
    """The E_RK scale (both channels, of the printed 0.22 V s/rad) at which the sampled inner
    loop's fastest eigenvalue is zero.

    Below it every eigenvalue is real-positive or a slow pair (the loop creeps to its
    surfaces); above it the fastest becomes negative, a mode that alternates sign from sample
    to sample, which the motor voltage's direct path into the ZMP passes straight to the foot
    (at the printed scale 1 it has left the unit circle: spectral radius 7.0).  The spectral
    radius itself cannot choose: from about 0.05 up to the root it is ``exp(-Lambda_1 T)`` =
    0.987, set by the sliding surfaces, not by E_RK.
    """

    def fastest(scale: float) -> float:
        ev = sampled_inner_loop_eigenvalues(params, _scaled_printed_gains(scale))
        return float(np.min(ev.real))

    # The printed gains are far past the root; 1/50 of them are far below it.
    return float(brentq(fastest, 0.02, 1.0, xtol=1e-10))


def single_support_inner_loop_gains(
    params: SingleSupportParams | None = None, scale: float | None = None
) -> SlidingModeGains:
    """The printed sliding-mode gains with E_RK multiplied by ``scale`` (both channels);
    None: :func:`deadbeat_inner_loop_gain_scale` of ``params``."""
    if scale is None:
        scale = deadbeat_inner_loop_gain_scale(params)
    check_positive("scale", scale)
    return _scaled_printed_gains(float(scale))


def trunk_acceleration_limit(
    params: SingleSupportParams | None = None, zmp_budget: float = TRUNK_ACCELERATION_ZMP_BUDGET
) -> float:
    """The trunk set point's acceleration limit [motor rad/s^2]: ``zmp_budget / |alpha_3|``
    with eq. 2's alpha_3 of the trunk motor at the upright posture (its largest over the
    travel), so that the set point's acceleration moves the ZMP by at most ``zmp_budget``."""
    check_number(
        "zmp_budget", zmp_budget, 0.0, 1.0, lo_open=True, allowed="(0, 1] of the half-foot"
    )
    return float(zmp_budget / abs(trunk_eq2(params).alpha_3))


@dataclass(frozen=True)
class ServoModel:
    """The flat-foot robot at rest with ideal position servos on the motors.

    True ZMP (normalised) = ``zmp_per_motor_rad . dgamma + zmp_per_motor_rad_s2 . gamma_ddot``
    to first order (the speed term vanishes at rest); ``voltage_model`` is Drake's
    linearisation with the foot coordinate removed (states gamma, gamma_dot; input U).
    """

    motor_angles_rad: tuple
    zmp_per_motor_rad: np.ndarray  # (3) [1 / motor rad]
    zmp_per_motor_rad_s2: np.ndarray  # (3) [1 / (motor rad/s^2)]
    zmp_per_motor_rad_s: np.ndarray  # (3), zero up to rounding
    voltage_model: ct.StateSpace

    def trunk_zero_rad_s(self) -> float:
        """The real zero pair +-sqrt(-k0/k2) of the trunk motor's servo model [rad/s]."""
        ratio = -self.zmp_per_motor_rad[1] / self.zmp_per_motor_rad_s2[1]
        return math.sqrt(ratio) if ratio > 0 else math.nan


@lru_cache(maxsize=16)
def servo_model(params: SingleSupportParams | None = None, motor_angles_rad=None) -> ServoModel:
    """Drake ``Linearize`` of the flat-foot plant at rest, reduced to the servo form (cached:
    pass ``motor_angles_rad`` as a tuple).

    ``gamma_ddot = A_m x + B_m U`` gives ``U = B_m^-1 (gamma_ddot - A_m x)``; substituted in
    the true ZMP's ``C x + D U`` this is a map from (gamma, gamma_dot, gamma_ddot).
    """
    params = SingleSupportParams() if params is None else params
    plant = SingleSupportPlant(params, mode=FLAT)
    context = plant.CreateDefaultContext()
    x = plant.model.rest_state(motor_angles_rad)
    context.SetContinuousState(x)
    plant.get_motor_voltage_input_port().FixValue(context, plant.model.holding_voltage(x))
    plant.get_trunk_external_force_input_port().FixValue(context, [0.0, 0.0])
    lin = Linearize(
        plant,
        context,
        input_port_index=plant.get_motor_voltage_input_port().get_index(),
        output_port_index=plant.GetOutputPort("true_zmp").get_index(),
    )
    keep = [1, 2, 3, 5, 6, 7]  # the flat mode's foot rows are zero
    A = np.asarray(lin.A())[np.ix_(keep, keep)]
    B = np.asarray(lin.B())[keep]
    C = np.asarray(lin.C())[:, keep]
    D = np.asarray(lin.D())
    per_acc = (D @ np.linalg.inv(B[3:]))[0]
    per_pos = C[0, :3] - per_acc @ A[3:, :3]
    per_vel = C[0, 3:] - per_acc @ A[3:, 3:]
    sys = ct.ss(
        A,
        B,
        C,
        D,
        inputs=[f"motor_voltage_V[{i}]" for i in range(3)],
        outputs=["true_zmp"],
        name="single_support_voltage_model",
    )
    return ServoModel(tuple(float(v) for v in x[1:4]), per_pos, per_acc, per_vel, sys)


def design_plant(
    params: SingleSupportParams | None = None, sensors: ForceSensorParams | None = None
) -> ct.TransferFunction:
    """Trunk motor angle [motor rad] -> measured ZMP at the upright posture (servo model).

    ``(k2 s^2 + k0) F(s)`` with F the force-sensor filter (unity DC gain; the measured ZMP is
    F times the true one to first order, both cells having the same filter) -- eq. 9's form.
    """
    params = SingleSupportParams() if params is None else params
    sensors = ForceSensorParams(foot=params.foot) if sensors is None else sensors
    servo = servo_model(params)
    den = np.asarray(sensors.filter_denominator, dtype=float)
    k0, k2 = float(servo.zmp_per_motor_rad[1]), float(servo.zmp_per_motor_rad_s2[1])
    return ct.tf(
        [k2 * den[-1], 0.0, k0 * den[-1]],
        den,
        inputs="trunk_motor_angle",
        outputs="zmp",
        name="G_single_support",
    )


@lru_cache(maxsize=8)
def design_single_support_regulator(
    params: SingleSupportParams | None = None, bandwidth_rad_s: float | None = None
) -> ReducedRegulatorDesign:
    """The outer-loop regulator for single support: the package's design chain on
    :func:`design_plant`, scaled by eq. 11's Du/De.

    Weights: eq. 10 (W_G), eq. 12 (W_u) and eq. 13's W_P with its bandwidth moved with the
    plant's right-half-plane zero (``bandwidth_rad_s`` default ``4 / 4.505`` times the zero,
    the ratio of eq. 13 to eq. 9).
    """
    params = SingleSupportParams() if params is None else params
    plant = design_plant(params)
    if bandwidth_rad_s is None:
        zero = servo_model(params).trunk_zero_rad_s()
        bandwidth_rad_s = pm.W_B_RAD_S / math.sqrt(-pm.G_P_NUM[-1] / pm.G_P_NUM[0]) * zero
    check_positive("bandwidth_rad_s", bandwidth_rad_s)
    weights = MixedSensitivityWeights.from_parameters(
        performance=PerformanceWeightParameters(bandwidth_rad_s=float(bandwidth_rad_s))
    )
    scaled = ct.ss(
        pm.DU_OVER_DE * plant, inputs=["trunk_motor_angle_scaled"], outputs=["zmp_scaled"]
    )
    return design_regulator(plant=scaled, weights=weights)
