"""The true simulated prototype: two links in double support on a tilting platform.

Leg and trunk are driven by two voltage-controlled DC motors through the SMART four-bar
linkages (:mod:`biped_zmp.model.smart`) and a torsional compliance at each joint (their
structural modes); the foot rests on two load cells on the platform (Caballero et al. 2004,
sec. 3).  This is the machine that the estimate of sec. 8, eq. 3 only approximates; its
calibration to eq. 9 is in ``docs/calibration.md``.

Equations (internal horizontal axis ``x`` points *backward*, ``z`` up; angles are positive for
a backward lean, :mod:`biped_zmp.model.params`):

* Links (Lagrange, absolute angles, ankle point A accelerating with the platform)::

      M(theta) theta_ddot + h(theta, theta_dot, a_A) = [tau_1 - tau_2, tau_2]
      M = [[I1c + m1 lc1^2 + m2 l1^2, m2 l1 lc2 cos(theta1 - theta2)],
           [m2 l1 lc2 cos(theta1 - theta2), I2c + m2 lc2^2]]
      h1 = m2 l1 lc2 sin(theta1 - theta2) theta2_dot^2 + (m1 lc1 + m2 l1) n1 . (a_A - g_vec)
      h2 = -m2 l1 lc2 sin(theta1 - theta2) theta1_dot^2 + m2 lc2 n2 . (a_A - g_vec)

  with ``n_i = (cos theta_i, -sin theta_i)`` and ``tau_i`` the joint torque of the compliance
  between SMART rocker angle ``r_i(gamma_i)`` and link joint angle ``q_i``.
* Motors (eq. 3 in its physical form, armature inductance neglected)::

      J_m gamma_ddot = k_t (sat(U) - k_e gamma_dot) / R - b gamma_dot - (dr/dgamma) tau + tau_stop

* Ground reaction: Newton-Euler on foot + loads + links, moments about the sole point O under
  the ankle, with every body's absolute acceleration (platform motion included).  The two load
  cells carry the normal component; their positions then fix how it splits.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector_,
    ContinuousStateIndex,
    LeafSystem_,
    ValueProducer,
)
from scipy.optimize import fsolve

from biped_zmp.model import core
from biped_zmp.model.core import PlantConstants
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import end_stop_tables, smart_linkage
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.memo import BoundedMemo
from biped_zmp.util.scalar import backend_name
from biped_zmp.util.validation import fail, require

__all__ = [
    "PrototypeScalars",
    "prototype_scalars",
    "PlantState",
    "PlatformMotion",
    "evaluate_prototype",
    "plant_constants",
    "mechanical_energy",
    "static_equilibrium_state",
    "BipedPlant",
    "BipedPlant_",
    "holding_voltage",
    "centre_of_mass_forward_m",
    "reflected_rigid_dynamics",
]

PlantState = namedview(
    "PlantState",
    [
        "gamma1",
        "gamma2",  # motor-shaft angles [motor rad]
        "q1",
        "q2",  # link joint angles (ankle, trunk) relative to the proximal body [rad]
        "gamma1_dot",
        "gamma2_dot",  # [motor rad/s]
        "q1_dot",
        "q2_dot",  # [rad/s]
    ],
)

PlatformMotion = namedview(
    "PlatformMotion",
    [
        "tilt_rad",  # positive heel down (same sense as the link angles)
        "tilt_rate_rad_per_s",
        "tilt_accel_rad_per_s2",
    ],
)

#: Rows of the ``motor_state`` and ``joint_state`` outputs in the :data:`PlantState` layout.
_MOTOR_ROWS = [
    PlantState.get_fields().index(n) for n in ("gamma1", "gamma2", "gamma1_dot", "gamma2_dot")
]
_JOINT_ROWS = [PlantState.get_fields().index(n) for n in ("q1", "q2", "q1_dot", "q2_dot")]
#: Entries of the dynamics cache (:data:`~biped_zmp.model.core.PLANT_OUTPUTS`) behind the
#: ``load_cell_forces`` and ``true_zmp`` outputs.
_CELL_ROWS = slice(core.PLANT_OUTPUTS.index("rear_N"), core.PLANT_OUTPUTS.index("front_N") + 1)
_ZMP_ROWS = slice(core.PLANT_OUTPUTS.index("true_zmp"), core.PLANT_OUTPUTS.index("true_zmp") + 1)


class PrototypeScalars:
    """Scalars pulled out of the parameter tree once, for a cheap per-step evaluation.

    :func:`plant_constants` turns them into the float core's
    :class:`~biped_zmp.model.core.PlantConstants`.  A batch of copies
    (:mod:`biped_zmp.simulation.batch`) builds one attribute by attribute with arrays over
    the copies, and may add ``linkage_pair``: both joints' SMART kinematics in one call.
    """

    def __init__(self, p: PrototypeParams):
        self.params = p
        self.g = p.gravity_m_per_s2
        self.m1, self.l1, self.lc1, self.I1 = (
            p.leg.mass_kg,
            p.leg.length_m,
            p.leg.com_distance_m,
            p.leg.inertia_about_com_kg_m2,
        )
        self.m2, self.lc2, self.I2 = (
            p.trunk.mass_kg,
            p.trunk.com_distance_m,
            p.trunk.inertia_about_com_kg_m2,
        )
        self.M11 = self.I1 + self.m1 * self.lc1**2 + self.m2 * self.l1**2
        self.M12 = self.m2 * self.l1 * self.lc2
        self.M22 = self.I2 + self.m2 * self.lc2**2
        self.G1 = self.m1 * self.lc1 + self.m2 * self.l1
        self.G2 = self.m2 * self.lc2
        f = p.foot
        self.depth = p.platform.pivot_depth_m
        self.ankle_z = f.ankle_height_m + self.depth  # ankle above the pivot, platform frame
        self.sole_z = self.depth
        self.mf, self.If = f.mass_kg, f.inertia_about_com_kg_m2
        self.foot_com = (-f.com_position_m, f.com_height_m + self.depth)  # backward x, z
        self.load_z = f.load_height_m + self.depth
        self.s_rear, self.s_front = f.rear_cell_position_m, f.front_cell_position_m
        self.zmp_centre, self.zmp_half = f.centre_position_m, 0.5 * f.length_m
        motors = (p.ankle_motor, p.trunk_motor)
        self.Jm = tuple(m.rotor_inertia_kg_m2 for m in motors)
        self.kt_over_R = tuple(
            m.torque_constant_N_m_per_A / m.armature_resistance_ohm for m in motors
        )
        self.ke = tuple(m.back_emf_V_s_per_rad for m in motors)
        self.b = tuple(m.viscous_friction_N_m_s_per_rad for m in motors)
        self.Umax = tuple(m.voltage_limit_V for m in motors)
        comps = (p.ankle_compliance, p.trunk_compliance)
        self.k = tuple(c.stiffness_N_m_per_rad for c in comps)
        self.c = tuple(c.damping_N_m_s_per_rad for c in comps)
        self.half_backlash = tuple(0.5 * c.backlash_rad for c in comps)
        self.linkages = (smart_linkage(p.ankle_smart), smart_linkage(p.trunk_smart))
        self.stop_lo, self.stop_hi = end_stop_tables(
            self.linkages, p.end_stops.crank_limit_fraction
        )
        self.k_stop = p.end_stops.stiffness_N_m_per_rad
        self.c_stop = p.end_stops.damping_N_m_s_per_rad

    @property
    def core(self) -> PlantConstants:
        """:func:`plant_constants` of these constants (built once)."""
        held = _CORE_CONSTANTS.get(self)
        if held is None:
            held = _CORE_CONSTANTS[self] = plant_constants(self)
        return held


# Kept outside the instances: a batch copies every instance attribute of a PrototypeScalars.
_CORE_CONSTANTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
# The scalars by prototype: a run's set-up reads them in several places (the resting point,
# the holding voltage, the constants, the end stops).
_SCALARS = BoundedMemo(PrototypeScalars, limit=16)


def prototype_scalars(params: PrototypeParams) -> PrototypeScalars:
    """The :class:`PrototypeScalars` of ``params``, one object shared by equal parameters
    (read-only: a batch copies the attributes it needs)."""
    return _SCALARS(params)


def plant_constants(K) -> PlantConstants:
    """The float core's :class:`~biped_zmp.model.core.PlantConstants` of a
    :class:`PrototypeScalars` (or a :class:`~biped_zmp.model.params.PrototypeParams`)."""
    if isinstance(K, PrototypeParams):
        return prototype_scalars(K).core
    return PlantConstants(
        K.g,
        K.m1,
        K.l1,
        K.lc1,
        K.I1,
        K.m2,
        K.lc2,
        K.I2,
        K.M11,
        K.M12,
        K.M22,
        K.G1,
        K.G2,
        K.ankle_z,
        K.sole_z,
        K.mf,
        K.If,
        K.foot_com[0],
        K.foot_com[1],
        K.load_z,
        K.s_rear,
        K.s_front,
        K.zmp_centre,
        K.zmp_half,
        K.Jm[0],
        K.Jm[1],
        K.kt_over_R[0],
        K.kt_over_R[1],
        K.ke[0],
        K.ke[1],
        K.b[0],
        K.b[1],
        K.Umax[0],
        K.Umax[1],
        K.k[0],
        K.k[1],
        K.c[0],
        K.c[1],
        K.half_backlash[0],
        K.half_backlash[1],
        K.stop_lo[0],
        K.stop_lo[1],
        K.stop_hi[0],
        K.stop_hi[1],
        K.k_stop,
        K.c_stop,
        K.linkages[0].core,
        K.linkages[1].core,
    )


#: The float core by backend name (biped_zmp.util.scalar.backend_name).
_BACKENDS = {"float": core, "numpy": core.NUMPY, "drake": core.DRAKE}


def _as_floats(values):
    # Python floats are several times cheaper than numpy float64 scalars.
    return values if type(values[0]) is float else [float(v) for v in values]


def evaluate_prototype(K: PrototypeScalars, x, u_volts, platform, loads, *, want_forces=True):
    """Evaluate the prototype's dynamics at one instant.

    Works for any Drake scalar with ordered comparisons (float, AutoDiffXd), for
    ``symbolic.Expression`` (``where_greater`` becomes ``if_then_else``) and for float numpy
    arrays with one entry per copy (:mod:`biped_zmp.simulation.batch`): the float core
    :func:`biped_zmp.model.core.prototype` in the backend of ``x[0]``'s type.  Floats (numpy
    float64 included) are converted to Python floats; the arithmetic, and so the result, is
    the same operation for operation on every backend.

    Parameters
    ----------
    K : PrototypeScalars
    x : sequence of 8 scalars in :data:`PlantState` order
    u_volts : 2 motor voltage commands [V] (saturated here at the amplifier limit)
    platform : tilt, tilt rate, tilt acceleration
    loads : 4 scalars, [mass1_kg, position1_m, mass2_kg, position2_m] (the ``foot_loads`` port)

    Returns
    -------
    dict with ``xdot`` (8), ``theta`` (link angles), ``rocker`` (SMART rocker angles) and,
    with ``want_forces``, ``cells`` (rear, front normal loads [N]), ``normal_N``,
    ``moment_N_m`` (about the sole point under the ankle, positive backward lean) and
    ``true_zmp`` (normalised centre of pressure).
    """
    kind = backend_name(x[0])
    if kind == "float":
        x, u_volts = _as_floats(x), _as_floats(u_volts)
        platform, loads = _as_floats(platform), _as_floats(loads)
    fns = _BACKENDS[kind]
    P = K.core
    pair = getattr(K, "linkage_pair", None)
    if pair is not None:
        (r1, r2), (j1, j2) = pair(x[0], x[1])
    else:
        r1, j1 = fns.smart_joint_ratio(P.smart1, x[0])
        r2, j2 = fns.smart_joint_ratio(P.smart2, x[1])
    y = fns.prototype_dynamics(P, x, u_volts, platform, loads, r1, r2, j1, j2, want_forces)
    out = {"xdot": y[:8], "theta": (y[8], y[9]), "rocker": (r1, r2)}
    if want_forces:
        out["cells"] = (y[10], y[11])
        out["normal_N"] = y[12]
        out["moment_N_m"] = y[13]
        out["true_zmp"] = y[14]
    return out


def mechanical_energy(params: PrototypeParams, x) -> float:
    """Kinetic + potential energy [J] of the prototype on a *fixed* level platform.

    Used by the conservation test: with friction, damping and back-EMF set to zero and no
    voltage, this is constant.
    """
    K = prototype_scalars(params)
    gd = (x[4], x[5])
    th1, th2 = x[2], x[2] + x[3]
    th1d, th2d = x[6], x[6] + x[7]
    kinetic = 0.5 * (K.Jm[0] * gd[0] ** 2 + K.Jm[1] * gd[1] ** 2)
    kinetic += 0.5 * (
        K.M11 * th1d**2 + 2 * K.M12 * math.cos(th1 - th2) * th1d * th2d + K.M22 * th2d**2
    )
    potential = K.g * (K.G1 * math.cos(th1) + K.G2 * math.cos(th2))
    for i in range(2):
        r, _, _ = K.linkages[i].joint_angle_derivatives(x[i])
        d = abs(r - x[2 + i])
        d = max(d - K.half_backlash[i], 0.0)
        potential += 0.5 * K.k[i] * d**2
        if x[i] > K.stop_hi[i]:
            potential += 0.5 * K.k_stop * (x[i] - K.stop_hi[i]) ** 2
        elif x[i] < K.stop_lo[i]:
            potential += 0.5 * K.k_stop * (x[i] - K.stop_lo[i]) ** 2
    return kinetic + potential


def static_equilibrium_state(params: PrototypeParams, gamma1: float, gamma2: float) -> np.ndarray:
    """The state at rest with the motors at ``gamma`` and the links settled on their compliances.

    Solves ``k (r - q) = gravity torque`` for the two joint deflections (level platform, no
    loads).  The motors are then held by whatever current the controller supplies.
    """
    K = prototype_scalars(params)
    for i, gamma in enumerate((gamma1, gamma2)):
        K.linkages[i].check_motor_angle(gamma)
    r = [K.linkages[i].joint_angle(g) for i, g in enumerate((gamma1, gamma2))]
    # The motors do not move during the solve: their rockers and ratios once (the same
    # numbers evaluate_prototype computes at every call).
    gamma1, gamma2 = float(gamma1), float(gamma2)
    P = K.core
    r1, j1 = core.smart_joint_ratio(P.smart1, gamma1)
    r2, j2 = core.smart_joint_ratio(P.smart2, gamma2)
    rest = (0.0, 0.0, 0.0)

    def residual(q):
        x = (gamma1, gamma2, float(q[0]), float(q[1]), 0.0, 0.0, 0.0, 0.0)
        y = core.prototype_dynamics(P, x, (0.0, 0.0), rest, (0.0,) * 4, r1, r2, j1, j2, False)
        return [y[6], y[7]]

    q, info, ier, msg = fsolve(residual, r, full_output=True, xtol=1e-12)
    if np.max(np.abs(residual(q))) > 1e-8:
        raise RuntimeError(f"static equilibrium not found at gamma = ({gamma1}, {gamma2}): {msg}")
    return np.array([gamma1, gamma2, q[0], q[1], 0.0, 0.0, 0.0, 0.0])


def _allocate_object():
    return AbstractValue.Make(None)


@template_system("BipedPlant_", __name__)
def BipedPlant_(T):

    class Impl(LeafSystem_[T]):
        """The true prototype (leg + trunk, SMART-driven, compliant joints) on its platform.

        .. pydrake_system::

            name: BipedPlant
            input_ports:
            - motor_voltage_V
            - platform_motion
            - foot_loads
            output_ports:
            - state
            - motor_state
            - joint_state
            - link_angles
            - load_cell_forces
            - true_zmp

        Ports (all vectors):

        * ``motor_voltage_V`` (2): amplifier command U [V], saturated at ``voltage_limit_V``.
        * ``platform_motion`` (3): :data:`PlatformMotion` (tilt, rate, acceleration).
        * ``foot_loads`` (4): two point masses on the foot, ``[mass1_kg, position1_m, mass2_kg,
          position2_m]`` (positions forward of the ankle along the foot).
        * ``state`` (8): :data:`PlantState`.
        * ``motor_state`` (4): gamma1, gamma2 [motor rad], gamma1_dot, gamma2_dot [motor rad/s].
        * ``joint_state`` (4): q1, q2 [rad], q1_dot, q2_dot [rad/s] (link side of the compliance).
        * ``link_angles`` (2): theta1, theta2 against the vertical [rad], tilt included.
        * ``load_cell_forces`` (2): rear (heel) and front (toe) normal loads [N], positive
          pressing, from the full dynamic reaction.
        * ``true_zmp`` (1): centre of pressure normalised to half the foot (+-1 = edges),
          the ground truth the estimator's filtered, sampled reading is compared with.
        """

        def _construct(self, params: PrototypeParams | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            params = PrototypeParams() if params is None else params
            require(
                isinstance(params, PrototypeParams),
                "BipedPlant.params",
                "a PrototypeParams",
                type(params).__name__,
            )
            self.params = params
            self._K = PrototypeScalars(params)
            self._P = self._K.core
            x0 = static_equilibrium_state(
                params,
                params.ankle_smart.motor_angle_centre_rad,
                params.trunk_smart.motor_angle_centre_rad,
            )
            self._x0 = x0
            self.DeclareContinuousState(BasicVector_[T](x0.tolist()), 4, 4, 0)
            self._u_port = self.DeclareVectorInputPort("motor_voltage_V", 2)
            self._platform_port = self.DeclareVectorInputPort("platform_motion", 3)
            self._loads_port = self.DeclareVectorInputPort("foot_loads", 4)
            xc = {self.xc_ticket()}
            # The state itself: a C++ output (no Python call per evaluation).
            self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
            self.DeclareVectorOutputPort(
                "motor_state", 4, self._calc_motor_state, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "joint_state", 4, self._calc_joint_state, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "link_angles",
                2,
                self._calc_link_angles,
                prerequisites_of_calc={self.xc_ticket(), self._platform_port.ticket()},
            )
            # One evaluation of the core per context serves the derivatives and both force outputs
            # (an RK3 stage used to evaluate the dynamics twice: derivatives, then the load
            # cells for the estimator).
            self._dynamics = self.DeclareCacheEntry(
                description="prototype dynamics (xdot, load cells, true ZMP)",
                value_producer=ValueProducer(allocate=_allocate_object, calc=self._calc_dynamics),
                prerequisites_of_calc={self.all_sources_ticket()},
            )
            dyn = {self._dynamics.ticket()}
            self.DeclareVectorOutputPort(
                "load_cell_forces", 2, self._calc_cells, prerequisites_of_calc=dyn
            )
            self.DeclareVectorOutputPort(
                "true_zmp", 1, self._calc_true_zmp, prerequisites_of_calc=dyn
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, converter=converter)

        # Accessors -------------------------------------------------------------------------
        def get_motor_voltage_input_port(self):
            return self._u_port

        def get_platform_motion_input_port(self):
            return self._platform_port

        def get_foot_loads_input_port(self):
            return self._loads_port

        def default_state(self) -> np.ndarray:
            """Static equilibrium at the SMART centres (level platform, no loads)."""
            return self._x0.copy()

        # Calculations ----------------------------------------------------------------------
        # The float path works on Python floats and tuples: the same float core, several times
        # cheaper per call than numpy scalars and small arrays (docs/speed.md, "Seventh round").
        def _calc_dynamics(self, context, abstract_value):
            """The cache entry: the float core's :data:`~biped_zmp.model.core.PLANT_OUTPUTS`
            (xdot, link angles, load cells, normal load, moment, true ZMP) as one array."""
            x = context.get_continuous_state_vector().CopyToVector()
            u = self._u_port.Eval(context)
            platform = self._platform_port.Eval(context)
            loads = self._loads_port.Eval(context)
            if T is float:
                y = core.prototype(
                    self._P, x.tolist(), u.tolist(), platform.tolist(), loads.tolist(), True
                )
                abstract_value.set_value(np.array(y))
            else:
                y = core.DRAKE.prototype(self._P, x, u, platform, loads, True)
                abstract_value.set_value(np.array(y, dtype=object))

        def DoCalcTimeDerivatives(self, context, derivatives):
            """xdot from the dynamics cache entry."""
            derivatives.SetFromVector(self._dynamics.Eval(context)[:8])

        def _calc_motor_state(self, context, output):
            """motor_state: gamma1, gamma2, gamma1_dot, gamma2_dot."""
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(x[_MOTOR_ROWS])

        def _calc_joint_state(self, context, output):
            """joint_state: q1, q2, q1_dot, q2_dot."""
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(x[_JOINT_ROWS])

        def _calc_link_angles(self, context, output):
            """link_angles: theta1, theta2 against the vertical, tilt included."""
            x = context.get_continuous_state_vector().CopyToVector()
            alpha = PlatformMotion(self._platform_port.Eval(context)).tilt_rad
            output.SetFromVector(np.array([alpha + x[2], alpha + x[2] + x[3]]))

        def _calc_cells(self, context, output):
            """load_cell_forces from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[_CELL_ROWS])

        def _calc_true_zmp(self, context, output):
            """true_zmp from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[_ZMP_ROWS])

    return Impl


BipedPlant = BipedPlant_[None]


def holding_voltage(params: PrototypeParams, x) -> np.ndarray:
    """Motor voltages [V] that give zero motor acceleration at state ``x`` (level, no loads).

    At a static equilibrium state this holds the robot still; used for initial conditions and
    the statics tests.
    """
    K = prototype_scalars(params)
    out = evaluate_prototype(K, x, (0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 4, want_forces=False)
    u = np.zeros(2)
    for i in range(2):
        # gamma_ddot is affine in U: J gdd(U) = J gdd(0) + (k_t/R) U.
        u[i] = -out["xdot"][4 + i] * K.Jm[i] / K.kt_over_R[i]
        if abs(u[i]) > K.Umax[i]:
            fail(
                f"holding voltage of motor {i + 1} [V]",
                f"|U| <= voltage_limit_V = {K.Umax[i]}",
                float(u[i]),
            )
    return u


def centre_of_mass_forward_m(
    params: PrototypeParams, x, tilt_rad: float = 0.0, loads=(0.0, 0.0, 0.0, 0.0)
) -> float:
    """Forward horizontal position [m] of the centre of mass of everything on the load cells,
    relative to the sole point under the ankle, measured along the (tilted) foot."""
    K = prototype_scalars(params)
    ca, sa = math.cos(tilt_rad), math.sin(tilt_rad)
    th1, th2 = tilt_rad + x[2], tilt_rad + x[2] + x[3]
    # World backward-x positions relative to the pivot.
    ankle_x = sa * K.ankle_z
    items = [(K.mf, ca * K.foot_com[0] + sa * K.foot_com[1])]
    for m, s in ((loads[0], loads[1]), (loads[2], loads[3])):
        items.append((m, ca * (-s) + sa * K.load_z))
    items.append((K.m1, ankle_x + K.lc1 * math.sin(th1)))
    items.append((K.m2, ankle_x + K.l1 * math.sin(th1) + K.lc2 * math.sin(th2)))
    mass = sum(m for m, _ in items)
    x_back = sum(m * px for m, px in items) / mass
    sole_x = sa * K.sole_z
    # Projection along the foot: horizontal ground for the centre of pressure is the foot's
    # plane; on a level platform this is just the horizontal offset.
    return -(x_back - sole_x) / ca


def reflected_rigid_dynamics(params: PrototypeParams, gamma) -> dict:
    """The true prototype written in the paper's motor-space form, eq. 3.

    With the joint compliances taken rigid (q = r(gamma)), a level platform and no loads::

        Psi gamma_ddot + Phi gamma_dot + Upsilon gamma_dot^2 + Delta = U

        Psi     = (R/k_t) (J_m I + J M_q J)          J = diag(dr_i/dgamma_i)
        Phi     = k_e + (R/k_t) b
        Upsilon = (R/k_t) J M_q diag(d2r_i/dgamma_i^2)
        Delta   = (R/k_t) J T^T [-(m1 lc1 + m2 l1) g sin theta1, -m2 lc2 g sin theta2]

    where M_q = T^T M_theta T is the link mass matrix in joint coordinates (T maps q to theta)
    and the Coriolis terms of the links (not in the paper's estimate) are left out.  This is
    what :class:`biped_zmp.paper.estimated_model.EstimatedMotorModel` estimates.
    """
    K = prototype_scalars(params)
    r, j, jj = zip(*(K.linkages[i].joint_angle_derivatives(float(gamma[i])) for i in range(2)))
    th1, th2 = r[0], r[0] + r[1]
    c12 = math.cos(th1 - th2)
    M_theta = np.array([[K.M11, K.M12 * c12], [K.M12 * c12, K.M22]])
    T = np.array([[1.0, 0.0], [1.0, 1.0]])
    M_q = T.T @ M_theta @ T
    J = np.diag(j)
    volts_per_N_m = np.array([1.0 / K.kt_over_R[0], 1.0 / K.kt_over_R[1]])
    V = np.diag(volts_per_N_m)
    gravity = np.array([-K.G1 * K.g * math.sin(th1), -K.G2 * K.g * math.sin(th2)])
    return {
        "Psi": V @ (np.diag(K.Jm) + J @ M_q @ J),
        "Phi": np.diag([K.ke[i] + volts_per_N_m[i] * K.b[i] for i in range(2)]),
        "Upsilon": V @ J @ M_q @ np.diag(jj),
        "Delta": V @ J @ T.T @ gravity,
    }
