"""The float core of the true prototype: SMART kinematics, plant dynamics and load-cell
reaction, and the force-sensor filter with its ZMP (Caballero et al. 2004, secs. 3 and 8).

Plain functions of a constants :class:`~typing.NamedTuple` (every prototype parameter, the
SMART geometry included, is runtime data) returning tuples.  Their math (``sin, cos, sqrt,
atan2, asin, fmin, fmax, where_greater, all_zero``) are this module's globals, bound to Python floats
here; :data:`NUMPY` and :data:`DRAKE` are the same functions rebound to float arrays and to
AutoDiffXd / symbolic.Expression (:func:`biped_zmp.util.scalar.rebind`), and
:mod:`biped_zmp.simulation.kernel` compiles them with numba.  The systems
(:class:`~biped_zmp.model.plant.BipedPlant`,
:class:`~biped_zmp.model.sensors.ForceSensorZmpEstimator`,
:class:`~biped_zmp.model.smart.SmartLinkage`) build the constants and call these functions;
``docs/kernel.md`` describes the layout.
"""

from __future__ import annotations

from typing import NamedTuple

from biped_zmp.util.scalar import DRAKE_MATH, FLOAT_MATH, NUMPY_MATH, rebind

__all__ = [
    "SmartConstants",
    "PlantConstants",
    "SensorConstants",
    "PLANT_OUTPUTS",
    "smart_crank_angle",
    "smart_rocker_direction",
    "smart_rocker_from_crank",
    "smart_joint_angle",
    "smart_joint",
    "smart_joint_ratio",
    "deadzone",
    "joint_torque",
    "end_stop_torque",
    "motor_acceleration",
    "prototype_dynamics",
    "prototype_dynamics_tilted",
    "prototype",
    "prototype_tilted",
    "sensor_calibrated",
    "sensor_filtered",
    "sensor_zmp",
    "sensor_rates",
    "CORE_FUNCTIONS",
    "NUMPY",
    "DRAKE",
]

# The float backend (other backends rebind these names, biped_zmp.util.scalar.rebind).
sin, cos, sqrt, atan2, asin = (FLOAT_MATH[k] for k in ("sin", "cos", "sqrt", "atan2", "asin"))
fmin, fmax = FLOAT_MATH["fmin"], FLOAT_MATH["fmax"]
where_greater, all_zero = FLOAT_MATH["where_greater"], FLOAT_MATH["all_zero"]


class SmartConstants(NamedTuple):
    """One SMART crank-rocker (:class:`biped_zmp.model.smart.SmartLinkage`)."""

    a: float  # crank [m]
    b: float  # coupler [m]
    c: float  # rocker [m]
    d: float  # ground [m]
    N: float  # gear ratio [motor rad / crank rad]
    gc: float  # motor angle at joint mid travel [motor rad]
    sig: float  # assembly branch, +1 or -1
    phi_c: float  # crank angle at joint mid travel [rad]
    s: float  # sign making dq/dgamma > 0
    umid_x: float  # rocker direction at mid travel
    umid_y: float


class PlantConstants(NamedTuple):
    """The prototype's numbers (:class:`biped_zmp.model.plant.BipedPlant`), per joint 1
    (ankle) and 2 (trunk)."""

    g: float  # gravity [m/s^2]
    m1: float  # leg
    l1: float
    lc1: float
    I1: float
    m2: float  # trunk
    lc2: float
    I2: float
    M11: float  # link mass matrix terms
    M12: float
    M22: float
    G1: float  # gravity moments m1 lc1 + m2 l1, m2 lc2
    G2: float
    ankle_z: float  # ankle above the pivot, platform frame [m]
    sole_z: float
    mf: float  # foot
    If: float
    foot_com_x: float  # backward x, platform frame [m]
    foot_com_z: float
    load_z: float
    s_rear: float  # load-cell positions, forward [m]
    s_front: float
    zmp_centre: float  # the normalised ZMP's zero and half range [m]
    zmp_half: float
    Jm1: float  # motors
    Jm2: float
    kt_R1: float  # k_t / R [N m / V]
    kt_R2: float
    ke1: float
    ke2: float
    bm1: float  # viscous friction [N m s/rad]
    bm2: float
    Umax1: float  # amplifier limit [V]
    Umax2: float
    k1: float  # joint compliances
    k2: float
    cd1: float
    cd2: float
    hb1: float  # half backlash [rad]
    hb2: float
    stop_lo1: float  # crank end stops [motor rad]
    stop_lo2: float
    stop_hi1: float
    stop_hi2: float
    k_stop: float
    c_stop: float
    smart1: SmartConstants
    smart2: SmartConstants


