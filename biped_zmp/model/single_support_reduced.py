"""The reduced-order ZMP model of single support: three coupled inverted pendulums
(Caballero et al. 2004, sec. 4, Fig. 4, eq. 2).

    ZMP(t) = alpha_0 + alpha_1 . gamma - gamma_dot^T alpha_2 gamma_dot - alpha_3 . gamma_ddot

Stance leg, trunk and swing leg are rigid pendulums on the flat stance foot, driven by the
three motors through the exact SMART kinematics (:mod:`biped_zmp.model.smart`); the
coefficients come in closed form at an operating point by the same n-pendulum expansion
as double support (:mod:`biped_zmp.model.reduced_order_zmp`'s chain functions).  With ``exact=True``
:func:`single_support_zmp` is the rigid model's full centre of pressure (not linearised in
the dynamic terms); it is what :class:`biped_zmp.model.single_support.SingleSupportPlant`
outputs with the foot flat and no push.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from biped_zmp.model.reduced_order_zmp import (
    Pendulum,
    RigidZmpTerms,
    chain_eq2_expansion,
    chain_link_motion,
    chain_zmp_m,
    chain_zmp_terms,
)
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.validation import require

__all__ = [
    "SingleSupportEq2",
    "TrunkEq2",
    "pendulum_zmp_terms",
    "single_support_zmp",
    "single_support_eq2",
    "trunk_eq2",
    "SingleSupportReducedZmp_",
    "SingleSupportReducedZmp",
]


def pendulum_zmp_terms(params: SingleSupportParams, theta) -> RigidZmpTerms:
    """The three pendulums' ground reaction at link angles ``theta`` = (leg, trunk, swing)
    [rad] (flat foot, no push): :func:`biped_zmp.model.reduced_order_zmp.chain_zmp_terms`
    with the leg on ``lc1``, the trunk on ``l1`` then ``lc2``, the swing leg on ``l1`` then
    ``-lc3`` (it hangs down at zero).  Any scalar type."""
    leg, trunk, swing = params.leg, params.trunk, params.swing
    pendulums = (
        Pendulum(leg.mass_kg, leg.inertia_about_com_kg_m2, 0, (leg.com_distance_m, 0.0, 0.0)),
        Pendulum(
            trunk.mass_kg,
            trunk.inertia_about_com_kg_m2,
            1,
            (leg.length_m, trunk.com_distance_m, 0.0),
        ),
        Pendulum(
            swing.mass_kg,
            swing.inertia_about_com_kg_m2,
            2,
            (leg.length_m, 0.0, -swing.com_distance_m),
        ),
    )
    return chain_zmp_terms(
        pendulums,
        theta,
        foot=params.foot,
        gravity_m_per_s2=params.gravity_m_per_s2,
        total_mass_kg=params.total_mass_kg,
    )


def _kinematics(params, gamma):
    """Link angles, rates-per-motor-rate and curvature factors through the three SMARTs."""
    r, j, k = zip(
        *(SmartLinkage(sp).joint_angle_derivatives(gm) for sp, gm in zip(params.smarts, gamma))
    )
    theta = (r[0], r[0] + r[1], r[0] + r[1] + r[2])
    return theta, j, k


def _normalised(params, cop_m):
    foot = params.foot
    return (cop_m - foot.centre_position_m) / (0.5 * foot.length_m)


def single_support_zmp(
    params: SingleSupportParams, gamma, gamma_dot, gamma_ddot, *, exact: bool = False
):
    """Normalised ZMP of the three pendulums from the motor angles, speeds, accelerations.

    ``exact=False``: eq. 2 with coefficients at the current angles (static ZMP plus the
    first-order acceleration and squared-speed terms); ``exact=True``: the full quotient
    Mo / N.  Any scalar type; each argument is (ankle, trunk, swing hip).
    """
    theta, j, k = _kinematics(params, gamma)
    terms = pendulum_zmp_terms(params, theta)
    rates, accs = chain_link_motion(j, k, gamma_dot, gamma_ddot)
    return _normalised(params, chain_zmp_m(terms, rates, accs, exact=exact))


@dataclass(frozen=True)
class SingleSupportEq2:
    """Eq. 2 for the three motors at ``motor_angles_rad``:

    ZMP = zmp_static + alpha_1 . (gamma - gamma_op) - gamma_dot^T alpha_2 gamma_dot
          - alpha_3 . gamma_ddot   (normalised ZMP; gamma in motor rad)
    """

    motor_angles_rad: tuple
    zmp_static: float
    alpha_1: np.ndarray  # (3) [1 / motor rad]
    alpha_2: np.ndarray  # (3, 3) symmetric [1 / (motor rad/s)^2]
    alpha_3: np.ndarray  # (3) [1 / (motor rad/s^2)]

    @property
    def alpha_0(self) -> float:
        """The constant of eq. 2 written with absolute motor angles."""
        return float(self.zmp_static - self.alpha_1 @ np.asarray(self.motor_angles_rad))


def single_support_eq2(
    params: SingleSupportParams | None = None, motor_angles_rad=None
) -> SingleSupportEq2:
    """:class:`SingleSupportEq2` in closed form (default: the upright posture)."""
    params = SingleSupportParams() if params is None else params
    gamma = params.motor_centres_rad if motor_angles_rad is None else motor_angles_rad
    gamma = tuple(float(v) for v in gamma)
    require(
        len(gamma) == 3,
        "motor_angles_rad",
        "three motor angles (ankle, trunk, swing hip)",
        motor_angles_rad,
    )
    for sp, value in zip(params.smarts, gamma):
        SmartLinkage(sp).check_motor_angle(value)
    theta, j, k = _kinematics(params, gamma)
    terms = pendulum_zmp_terms(params, theta)
    cop0, alpha_1, alpha_2, alpha_3 = chain_eq2_expansion(terms, j, k, 0.5 * params.foot.length_m)
    return SingleSupportEq2(
        motor_angles_rad=gamma,
        zmp_static=float(_normalised(params, cop0)),
        alpha_1=alpha_1,
        alpha_2=alpha_2,
        alpha_3=alpha_3,
    )


@dataclass(frozen=True)
class TrunkEq2:
    """The paper's scalar eq. 2 for the trunk motor (ankle and swing hip held):
    ZMP = alpha_0 + alpha_1 gamma - alpha_2 gamma_dot^2 - alpha_3 gamma_ddot."""

    trunk_motor_rad: float
    alpha_0: float
    alpha_1: float  # [1 / motor rad]
    alpha_2: float  # [1 / (motor rad/s)^2]
    alpha_3: float  # [1 / (motor rad/s^2)]

    @property
    def zero_rad_s(self) -> float:
        """The real zero pair +-sqrt(alpha_1/alpha_3) of the linearised eq. 2 [rad/s]."""
        ratio = self.alpha_1 / self.alpha_3
        return float(np.sqrt(ratio)) if ratio > 0 else float("nan")


def trunk_eq2(params: SingleSupportParams | None = None, motor_angles_rad=None) -> TrunkEq2:
    """Scalar eq. 2 for the trunk motor (see :func:`single_support_eq2`)."""
    c = single_support_eq2(params, motor_angles_rad)
    trunk = c.motor_angles_rad[1]
    alpha_1 = float(c.alpha_1[1])
    return TrunkEq2(
        trunk_motor_rad=trunk,
        alpha_0=float(c.zmp_static - alpha_1 * trunk),
        alpha_1=alpha_1,
        alpha_2=float(c.alpha_2[1, 1]),
        alpha_3=float(c.alpha_3[1]),
    )


@template_system("SingleSupportReducedZmp_", __name__)
def SingleSupportReducedZmp_(T):

    class Impl(LeafSystem_[T]):
        """Eq. 2 for single support as a Drake system (no state, direct feedthrough).

        .. pydrake_system::

            name: SingleSupportReducedZmp
            input_ports:
            - motor_angles
            - motor_speeds
            - motor_accelerations
            output_ports:
            - zmp

        Inputs (3 each): ankle, trunk, swing hip [motor rad, motor rad/s, motor rad/s^2].
        ``zmp`` (1): normalised ZMP, eq. 2 (or the exact quotient with ``exact=True``).
        """

        def _construct(
            self, params: SingleSupportParams | None = None, exact: bool = False, converter=None
        ):
            LeafSystem_[T].__init__(self, converter)
            params = SingleSupportParams() if params is None else params
            require(
                isinstance(params, SingleSupportParams),
                "SingleSupportReducedZmp.params",
                "a SingleSupportParams",
                type(params).__name__,
            )
            self.params = params
            self.exact = bool(exact)
            self._angles = self.DeclareVectorInputPort("motor_angles", 3)
            self._speeds = self.DeclareVectorInputPort("motor_speeds", 3)
            self._accelerations = self.DeclareVectorInputPort("motor_accelerations", 3)
            self.DeclareVectorOutputPort("zmp", BasicVector_[T](1), self._calc_zmp)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, exact=other.exact, converter=converter)

        def _calc_zmp(self, context, output):
            """ZMP by eq. 2 at the current inputs."""
            output.SetAtIndex(
                0,
                single_support_zmp(
                    self.params,
                    self._angles.Eval(context),
                    self._speeds.Eval(context),
                    self._accelerations.Eval(context),
                    exact=self.exact,
                ),
            )

    return Impl


SingleSupportReducedZmp = SingleSupportReducedZmp_[None]
