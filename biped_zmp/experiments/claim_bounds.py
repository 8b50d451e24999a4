"""What the claims of the paper's experiments (Caballero et al. 2004, secs. 7-10) are judged
against besides the runs: eq. 9's loop with the printed eq. 16, the trunk's ZMP authority over
eq. 10's uncertainty set, and the ankle's authority at a disturbance frequency."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import control as ct
import numpy as np

from biped_zmp.design import hinf
from biped_zmp.design.chain import paper_regulator
from biped_zmp.experiments.authority import correction_side
from biped_zmp.experiments.results import Bound
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.paper import equations as paper_models

__all__ = [
    "LoopNumbers",
    "loop_numbers",
    "sensitivity_at",
    "uncertainty_bound_at",
    "feasibility_bound",
    "AnkleAuthority",
    "ankle_authority",
]


def _rhp_zero_rad_per_s() -> float:
    """The right-half-plane zero of eq. 9 [rad/s] (Caballero et al. 2004, sec. 7)."""
    zeros = np.atleast_1d(paper_models.plant_gp().zeros())
    return float(max(z.real for z in zeros))


@lru_cache(maxsize=1)
def _eq16_loop():
    """(S, T) of eq. 9 with the printed eq. 16 (unscaled reading)."""
    S, T, _ = hinf.closed_loop_maps(paper_models.plant_gp(), paper_regulator("eq16"))
    return S, T


@dataclass(frozen=True)
class LoopNumbers:
    """The linear loop of eq. 9 with the printed eq. 16."""

    crossover_rad_per_s: float
    s_above_one_from_rad_per_s: float
    s_peak: float
    s_peak_rad_per_s: float
    t_step_undershoot: float
    t_step_undershoot_time_s: float
    rhp_zero_rad_per_s: float

    def text(self) -> str:
        return (
            f"the loop (eq. 9 with eq. 16) crosses over at {self.crossover_rad_per_s:.2f} rad/s, "
            f"|S| > 1 above {self.s_above_one_from_rad_per_s:.2f} rad/s (peak "
            f"{self.s_peak:.2f} at {self.s_peak_rad_per_s:.2f} rad/s), and T's step response "
            f"first goes the wrong way, to {self.t_step_undershoot:+.3f} at "
            f"{self.t_step_undershoot_time_s:.2f} s (the right-half-plane zero at "
            f"{self.rhp_zero_rad_per_s:.2f} rad/s)"
        )


@lru_cache(maxsize=1)
def loop_numbers() -> LoopNumbers:
    """The crossover frequency of L, the band where |S| > 1 (disturbances amplified), |S|'s
    peak, and T's inverse response (the most negative value of its unit step response, from
    eq. 9's right-half-plane zero).  The crossover is interpolated in log frequency between
    the grid points either side of |L| = 1, so it does not hang on the grid."""
    S, T = _eq16_loop()
    w = np.logspace(-3, 3, 6000)
    s_mag = np.abs(S(1j * w))
    l_db = 20 * np.log10(np.abs(1.0 / S(1j * w) - 1.0))
    k = np.nonzero(np.diff(np.sign(l_db)))[0]
    if k.size:
        i = int(k[0])
        lw = np.log10(w[i]) + (0 - l_db[i]) / (l_db[i + 1] - l_db[i]) * np.log10(w[i + 1] / w[i])
        cross = float(10**lw)
    else:
        cross = math.nan
    above = w[s_mag > 1.0]
    t = np.linspace(0.0, 10.0, 5001)
    y = np.squeeze(ct.step_response(ct.ss(T), t).outputs)
    return LoopNumbers(
        crossover_rad_per_s=cross,
        s_above_one_from_rad_per_s=float(above.min()) if above.size else math.nan,
        s_peak=float(s_mag.max()),
        s_peak_rad_per_s=float(w[np.argmax(s_mag)]),
        t_step_undershoot=float(y.min()),
        t_step_undershoot_time_s=float(t[np.argmin(y)]),
        rhp_zero_rad_per_s=_rhp_zero_rad_per_s(),
    )


def sensitivity_at(freq_hz: float) -> float:
    """|S(j w)| of eq. 9 with the printed eq. 16 (unscaled reading): the linear loop's
    disturbance attenuation at frequency ``freq_hz``."""
    S, _ = _eq16_loop()
    return float(abs(S(2j * math.pi * freq_hz)))


def uncertainty_bound_at(authority, correction: float, freq_hz: float = 0.0) -> float:
    """Largest ZMP correction of this sign, at ``freq_hz``, that any plant inside eq. 10's set
    around the calibration's nominal plant (k x eq. 9, ``authority.gain_factor_k``) could make
    with the trunk's whole travel: that plant's bound on the exact SMART map scaled by
    ``|G_P(j w)| / |G_P(0)|`` and by ``1 + |W_G(j w)|``."""
    w = 2 * math.pi * freq_hz
    g = paper_models.plant_gp()
    wg = paper_models.uncertainty_weight_wg()
    nominal = authority.eq9_bound_by_side[correction_side(correction)]
    return float(nominal * abs(g(1j * w)) / abs(g(0j)) * (1.0 + abs(wg(1j * w))))


def feasibility_bound(authority, needed: float, freq_hz: float = 0.0) -> Bound:
    """The ZMP correction ``needed`` (signed) against what any plant inside eq. 10's set
    around the calibration's nominal plant could make with the trunk's whole travel."""
    where = "static" if freq_hz == 0 else f"at {freq_hz:g} Hz"
    side = correction_side(needed)
    return Bound(
        quantity=f"ZMP correction ({where}, {side.replace('_', ' ')})",
        needed=float(needed),
        available=uncertainty_bound_at(authority, needed, freq_hz),
        unit="",
        source=(
            f"the most any plant inside eq. 10's set makes with the trunk's whole travel: "
            f"{_nominal_name(authority)}'s {authority.eq9_bound_by_side[side]:.4f} x (1 + |W_G|)"
        ),
    )


def _nominal_name(authority) -> str:
    k = authority.gain_factor_k
    return "eq. 9" if k == 1.0 else f"{authority.calibration} (k = {k:.2f} x eq. 9)"


@dataclass(frozen=True)
class AnkleAuthority:
    """The largest ankle sinusoid amplitude [motor rad] at ``frequency_hz`` the actuator can
    make: its travel to the end stops, its no-load speed (the voltage limit over the back-emf
    and friction constant) and its voltage limit with the rotor's inertia at that frequency
    (gravity load neglected, so the bound is an upper one)."""

    frequency_hz: float
    travel_motor_rad: float
    no_load_speed_motor_rad_per_s: float
    speed_amplitude_motor_rad: float
    voltage_amplitude_motor_rad: float

    @property
    def amplitude_motor_rad(self) -> float:
        return min(
            self.travel_motor_rad, self.speed_amplitude_motor_rad, self.voltage_amplitude_motor_rad
        )

    @property
    def limited_by(self) -> str:
        pairs = {
            "travel": self.travel_motor_rad,
            "no-load speed": self.speed_amplitude_motor_rad,
            "voltage limit": self.voltage_amplitude_motor_rad,
        }
        return min(pairs, key=pairs.get)


def ankle_authority(params, frequency_hz: float, centre_offset_motor_rad: float = 0.0):
    """:class:`AnkleAuthority` of the prototype ``params`` at ``frequency_hz``."""
    K = PrototypeScalars(params)
    g = params.ankle_smart.motor_angle_centre_rad + centre_offset_motor_rad
    travel = float(min(g - K.stop_lo[0], K.stop_hi[0] - g))
    m = params.ankle_motor
    # Steady sinusoid gamma = A sin(w t) at the motor: U = Phi w A cos + (R/k_t) J w^2 A sin
    # with Phi = k_e + (R/k_t) b (Caballero et al. 2004, eq. 3), so |U| peaks at A w |Phi + j (R/k_t) J w|.
    phi = m.back_emf_V_s_per_rad + m.armature_resistance_ohm / m.torque_constant_N_m_per_A * (
        m.viscous_friction_N_m_s_per_rad
    )
    w = 2 * math.pi * frequency_hz
    inertia_term = (
        m.armature_resistance_ohm / m.torque_constant_N_m_per_A * m.rotor_inertia_kg_m2 * w
    )
    no_load = m.voltage_limit_V / phi
    return AnkleAuthority(
        frequency_hz=frequency_hz,
        travel_motor_rad=travel,
        no_load_speed_motor_rad_per_s=no_load,
        speed_amplitude_motor_rad=no_load / w if w > 0 else math.inf,
        voltage_amplitude_motor_rad=(
            m.voltage_limit_V / (w * math.hypot(phi, inertia_term)) if w > 0 else math.inf
        ),
    )
