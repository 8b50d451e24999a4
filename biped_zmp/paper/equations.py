"""The paper's printed numbers and outer-loop transfer functions, as python-control objects.

Every number here is copied from Caballero, Armada and Akinfiev, "Robust Cascade Controller
for Nonlinearly Actuated Biped Robots: Experimental Evaluation", IJRR 23(10-11), 2004
(Caballero et al. 2004, sec. 7, eqs. 9-17, and the prototype values of secs. 8-9). This module
holds data only; the design code that uses it is :mod:`biped_zmp.design.hinf`, which also
documents how the printed controllers are to be read (sign of the error, scaling, gain
convention).

Signals and units
-----------------
``trunk_motor_angle``
    Deviation of the trunk (upper, index 2) motor angle gamma_2 from its centre value 270,
    in the paper's motor units (the unit in which Du = 740 spans the SMART travel).
``zmp``
    ZMP normalised to half the foot length (+-1 = foot edge), deviation from the operating point.
``*_scaled``
    The same signal divided by its scale: gamma / Du for the motor angle, zmp / De for the ZMP
    and the ZMP error (eq. 11).
``zmp_error``
    ``zmp - zmp_reference`` (measured minus reference). This sign is not printed in the
    paper; it is the one under which the printed gain K_c = -4.015 closes a stable loop
    (:data:`ERROR_SIGN`, see :mod:`biped_zmp.design.hinf`).
"""

from __future__ import annotations

import control as ct
import numpy as np

__all__ = [
    "G_P_NUM",
    "G_P_DEN",
    "W_G_NUM",
    "W_G_DEN",
    "DU_MOTOR",
    "DE_ZMP",
    "G_PE_PRINTED_GAIN",
    "DU_OVER_DE",
    "ERROR_SIGN",
    "SAMPLE_PERIOD_S",
    "GEAR_RATIO",
    "MOTOR_CENTRE_RAD",
    "JOINT_AMPLITUDE_RAD",
    "K_FF",
    "W_U",
    "M_T",
    "A_T",
    "W_B_RAD_S",
    "W_P_NUM",
    "W_P_DEN",
    "EQ15_GAIN",
    "EQ15_ZEROS",
    "EQ15_POLES",
    "EQ16_GAIN",
    "EQ16_ZEROS",
    "EQ16_POLES",
    "plant_gp",
    "plant_gpe",
    "plant_gpe_printed",
    "uncertainty_weight_wg",
    "performance_weight_wp_printed",
    "controller_eq15",
    "controller_eq16",
    "controller_eq16_speed",
]

# --- eq. 9: identified nominal model, trunk motor angle -> normalised ZMP, centre point ----
G_P_NUM = (7.1, 0.0, -144.1)
G_P_DEN = (1.0, 86.2, 3718.0, 93908.0, 1.185e6)

# --- eq. 10: multiplicative uncertainty weight (dimensionless) ------------------------------
W_G_NUM = (14.8, 121.6, 498.9, 1199.0, 1441.0)
W_G_DEN = (1.0, 18.3, 167.3, 896.3, 2401.0)

# --- eq. 11: scaling. G_Pe = (Du/De) G_P --------------------------------------------------
DU_MOTOR = 740.0  # Du: largest trunk motor excursion, motor units (about the whole SMART travel)
DE_ZMP = 0.27  # De: largest ZMP error, normalised ZMP units
# The paper prints the product as 2.75e3, but 740/0.27 = 2740.74 (0.34 % lower). We use
# 740/0.27 everywhere; this constant only reproduces the printed line of eq. 11.
G_PE_PRINTED_GAIN = 2.75e3
#: Du/De of eq. 11: the factor between the printed (scaled) controllers and the unscaled plant.
DU_OVER_DE = DU_MOTOR / DE_ZMP

# --- the error sign: not printed. e = zmp - zmp_ref (measured minus reference) is the one
# under which the printed gain K_c = -4.015 closes a stable loop; see biped_zmp.design.hinf.
ERROR_SIGN = -1

# --- sec. 8: the prototype's sampling and the estimated model's SMART reading -------------
SAMPLE_PERIOD_S = 0.9e-3  # the DSP's sample period, both loops [s]
GEAR_RATIO = 236.0  # motor rad per SMART crank rad: the 1/236 in cos((gamma - gamma_c)/236)
MOTOR_CENTRE_RAD = (50.0, 270.0)  # gamma_c of the ankle and trunk motors [motor rad]
# a_i of q_i = a_i sin((gamma_i - gamma_ci)/236), ankle and trunk [rad]
JOINT_AMPLITUDE_RAD = (1.0 / 6.0, 1.0 / 2.0)

# --- sec. 9: feedforward gain, ankle reference speed -> trunk speed set point --------------
K_FF = 1.25  # trunk motor rad per ankle motor rad

# --- eq. 12: control weight (on C S, scaled units) ----------------------------------------
W_U = 0.15

# --- eq. 13: performance weight W_P = (s/M_t + w_b)/(s + A_t w_b) ---------------------------
M_T = 2.0  # M_t: bound on |S| at high frequency (overshoot)
A_T = 1.0 / 200.0  # A_t: bound on |S(0)| (steady-state error)
W_B_RAD_S = 4.0  # w_b [rad/s]: closed-loop bandwidth
W_P_NUM = (0.5, 4.0)  # eq. 13 as printed
W_P_DEN = (1.0, 0.02)

