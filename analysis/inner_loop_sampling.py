"""Do the printed inner-loop gains work at a 0.9 ms zero-order hold? (Caballero et al. 2004,
sec. 8, eqs. 4-8; the readings are in docs/inner_loop.md)

Prints four tables:

(a) the linear sampled loop (eqs. 3-8 linearised at rest, inside the boundary layer, no
    saturation): spectral radius of the closed-loop transition matrix against a scale on the
    plant's inertia, against an armature lag, and the critical inertia factor / sample period;
(b) the nonlinear loop on :class:`~biped_zmp.model.motor_space_plant.MotorSpacePlant` with the
    amplifier saturation U_max: chatter band (e, e_dot, phi), boundary-layer occupancy and the
    tracking error of a 1 rad/s, 50-motor-rad sinusoid on the trunk (ankle at its centre);
(c) the unsaturated nonlinear loop (divergence);
(d) robustness of the chosen U_max to plant/model inertia mismatch and an initial offset.

Usage::

    python analysis/inner_loop_sampling.py [--duration 6.3] [--umax 6 9 10 12 18 24 48]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from biped_zmp.controllers.inner_loop import (
    DEFAULT_VOLTAGE_LIMIT_V,
    SlidingModeGains,
    build_inner_loop_study,
    sampled_loop,
    tracking_metrics,
)
from biped_zmp.model.params import MotorParams
from biped_zmp.paper.estimated_model import EstimatedMotorModel

# The true prototype's motor (armature resistance, back-EMF and torque constants).
_MOTOR = MotorParams()
ARMATURE_R_OHM = _MOTOR.armature_resistance_ohm
ARMATURE_BACK_EMF = _MOTOR.back_emf_V_s_per_rad  # V s/rad
TORQUE_CONSTANT = _MOTOR.torque_constant_N_m_per_A  # N m/A


def bisect(f, lo, hi, tol=1e-4):
    """Root of the increasing-or-decreasing ``f`` on [lo, hi] (sign change assumed)."""
    flo = f(lo)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
        if hi - lo < tol * max(1.0, abs(mid)):
            break
    return 0.5 * (lo + hi)


def linear_tables(gains: SlidingModeGains) -> None:
    model = EstimatedMotorModel()
    ts = gains.sample_period_s
    psi = model.inertia_matrix(model.centre())
    kv = np.diag(gains.linear_speed_gain_V_s_per_rad())
    rates = np.sort(np.linalg.eigvals(np.linalg.solve(psi, kv + model.damping_matrix())).real)
    print("== (a) linear sampled loop, printed gains, Ts = %.2f ms ==" % (ts * 1e3))
    print("Psi_hat(centre) = [[%.4g, %.4g], [%.4g, %.4g]] V s^2/rad" % tuple(psi.ravel()))
    print(
        "speed-loop gain inside the boundary layer E_RK (k_l + k_s/s_a) = (%.3f, %.3f) V s/rad"
        % tuple(np.diag(kv))
    )
    print(
        "continuous speed-loop rates eig(Psi^-1 (K + Phi)) = (%.0f, %.0f) rad/s;"
        " Ts x rate = (%.2f, %.2f)  (ZOH stability needs < ~2)"
        % (rates[0], rates[1], ts * rates[0], ts * rates[1])
    )
    print()
    print("%-18s %-14s %s" % ("inertia factor", "spectral rad.", "eigenvalues (|z| > 0.9)"))
    for f in (1, 2, 3, 4, 5, 6, 7, 8, 10, 15, 20):
        lp = sampled_loop(gains, model.scaled_inertia(f))
        z = np.linalg.eigvals(lp.closed_loop)
        big = ", ".join("%.3f%+.3fj" % (v.real, v.imag) for v in z if abs(v) > 0.9)
        print("%-18g %-14.4f %s" % (f, lp.spectral_radius, big))
    f_crit = bisect(
        lambda f: sampled_loop(gains, model.scaled_inertia(f)).spectral_radius - 1, 1.0, 50.0
    )
    ts_crit = bisect(
        lambda t: sampled_loop(SlidingModeGains(sample_period_s=t)).spectral_radius - 1, 1e-5, ts
    )
    off = (model.motor_centre_rad[0] + 200, model.motor_centre_rad[1] + 200)
    f_crit_off = bisect(
        lambda f: sampled_loop(gains, model.scaled_inertia(f), gamma0=off).spectral_radius - 1,
        1.0,
        50.0,
    )
    j_rotor = bisect(
        lambda j: (
            sampled_loop(gains, dataclasses.replace(model, rotor_inertia_kg_m2=j)).spectral_radius
            - 1
        ),
        model.rotor_inertia_kg_m2,
        1e-3,
        tol=1e-6,
    )
    print()
    print(
        "critical inertia factor (spectral radius = 1): %.2f at the centre, %.2f at +200 motor"
        " rad on both motors" % (f_crit, f_crit_off)
    )
    print(
        "  -> Psi(centre)_11 would have to be %.3g V s^2/rad (printed %.3g); equivalently"
        " the printed gains divided by %.2f" % (psi[0, 0] * f_crit, psi[0, 0], f_crit)
    )
    print(
        "  -> or the rotor + gear inertia alone raised from %.2g to %.3g kg m^2 (x%.1f);"
        " mechanical time constant J R/(k_t k_e) = %.0f ms instead of %.0f ms"
        % (
            model.rotor_inertia_kg_m2,
            j_rotor,
            j_rotor / model.rotor_inertia_kg_m2,
            1e3 * j_rotor * ARMATURE_R_OHM / (TORQUE_CONSTANT * ARMATURE_BACK_EMF),
            1e3
            * model.rotor_inertia_kg_m2
            * ARMATURE_R_OHM
            / (TORQUE_CONSTANT * ARMATURE_BACK_EMF),
        )
    )
    print(
        "critical sample period at the printed inertia: %.3f ms (printed 0.9 ms)" % (ts_crit * 1e3)
    )
    print()
    print("%-30s %s" % ("armature lag L/R [ms]", "spectral radius (printed inertia)"))
    for tau in (0.0, 0.1, 0.3, 1.0, 3.0, 10.0):
        lp = sampled_loop(gains, model, electrical_time_constant_s=tau * 1e-3)
        print("%-30g %.4f" % (tau, lp.spectral_radius))
    print(
        "  (k_e = 0.02 V s/rad moved into the armature circuit; no L/R up to 10 ms makes the"
        " sampled loop stable)"
    )
    print()


def nonlinear_row(
    label,
    gains,
    *,
    duration,
    plant_model=None,
    plant_umax=None,
    initial_state=None,
    amplitude=(0.0, 50.0),
):
    study = build_inner_loop_study(
        gains=gains,
        plant_model=plant_model,
        plant_voltage_limit_V=plant_umax,
        initial_state=initial_state,
        amplitude_rad=amplitude,
    )
    t0 = time.perf_counter()
    sim = study.simulate(duration)
    wall = time.perf_counter() - t0
    logs = study.logs(sim)
    met = tracking_metrics(
        logs,
        t_start_s=1.0,
        boundary_layer_rad_per_s=gains.s_a,
        voltage_limit_V=gains.voltage_limit_V,
    )
    # Armature current of the prototype's motor (R = 4 ohm, k_e = 0.02 V s/rad), inductance
    # neglected: i = (U - k_e gamma_dot) / R, with U held over each sample.
    m = logs["t"] > 1.0
    i = (logs["u"][:, m] - ARMATURE_BACK_EMF * logs["x"][2:, m]) / ARMATURE_R_OHM
    i_rms = np.sqrt(np.mean(i**2, axis=1))
    amp = max(amplitude[1], 1e-300)
    print(
        "%-22s %7.3f %13s %13s %13s %13s %11s %11s %11s %5.1f"
        % (
            label,
            100 * met["rms_e"][1] / amp,
            "%.3f/%.3f" % tuple(met["max_abs_e"]),
            "%.2f/%.2f" % tuple(met["rms_e"]),
            "%.1f/%.1f" % tuple(met["max_abs_e_dot"]),
            "%.1f/%.1f" % tuple(met["max_abs_phi"]),
            "%.1f/%.1f" % tuple(100 * met["frac_phi_outside"]),
            "%.0f/%.0f" % tuple(100 * met["frac_saturated"]),
            "%.2f/%.2f" % tuple(i_rms),
            wall,
        )
    )
    return met


def nonlinear_header(title):
    print(title)
    print(
        "%-22s %7s %13s %13s %13s %13s %11s %11s %11s %5s"
        % (
            "case",
            "rms e2",
            "max|e| 1/2",
            "rms e 1/2",
            "max|edot|",
            "max|phi|",
            "%|phi|>s_a",
            "% sat",
            "i_rms 1/2",
            "wall",
        )
    )
    print(
        "%-22s %7s %13s %13s %13s %13s %11s %11s %11s %5s"
        % ("", "% of 50", "motor rad", "motor rad", "rad/s", "rad/s", "1/2", "1/2", "A", "s")
    )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--duration",
        type=float,
        default=2 * math.pi,
        help="simulated seconds per nonlinear run (metrics after 1 s)",
    )
    parser.add_argument(
        "--umax",
        type=float,
        nargs="+",
        default=[6, 9, 10, 12, 18, 24, 48],
        help="amplifier voltage limits to sweep [V]",
    )
    args = parser.parse_args(argv)

    gains0 = SlidingModeGains()
    linear_tables(gains0)

    nonlinear_header(
        "== (b) nonlinear loop, printed gains and model, amplifier limit U_max;"
        " trunk 270 + 50 sin(t), ankle at 50; after t = 1 s =="
    )
    for umax in args.umax:
        nonlinear_row(
            "U_max = %g V" % umax, SlidingModeGains(voltage_limit_V=umax), duration=args.duration
        )
    ts = gains0.sample_period_s
    model = EstimatedMotorModel()
    print(
        "  period-2 chatter estimate of the e_dot band, ankle: Ts/2 |Psi^-1 (-1, 1)| U_max"
        " = %.3f rad/s per volt"
        % (ts / 2 * abs(np.linalg.solve(model.inertia_matrix(model.centre()), [-1.0, 1.0])[0]))
    )
    print()

    print("== (c) no saturation (U_max = inf): the linear instability, first samples ==")
    study = build_inner_loop_study(gains=SlidingModeGains(voltage_limit_V=math.inf))
    with np.errstate(all="ignore"):
        sim = study.simulate(12 * ts)
    logs = study.logs(sim)
    ed = np.abs(logs["x"][2:] - logs["r"][2:4]).max(axis=0)
    uu = np.abs(logs["u"]).max(axis=0)
    for k in (2, 4, 6, 8, 10, 12):
        k = min(k, ed.size - 1)
        print("  sample %2d: max |e_dot| = %9.3g rad/s, max |U| = %9.3g V" % (k, ed[k], uu[k]))
    print()

    chosen = DEFAULT_VOLTAGE_LIMIT_V
    g = SlidingModeGains(voltage_limit_V=chosen)
    nonlinear_header("== (d) robustness at the chosen U_max = %g V ==" % chosen)
    nonlinear_row("plant = model", g, duration=args.duration)
    for f in (0.5, 2.0):
        nonlinear_row(
            "plant inertia x%g" % f, g, duration=args.duration, plant_model=model.scaled_inertia(f)
        )
    nonlinear_row(
        "start 5 rad off", g, duration=args.duration, initial_state=(55.0, 265.0, 0.0, 50.0)
    )
    nonlinear_row("ankle 50 sin t too", g, duration=args.duration, amplitude=(50.0, 50.0))
    f_big = 10.0
    nonlinear_row(
        "plant inertia x%g" % f_big,
        g,
        duration=args.duration,
        plant_model=model.scaled_inertia(f_big),
    )
    print("  (x%g: the linear sampled loop is stable, the loop leaves saturation)" % f_big)


if __name__ == "__main__":
    main()
