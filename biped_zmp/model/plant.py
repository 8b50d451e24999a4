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

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem
from scipy.optimize import fsolve

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.util.scalar import ops_for, where_greater
from biped_zmp.util.validation import fail, require

__all__ = ["PlantState", "PlatformMotion", "evaluate_prototype", "mechanical_energy",
           "static_equilibrium_state", "BipedPlant", "BipedPlant_", "holding_voltage",
           "centre_of_mass_forward_m", "reflected_rigid_dynamics"]

PlantState = namedview("PlantState", [
    "gamma1", "gamma2",  # motor-shaft angles [motor rad]
    "q1", "q2",  # link joint angles (ankle, trunk) relative to the proximal body [rad]
    "gamma1_dot", "gamma2_dot",  # [motor rad/s]
    "q1_dot", "q2_dot",  # [rad/s]
])

PlatformMotion = namedview("PlatformMotion", [
    "tilt_rad",  # positive heel down (same sense as the link angles)
    "tilt_rate_rad_per_s",
    "tilt_accel_rad_per_s2",
])

#: Rows of the ``motor_state`` and ``joint_state`` outputs in the :data:`PlantState` layout.
_MOTOR_ROWS = [PlantState.get_fields().index(n)
               for n in ("gamma1", "gamma2", "gamma1_dot", "gamma2_dot")]
_JOINT_ROWS = [PlantState.get_fields().index(n) for n in ("q1", "q2", "q1_dot", "q2_dot")]


class _Constants:
    """Scalars pulled out of the parameter tree once, for a cheap per-step evaluation."""

    def __init__(self, p: PrototypeParams):
        self.params = p
        self.g = p.gravity_m_per_s2
        self.m1, self.l1, self.lc1, self.I1 = (p.leg.mass_kg, p.leg.length_m,
                                               p.leg.com_distance_m, p.leg.inertia_about_com_kg_m2)
        self.m2, self.lc2, self.I2 = (p.trunk.mass_kg, p.trunk.com_distance_m,
                                      p.trunk.inertia_about_com_kg_m2)
        self.M11 = self.I1 + self.m1 * self.lc1 ** 2 + self.m2 * self.l1 ** 2
        self.M12 = self.m2 * self.l1 * self.lc2
        self.M22 = self.I2 + self.m2 * self.lc2 ** 2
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
        motors = (p.ankle_motor, p.trunk_motor)
        self.Jm = tuple(m.rotor_inertia_kg_m2 for m in motors)
        self.kt_over_R = tuple(m.torque_constant_N_m_per_A / m.armature_resistance_ohm
                               for m in motors)
        self.ke = tuple(m.back_emf_V_s_per_rad for m in motors)
        self.b = tuple(m.viscous_friction_N_m_s_per_rad for m in motors)
        self.Umax = tuple(m.voltage_limit_V for m in motors)
        comps = (p.ankle_compliance, p.trunk_compliance)
        self.k = tuple(c.stiffness_N_m_per_rad for c in comps)
        self.c = tuple(c.damping_N_m_s_per_rad for c in comps)
        self.half_backlash = tuple(0.5 * c.backlash_rad for c in comps)
        self.linkages = (SmartLinkage(p.ankle_smart), SmartLinkage(p.trunk_smart))
        self.stop_lo, self.stop_hi = [], []
        for link in self.linkages:
            lo, hi = link.toggle_motor_angles
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            self.stop_lo.append(mid - p.end_stops.crank_limit_fraction * half)
            self.stop_hi.append(mid + p.end_stops.crank_limit_fraction * half)
        self.k_stop = p.end_stops.stiffness_N_m_per_rad
        self.c_stop = p.end_stops.damping_N_m_s_per_rad


_FLOAT_OPS = ops_for(0.0)


def _deadzone(x, half_width, where=where_greater):
    if isinstance(half_width, float):
        if half_width == 0.0:
            return x
    elif np.all(np.equal(half_width, 0.0)):
        return x
    inside_or_below = where(-half_width, x, x + half_width, 0.0 * x)
    return where(x, half_width, x - half_width, inside_or_below)


