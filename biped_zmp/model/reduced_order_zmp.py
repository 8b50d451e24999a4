"""The reduced-order ZMP model of Caballero et al. 2004, sec. 4, eq. 2 (Fig. 5).

    ZMP(t) = alpha_0 + alpha_1 gamma - alpha_2 gamma_dot^2 - alpha_3 gamma_ddot

Its coefficients come in closed form from the two-pendulum double-support model (leg and
trunk as rigid links on a level foot, Fig. 4) through the exact SMART kinematics. The
gamma_dot^2 term is where the SMART's second derivative d2q/dgamma2 enters: a joint
acceleration q_ddot = (dq/dgamma) gamma_ddot + (d2q/dgamma2) gamma_dot^2.

For two motors the same expansion gives a gradient alpha_1 (2), a symmetric alpha_2 (2x2)
and alpha_3 (2); :func:`trunk_eq2_coefficients` gives the paper's scalar form, for the trunk
motor with the ankle held.  The chain functions (:func:`chain_zmp_terms`,
:func:`chain_link_motion`, :func:`chain_zmp_m`, :func:`chain_eq2_expansion`) take any number
of pendulums: single support's three (:mod:`biped_zmp.model.single_support_reduced`) use them.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.scalar import ops_for

__all__ = [
    "RigidZmpTerms",
    "Pendulum",
    "chain_zmp_terms",
    "chain_link_motion",
    "chain_zmp_m",
    "Eq2Coefficients",
    "TrunkEq2Coefficients",
    "rigid_zmp_terms",
    "eq2_coefficients",
    "chain_eq2_expansion",
    "trunk_eq2_coefficients",
    "eq2_zmp",
    "ReducedOrderZmpModel_",
    "ReducedOrderZmpModel",
]


@dataclass(frozen=True)
class RigidZmpTerms:
    """The ground reaction of a chain of rigid pendulums on a level foot at given link angles.

    The moment ``Mo`` about the sole point under the ankle and the normal load ``N`` are
    affine in the link accelerations and in the squared link rates (absolute angles theta_i
    from the vertical, positive for a backward lean; one entry per link):

        Mo = Mo_static + a . theta_ddot + b . theta_dot^2,
        N  = N_static  + na . theta_ddot + nb . theta_dot^2,

    and the centre of pressure is Mo / N (forward coordinate, m).
    """

    moment_static_N_m: object
    normal_static_N: float
    moment_per_acceleration: tuple  # a [N m / (rad/s^2)]
    moment_per_rate_squared: tuple  # b [N m / (rad/s)^2]
    normal_per_acceleration: tuple  # na [N / (rad/s^2)]
    normal_per_rate_squared: tuple  # nb [N / (rad/s)^2]
    moment_static_gradient: tuple  # dMo_static / dtheta [N m / rad]


@dataclass(frozen=True)
class Pendulum:
    """One rigid body of the chain: its centre of mass sits at ``sum_k L_k (sin theta_k,
    cos theta_k)`` above the ankle (backward offset, height), ``levers_m`` the ``L_k`` on
    every link (0 where it does not ride on that link), ``link`` the one whose rotation spins
    it (its inertia about its centre of mass enters that link's acceleration term)."""

    mass_kg: float
    inertia_about_com_kg_m2: float
    link: int
    levers_m: tuple


def chain_zmp_terms(pendulums, theta, *, foot, gravity_m_per_s2, total_mass_kg) -> RigidZmpTerms:
    """:class:`RigidZmpTerms` of ``pendulums`` (:class:`Pendulum`) at link angles ``theta``
    on the level ``foot`` (its weight at its forward centre-of-mass position), by Newton-Euler
    about the sole point under the ankle.  Any scalar type (float, AutoDiffXd, Expression).

    Caballero et al. 2004, sec. 4, Fig. 4: two pendulums in double support (leg, trunk),
    three in single support (stance leg, trunk, swing leg).
    """
    ops = ops_for(theta[0])
    g = gravity_m_per_s2
    h = foot.ankle_height_m
    n = len(theta)
    s = [ops.sin(t) for t in theta]
    c = [ops.cos(t) for t in theta]
    zero = 0.0 * s[0]
    moment = foot.mass_kg * g * foot.com_position_m
    a, b, na, nb, grad = ([zero] * n for _ in range(5))
    for p in pendulums:
        m, lever = p.mass_kg, p.levers_m
        P = sum(lever[k] * s[k] for k in range(n))  # backward offset
        H = h + sum(lever[k] * c[k] for k in range(n))  # height above the sole
        moment = moment - m * g * P
        for k in range(n):
            if lever[k] == 0.0:
                continue
            dP, dH = lever[k] * c[k], -lever[k] * s[k]
            a[k] = a[k] + m * (H * dP - P * dH)
            b[k] = b[k] + m * lever[k] * (P * c[k] - H * s[k])
            na[k] = na[k] + m * dH
            nb[k] = nb[k] - m * lever[k] * c[k]
            grad[k] = grad[k] - m * g * dP
        a[p.link] = a[p.link] + p.inertia_about_com_kg_m2
    return RigidZmpTerms(
        moment_static_N_m=moment,
        normal_static_N=total_mass_kg * g,
        moment_per_acceleration=tuple(a),
        moment_per_rate_squared=tuple(b),
        normal_per_acceleration=tuple(na),
        normal_per_rate_squared=tuple(nb),
        moment_static_gradient=tuple(grad),
    )


def chain_link_motion(dq_dgamma, d2q_dgamma2, gamma_dot, gamma_ddot):
    """Absolute link rates and accelerations of a chain on SMART joints: theta_i is the sum
    of the joint angles up to link i, each joint's ``q_dot = q' gamma_dot`` and ``q_ddot =
    q' gamma_ddot + q'' gamma_dot^2``.  Returns ``(rates, accelerations)``."""
    rates, accs = [], []
    w = 0.0 * gamma_dot[0]
    al = 0.0 * gamma_ddot[0]
    for j, k, gd, gdd in zip(dq_dgamma, d2q_dgamma2, gamma_dot, gamma_ddot):
        w = w + j * gd
        al = al + j * gdd + k * gd * gd
        rates.append(w)
        accs.append(al)
    return rates, accs


def chain_zmp_m(terms: RigidZmpTerms, rates, accelerations, *, exact: bool = False):
    """The centre of pressure [m, forward of the sole point under the ankle] of
    ``terms`` moving at link ``rates`` and ``accelerations``: eq. 2's first order in the
    dynamic terms (``exact=False``: ``cop0 + (dMo - cop0 dN) / N``) or the full quotient
    ``Mo / N``."""
    a, b = terms.moment_per_acceleration, terms.moment_per_rate_squared
    na, nb = terms.normal_per_acceleration, terms.normal_per_rate_squared
    n = len(a)
    d_moment = sum(a[i] * accelerations[i] + b[i] * rates[i] * rates[i] for i in range(n))
    d_normal = sum(na[i] * accelerations[i] + nb[i] * rates[i] * rates[i] for i in range(n))
    weight = terms.normal_static_N
    if exact:
        return (terms.moment_static_N_m + d_moment) / (weight + d_normal)
    cop0 = terms.moment_static_N_m / weight
    # d(Mo/N) = (dMo - (Mo/N) dN) / N at rest: first order in the dynamic terms.
    return cop0 + (d_moment - cop0 * d_normal) / weight


def rigid_zmp_terms(params: PrototypeParams, theta1, theta2) -> RigidZmpTerms:
    """:class:`RigidZmpTerms` of the double-support prototype at link angles ``theta1`` (leg),
    ``theta2`` (trunk) [rad]: the two pendulums of :func:`chain_zmp_terms`.

    The same Newton-Euler sums as the full plant (:func:`biped_zmp.model.plant.evaluate_prototype`)
    on a level platform with no loads on the foot, the links rigidly on their SMART rockers.
    """
    leg, trunk = params.leg, params.trunk
    pendulums = (
        Pendulum(leg.mass_kg, leg.inertia_about_com_kg_m2, 0, (leg.com_distance_m, 0.0)),
        Pendulum(
            trunk.mass_kg, trunk.inertia_about_com_kg_m2, 1, (leg.length_m, trunk.com_distance_m)
        ),
    )
    return chain_zmp_terms(
        pendulums,
        (theta1, theta2),
        foot=params.foot,
        gravity_m_per_s2=params.gravity_m_per_s2,
        total_mass_kg=params.foot.mass_kg + leg.mass_kg + trunk.mass_kg,
    )


@dataclass(frozen=True)
class Eq2Coefficients:
    """Eq. 2 for both motors at the operating point ``motor_angles_rad``:

    ZMP = zmp_static + alpha_1 . (gamma - gamma_op) - gamma_dot^T alpha_2 gamma_dot
          - alpha_3 . gamma_ddot   (normalised ZMP; gamma in motor rad)
    """

    motor_angles_rad: tuple
    zmp_static: float  # alpha_0 + alpha_1 . gamma_op: the static ZMP at the operating point
    alpha_1: np.ndarray  # (2) [1 / motor rad]
    alpha_2: np.ndarray  # (2, 2) symmetric [1 / (motor rad/s)^2]
    alpha_3: np.ndarray  # (2) [1 / (motor rad/s^2)]

    @property
    def alpha_0(self) -> float:
        """The constant of eq. 2 written with absolute motor angles."""
        return float(self.zmp_static - self.alpha_1 @ np.asarray(self.motor_angles_rad))


def _link_kinematics(params, gamma1, gamma2):
    """Link angles and the SMART derivatives of both joints at the motor angles."""
    r1, j1, k1 = SmartLinkage(params.ankle_smart).joint_angle_derivatives(gamma1)
    r2, j2, k2 = SmartLinkage(params.trunk_smart).joint_angle_derivatives(gamma2)
    return (r1, r1 + r2), (j1, j2), (k1, k2)


def _normalised(params, cop_m):
    foot = params.foot
    return (cop_m - foot.centre_position_m) / (0.5 * foot.length_m)


def eq2_zmp(params: PrototypeParams, gamma, gamma_dot, gamma_ddot):
    """Eq. 2 with its coefficients evaluated at the current motor angles: the static ZMP of
    the rigid model at ``gamma`` plus the first-order acceleration and squared-speed terms.

    Any scalar type; ``gamma``, ``gamma_dot``, ``gamma_ddot`` are pairs (ankle, trunk).
    """
    (t1, t2), j, k = _link_kinematics(params, gamma[0], gamma[1])
    terms = rigid_zmp_terms(params, t1, t2)
    rates, accs = chain_link_motion(j, k, gamma_dot, gamma_ddot)
    return _normalised(params, chain_zmp_m(terms, rates, accs))


def eq2_coefficients(
    params: PrototypeParams | None = None, motor_angles_rad=None
) -> Eq2Coefficients:
    """:class:`Eq2Coefficients` in closed form at ``motor_angles_rad`` (default: centres)."""
    params = PrototypeParams() if params is None else params
    if motor_angles_rad is None:
        motor_angles_rad = (
            params.ankle_smart.motor_angle_centre_rad,
            params.trunk_smart.motor_angle_centre_rad,
        )
    g1, g2 = (float(v) for v in motor_angles_rad)
    for linkage, value in (
        (SmartLinkage(params.ankle_smart), g1),
        (SmartLinkage(params.trunk_smart), g2),
    ):
        linkage.check_motor_angle(value)
    (t1, t2), (j1, j2), (k1, k2) = _link_kinematics(params, g1, g2)
    terms = rigid_zmp_terms(params, t1, t2)
    cop0, alpha_1, alpha_2, alpha_3 = chain_eq2_expansion(
        terms, (j1, j2), (k1, k2), 0.5 * params.foot.length_m
    )
    return Eq2Coefficients(
        motor_angles_rad=(g1, g2),
        zmp_static=float(_normalised(params, cop0)),
        alpha_1=alpha_1,
        alpha_2=alpha_2,
        alpha_3=alpha_3,
    )


def chain_eq2_expansion(terms, dq_dgamma, d2q_dgamma2, half_foot_m):
    """Eq. 2's coefficients of a chain of links on SMART joints, from its ground reaction.

    ``terms`` holds the reaction's static moment and normal load and their sensitivities to
    the absolute link accelerations and squared rates (:class:`RigidZmpTerms`); link ``i``'s
    absolute angle is the sum of the joint angles up to it, so theta_dot = E gamma_dot with
    ``E[i, m] = dq_m/dgamma_m`` for ``m <= i``, and theta_i's acceleration gains the SMART
    curvature ``d2q_m/dgamma_m^2 gamma_m_dot^2`` of every joint ``m <= i``.
    Returns ``(cop0_m, alpha_1, alpha_2, alpha_3)`` (normalised by ``half_foot_m``).
    """
    n = len(dq_dgamma)
    weight = terms.normal_static_N
    cop0 = terms.moment_static_N_m / weight
    # Sensitivities of the centre of pressure to link accelerations and squared rates.
    A = (
        np.array(
            [
                terms.moment_per_acceleration[i] - cop0 * terms.normal_per_acceleration[i]
                for i in range(n)
            ]
        )
        / weight
    )
    B = (
        np.array(
            [
                terms.moment_per_rate_squared[i] - cop0 * terms.normal_per_rate_squared[i]
                for i in range(n)
            ]
        )
        / weight
    )
    E = np.array([[dq_dgamma[m] if m <= i else 0.0 for m in range(n)] for i in range(n)])
    alpha_3 = -(A @ E) / half_foot_m
    curvature = np.diag([d2q_dgamma2[m] * A[m:].sum() for m in range(n)])
    alpha_2 = -(curvature + E.T @ np.diag(B) @ E) / half_foot_m
    alpha_1 = (np.array(terms.moment_static_gradient) / weight @ E) / half_foot_m
    return cop0, alpha_1, alpha_2, alpha_3


@dataclass(frozen=True)
class TrunkEq2Coefficients:
    """The paper's scalar eq. 2 for the trunk motor (ankle held), at ``trunk_motor_rad``:
    ZMP = alpha_0 + alpha_1 gamma - alpha_2 gamma_dot^2 - alpha_3 gamma_ddot."""

    trunk_motor_rad: float
    alpha_0: float
    alpha_1: float  # [1 / motor rad]
    alpha_2: float  # [1 / (motor rad/s)^2]
    alpha_3: float  # [1 / (motor rad/s^2)]
    source: str  # "closed form" or "least squares"

    @property
    def zero_rad_s(self) -> float:
        """The real zero pair +-sqrt(alpha_1/alpha_3) of the linearised eq. 2 (the plant's
        right-half-plane zero; eq. 9 has it at sqrt(144.1/7.1) = 4.505 rad/s)."""
        ratio = self.alpha_1 / self.alpha_3
        return float(np.sqrt(ratio)) if ratio > 0 else float("nan")


def trunk_eq2_coefficients(
    params: PrototypeParams | None = None,
    trunk_motor_rad: float | None = None,
    ankle_motor_rad: float | None = None,
) -> TrunkEq2Coefficients:
    """Scalar eq. 2 for the trunk motor in closed form (see :func:`eq2_coefficients`)."""
    params = PrototypeParams() if params is None else params
    trunk = (
        params.trunk_smart.motor_angle_centre_rad if trunk_motor_rad is None else trunk_motor_rad
    )
    ankle = (
        params.ankle_smart.motor_angle_centre_rad if ankle_motor_rad is None else ankle_motor_rad
    )
    c = eq2_coefficients(params, (ankle, trunk))
    alpha_1 = float(c.alpha_1[1])
    return TrunkEq2Coefficients(
        trunk_motor_rad=float(trunk),
        alpha_0=float(c.zmp_static - alpha_1 * float(trunk)),
        alpha_1=alpha_1,
        alpha_2=float(c.alpha_2[1, 1]),
        alpha_3=float(c.alpha_3[1]),
        source="closed form",
    )


@template_system("ReducedOrderZmpModel_", __name__)
def ReducedOrderZmpModel_(T):

    class Impl(LeafSystem_[T]):
        """Eq. 2 as a Drake system: the ZMP from the motor angles, speeds and accelerations.

        .. pydrake_system::

            name: ReducedOrderZmpModel
            input_ports:
            - motor_angles
            - motor_speeds
            - motor_accelerations
            output_ports:
            - zmp

        * ``motor_angles`` (2) [motor rad], ``motor_speeds`` (2) [motor rad/s],
          ``motor_accelerations`` (2) [motor rad/s^2]: ankle, trunk.
        * ``zmp`` (1): normalised ZMP by eq. 2 (+-1 at the foot edges, positive forward),
          direct feedthrough, no state.
        """

        def _construct(self, params: PrototypeParams | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            params = PrototypeParams() if params is None else params
            if not isinstance(params, PrototypeParams):
                raise ValueError(
                    f"params = {params!r} is outside the allowed range: a PrototypeParams"
                )
            self.params = params
            self._angles = self.DeclareVectorInputPort("motor_angles", 2)
            self._speeds = self.DeclareVectorInputPort("motor_speeds", 2)
            self._accelerations = self.DeclareVectorInputPort("motor_accelerations", 2)
            self.DeclareVectorOutputPort("zmp", BasicVector_[T](1), self._calc_zmp)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, converter=converter)

        def _calc_zmp(self, context, output):
            """ZMP by eq. 2 at the current inputs."""
            gamma = self._angles.Eval(context)
            gamma_dot = self._speeds.Eval(context)
            gamma_ddot = self._accelerations.Eval(context)
            output.SetAtIndex(0, eq2_zmp(self.params, gamma, gamma_dot, gamma_ddot))

    return Impl


ReducedOrderZmpModel = ReducedOrderZmpModel_[None]
