"""The single-support robot with a passive foot joint (Caballero et al. 2004, sec. 4, Figs. 3-4).

Stance foot, stance leg, trunk and swing leg in the sagittal plane; the stance ankle, the
trunk joint and the swing hip are driven by DC motors through rigid SMART linkages
(:mod:`biped_zmp.model.smart`).  The foot has a passive joint with the ground at its toe and
at its heel edge (Fig. 3): while the centre of pressure is strictly inside the foot the foot is
flat (no foot degree of freedom); when it reaches an edge the foot rotates about that edge
with zero torque there.  :class:`SingleSupportPlant` is the hybrid Drake system (mode in
discrete state, witness functions, a plastic impact when the foot lands flat again); with a
fixed ``mode`` it is purely continuous (for ``Linearize``).  Equations, frames and the choice
of every parameter: ``docs/single_support.md``.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.containers import namedview
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector_,
    EventStatus,
    LeafSystem_,
    PublishEvent_,
    UnrestrictedUpdateEvent_,
    ValueProducer,
    WitnessFunctionDirection,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.util.scalar import ops_for
from biped_zmp.util.validation import check_choice, fail, require

__all__ = [
    "FLAT",
    "TOE",
    "HEEL",
    "MODES",
    "MODE_NAMES",
    "SingleSupportState",
    "SingleSupportModel",
    "SingleSupportPlant",
    "SingleSupportPlant_",
]

#: Contact modes: foot flat, rotating about the toe edge, rotating about the heel edge.
FLAT, TOE, HEEL = 0, 1, -1
MODES = (FLAT, TOE, HEEL)
MODE_NAMES = {FLAT: "flat", TOE: "toe", HEEL: "heel"}

SingleSupportState = namedview(
    "SingleSupportState",
    [
        "foot_angle",  # [rad], positive toes up (backward, like the link angles); <= 0 about the toe
        "gamma1",
        "gamma2",
        "gamma3",  # ankle, trunk, swing-hip motor angles [motor rad]
        "foot_angle_dot",  # [rad/s]
        "gamma1_dot",
        "gamma2_dot",
        "gamma3_dot",  # [motor rad/s]
    ],
)

_FLOAT_OPS = ops_for(0.0)
_N_BODIES = 4  # foot, stance leg, trunk, swing leg (absolute angle index = body index)


def _solve(M, b):
    """Solve ``M z = b`` for a small symmetric positive-definite M (lists; any scalar type).

    Gaussian elimination without pivoting, which is stable for SPD matrices.
    """
    n = len(b)
    A = [list(row) for row in M]
    z = list(b)
    for k in range(n):
        inv = 1.0 / A[k][k]
        for i in range(k + 1, n):
            f = A[i][k] * inv
            for j in range(k + 1, n):
                A[i][j] = A[i][j] - f * A[k][j]
            z[i] = z[i] - f * z[k]
    for k in range(n - 1, -1, -1):
        acc = z[k]
        for j in range(k + 1, n):
            acc = acc - A[k][j] * z[j]
        z[k] = acc / A[k][k]
    return z


class _Pivot:
    """Body vectors (x backward, z up) from one ground point and their mass sums.

    Every body position is ``E + sum_k R(alpha_k) v_bk`` with ``E`` the pivot on the ground,
    ``alpha = (foot, stance leg, trunk, swing leg)`` absolute angles and
    ``R(a) = [[cos a, sin a], [-sin a, cos a]]``.
    """

    def __init__(self, p: SingleSupportParams, forward_position_m: float):
        f = p.foot
        ex = -forward_position_m  # pivot, world x (backward)
        self.forward_position_m = forward_position_m
        self.ex = ex
        ankle = (0.0 - ex, f.ankle_height_m)
        foot_com = (-f.com_position_m - ex, f.com_height_m)
        up_l1 = (0.0, p.leg.length_m)
        self.vectors = [
            [foot_com, None, None, None],
            [ankle, (0.0, p.leg.com_distance_m), None, None],
            [ankle, up_l1, (0.0, p.trunk.com_distance_m), None],
            [ankle, up_l1, None, (0.0, -p.swing.com_distance_m)],
        ]
        self.push = [ankle, up_l1, (0.0, p.push_height_above_hip_m), None]
        self.masses = (f.mass_kg, p.leg.mass_kg, p.trunk.mass_kg, p.swing.mass_kg)
        self.inertias = (
            f.inertia_about_com_kg_m2,
            p.leg.inertia_about_com_kg_m2,
            p.trunk.inertia_about_com_kg_m2,
            p.swing.inertia_about_com_kg_m2,
        )
        n = _N_BODIES
        P = [[0.0] * n for _ in range(n)]
        Q = [[0.0] * n for _ in range(n)]
        Gx, Gz = [0.0] * n, [0.0] * n
        for m, vs in zip(self.masses, self.vectors):
            for i in range(n):
                vi = vs[i]
                if vi is None:
                    continue
                Gx[i] += m * vi[0]
                Gz[i] += m * vi[1]
                for j in range(n):
                    vj = vs[j]
                    if vj is None:
                        continue
                    P[i][j] += m * (vi[0] * vj[0] + vi[1] * vj[1])
                    Q[i][j] += m * (vi[0] * vj[1] - vi[1] * vj[0])
        self.P, self.Q, self.Gx, self.Gz = P, Q, Gx, Gz


class SingleSupportModel:
    """The equations of the single-support robot on any Drake scalar (float, AutoDiffXd).

    Generalised coordinates ``y = (foot_angle, gamma1, gamma2, gamma3)``; in the flat mode the
    foot angle and its rate are held at zero and only the motors move.  Absolute link angles
    ``theta1 = phi + r1(gamma1)``, ``theta2 = theta1 + r2(gamma2)``,
    ``theta3 = theta2 + r3(gamma3)`` through the exact SMART kinematics ``r_i``.
    """

    def __init__(self, params: SingleSupportParams | None = None):
        p = SingleSupportParams() if params is None else params
        require(
            isinstance(p, SingleSupportParams),
            "SingleSupportModel.params",
            "a SingleSupportParams",
            type(p).__name__,
        )
        self.params = p
        self.g = p.gravity_m_per_s2
        f = p.foot
        self.s_rear, self.s_front = f.rear_cell_position_m, f.front_cell_position_m
        self.s_heel, self.s_toe = f.rear_edge_position_m, f.front_edge_position_m
        self.zmp_centre, self.zmp_half = f.centre_position_m, 0.5 * f.length_m
        self.pivots = {
            FLAT: _Pivot(p, 0.0),
            TOE: _Pivot(p, self.s_toe),
            HEEL: _Pivot(p, self.s_heel),
        }
        self.linkages = tuple(SmartLinkage(s) for s in p.smarts)
        self.Jm = tuple(m.rotor_inertia_kg_m2 for m in p.motors)
        self.kt_over_R = tuple(
            m.torque_constant_N_m_per_A / m.armature_resistance_ohm for m in p.motors
        )
        self.ke = tuple(m.back_emf_V_s_per_rad for m in p.motors)
        self.b = tuple(m.viscous_friction_N_m_s_per_rad for m in p.motors)
        self.Umax = tuple(m.voltage_limit_V for m in p.motors)
        self.stop_lo, self.stop_hi = [], []
        for link in self.linkages:
            lo, hi = link.toggle_motor_angles
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            self.stop_lo.append(mid - p.end_stops.crank_limit_fraction * half)
            self.stop_hi.append(mid + p.end_stops.crank_limit_fraction * half)
        self.k_stop = p.end_stops.stiffness_N_m_per_rad
        self.c_stop = p.end_stops.damping_N_m_s_per_rad
        self.weight_N = p.total_mass_kg * self.g

    # ---------------------------------------------------------------------- pieces
    def _stop_torque(self, i, gamma, gamma_dot, where):
        above = -self.k_stop * (gamma - self.stop_hi[i]) - self.c_stop * gamma_dot
        below = -self.k_stop * (gamma - self.stop_lo[i]) - self.c_stop * gamma_dot
        return where(
            gamma, self.stop_hi[i], above, where(self.stop_lo[i], gamma, below, 0.0 * gamma)
        )

    def _kinematics(self, mode, x, ops):
        """Absolute angles, rates, curvature terms and SMART ratios at state ``x``."""
        r, j, k = zip(
            *(link.joint_angle_derivatives(x[1 + i]) for i, link in enumerate(self.linkages))
        )
        zero = 0.0 * x[1]
        alpha = [zero if mode == FLAT else x[0]]
        rate = [zero if mode == FLAT else x[4]]
        curv = [zero]  # alpha_ddot = W y_ddot + curv: the SMARTs' d2r/dgamma2 gamma_dot^2
        for i in range(3):
            gd = x[5 + i]
            alpha.append(alpha[-1] + r[i])
            rate.append(rate[-1] + j[i] * gd)
            curv.append(curv[-1] + k[i] * gd * gd)
        return tuple(alpha), tuple(rate), tuple(curv), j

    def mass_matrix_alpha(self, mode, alpha):
        """The 4x4 mass matrix in absolute angles (difference-dependent form)."""
        pv = self.pivots[mode]
        ops = ops_for(alpha[1])
        M = [[None] * 4 for _ in range(4)]
        for i in range(4):
            M[i][i] = pv.P[i][i] + pv.inertias[i] + 0.0 * alpha[1]
            for jj in range(i + 1, 4):
                d = alpha[jj] - alpha[i]
                M[i][jj] = M[jj][i] = ops.cos(d) * pv.P[i][jj] + ops.sin(d) * pv.Q[i][jj]
        return M

    def evaluate(self, mode, x, u_volts, force_N, *, want_forces=True):
        """The robot's dynamics at one instant in contact ``mode``.

        Parameters
        ----------
        mode : FLAT, TOE or HEEL
        x : 8 scalars in :data:`SingleSupportState` order
        u_volts : 3 motor voltages [V] (saturated here at the amplifier limit)
        force_N : external force on the trunk's push point, (forward, upward) [N]

        Returns
        -------
        dict with ``xdot`` (8), ``alpha`` / ``alpha_dot`` / ``alpha_ddot`` (absolute angles of
        foot, leg, trunk, swing leg), ``mass_matrix`` (in the mode's coordinates y), and with
        ``want_forces`` ``normal_N``, ``tangential_N`` (forward force of the ground on the
        foot), ``moment_N_m`` (ground reaction about the sole point under the ankle,
        ``N * s_cop``) and ``cells`` (rear, front).
        """
        ops = ops_for(x[1])
        if ops is _FLOAT_OPS:
            x = [float(v) for v in x]
            u_volts = [float(v) for v in u_volts]
            force_N = [float(v) for v in force_N]
        where = ops.where_greater
        sin, cos = ops.sin, ops.cos
        pv = self.pivots[mode]
        alpha, alpha_d, curv, j = self._kinematics(mode, x, ops)
        rotating = mode != FLAT
        ca = [cos(a) for a in alpha]
        sa = [sin(a) for a in alpha]
        Fx, Fz = -force_N[0], force_N[1]  # world (backward, up)
        # Bias in absolute angles: M curvature + velocity terms + gravity - external force.
        Ma = self.mass_matrix_alpha(mode, alpha)
        bias = []
        for i in range(4):
            acc = 0.0 * alpha[1]
            for kk in range(4):
                acc = acc + Ma[i][kk] * curv[kk]
                if kk != i:
                    d = alpha[kk] - alpha[i]
                    acc = acc + alpha_d[kk] * alpha_d[kk] * (
                        cos(d) * pv.Q[i][kk] - sin(d) * pv.P[i][kk]
                    )
            acc = acc - self.g * (pv.Gx[i] * ca[i] + pv.Gz[i] * sa[i])
            v = pv.push[i]
            if v is not None:
                # d(push point)/d(alpha_i) = R J v = (c vz - s vx, -s vz - c vx).
                acc = acc - (
                    (ca[i] * v[1] - sa[i] * v[0]) * Fx + (-sa[i] * v[1] - ca[i] * v[0]) * Fz
                )
            bias.append(acc)
        # W: columns of d alpha / d y (y = foot angle?, gamma1..3).
        cols = []
        if rotating:
            cols.append((1.0, 1.0, 1.0, 1.0))
        cols.append((0.0, j[0], j[0], j[0]))
        cols.append((0.0, 0.0, j[1], j[1]))
        cols.append((0.0, 0.0, 0.0, j[2]))
        n = len(cols)
        # Motor shaft torques (amplifier limit, back-EMF, friction, end stops).
        gd = (x[5], x[6], x[7])
        tau = []
        for i in range(3):
            ui = ops.min(ops.max(u_volts[i], -self.Umax[i]), self.Umax[i])
            t = self.kt_over_R[i] * (ui - self.ke[i] * gd[i]) - self.b[i] * gd[i]
            tau.append(t + self._stop_torque(i, x[1 + i], gd[i], where))
        rhs = [0.0 * alpha[1]] * n
        My = [[None] * n for _ in range(n)]
        MW = [[sum(Ma[i][kk] * cols[c][kk] for kk in range(4)) for c in range(n)] for i in range(4)]
        for a in range(n):
            for c in range(a, n):
                val = sum(cols[a][i] * MW[i][c] for i in range(4))
                if a == c and (a > 0 or not rotating):
                    val = val + self.Jm[a - (1 if rotating else 0)]
                My[a][c] = val
                My[c][a] = val
            gen = tau[a - 1] if rotating and a > 0 else (0.0 * alpha[1] if rotating else tau[a])
            rhs[a] = gen - sum(cols[a][i] * bias[i] for i in range(4))
        ydd = _solve(My, rhs)
        if rotating:
            phidd, gdd = ydd[0], ydd[1:]
        else:
            phidd, gdd = 0.0 * alpha[1], ydd
        alpha_dd = [sum(cols[c][i] * ydd[c] for c in range(n)) + curv[i] for i in range(4)]
        zero = 0.0 * alpha[1]
        xdot = ((alpha_d[0] if rotating else zero), x[5], x[6], x[7], phidd, gdd[0], gdd[1], gdd[2])
        out = {
            "xdot": xdot,
            "alpha": alpha,
            "alpha_dot": alpha_d,
            "alpha_ddot": alpha_dd,
            "mass_matrix": My,
        }
        if not want_forces:
            return out
        # Newton-Euler of the whole robot about the sole point O under the ankle (the origin).
        g = self.g
        FX, FZ, MO = zero, zero, zero

        def point(vectors):
            # Position E + sum R v and acceleration sum (a_dd R J v - a_d^2 R v).
            px, pz, ax, az = pv.ex + zero, zero, zero, zero
            for kk, v in enumerate(vectors):
                if v is not None:
                    rx, rz = ca[kk] * v[0] + sa[kk] * v[1], -sa[kk] * v[0] + ca[kk] * v[1]
                    w2 = alpha_d[kk] * alpha_d[kk]
                    px, pz = px + rx, pz + rz
                    ax = ax + alpha_dd[kk] * (ca[kk] * v[1] - sa[kk] * v[0]) - w2 * rx
                    az = az + alpha_dd[kk] * (-sa[kk] * v[1] - ca[kk] * v[0]) - w2 * rz
            return px, pz, ax, az

        for b in range(_N_BODIES):
            px, pz, ax, az = point(pv.vectors[b])
            fx, fz = pv.masses[b] * ax, pv.masses[b] * (az + g)
            FX, FZ = FX + fx, FZ + fz
            MO = MO + pv.inertias[b] * alpha_dd[b] + pz * fx - px * fz
        ex_x, ex_z, _, _ = point(pv.push)
        # The ground reaction balances the bodies' momentum rates less the push.
        FX, normal = FX - Fx, FZ - Fz
        MO = MO - (ex_z * Fx - ex_x * Fz)
        if rotating:
            # All of the load is at the pivot edge: the lever rule between the two cells.
            s_edge = pv.forward_position_m
            front = normal * (s_edge - self.s_rear) / (self.s_front - self.s_rear)
        else:
            front = (MO - normal * self.s_rear) / (self.s_front - self.s_rear)
        out.update(normal_N=normal, tangential_N=-FX, moment_N_m=MO, cells=(normal - front, front))
        return out

    # ------------------------------------------------------------------- derived
    def zmp(self, out):
        """Normalised ZMP (+-1 at the foot edges, positive toward the toes) of an
        :meth:`evaluate` result."""
        return (out["moment_N_m"] / out["normal_N"] - self.zmp_centre) / self.zmp_half

    def edge_margins(self, out):
        """(toe, heel) moment margins ``N s_toe - M``, ``M - N s_heel`` over ``weight * L/2``:
        both positive while the flat foot's centre of pressure is strictly inside it."""
        scale = 1.0 / (self.weight_N * self.zmp_half)
        N, M = out["normal_N"], out["moment_N_m"]
        return (N * self.s_toe - M) * scale, (M - N * self.s_heel) * scale

    def mechanical_energy(self, mode, x) -> float:
        """Kinetic + potential energy [J] (gravity and the end-stop springs), float only.

        With friction, back-EMF, end-stop damping and voltage zero this is constant while the
        mode does not change (and across a FLAT -> edge switch, which is smooth).
        """
        x = [float(v) for v in x]
        alpha, alpha_d, _, _ = self._kinematics(mode, x, math)
        pv = self.pivots[mode]
        Ma = self.mass_matrix_alpha(mode, alpha)
        kinetic = 0.5 * sum(alpha_d[i] * Ma[i][k] * alpha_d[k] for i in range(4) for k in range(4))
        kinetic += 0.5 * sum(self.Jm[i] * x[5 + i] ** 2 for i in range(3))
        potential = 0.0
        for m, vs in zip(pv.masses, pv.vectors):
            z = sum(
                -math.sin(alpha[k]) * v[0] + math.cos(alpha[k]) * v[1]
                for k, v in enumerate(vs)
                if v is not None
            )
            potential += m * self.g * z
        for i in range(3):
            if x[1 + i] > self.stop_hi[i]:
                potential += 0.5 * self.k_stop * (x[1 + i] - self.stop_hi[i]) ** 2
            elif x[1 + i] < self.stop_lo[i]:
                potential += 0.5 * self.k_stop * (x[1 + i] - self.stop_lo[i]) ** 2
        return kinetic + potential

    def rest_state(self, gamma=None) -> np.ndarray:
        """The flat-foot state at rest with the motors at ``gamma`` (default: the centres)."""
        gamma = self.params.motor_centres_rad if gamma is None else gamma
        for link, value in zip(self.linkages, gamma):
            link.check_motor_angle(value)
        return np.array([0.0, *[float(v) for v in gamma], 0.0, 0.0, 0.0, 0.0])

    def holding_voltage(self, x, force_N=(0.0, 0.0)) -> np.ndarray:
        """Motor voltages [V] that give zero motor acceleration at the flat state ``x``.

        Zero acceleration is affine in U: ``M y_ddot = (k_t/R) U + rest``, so U cancels
        ``rest``; the voltage limit is not applied (the result is checked against it).
        """
        out = self.evaluate(FLAT, x, (0.0, 0.0, 0.0), force_N, want_forces=False)
        gdd = out["xdot"][5:]
        M = out["mass_matrix"]
        u = np.array(
            [-sum(M[i][k] * gdd[k] for k in range(3)) / self.kt_over_R[i] for i in range(3)],
            dtype=float,
        )
        for i in range(3):
            if abs(u[i]) > self.Umax[i]:
                fail(
                    f"holding voltage of motor {i + 1} [V]",
                    f"|U| <= voltage_limit_V = {self.Umax[i]}",
                    float(u[i]),
                )
        return u

    def centre_of_mass_forward_m(self, mode, x) -> float:
        """Forward position [m] of the centre of mass, from the sole point under the ankle."""
        x = [float(v) for v in x]
        alpha, _, _, _ = self._kinematics(mode, x, math)
        pv = self.pivots[mode]
        total, moment = 0.0, 0.0
        for m, vs in zip(pv.masses, pv.vectors):
            px = pv.ex + sum(
                math.cos(alpha[k]) * v[0] + math.sin(alpha[k]) * v[1]
                for k, v in enumerate(vs)
                if v is not None
            )
            total += m
            moment += m * px
        return -moment / total

    def landing_impact(self, mode, x) -> list:
        """The state right after a rotating foot (``mode`` TOE or HEEL) lands flat.

        Plastic impact of the landing edge: the ground's impulse acts on the foot angle only
        (the pivot edge stays put), ``M (y_dot+ - y_dot-) = e_phi P`` with ``phi_dot+ = 0``.
        """
        require(mode in (TOE, HEEL), "landing_impact.mode", "TOE or HEEL", mode)
        out = self.evaluate(mode, x, (0.0, 0.0, 0.0), (0.0, 0.0), want_forces=False)
        M = out["mass_matrix"]
        z = _solve(M, [1.0, 0.0, 0.0, 0.0])  # M^-1 e_phi
        impulse = -x[4] / z[0]
        new = list(x)
        new[0] = 0.0 * x[0]
        new[4] = 0.0 * x[4]
        for i in range(3):
            new[5 + i] = x[5 + i] + z[1 + i] * impulse
        return new

    def contact_mode(self, x, u_volts, force_N):
        """The mode a flat foot at state ``x`` takes: FLAT while its centre of pressure is
        inside the foot, else the edge it has reached (float)."""
        out = self.evaluate(FLAT, x, u_volts, force_N)
        toe, heel = self.edge_margins(out)
        if toe < 0.0 and toe <= heel:
            return TOE
        if heel < 0.0:
            return HEEL
        return FLAT


def _allocate_object():
    return AbstractValue.Make(None)


_MOTOR_ROWS = [1, 2, 3, 5, 6, 7]


@TemplateSystem.define("SingleSupportPlant_")
def SingleSupportPlant_(T):

    class Impl(LeafSystem_[T]):
        """The single-support robot on its passive foot joint (hybrid, or in a fixed mode).

        .. pydrake_system::

            name: SingleSupportPlant
            input_ports:
            - motor_voltage_V
            - trunk_external_force_N
            output_ports:
            - state
            - motor_state
            - link_angles
            - load_cell_forces
            - true_zmp
            - ground_reaction
            - foot_angle
            - mode

        * ``motor_voltage_V`` (3): ankle, trunk, swing-hip amplifier commands [V].
        * ``trunk_external_force_N`` (2): (forward, upward) force on the trunk's push point.
        * ``state`` (8): :data:`SingleSupportState`.
        * ``motor_state`` (6): gamma1..3 [motor rad], gamma1..3_dot [motor rad/s].
        * ``link_angles`` (4): foot, stance leg, trunk, swing leg against the vertical [rad].
        * ``load_cell_forces`` (2): rear (heel) and front (toe) normal loads [N].
        * ``true_zmp`` (1): centre of pressure normalised to half the foot (+-1 = edges,
          positive toward the toes); exactly +-1 while the foot rotates about an edge.
        * ``ground_reaction`` (2): forward tangential and normal force of the ground [N].
        * ``foot_angle`` (1) [rad]; ``mode`` (1): FLAT 0, TOE 1, HEEL -1.

        With ``mode=None`` (default) the contact mode is discrete state (see
        :meth:`mode_state_index`) changed by witness functions: the flat foot starts to rotate
        when the centre of pressure reaches an edge, a rotating foot lands (plastic impact)
        when its angle returns to zero; the run ends (``ReachedTermination``) when the normal
        load falls below ``min_normal_load_N`` or ``|foot angle|`` reaches
        ``fall_foot_angle_rad``.  A per-step check restores the contact conditions after jumps
        of the inputs.  The termination message starts with ``"tipped: "`` and
        :attr:`last_trigger` holds its cause (``"fallen"`` or ``"lift_off"``), as
        :mod:`biped_zmp.simulation.monitors` expects.  With a fixed ``mode`` there is no
        discrete state and no event: the system is purely continuous.
        """

        def _construct(self, params: SingleSupportParams | None = None, mode=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            params = SingleSupportParams() if params is None else params
            require(
                isinstance(params, SingleSupportParams),
                "SingleSupportPlant.params",
                "a SingleSupportParams",
                type(params).__name__,
            )
            if mode is not None:
                check_choice("SingleSupportPlant.mode", mode, MODES)
            self.params = params
            self.fixed_mode = mode
            self.model = SingleSupportModel(params)
            self._x0 = self.model.rest_state()
            self.DeclareContinuousState(BasicVector_[T](self._x0.tolist()), 4, 4, 0)
            self._u_port = self.DeclareVectorInputPort("motor_voltage_V", 3)
            self._f_port = self.DeclareVectorInputPort("trunk_external_force_N", 2)
            self.last_trigger = None
            hybrid = mode is None
            if hybrid:
                self._mode_index = self.DeclareDiscreteState(
                    BasicVector_[T]([float(FLAT), 0.0, 0.0, -1.0])
                )
            xc = {self.xc_ticket()}
            state_deps = {self.all_state_ticket()}
            self.DeclareVectorOutputPort("state", 8, self._calc_state, prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort(
                "motor_state", 6, self._calc_motor_state, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "link_angles", 4, self._calc_link_angles, prerequisites_of_calc=state_deps
            )
            self._dynamics = self.DeclareCacheEntry(
                description="single-support dynamics (xdot, reaction, ZMP)",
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
            self.DeclareVectorOutputPort(
                "ground_reaction", 2, self._calc_reaction, prerequisites_of_calc=dyn
            )
            self.DeclareVectorOutputPort(
                "foot_angle", 1, self._calc_foot_angle, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "mode", 1, self._calc_mode, prerequisites_of_calc=state_deps
            )
            self._witnesses = {}
            if hybrid:
                D = WitnessFunctionDirection.kPositiveThenNonPositive
                U = UnrestrictedUpdateEvent_[T]
                P = PublishEvent_[T]
                self._witnesses[FLAT] = [
                    self.MakeWitnessFunction(
                        "toe edge reached", D, self._toe_margin, U(self._do_start_rotation)
                    ),
                    self.MakeWitnessFunction(
                        "heel edge reached", D, self._heel_margin, U(self._do_start_rotation)
                    ),
                    self.MakeWitnessFunction(
                        "lift off", D, self._load_margin, P(self._do_terminate)
                    ),
                ]
                for m in (TOE, HEEL):
                    self._witnesses[m] = [
                        self.MakeWitnessFunction(
                            f"{MODE_NAMES[m]} rotation lands",
                            D,
                            self._rotation_angle,
                            U(self._do_land),
                        ),
                        self.MakeWitnessFunction(
                            "fallen", D, self._fall_margin, P(self._do_terminate)
                        ),
                        self.MakeWitnessFunction(
                            "lift off", D, self._load_margin, P(self._do_terminate)
                        ),
                    ]
                self.DeclarePerStepUnrestrictedUpdateEvent(self._do_contact_check)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, mode=other.fixed_mode, converter=converter)

        # Accessors -------------------------------------------------------------------------
        def get_motor_voltage_input_port(self):
            return self._u_port

        def get_trunk_external_force_input_port(self):
            return self._f_port

        def default_state(self) -> np.ndarray:
            """Flat foot at rest, motors at the SMART centres (all links upright)."""
            return self._x0.copy()

        def mode_state_index(self):
            """Index of the discrete state group ``[mode, time_of_last_switch_s,
            switch_count, time_of_first_switch_s]`` (hybrid plant only; ``[0, 0, 0, -1]``
            before the first switch)."""
            return self._mode_index

        def current_mode(self, context) -> int:
            """The contact mode in ``context``."""
            if self.fixed_mode is not None:
                return self.fixed_mode
            value = context.get_discrete_state(self._mode_index).GetAtIndex(0)
            return int(round(float(value.value() if hasattr(value, "value") else value)))

        # Calculations ----------------------------------------------------------------------
        def _inputs(self, context):
            u = self._u_port.Eval(context)
            f = self._f_port.Eval(context)
            if T is float:
                return u.tolist(), f.tolist()
            return u, f

        def _x(self, context):
            x = context.get_continuous_state_vector().CopyToVector()
            return x.tolist() if T is float else x

        def _calc_dynamics(self, context, abstract_value):
            """The cache entry: xdot, cells, true ZMP, reaction and the edge margins."""
            mode = self.current_mode(context)
            u, f = self._inputs(context)
            out = self.model.evaluate(mode, self._x(context), u, f)
            abstract_value.set_value(
                (
                    np.array(out["xdot"]),
                    np.array(out["cells"]),
                    np.array([self.model.zmp(out)]),
                    np.array([out["tangential_N"], out["normal_N"]]),
                    self.model.edge_margins(out),
                )
            )

        def DoCalcTimeDerivatives(self, context, derivatives):
            """xdot from the dynamics cache entry."""
            derivatives.get_mutable_vector().SetFromVector(self._dynamics.Eval(context)[0])

        def DoGetWitnessFunctions(self, context):
            """The witnesses of the current contact mode (none in a fixed mode)."""
            if self.fixed_mode is not None:
                return []
            return self._witnesses[self.current_mode(context)]

        def _calc_state(self, context, output):
            """state: the continuous state."""
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

        def _calc_motor_state(self, context, output):
            """motor_state: gamma1..3 and their rates."""
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(x[_MOTOR_ROWS])

        def _calc_link_angles(self, context, output):
            """link_angles: foot, leg, trunk, swing leg against the vertical."""
            x = self._x(context)
            alpha, _, _, _ = self.model._kinematics(self.current_mode(context), x, ops_for(x[1]))
            output.SetFromVector(np.array(alpha))

        def _calc_cells(self, context, output):
            """load_cell_forces from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[1])

        def _calc_true_zmp(self, context, output):
            """true_zmp from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[2])

        def _calc_reaction(self, context, output):
            """ground_reaction from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[3])

        def _calc_foot_angle(self, context, output):
            """foot_angle: the passive joint's angle."""
            x = SingleSupportState(context.get_continuous_state_vector().CopyToVector())
            output.SetFromVector(np.array([x.foot_angle]))

        def _calc_mode(self, context, output):
            """mode: the contact mode as a number."""
            output.SetFromVector(np.array([float(self.current_mode(context))]))

        # Witnesses -------------------------------------------------------------------------
        def _toe_margin(self, context):
            """Flat: the toe-edge moment margin (zero when the ZMP reaches +1)."""
            return self._dynamics.Eval(context)[4][0]

        def _heel_margin(self, context):
            """Flat: the heel-edge moment margin (zero when the ZMP reaches -1)."""
            return self._dynamics.Eval(context)[4][1]

        def _load_margin(self, context):
            """Normal load above ``min_normal_load_N``, in units of the weight."""
            normal = self._dynamics.Eval(context)[3][1]
            return (normal - self.params.min_normal_load_N) / self.model.weight_N

        def _rotation_angle(self, context):
            """Rotating: the foot angle on the rotating side (zero when the foot lands)."""
            x = SingleSupportState(context.get_continuous_state_vector().CopyToVector())
            return -x.foot_angle if self.current_mode(context) == TOE else x.foot_angle

        def _fall_margin(self, context):
            """Rotating: ``fall_foot_angle_rad - |foot angle|``."""
            return self.params.fall_foot_angle_rad - self._rotation_angle(context)

        # Events ----------------------------------------------------------------------------
        def _set_mode(self, context, state, mode):
            value = context.get_discrete_state(self._mode_index).CopyToVector()
            t = context.get_time()
            first = value[3] if value[2] > 0 else t
            state.get_mutable_discrete_state(self._mode_index).SetFromVector(
                np.array([float(mode), t, value[2] + 1.0, first])
            )

        def _do_start_rotation(self, context, event, state):
            """Witness: the ZMP reached an edge, the foot starts to rotate about it."""
            margins = self._dynamics.Eval(context)[4]
            mode = TOE if margins[0] <= margins[1] else HEEL
            self._set_mode(context, state, mode)
            x = self._x(context)
            x[0] = 0.0 * x[0]
            x[4] = 0.0 * x[4]
            state.get_mutable_continuous_state().SetFromVector(np.array(x))
            return EventStatus.Succeeded()

        def _land(self, context, state, mode, x):
            x = self.model.landing_impact(mode, x)
            u, f = self._inputs(context)
            new_mode = self.model.contact_mode(x, u, f) if T is float else FLAT
            self._set_mode(context, state, new_mode)
            state.get_mutable_continuous_state().SetFromVector(np.array(x))

        def _do_land(self, context, event, state):
            """Witness: the rotating foot is flat again (plastic impact of the other edge)."""
            self._land(context, state, self.current_mode(context), self._x(context))
            return EventStatus.Succeeded()

        def _do_contact_check(self, context, state):
            """Per step: restore the contact conditions after a jump of the inputs."""
            if T is not float:
                return EventStatus.DidNothing()
            mode = self.current_mode(context)
            x = self._x(context)
            if mode == FLAT:
                margins = self._dynamics.Eval(context)[4]
                if margins[0] >= 0.0 and margins[1] >= 0.0:
                    return EventStatus.DidNothing()
                new = TOE if margins[0] < margins[1] else HEEL
                self._set_mode(context, state, new)
                return EventStatus.Succeeded()
            if (x[0] > 0.0 and mode == TOE) or (x[0] < 0.0 and mode == HEEL):
                self._land(context, state, mode, x)
                return EventStatus.Succeeded()
            return EventStatus.DidNothing()

        def _do_terminate(self, context, event):
            """Witness: the robot fell or lifted off; end the simulation."""
            t = context.get_time()
            mode = self.current_mode(context)
            normal = float(self._dynamics.Eval(context)[3][1])
            phi = float(context.get_continuous_state_vector().GetAtIndex(0))
            cause = "lift_off" if normal <= self.params.min_normal_load_N + 1e-9 else "fallen"
            # The "tipped: " prefix is what biped_zmp.simulation.monitors reads as a fall.
            message = (
                f"tipped: {cause}: single support ended (mode {MODE_NAMES[mode]}, foot "
                f"angle {phi:.4f} rad, normal load {normal:.1f} N) at t = {t:.6f} s"
            )
            self.last_trigger = {
                "cause": cause,
                "time_s": t,
                "foot_angle_rad": phi,
                "normal_load_N": normal,
                "message": message,
            }
            return EventStatus.ReachedTermination(self, message)

    return Impl


SingleSupportPlant = SingleSupportPlant_[None]