def _end_stop_torque(K, i, gamma, gamma_dot, where=where_greater):
    """Penalty spring-damper of the crank end stops [N m at the motor shaft]."""
    above = -K.k_stop * (gamma - K.stop_hi[i]) - K.c_stop * gamma_dot
    below = -K.k_stop * (gamma - K.stop_lo[i]) - K.c_stop * gamma_dot
    return where(gamma, K.stop_hi[i], above,
                 where(K.stop_lo[i], gamma, below, 0.0 * gamma))


def _clip(x, limit, ops):
    return ops.min(ops.max(x, -limit), limit)


def _rockers(K, gamma):
    """SMART rocker angles and velocity ratios ``((r1, r2), (j1, j2))`` of both joints.

    A batch of copies (:mod:`biped_zmp.simulation.batch`) may supply ``K.linkage_pair``, which evaluates
    both joints' :meth:`SmartLinkage.joint_angle_derivatives` in one vectorised call.
    """
    pair = getattr(K, "linkage_pair", None)
    if pair is not None:
        return pair(gamma[0], gamma[1])
    r0, j0, _ = K.linkages[0].joint_angle_derivatives(gamma[0])
    r1, j1, _ = K.linkages[1].joint_angle_derivatives(gamma[1])
    return (r0, r1), (j0, j1)