#: Entries of :func:`prototype`'s tuple.
PLANT_OUTPUTS = (
    "gamma1_dot",
    "gamma2_dot",
    "q1_dot",
    "q2_dot",
    "gamma1_ddot",
    "gamma2_ddot",
    "q1_ddot",
    "q2_ddot",
    "theta1",
    "theta2",
    "rear_N",
    "front_N",
    "normal_N",
    "moment_N_m",
    "true_zmp",
)


class SensorConstants(NamedTuple):
    """The force-sensor chain (:class:`biped_zmp.model.sensors.ForceSensorZmpEstimator`):
    the scaled companion filter of order ``n`` per cell, calibration and ZMP."""

    n: int
    a_super: tuple  # super-diagonal of A, padded with one 0.0 to n entries
    a_last: tuple  # last row of A (n entries)
    b_last: float
    c0: float  # C[0]: the filtered force is state 0 of each cell
    gain_rear: float
    gain_front: float
    offset_rear: float
    offset_front: float
    min_load: float  # [N]
    s_rear: float
    s_front: float
    centre: float
    half: float
    hold_tau: float  # [s]


# ------------------------------------------------------------------------------ SMART
def smart_crank_angle(L, gamma):
    """Crank angle ``phi = phi_c + (gamma - gamma_c)/N`` [rad]."""
    return L.phi_c + (gamma - L.gc) / L.N


def smart_rocker_direction(L, phi):
    """Unit vector (cos psi, sin psi) of the rocker for crank angle phi."""
    return smart_rocker_from_crank(L, cos(phi), sin(phi))


def smart_rocker_from_crank(L, cphi, sphi):
    """:func:`smart_rocker_direction` from the crank's (cos phi, sin phi) (the callers that
    also need them compute them once)."""
    a, b, c, d = L.a, L.b, L.c, L.d
    wx = a * cphi - d
    wy = a * sphi
    e2 = wx * wx + wy * wy
    # One division for the three quotients by e (the law of cosines' cb and the unit vector).
    inv_e = 1.0 / sqrt(e2)
    cb = (c * c + e2 - b * b) * (inv_e * (0.5 / c))
    sb = sqrt(1.0 - cb * cb)
    ux = (cb * wx - L.sig * sb * wy) * inv_e
    uy = (cb * wy + L.sig * sb * wx) * inv_e
    return ux, uy


def smart_joint_angle(L, gamma):
    """Joint angle ``q`` [rad] for motor angle ``gamma`` [motor rad]."""
    ux, uy = smart_rocker_direction(L, smart_crank_angle(L, gamma))
    return _rocker_swing(L, ux, uy)


def _rocker_swing(L, ux, uy):
    # The rocker's angle from its mid direction: the arcsine of the two unit vectors' cross
    # product.  A crank-rocker's rocker swings between its toggles for every crank angle, so
    # the angle never exceeds the half travel, which SmartLinkage keeps below 80 degrees:
    # there the arcsine is the angle (exact in algebra) and costs two thirds of an atan2.
    return L.s * asin(L.umid_x * uy - L.umid_y * ux)


def _smart_closure(L, gamma):
    # The crank's trig, the rocker direction, q and the loop closure's half partial
    # derivatives G_phi, G_psi: what smart_joint and smart_joint_ratio share.
    a, c, d = L.a, L.c, L.d
    phi = smart_crank_angle(L, gamma)
    cphi, sphi = cos(phi), sin(phi)
    ux, uy = smart_rocker_from_crank(L, cphi, sphi)  # (cos psi, sin psi)
    q = _rocker_swing(L, ux, uy)
    # cos(psi - phi), sin(psi - phi)
    cd = ux * cphi + uy * sphi
    sd = uy * cphi - ux * sphi
    g_phi = a * d * sphi - a * c * sd
    g_psi = -d * c * uy + a * c * sd
    return q, ux, cphi, cd, g_phi, g_psi


def smart_joint(L, gamma):
    """``(q, dq/dgamma, d2q/dgamma2)`` in closed form (loop closure and its implicit
    derivatives, :class:`biped_zmp.model.smart.SmartLinkage`)."""
    a, c, d = L.a, L.c, L.d
    q, ux, cphi, cd, g_phi, g_psi = _smart_closure(L, gamma)
    # The second half partial derivatives of the loop-closure G(phi, psi).
    g_pp = a * d * cphi + a * c * cd
    g_pq = -a * c * cd
    g_qq = -d * c * ux + a * c * cd
    dpsi = -g_phi / g_psi
    d2psi = -(g_pp + 2.0 * g_pq * dpsi + g_qq * dpsi * dpsi) / g_psi
    k = L.s / L.N
    return q, k * dpsi, (k / L.N) * d2psi