# --- eq. 15: ninth-order controller C = K_c N(s)/D(s), monic factors (s - z) ---------------
EQ15_GAIN = -4.015
EQ15_ZEROS = (-8.35, -6.47 + 2.68j, -6.47 - 2.68j, -2.68 + 6.47j, -2.68 - 6.47j, -23.2, 13.0, -47.9)
EQ15_POLES = (
    -0.02,
    -3.8 + 1.1j,
    -3.8 - 1.1j,
    -1.6 + 4.0j,
    -1.6 - 4.0j,
    -6.6 + 4.6j,
    -6.6 - 4.6j,
    -101.0 + 101.0j,
    -101.0 - 101.0j,
)

# --- eq. 16: sixth-order controller C_red = K_red N_red/(s D_red) --------------------------
EQ16_GAIN = -4.015
EQ16_ZEROS = (-2.98 + 6.24j, -2.98 - 6.24j, -30.0, 13.0, -42.4)
EQ16_POLES = (0.0, -2.94, -1.47 + 3.96j, -1.47 - 3.96j, -100.3 + 100.3j, -100.3 - 100.3j)


def _poly(roots) -> np.ndarray:
    return np.real(np.poly(np.asarray(roots, dtype=complex)))


def plant_gp() -> ct.TransferFunction:
    """Eq. 9: nominal ZMP model ``trunk_motor_angle`` [motor units] -> ``zmp`` [normalised].

    DC gain -144.1/1.185e6 = -1.216e-4 normalised ZMP per motor unit; zeros at +-4.505 rad/s.
    """
    return ct.tf(G_P_NUM, G_P_DEN, inputs="trunk_motor_angle", outputs="zmp", name="G_P")


def plant_gpe(du_motor: float = DU_MOTOR, de_zmp: float = DE_ZMP) -> ct.TransferFunction:
    """Eq. 11: scaled plant G_Pe = (Du/De) G_P, ``trunk_motor_angle_scaled`` -> ``zmp_scaled``.

    Uses Du/De = 740/0.27 = 2740.74, not the printed 2.75e3 (see :data:`G_PE_PRINTED_GAIN`).
    """
    k = du_motor / de_zmp
    return ct.tf(
        np.multiply(k, G_P_NUM),
        G_P_DEN,
        inputs="trunk_motor_angle_scaled",
        outputs="zmp_scaled",
        name="G_Pe",
    )


def plant_gpe_printed() -> ct.TransferFunction:
    """Eq. 11 exactly as printed, with the rounded factor 2.75e3."""
    return ct.tf(
        np.multiply(G_PE_PRINTED_GAIN, G_P_NUM),
        G_P_DEN,
        inputs="trunk_motor_angle_scaled",
        outputs="zmp_scaled",
        name="G_Pe_printed",
    )


def uncertainty_weight_wg() -> ct.TransferFunction:
    """Eq. 10: multiplicative uncertainty weight W_G (dimensionless, acts on T).

    |W_G(0)| = 1441/2401 = 0.60, |W_G(inf)| = 14.8.
    """
    return ct.tf(W_G_NUM, W_G_DEN, inputs="zmp_scaled", outputs="z_w_g", name="W_G")


def performance_weight_wp_printed() -> ct.TransferFunction:
    """Eq. 13 as printed: W_P = (0.5 s + 4)/(s + 0.02) (dimensionless, acts on S)."""
    return ct.tf(W_P_NUM, W_P_DEN, inputs="zmp_error_scaled", outputs="z_w_p", name="W_P")


def _controller(zeros, poles, gain, output, name) -> ct.TransferFunction:
    return ct.tf(
        gain * _poly(zeros), _poly(poles), inputs="zmp_error_scaled", outputs=output, name=name
    )


def controller_eq15() -> ct.TransferFunction:
    """Eq. 15, ninth order: ``zmp_error_scaled`` -> ``trunk_motor_angle_scaled``.

    Read as C(s) = K_c prod(s - z_i)/prod(s - p_j) with K_c = -4.015 (monic factors, so
    C(s) ~ K_c/s at high frequency), acting on the *scaled* plant G_Pe with the error
    e = (zmp - zmp_ref)/De. See :mod:`biped_zmp.design.hinf` for the evidence.
    """
    return _controller(EQ15_ZEROS, EQ15_POLES, EQ15_GAIN, "trunk_motor_angle_scaled", "C_eq15")


def controller_eq16() -> ct.TransferFunction:
    """Eq. 16, sixth order: C_red = K_red N_red/(s D_red), K_red = -4.015, monic factors.

    Output is the (scaled) trunk motor *angle*: the 1/s of eq. 16 is part of the position
    controller; the speed set point of eq. 17 is s C_red = K_red N_red/D_red
    (:func:`controller_eq16_speed`).
    """
    return _controller(EQ16_ZEROS, EQ16_POLES, EQ16_GAIN, "trunk_motor_angle_scaled", "C_eq16")


def controller_eq16_speed() -> ct.TransferFunction:
    """Eq. 17: speed set point s C_red(s) = K_red N_red(s)/D_red(s) (biproper, fifth order).

    ``zmp_error_scaled`` -> ``trunk_motor_speed_scaled`` [(motor units/s)/Du].
    """
    poles = [p for p in EQ16_POLES if p != 0.0]
    return _controller(EQ16_ZEROS, poles, EQ16_GAIN, "trunk_motor_speed_scaled", "C_eq16_speed")