def evaluate_prototype(K: _Constants, x, u_volts, platform, loads, *, want_forces=True):
    """Evaluate the prototype's dynamics at one instant.

    Works for any Drake scalar with ordered comparisons (float, AutoDiffXd), for
    ``symbolic.Expression`` (``where_greater`` becomes ``if_then_else``) and for float numpy
    arrays with one entry per copy (:mod:`biped_zmp.simulation.batch`).  Floats (numpy float64 included)
    take a fast path: the inputs are converted to Python floats and branches are plain ``if``;
    the arithmetic, and so the result, is the same operation for operation.

    Parameters
    ----------
    K : _Constants
    x : sequence of 8 scalars in :data:`PlantState` order
    u_volts : 2 motor voltage commands [V] (saturated here at the amplifier limit)
    platform : tilt, tilt rate, tilt acceleration
    loads : 4 scalars, [mass1_kg, position1_m, mass2_kg, position2_m] (the ``foot_loads`` port)

    Returns
    -------
    dict with ``xdot`` (8), ``cells`` (rear, front normal loads [N]), ``normal_N``,
    ``moment_N_m`` (about the sole point under the ankle, positive backward lean) and
    ``theta`` (link angles).
    """
    ops = ops_for(x[0])
    if ops is _FLOAT_OPS:
        # Python floats are several times cheaper than numpy float64 scalars.
        if type(x[0]) is not float:
            x = [float(v) for v in x]
        if type(u_volts[0]) is not float:
            u_volts = [float(v) for v in u_volts]
        if type(platform[0]) is not float:
            platform = [float(v) for v in platform]
        if type(loads[0]) is not float:
            loads = [float(v) for v in loads]
    where = ops.where_greater
    sin, cos = ops.sin, ops.cos
    gamma = (x[0], x[1])
    q1, q2 = x[2], x[3]
    gamma_dot = (x[4], x[5])
    q1d, q2d = x[6], x[7]
    alpha, alpha_d, alpha_dd = platform[0], platform[1], platform[2]

    # SMART rockers and joint torques from the compliances.
    r, j = _rockers(K, gamma)
    qs, qds = (q1, q2), (q1d, q2d)
    tau = [K.k[i] * _deadzone(r[i] - qs[i], K.half_backlash[i], where)
           + K.c[i] * (j[i] * gamma_dot[i] - qds[i]) for i in range(2)]

    # Platform frame kinematics: p = R(alpha) rho, R = [[c, s], [-s, c]] on (x_back, z):
    # position (ca rx + sa rz, -sa rx + ca rz); acceleration of a platform-fixed point
    # (alpha_dd pz - alpha_d^2 px, -alpha_dd px - alpha_d^2 pz) with (px, pz) its position.
    ca, sa = cos(alpha), sin(alpha)
    ad2 = alpha_d * alpha_d
    Ax, Az = sa * K.ankle_z, ca * K.ankle_z  # ankle A = R (0, ankle_z)
    aAx, aAz = alpha_dd * Az - ad2 * Ax, -alpha_dd * Ax - ad2 * Az
    g = K.g
    th1 = alpha + q1
    th2 = th1 + q2
    th1d = alpha_d + q1d
    th2d = th1d + q2d
    s1, c1, s2, c2 = sin(th1), cos(th1), sin(th2), cos(th2)
    s12, c12 = sin(th1 - th2), cos(th1 - th2)
    # n_i . (a_A - g_vec) with g_vec = (0, -g)
    n1a = c1 * aAx - s1 * (aAz + g)
    n2a = c2 * aAx - s2 * (aAz + g)
    M11, M12c, M22 = K.M11, K.M12 * c12, K.M22
    h1 = K.M12 * s12 * th2d * th2d + K.G1 * n1a
    h2 = -K.M12 * s12 * th1d * th1d + K.G2 * n2a
    b1 = (tau[0] - tau[1]) - h1
    b2 = tau[1] - h2
    det = M11 * M22 - M12c * M12c
    th1dd = (M22 * b1 - M12c * b2) / det
    th2dd = (M11 * b2 - M12c * b1) / det
    q1dd = th1dd - alpha_dd
    q2dd = th2dd - th1dd

    # Motors.
    gdd = [None, None]
    for i in range(2):
        u = _clip(u_volts[i], K.Umax[i], ops)
        torque = K.kt_over_R[i] * (u - K.ke[i] * gamma_dot[i]) - K.b[i] * gamma_dot[i]
        torque = torque - j[i] * tau[i] + _end_stop_torque(K, i, gamma[i], gamma_dot[i], where)
        gdd[i] = torque / K.Jm[i]

    out = {
        "xdot": (gamma_dot[0], gamma_dot[1], q1d, q2d, gdd[0], gdd[1], q1dd, q2dd),
        "theta": (th1, th2),
        "rocker": (r[0], r[1]),
    }
    if not want_forces:
        return out

    # Newton-Euler of foot + loads + links about the sole point O (moving with the platform):
    # each body adds m a to F = (Fx, Fz) with gravity, f = m (a - g_vec), and
    # (p - O) x f to the moment.
    Ox, Oz = sa * K.sole_z, ca * K.sole_z
    Mo = (K.If * alpha_dd + K.I1 * th1dd + K.I2 * th2dd)
    # The foot's centre of mass.
    rx, rz = K.foot_com
    px, pz = ca * rx + sa * rz, -sa * rx + ca * rz
    m = K.mf
    fx, fz = m * (alpha_dd * pz - ad2 * px), m * ((-alpha_dd * px - ad2 * pz) + g)
    Fx = 0.0 * alpha + fx
    Fz = 0.0 * alpha + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    # The two point loads on the foot.
    for m, s_load in ((loads[0], loads[1]), (loads[2], loads[3])):
        rx, rz = -s_load, K.load_z
        px, pz = ca * rx + sa * rz, -sa * rx + ca * rz
        fx, fz = m * (alpha_dd * pz - ad2 * px), m * ((-alpha_dd * px - ad2 * pz) + g)
        Fx = Fx + fx
        Fz = Fz + fz
        Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    # Leg and trunk centres of mass: A + lc1 u1, u = (sin, cos), du/dtheta = n,
    # dn/dtheta = -u.
    t1x, t1z = th1dd * c1 - th1d * th1d * s1, -th1dd * s1 - th1d * th1d * c1
    t2x, t2z = th2dd * c2 - th2d * th2d * s2, -th2dd * s2 - th2d * th2d * c2
    m = K.m1
    px, pz = Ax + K.lc1 * s1, Az + K.lc1 * c1
    fx, fz = m * (aAx + K.lc1 * t1x), m * ((aAz + K.lc1 * t1z) + g)
    Fx = Fx + fx
    Fz = Fz + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    m = K.m2
    px, pz = Ax + K.l1 * s1 + K.lc2 * s2, Az + K.l1 * c1 + K.lc2 * c2
    fx = m * (aAx + K.l1 * t1x + K.lc2 * t2x)
    fz = m * ((aAz + K.l1 * t1z + K.lc2 * t2z) + g)
    Fx = Fx + fx
    Fz = Fz + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    normal = Fx * sa + Fz * ca  # component along the foot normal (s, c)
    # Sum of cell moments (forward positions): N_f s_f + N_r s_r = Mo.
    front = (Mo - normal * K.s_rear) / (K.s_front - K.s_rear)
    out["cells"] = (normal - front, front)
    out["normal_N"] = normal
    out["moment_N_m"] = Mo
    return out