def smart_joint_ratio(L, gamma):
    """``(q, dq/dgamma)``: :func:`smart_joint` without the second derivative (the plant's
    evaluation needs only these; the same operations, so the same numbers)."""
    q, _ux, _cphi, _cd, g_phi, g_psi = _smart_closure(L, gamma)
    dpsi = -g_phi / g_psi
    return q, (L.s / L.N) * dpsi


# ------------------------------------------------------------------------------ plant
def deadzone(x, half_width):
    """``x`` less the backlash's free play ``[-half_width, half_width]``."""
    if all_zero(half_width):
        return x
    inside_or_below = where_greater(-half_width, x, x + half_width, 0.0 * x)
    return where_greater(x, half_width, x - half_width, inside_or_below)


def joint_torque(k, c, half_backlash, r, q, j, gamma_dot, q_dot):
    """Torque of the compliance between rocker angle ``r`` and link joint angle ``q``."""
    return k * deadzone(r - q, half_backlash) + c * (j * gamma_dot - q_dot)


def end_stop_torque(k_stop, c_stop, lo, hi, gamma, gamma_dot):
    """Penalty spring-damper of the crank end stops [N m at the motor shaft]."""
    above = -k_stop * (gamma - hi) - c_stop * gamma_dot
    below = -k_stop * (gamma - lo) - c_stop * gamma_dot
    return where_greater(gamma, hi, above, where_greater(lo, gamma, below, 0.0 * gamma))


def motor_acceleration(u_max, kt_R, ke, b, Jm, u, gamma_dot, j, tau, stop):
    """Motor-shaft acceleration (eq. 3's physical form) with the amplifier saturation."""
    u = fmin(fmax(u, -u_max), u_max)
    torque = kt_R * (u - ke * gamma_dot) - b * gamma_dot
    torque = torque - j * tau + stop
    return torque / Jm


def prototype_dynamics(P, x, u, platform, loads, r1, r2, j1, j2, want_forces):
    """The prototype at one instant, the SMART rockers ``r`` and ratios ``j`` given.

    ``x``: 8 scalars (PlantState order); ``u``: 2 voltages [V]; ``platform``: tilt, rate,
    acceleration; ``loads``: [mass1_kg, position1_m, mass2_kg, position2_m].  Returns the
    :data:`PLANT_OUTPUTS` tuple (xdot, link angles, then rear and front cell loads, normal
    load, moment about the sole point under the ankle and the true normalised ZMP; zeros
    when not ``want_forces``).
    """
    alpha = platform[0]
    return prototype_dynamics_tilted(
        P, x, u, platform, cos(alpha), sin(alpha), loads, r1, r2, j1, j2, want_forces
    )


