"""The single-support robot's equations on any Drake scalar (Caballero et al. 2004, sec. 4,
Figs. 3-4): contact modes, the state layout and :class:`SingleSupportModel`, the
multibody terms, ground reaction and centre of pressure that the Drake system
(:mod:`biped_zmp.model.single_support`) integrates.  Equations: ``docs/single_support.md``.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.containers import namedview

from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.smart import SmartLinkage, end_stop_tables
from biped_zmp.util.scalar import ops_for
from biped_zmp.util.validation import fail, require

__all__ = [
    "FLAT",
    "TOE",
    "HEEL",
    "MODES",
    "MODE_NAMES",
    "SingleSupportState",
    "SingleSupportModel",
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
        self.stop_lo, self.stop_hi = end_stop_tables(
            self.linkages, p.end_stops.crank_limit_fraction
        )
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
