"""The controller's estimated motor-space model of the prototype (Caballero et al. 2004, sec. 8,
eq. 3).

:class:`EstimatedMotorModel` evaluates the printed Psi_hat, Phi_hat, Upsilon_hat and Delta_hat
of ``Psi gamma_ddot + Phi gamma_dot + Upsilon gamma_dot^2 + Delta = U`` for float, AutoDiffXd or
Expression motor angles.  This is what the sliding-mode inner loop believes; the true prototype
is :mod:`biped_zmp.model.plant`.  The printed formulas, their physical reading and the
observations on the printed numbers are in ``docs/estimated_model.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from biped_zmp.paper.equations import GEAR_RATIO, JOINT_AMPLITUDE_RAD, MOTOR_CENTRE_RAD
from biped_zmp.util.scalar import ops_for
from biped_zmp.util.validation import check_non_negative, check_positive, is_number, require

__all__ = ["MotorTerms", "EstimatedMotorModel", "trig_for"]


def _finite(x) -> bool:
    return is_number(x) and math.isfinite(x)


def _pair(obj, name: str, *, positive: bool = False, nonneg: bool = False):
    value = getattr(obj, name)
    ok = isinstance(value, (tuple, list)) and len(value) == 2 and all(_finite(v) for v in value)
    if ok and positive:
        ok = all(v > 0 for v in value)
    if ok and nonneg:
        ok = all(v >= 0 for v in value)
    allowed = "two finite numbers" + (" > 0" if positive else " >= 0" if nonneg else "")
    require(ok, f"{type(obj).__name__}.{name}", allowed, value)


def _matrix22(obj, name: str):
    value = getattr(obj, name)
    ok = (
        isinstance(value, (tuple, list))
        and len(value) == 2
        and all(
            isinstance(r, (tuple, list)) and len(r) == 2 and all(_finite(v) for v in r)
            for r in value
        )
    )
    require(ok, f"{type(obj).__name__}.{name}", "a 2x2 nested tuple of finite numbers", value)


def trig_for(*xs) -> tuple[Callable, Callable]:
    """``(sin, cos)`` of :func:`biped_zmp.util.scalar.ops_for` for the scalar types of ``xs``."""
    ops = ops_for(*xs)
    return ops.sin, ops.cos


class MotorTerms(NamedTuple):
    """Scalar entries of eq. 3's matrices at one configuration (see
    :meth:`EstimatedMotorModel.motor_terms`).

    ``psi_ij`` [V s^2/rad], ``phi_ij`` [V s/rad], ``ups_ij`` [V s^2/rad^2] (multiplying
    ``gamma_j_dot^2``), ``delta_i`` [V].
    """

    psi11: object
    psi12: object
    psi21: object
    psi22: object
    phi11: object
    phi12: object
    phi21: object
    phi22: object
    ups11: object
    ups12: object
    ups21: object
    ups22: object
    delta1: object
    delta2: object


@dataclass(frozen=True)
class EstimatedMotorModel:
    """The printed estimate of eq. 3 (Caballero et al. 2004, sec. 8); defaults are the printed
    numbers.

    Parameters
    ----------
    torque_to_voltage_V_per_N_m : float
        The printed factor 200.25, read as R/k_t [V/(N m)].
    gear_ratio : float
        Motor rad per SMART crank rad, 236.
    motor_centre_rad : (float, float)
        Motor angles of the crank centres gamma_c, (50, 270) [motor rad].
    joint_amplitude_rad : (float, float)
        a_i in ``q_i = a_i sin((gamma_i - gamma_ci)/236)``, (1/6, 1/2) [rad]; also the
        per-joint multipliers of Upsilon_hat.
    reflected_link_inertia_kg_m2 : 2x2
        The printed ``[[1.0e-6, 1.7e-6], [1.7e-6, 3.0e-6]]`` [kg m^2], link inertia already
        reflected to the motor shaft (multiplied by 200.25 and the cos factors in Psi_hat).
    rotor_inertia_kg_m2 : float
        2.6e-6 [kg m^2], rotor + gearhead inertia at the motor shaft.
    damping_V_s_per_rad : float
        Phi_hat's diagonal, 3.9e-2 [V s/rad].
    quadratic_mass_matrix_kg_m2 : 2x2
        The printed ``[[2.9375, 1.2812], [1.2812, 0.5938]]`` in Upsilon_hat [kg m^2].
    gravity_jacobian : 2x2
        The printed ``[[0.167, 0.167], [0, 0.5]]`` in Delta_hat [rad/rad].
    gravity_torque_N_m : (float, float)
        The printed (20.84, 13.49) [N m], ``m g l_c`` of leg and trunk.
    """

    torque_to_voltage_V_per_N_m: float = 200.25
    gear_ratio: float = GEAR_RATIO
    motor_centre_rad: tuple[float, float] = MOTOR_CENTRE_RAD
    joint_amplitude_rad: tuple[float, float] = JOINT_AMPLITUDE_RAD
    reflected_link_inertia_kg_m2: tuple[tuple[float, float], tuple[float, float]] = (
        (1.0e-6, 1.7e-6),
        (1.7e-6, 3.0e-6),
    )
    rotor_inertia_kg_m2: float = 2.6e-6
    damping_V_s_per_rad: float = 3.9e-2
    quadratic_mass_matrix_kg_m2: tuple[tuple[float, float], tuple[float, float]] = (
        (2.9375, 1.2812),
        (1.2812, 0.5938),
    )
    gravity_jacobian: tuple[tuple[float, float], tuple[float, float]] = ((0.167, 0.167), (0.0, 0.5))
    gravity_torque_N_m: tuple[float, float] = (20.84, 13.49)

    def __post_init__(self):
        cls = type(self).__name__
        for name in ("torque_to_voltage_V_per_N_m", "gear_ratio"):
            check_positive(f"{cls}.{name}", getattr(self, name))
        for name in ("rotor_inertia_kg_m2", "damping_V_s_per_rad"):
            check_non_negative(f"{cls}.{name}", getattr(self, name))
        _pair(self, "motor_centre_rad")
        _pair(self, "joint_amplitude_rad", positive=True)
        _pair(self, "gravity_torque_N_m")
        for name in (
            "reflected_link_inertia_kg_m2",
            "quadratic_mass_matrix_kg_m2",
            "gravity_jacobian",
        ):
            _matrix22(self, name)
        # Psi_hat must stay positive definite for every gamma: the rotor term must be > 0
        # or the link block positive definite.  Checking the rotor term is enough for the
        # printed numbers and simple to state.
        require(
            self.rotor_inertia_kg_m2 > 0,
            f"{cls}.rotor_inertia_kg_m2",
            "> 0 (keeps Psi_hat positive definite at the toggle points)",
            self.rotor_inertia_kg_m2,
        )

    # ------------------------------------------------------------------ helpers
    def scaled_inertia(self, factor: float) -> EstimatedMotorModel:
        """A copy whose whole Psi (rotor and link terms) is multiplied by ``factor``.

        Used by the sampling analysis (an inertia larger than printed); Upsilon and Delta are
        unchanged.
        """
        check_positive("factor", factor)
        m = self.reflected_link_inertia_kg_m2
        return dataclasses.replace(
            self,
            rotor_inertia_kg_m2=self.rotor_inertia_kg_m2 * factor,
            reflected_link_inertia_kg_m2=tuple(tuple(v * factor for v in row) for row in m),
        )

    def _crank(self, gamma1, gamma2, sin, cos):
        n = self.gear_ratio
        c1, c2 = self.motor_centre_rad
        x1 = (gamma1 - c1) / n
        x2 = (gamma2 - c2) / n
        return sin(x1), cos(x1), sin(x2), cos(x2)

    # ---------------------------------------------------------------- fast path
    def motor_terms(self, gamma1, gamma2, sin=None, cos=None) -> MotorTerms:
        """All entries of Psi_hat, Phi_hat, Upsilon_hat and Delta_hat at ``(gamma1, gamma2)``.

        Scalar code (no numpy), for the Drake systems' per-step callbacks.  ``sin``/``cos``
        default to :func:`trig_for` of the arguments.
        """
        if sin is None:
            sin, cos = trig_for(gamma1, gamma2)
        k = self.torque_to_voltage_V_per_N_m
        n = self.gear_ratio
        a1, a2 = self.joint_amplitude_rad
        s1, c1, s2, c2 = self._crank(gamma1, gamma2, sin, cos)
        (m11, m12), (m21, m22) = self.reflected_link_inertia_kg_m2
        jr = k * self.rotor_inertia_kg_m2
        psi11 = k * c1 * m11 * c1 + jr
        psi12 = k * c1 * m12 * c2
        psi21 = k * c2 * m21 * c1
        psi22 = k * c2 * m22 * c2 + jr
        d = self.damping_V_s_per_rad
        (u11, u12), (u21, u22) = self.quadratic_mass_matrix_kg_m2
        ku = k / (n * n)
        l1 = a1 * c1  # left diag(c1/6, c2/2)
        l2 = a2 * c2
        r1 = a1 * s1  # right diag(s1/6, s2/2)
        r2 = a2 * s2
        ups11 = ku * l1 * u11 * r1
        ups12 = ku * l1 * u12 * r2
        ups21 = ku * l2 * u21 * r1
        ups22 = ku * l2 * u22 * r2
        # Link angles theta_1 = q_1, theta_2 = q_1 + q_2 (no platform tilt).
        q1 = a1 * s1
        q2 = a2 * s2
        g1 = (self.gravity_torque_N_m[0] / n) * sin(q1)
        g2 = (self.gravity_torque_N_m[1] / n) * sin(q1 + q2)
        (j11, j12), (j21, j22) = self.gravity_jacobian
        delta1 = -k * c1 * (j11 * g1 + j12 * g2)
        delta2 = -k * c2 * (j21 * g1 + j22 * g2)
        return MotorTerms(
            psi11, psi12, psi21, psi22, d, 0.0, 0.0, d, ups11, ups12, ups21, ups22, delta1, delta2
        )

    # ------------------------------------------------------------ matrix forms
    @staticmethod
    def _array(values, shape):
        if all(isinstance(v, (float, int)) for v in values):
            return np.array(values, dtype=float).reshape(shape)
        return np.array(values, dtype=object).reshape(shape)

    def inertia_matrix(self, gamma: Sequence) -> np.ndarray:
        """Psi_hat(gamma) [V s^2/rad], 2x2."""
        t = self.motor_terms(gamma[0], gamma[1])
        return self._array([t.psi11, t.psi12, t.psi21, t.psi22], (2, 2))

    def damping_matrix(self) -> np.ndarray:
        """Phi_hat [V s/rad], 2x2 (constant)."""
        d = self.damping_V_s_per_rad
        return np.array([[d, 0.0], [0.0, d]])

    def quadratic_matrix(self, gamma: Sequence) -> np.ndarray:
        """Upsilon_hat(gamma) [V s^2/rad^2], 2x2; multiplies ``[g1dot^2, g2dot^2]``.

        Reproduced with the printed sign (the derivative of the sine reading would give the
        opposite sign; see ``docs/estimated_model.md``).
        """
        t = self.motor_terms(gamma[0], gamma[1])
        return self._array([t.ups11, t.ups12, t.ups21, t.ups22], (2, 2))

    def gravity_vector(self, gamma: Sequence) -> np.ndarray:
        """Delta_hat(gamma) [V], length 2 (the platform tilt is not included)."""
        t = self.motor_terms(gamma[0], gamma[1])
        return self._array([t.delta1, t.delta2], (2,))

    def joint_angles(self, gamma: Sequence) -> np.ndarray:
        """``q_i = a_i sin((gamma_i - gamma_ci)/236)`` [rad], length 2."""
        sin, cos = trig_for(gamma[0], gamma[1])
        s1, _, s2, _ = self._crank(gamma[0], gamma[1], sin, cos)
        a1, a2 = self.joint_amplitude_rad
        return self._array([a1 * s1, a2 * s2], (2,))

    def link_angles(self, gamma: Sequence) -> np.ndarray:
        """Link angles against the vertical as the controller sees them [rad], length 2.

        ``theta_1 = q_1``, ``theta_2 = q_1 + q_2``.  The controller does not know the
        platform tilt, so it is absent here (the true ``theta_i`` add it).
        """
        q = self.joint_angles(gamma)
        return self._array([q[0], q[0] + q[1]], (2,))

    def centre(self) -> np.ndarray:
        """The motor configuration at the crank centres [motor rad]."""
        return np.array(self.motor_centre_rad, dtype=float)