def prototype_dynamics_tilted(P, x, u, platform, ca, sa, loads, r1, r2, j1, j2, want_forces):
    """:func:`prototype_dynamics` with the tilt's cosine ``ca`` and sine ``sa`` given (a
    caller that knows the platform level passes 1 and the tilt, the same numbers)."""
    g1, g2 = x[0], x[1]
    q1, q2 = x[2], x[3]
    g1d, g2d = x[4], x[5]
    q1d, q2d = x[6], x[7]
    alpha, alpha_d, alpha_dd = platform[0], platform[1], platform[2]

    # Joint torques from the compliances.
    tau1 = joint_torque(P.k1, P.cd1, P.hb1, r1, q1, j1, g1d, q1d)
    tau2 = joint_torque(P.k2, P.cd2, P.hb2, r2, q2, j2, g2d, q2d)

    # Platform frame kinematics: p = R(alpha) rho, R = [[c, s], [-s, c]] on (x_back, z):
    # position (ca rx + sa rz, -sa rx + ca rz); acceleration of a platform-fixed point
    # (alpha_dd pz - alpha_d^2 px, -alpha_dd px - alpha_d^2 pz) with (px, pz) its position.
    ad2 = alpha_d * alpha_d
    Ax, Az = sa * P.ankle_z, ca * P.ankle_z  # ankle A = R (0, ankle_z)
    aAx, aAz = alpha_dd * Az - ad2 * Ax, -alpha_dd * Ax - ad2 * Az
    g = P.g
    th1 = alpha + q1
    th2 = th1 + q2
    th1d = alpha_d + q1d
    th2d = th1d + q2d
    # theta_2 = theta_1 + q_2: its sine and cosine by the angle-addition identities, and
    # theta_1 - theta_2 = -q_2 (one sincos fewer per evaluation).
    s1, c1 = sin(th1), cos(th1)
    sq2, cq2 = sin(q2), cos(q2)
    s2, c2 = s1 * cq2 + c1 * sq2, c1 * cq2 - s1 * sq2
    s12, c12 = -sq2, cq2
    # n_i . (a_A - g_vec) with g_vec = (0, -g)
    n1a = c1 * aAx - s1 * (aAz + g)
    n2a = c2 * aAx - s2 * (aAz + g)
    M11, M12c, M22 = P.M11, P.M12 * c12, P.M22
    h1 = P.M12 * s12 * th2d * th2d + P.G1 * n1a
    h2 = -P.M12 * s12 * th1d * th1d + P.G2 * n2a
    b1 = (tau1 - tau2) - h1
    b2 = tau2 - h2
    inv_det = 1.0 / (M11 * M22 - M12c * M12c)
    th1dd = (M22 * b1 - M12c * b2) * inv_det
    th2dd = (M11 * b2 - M12c * b1) * inv_det
    q1dd = th1dd - alpha_dd
    q2dd = th2dd - th1dd

    # Motors.
    stop1 = end_stop_torque(P.k_stop, P.c_stop, P.stop_lo1, P.stop_hi1, g1, g1d)
    gdd1 = motor_acceleration(P.Umax1, P.kt_R1, P.ke1, P.bm1, P.Jm1, u[0], g1d, j1, tau1, stop1)
    stop2 = end_stop_torque(P.k_stop, P.c_stop, P.stop_lo2, P.stop_hi2, g2, g2d)
    gdd2 = motor_acceleration(P.Umax2, P.kt_R2, P.ke2, P.bm2, P.Jm2, u[1], g2d, j2, tau2, stop2)

    if not want_forces:
        return (g1d, g2d, q1d, q2d, gdd1, gdd2, q1dd, q2dd, th1, th2, 0.0, 0.0, 0.0, 0.0, 0.0)

    # Newton-Euler of foot + loads + links about the sole point O (moving with the platform):
    # each body adds m a to F = (Fx, Fz) with gravity, f = m (a - g_vec), and
    # (p - O) x f to the moment.
    Ox, Oz = sa * P.sole_z, ca * P.sole_z
    Mo = P.If * alpha_dd + P.I1 * th1dd + P.I2 * th2dd
    # The foot's centre of mass.
    rx, rz = P.foot_com_x, P.foot_com_z
    px, pz = ca * rx + sa * rz, -sa * rx + ca * rz
    m = P.mf
    fx, fz = m * (alpha_dd * pz - ad2 * px), m * ((-alpha_dd * px - ad2 * pz) + g)
    Fx = 0.0 * alpha + fx
    Fz = 0.0 * alpha + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    # The two point loads on the foot.
    m = loads[0]
    rx, rz = -loads[1], P.load_z
    px, pz = ca * rx + sa * rz, -sa * rx + ca * rz
    fx, fz = m * (alpha_dd * pz - ad2 * px), m * ((-alpha_dd * px - ad2 * pz) + g)
    Fx = Fx + fx
    Fz = Fz + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    m = loads[2]
    rx, rz = -loads[3], P.load_z
    px, pz = ca * rx + sa * rz, -sa * rx + ca * rz
    fx, fz = m * (alpha_dd * pz - ad2 * px), m * ((-alpha_dd * px - ad2 * pz) + g)
    Fx = Fx + fx
    Fz = Fz + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    # Leg and trunk centres of mass: A + lc1 u1, u = (sin, cos), du/dtheta = n,
    # dn/dtheta = -u.
    t1x, t1z = th1dd * c1 - th1d * th1d * s1, -th1dd * s1 - th1d * th1d * c1
    t2x, t2z = th2dd * c2 - th2d * th2d * s2, -th2dd * s2 - th2d * th2d * c2
    m = P.m1
    px, pz = Ax + P.lc1 * s1, Az + P.lc1 * c1
    fx, fz = m * (aAx + P.lc1 * t1x), m * ((aAz + P.lc1 * t1z) + g)
    Fx = Fx + fx
    Fz = Fz + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    m = P.m2
    px, pz = Ax + P.l1 * s1 + P.lc2 * s2, Az + P.l1 * c1 + P.lc2 * c2
    fx = m * (aAx + P.l1 * t1x + P.lc2 * t2x)
    fz = m * ((aAz + P.l1 * t1z + P.lc2 * t2z) + g)
    Fx = Fx + fx
    Fz = Fz + fz
    Mo = Mo + (pz - Oz) * fx - (px - Ox) * fz
    normal = Fx * sa + Fz * ca  # component along the foot normal (s, c)
    # Sum of cell moments (forward positions): N_f s_f + N_r s_r = Mo.
    front = (Mo - normal * P.s_rear) / (P.s_front - P.s_rear)
    true_zmp = (Mo / normal - P.zmp_centre) / P.zmp_half
    return (
        g1d,
        g2d,
        q1d,
        q2d,
        gdd1,
        gdd2,
        q1dd,
        q2dd,
        th1,
        th2,
        normal - front,
        front,
        normal,
        Mo,
        true_zmp,
    )