def mechanical_energy(params: PrototypeParams, x) -> float:
    """Kinetic + potential energy [J] of the prototype on a *fixed* level platform.

    Used by the conservation test: with friction, damping and back-EMF set to zero and no
    voltage, this is constant.
    """
    K = _Constants(params)
    gd = (x[4], x[5])
    th1, th2 = x[2], x[2] + x[3]
    th1d, th2d = x[6], x[6] + x[7]
    kinetic = 0.5 * (K.Jm[0] * gd[0] ** 2 + K.Jm[1] * gd[1] ** 2)
    kinetic += 0.5 * (K.M11 * th1d ** 2 + 2 * K.M12 * math.cos(th1 - th2) * th1d * th2d
                      + K.M22 * th2d ** 2)
    potential = K.g * (K.G1 * math.cos(th1) + K.G2 * math.cos(th2))
    for i in range(2):
        r, _, _ = K.linkages[i].joint_angle_derivatives(x[i])
        d = abs(r - x[2 + i])
        d = max(d - K.half_backlash[i], 0.0)
        potential += 0.5 * K.k[i] * d ** 2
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
    K = _Constants(params)
    for i, gamma in enumerate((gamma1, gamma2)):
        K.linkages[i].check_motor_angle(gamma)
    r = [K.linkages[i].joint_angle(g) for i, g in enumerate((gamma1, gamma2))]

    def residual(q):
        x = (gamma1, gamma2, q[0], q[1], 0.0, 0.0, 0.0, 0.0)
        out = evaluate_prototype(K, x, (0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 4,
                                 want_forces=False)
        return [out["xdot"][6], out["xdot"][7]]

    q, info, ier, msg = fsolve(residual, r, full_output=True, xtol=1e-12)
    if np.max(np.abs(residual(q))) > 1e-8:
        raise RuntimeError(f"static equilibrium not found at gamma = ({gamma1}, {gamma2}): {msg}")
    return np.array([gamma1, gamma2, q[0], q[1], 0.0, 0.0, 0.0, 0.0])


def _allocate_object():
    return AbstractValue.Make(None)


@TemplateSystem.define("BipedPlant_")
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
            require(isinstance(params, PrototypeParams), "BipedPlant.params",
                    "a PrototypeParams", type(params).__name__)
            self.params = params
            self._K = _Constants(params)
            x0 = static_equilibrium_state(params, params.ankle_smart.motor_angle_centre_rad,
                                          params.trunk_smart.motor_angle_centre_rad)
            self._x0 = x0
            self.DeclareContinuousState(BasicVector_[T](x0.tolist()), 4, 4, 0)
            self._u_port = self.DeclareVectorInputPort("motor_voltage_V", 2)
            self._platform_port = self.DeclareVectorInputPort("platform_motion", 3)
            self._loads_port = self.DeclareVectorInputPort("foot_loads", 4)
            xc = {self.xc_ticket()}
            self.DeclareVectorOutputPort("state", 8, self._calc_state,
                                         prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort("motor_state", 4, self._calc_motor_state,
                                         prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort("joint_state", 4, self._calc_joint_state,
                                         prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort(
                "link_angles", 2, self._calc_link_angles,
                prerequisites_of_calc={self.xc_ticket(), self._platform_port.ticket()})
            foot = params.foot
            self._zmp_centre = foot.centre_position_m
            self._zmp_half = 0.5 * foot.length_m
            # One evaluate_prototype per context serves the derivatives and both force outputs
            # (an RK3 stage used to evaluate the dynamics twice: derivatives, then the load
            # cells for the estimator).
            self._dynamics = self.DeclareCacheEntry(
                description="prototype dynamics (xdot, load cells, true ZMP)",
                value_producer=ValueProducer(allocate=_allocate_object,
                                             calc=self._calc_dynamics),
                prerequisites_of_calc={self.all_sources_ticket()})
            dyn = {self._dynamics.ticket()}
            self.DeclareVectorOutputPort("load_cell_forces", 2, self._calc_cells,
                                         prerequisites_of_calc=dyn)
            self.DeclareVectorOutputPort("true_zmp", 1, self._calc_true_zmp,
                                         prerequisites_of_calc=dyn)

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
        def _evaluate(self, context, want_forces):
            x = context.get_continuous_state_vector().CopyToVector()
            u = self._u_port.Eval(context)
            platform = self._platform_port.Eval(context)
            loads = self._loads_port.Eval(context)
            if T is float:
                x, u, platform, loads = x.tolist(), u.tolist(), platform.tolist(), loads.tolist()
            return evaluate_prototype(self._K, x, u, platform, loads, want_forces=want_forces)

        def _calc_dynamics(self, context, abstract_value):
            """The cache entry: evaluate_prototype's xdot, load cells and true ZMP."""
            out = self._evaluate(context, want_forces=True)
            s_cop = out["moment_N_m"] / out["normal_N"]
            abstract_value.set_value((
                np.array(out["xdot"]), np.array(out["cells"]),
                np.array([(s_cop - self._zmp_centre) / self._zmp_half])))

        def DoCalcTimeDerivatives(self, context, derivatives):
            """xdot from the dynamics cache entry."""
            derivatives.get_mutable_vector().SetFromVector(self._dynamics.Eval(context)[0])

        def _calc_state(self, context, output):
            """state: the continuous state (PlantState layout)."""
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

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
            output.SetFromVector(self._dynamics.Eval(context)[1])

        def _calc_true_zmp(self, context, output):
            """true_zmp from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[2])

    return Impl


BipedPlant = BipedPlant_[None]


def holding_voltage(params: PrototypeParams, x) -> np.ndarray:
    """Motor voltages [V] that give zero motor acceleration at state ``x`` (level, no loads).

    At a static equilibrium state this holds the robot still; used for initial conditions and
    the statics tests.
    """
    K = _Constants(params)
    out = evaluate_prototype(K, x, (0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 4, want_forces=False)
    u = np.zeros(2)
    for i in range(2):
        # gamma_ddot is affine in U: J gdd(U) = J gdd(0) + (k_t/R) U.
        u[i] = -out["xdot"][4 + i] * K.Jm[i] / K.kt_over_R[i]
        if abs(u[i]) > K.Umax[i]:
            fail(f"holding voltage of motor {i + 1} [V]",
                 f"|U| <= voltage_limit_V = {K.Umax[i]}", float(u[i]))
    return u


def centre_of_mass_forward_m(params: PrototypeParams, x, tilt_rad: float = 0.0,
                             loads=(0.0, 0.0, 0.0, 0.0)) -> float:
    """Forward horizontal position [m] of the centre of mass of everything on the load cells,
    relative to the sole point under the ankle, measured along the (tilted) foot."""
    K = _Constants(params)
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
    K = _Constants(params)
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
