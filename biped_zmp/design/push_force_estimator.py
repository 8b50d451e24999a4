"""The push force on the single-support robot's trunk from the measured ZMP and the motors'
states (Caballero et al. 2004, sec. 4, eq. 2): an observer on eq. 2's rigid model through the
force sensor's own filter.  Its check against the true push: ``tests/test_push_replan.py``;
``docs/single_support.md``.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.signal import cont2discrete

from biped_zmp.design.trunk_lp import trunk_table
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.util.validation import check_number

__all__ = ["PushForceEstimator", "sensor_filter_lag_s"]


def sensor_filter_lag_s(sensors: ForceSensorParams | None = None) -> float:
    """The force sensor filter's low-frequency group delay ``den[-2] / den[-1]`` [s] (the lag
    of a slow push's estimate behind the push)."""
    den = (ForceSensorParams() if sensors is None else sensors).filter_denominator
    return float(den[-2] / den[-1])


@lru_cache(maxsize=8)
def _filter_matrices(sensors: ForceSensorParams, period_s: float):
    A, B, C = sensors.filter_state_space()
    Ad, Bd, Cd, _, _ = cont2discrete((A, B[:, None], C[None, :], np.zeros((1, 1))), period_s)
    Bd = Bd[:, 0]
    Cd = Cd[0]
    # The state the filter holds under a constant input of 1 (unity DC gain).
    x_unit = np.linalg.solve(np.eye(len(Bd)) - Ad, Bd)
    for a in (Ad, Bd, Cd, x_unit):
        a.flags.writeable = False
    return Ad, Bd, Cd, x_unit


class PushForceEstimator:
    """The push force from the measured ZMP, one inner-loop sample at a time.

    Eq. 2 on the rigid robot, its coefficients at the trunk's angle: true ZMP =
    zmp_static(gamma) - alpha_3 . gamma_ddot - gamma_dot^T alpha_2 gamma_dot + z_F F (the
    speed term is 0.07 of the half-foot at 250 motor rad/s with the trunk leaned back).  The
    measured ZMP is the force sensor's filter F(s) of the true one (its cells filtered alike),
    so the model's part goes through the same filter (discretised with the input held over
    each sample: the angles and speeds at the sample's mid-point, the acceleration as the
    sample's speed difference), and ``F_hat = (zmp - F[model]) / z_F``: the push force through F(s)
    (its lag, 79 ms at low frequency, ``den[-2] / den[-1]``)."""

    def __init__(self, params: SingleSupportParams, sensors: ForceSensorParams, period_s: float):
        check_number("period_s", period_s, 1e-6, 0.1, unit="s")
        self.table = trunk_table(params)
        self.period_s = float(period_s)
        self.Ad, self.Bd, self.Cd, self._x_unit = _filter_matrices(sensors, self.period_s)
        self.centres = self.table.centres_rad

    def state_size(self) -> int:
        """Filter states + the last sample's motor angles (3) and speeds (3)."""
        return len(self.Bd) + 6

    def static_zmp(self, gamma) -> float:
        """Eq. 2's static ZMP at motor angles ``gamma`` (the trunk's exact, the ankle and
        swing hip to first order about their centres)."""
        tb = self.table
        slopes = tb.at("zmp_per_motor_rad", gamma[1])
        return float(
            tb.at("zmp_static", gamma[1])
            + slopes[0] * (gamma[0] - self.centres[0])
            + slopes[2] * (gamma[2] - self.centres[2])
        )

    def initial_state(self, motor_state) -> np.ndarray:
        """At rest at ``motor_state`` (angles, speeds): the filter settled on its static ZMP."""
        ms = np.asarray(motor_state, dtype=float)
        return np.concatenate((self._x_unit * self.static_zmp(ms[:3]), ms[:6]))

    def update(self, state: np.ndarray, motor_state) -> np.ndarray:
        """The state after the sample with ``motor_state`` (angles, speeds)."""
        nf = len(self.Bd)
        ms = np.asarray(motor_state, dtype=float)
        g_prev, v_prev = state[nf : nf + 3], state[nf + 3 : nf + 6]
        mid = 0.5 * (g_prev + ms[:3])
        acc = (ms[3:6] - v_prev) / self.period_s
        speed = 0.5 * (v_prev + ms[3:6])
        quad = self.table.at("zmp_per_speed_squared", mid[1]).reshape(3, 3)
        w = (
            self.static_zmp(mid)
            + float(self.table.at("zmp_per_motor_rad_s2", mid[1]) @ acc)
            + float(speed @ quad @ speed)
        )
        out = np.empty_like(state)
        out[:nf] = self.Ad @ state[:nf] + self.Bd * w
        out[nf:] = ms[:6]
        return out

    def force_N(self, state: np.ndarray, zmp: float) -> float:
        """The push force estimate [N] from the state and the measured ZMP at a sample."""
        nf = len(self.Bd)
        model = float(self.Cd @ state[:nf])
        lever = float(self.table.at("zmp_per_N", state[nf + 1]))
        return (float(zmp) - model) / lever