def prototype(P, x, u, platform, loads, want_forces):
    """:func:`prototype_dynamics` with both SMART rockers evaluated from ``x``."""
    alpha = platform[0]
    return prototype_tilted(P, x, u, platform, cos(alpha), sin(alpha), loads, want_forces)


def prototype_tilted(P, x, u, platform, ca, sa, loads, want_forces):
    """:func:`prototype` with the tilt's cosine and sine given
    (:func:`prototype_dynamics_tilted`)."""
    r1, j1 = smart_joint_ratio(P.smart1, x[0])
    r2, j2 = smart_joint_ratio(P.smart2, x[1])
    return prototype_dynamics_tilted(P, x, u, platform, ca, sa, loads, r1, r2, j1, j2, want_forces)


# ----------------------------------------------------------------------------- sensor
def sensor_calibrated(S, rear, front):
    """Calibrated (rear, front) cell loads from the filtered ones [N]."""
    return S.gain_rear * rear + S.offset_rear, S.gain_front * front + S.offset_front


def sensor_filtered(S, x):
    """Calibrated filtered (rear, front) loads from the estimator state ``x`` (2 n + 1)."""
    return sensor_calibrated(S, S.c0 * x[0], S.c0 * x[S.n])


def sensor_zmp(S, rear, front, fallback):
    """``(zmp, valid)``: the live normalised ZMP of the cell loads, or ``fallback`` when the
    total load is not above ``S.min_load``."""
    total = rear + front
    threshold = S.min_load
    # Divide by a load that never falls below the threshold: no 0/0 on either branch.
    safe_total = where_greater(total, threshold, total, 0.0 * total + threshold)
    s = (rear * S.s_rear + front * S.s_front) / safe_total
    live = (s - S.centre) / S.half
    return (
        where_greater(total, threshold, live, fallback),
        where_greater(total, threshold, 1.0, 0.0),
    )


def sensor_rates(S, x, rear_input, front_input, out):
    """Write the estimator's state derivative (2 n + 1: rear filter, front filter, held
    ZMP) for filter inputs ``rear_input, front_input`` [N] into ``out``."""
    rear, front = sensor_filtered(S, x)
    # The filter's order as the length of a tuple: a constant of the compiled types, so that
    # numba's loops below unroll with the table entries in registers.
    n = len(S.a_last)
    zmp, _ = sensor_zmp(S, rear, front, x[2 * n])
    for cell in range(2):
        base = cell * n
        for k in range(n - 1):
            out[base + k] = S.a_super[k] * x[base + k + 1]
        acc = S.a_last[0] * x[base]
        for k in range(1, n):
            acc = acc + S.a_last[k] * x[base + k]
        out[base + n - 1] = acc + S.b_last * (rear_input if cell == 0 else front_input)
    # Track the live ZMP while valid; when not, zmp == held and the state freezes.
    out[2 * n] = (zmp - x[2 * n]) / S.hold_tau


#: The core's functions, for :func:`biped_zmp.util.scalar.rebind`.
CORE_FUNCTIONS = (
    smart_crank_angle,
    smart_rocker_direction,
    smart_rocker_from_crank,
    smart_joint_angle,
    _rocker_swing,
    _smart_closure,
    smart_joint,
    smart_joint_ratio,
    deadzone,
    joint_torque,
    end_stop_torque,
    motor_acceleration,
    prototype_dynamics,
    prototype_dynamics_tilted,
    prototype,
    prototype_tilted,
    sensor_calibrated,
    sensor_filtered,
    sensor_zmp,
    sensor_rates,
)
#: The core on float numpy arrays (one entry per copy).
NUMPY = rebind(CORE_FUNCTIONS, NUMPY_MATH)
#: The core on AutoDiffXd and symbolic.Expression.
DRAKE = rebind(CORE_FUNCTIONS, DRAKE_MATH)
