"""Figures of the experiments E1-E6 (Caballero et al. 2004, Figs. 21-27), PNG and SVG.

Each function takes an :class:`biped_zmp.experiments.runs.ExperimentResult` and an output
directory and returns the paths written.  Figures are built on ``matplotlib.figure.Figure``
(the Agg canvas, no pyplot state, nothing left open); dense traces are rasterized inside the
SVG to keep it small.  Every figure is titled with what it shows and the paper figure it
corresponds to; every axis has units.
"""

from __future__ import annotations

import numpy as np

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.experiments import metrics as M
from biped_zmp.model.calibrations import DEFAULT_CALIBRATION, calibrated_prototype
from biped_zmp.report.figures import save_figure

__all__ = [
    "plot_experiment",
    "fig21_load_steps",
    "fig22_phase_portraits",
    "fig23_platform_step",
    "fig24_platform_sinusoid",
    "fig25_combined",
    "fig26_ankle_feedforward",
    "fig27_switching",
    "plot_generic",
]

ZMP_LABEL = "ZMP [norm., +-1 = foot edge]"
#: One colour per loop in every panel.
_LOOP_STYLE = {"closed": dict(lw=1.2, color="C0"), "open": dict(lw=1.0, ls="--", color="C1")}
SET_POINT_LABEL = "trunk set point - SMART centre [motor rad]"


def _figure(nrows, ncols, size, sharex=False):
    from matplotlib.figure import Figure  # heavy, and only when a figure is drawn

    fig = Figure(figsize=size)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=False)
    return fig, axes


def _thin(t, *ys, n=4000):
    step = max(1, int(np.ceil(len(t) / n)))
    return (t[::step],) + tuple(np.asarray(y)[..., ::step] for y in ys)


def _zmp(log):
    return np.asarray(log["zmp"])[0]


def _margin(cm, loop):
    return f"{cm.loops[loop].margin:.3f}" if loop in cm.loops else "n/a"


def _trunk_centre(result, case) -> float:
    """The trunk SMART centre [motor rad] of the run (set points are plotted from it, in the
    scenario files' units)."""
    rec = result.runs[(case.name, "closed" if (case.name, "closed") in result.runs else "open")]
    params = calibrated_prototype(rec.metadata.get("calibration", DEFAULT_CALIBRATION))
    return params.trunk_smart.motor_angle_centre_rad


def _finish(ax, ylabel, xlabel="time [s]"):
    ax.set_ylabel(ylabel)
    ax.set_xlabel(xlabel)
    ax.grid(True, alpha=0.3)


def _zmp_panel(ax, result, case, loops=("open", "closed"), label_prefix=""):
    cm = result.metrics[case.name].loops
    for loop in loops:
        if (case.name, loop) not in result.runs:
            continue
        log = result.log(case.name, loop)
        t, z = _thin(np.asarray(log.t), _zmp(log))
        ax.plot(t, z, label=f"{label_prefix}{loop} loop", **_LOOP_STYLE[loop])
    zref = cm["closed" if "closed" in cm else "open"].zmp_reference
    ax.axhline(zref, color="k", lw=0.6, alpha=0.6, label="reference")
    return zref


def fig21_load_steps(result, out_dir):
    """ZMP, open vs closed loop, for each mass and side (Caballero et al. 2004, Fig. 21)."""
    cases = result.scenario_set.cases
    fronts = [c for c in cases if c.disturbances.foot_loads[0].position_m > 0]
    rears = [c for c in cases if c.disturbances.foot_loads[0].position_m <= 0]
    ncols = max(len(fronts), len(rears))
    fig, axes = _figure(2, ncols, (4.2 * ncols, 7.0))
    for row, group in enumerate((fronts, rears)):
        for col in range(ncols):
            ax = axes[row][col]
            if col >= len(group):
                ax.set_visible(False)
                continue
            case = group[col]
            zref = _zmp_panel(ax, result, case)
            closed = result.metrics[case.name].closed
            for k, ev in enumerate(closed.steps):
                ax.axvline(ev.time_s, color="0.5", lw=0.6, ls=":")
                a, b = ev.window_s
                ax.fill_between(
                    [a, b],
                    zref - ev.band,
                    zref + ev.band,
                    color="g",
                    alpha=0.12,
                    lw=0,
                    label="settling band" if k == 0 else None,
                )
            ld = case.disturbances.foot_loads[0]
            ts = ", ".join(
                "not settled" if t is None else f"{t:.2f} s"
                for t in (
                    e.settling_from_down_s if e.settled_from_s is not None else e.settling_time_s
                    for e in closed.steps
                )
            )
            ax.set_title(f"{ld.mass_kg:g} kg at {ld.position_m:+.2f} m (settling {ts})", fontsize=9)
            _finish(ax, ZMP_LABEL)
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(
        f"E1: measured ZMP after placing and removing masses of "
        f"{', '.join(sorted({f'{c.disturbances.foot_loads[0].mass_kg:g}' for c in cases}))} kg "
        "on the foot, open vs closed loop (cf. Caballero et al. 2004, Fig. 21)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig21_load_steps")


def fig22_phase_portraits(result, out_dir):
    """Joint-error phase portraits with the sliding lines phi = 0 and the band
    (Caballero et al. 2004, Fig. 22).

    Top: e_dot against e for the ankle and the trunk (closed loop, every case), with
    phi = lambda e + e_dot = 0 and |phi| = s_a.  Bottom: phi_i(t) of the largest front load.
    """
    gains = SlidingModeGains()
    fig, axes = _figure(2, 2, (11.0, 8.5))
    all_cases = result.scenario_set.cases

    def load(c):
        ld = c.disturbances.foot_loads
        return (ld[0].mass_kg, ld[0].position_m) if ld else (0.0, 0.0)

    big = max(all_cases, key=load)
    # Readability: a mid-size load (1 kg where there is one) and the largest one.
    mid = [c for c in all_cases if load(c)[0] == 1.0 and c is not big]
    cases = (mid[:1] or [c for c in all_cases if c is not big][:1]) + [big]
    for j, joint in enumerate(("ankle", "trunk")):
        ax = axes[0][j]
        lam, s_a = gains.lam[j], gains.s_a[j]
        emax = 0.0
        for case in cases:
            log = result.log(case.name, "closed")
            te = M.tracking_errors(log)
            m = te["t"] >= case.metrics.sliding_start_s
            e, ed = te["e"][j][m], te["e_dot"][j][m]
            emax = max(emax, float(np.max(np.abs(e))))
            ax.plot(e, ed, lw=0.3, alpha=0.6, label=case.name, rasterized=True)
        ee = np.linspace(-1.2 * emax, 1.2 * emax, 3)
        ax.plot(ee, -lam * ee, "k", lw=1.2, label=f"phi = {lam:g} e + e_dot = 0")
        ax.plot(ee, -lam * ee + s_a, "k--", lw=0.8, label=f"|phi| = s_a = {s_a:g}")
        ax.plot(ee, -lam * ee - s_a, "k--", lw=0.8)
        ax.set_title(
            f"{joint}: tracking error phase portrait (closed loop, t >= "
            f"{cases[0].metrics.sliding_start_s:g} s)",
            fontsize=9,
        )
        _finish(ax, "e_dot [motor rad/s]", "e = gamma - gamma_r [motor rad]")
        ax.legend(fontsize=6, loc="upper right")
    log = result.log(big.name, "closed")
    t = np.asarray(log.t)
    phi = np.asarray(log["sliding_variables"])
    for j, joint in enumerate(("ankle", "trunk")):
        ax = axes[1][j]
        ax.plot(t, phi[j], lw=0.3, rasterized=True, label=f"phi_{j + 1}")
        ax.axhline(gains.s_a[j], color="k", ls="--", lw=0.8, label="+-s_a")
        ax.axhline(-gains.s_a[j], color="k", ls="--", lw=0.8)
        for ev in result.metrics[big.name].closed.events:
            ax.axvline(ev.time_s, color="0.5", lw=0.6, ls=":")
        ax.set_title(f"{joint}: sliding variable, case {big.name}", fontsize=9)
        _finish(ax, f"phi_{j + 1} [motor rad/s]")
        ax.legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "E1: sliding-mode inner loop, joint errors against the sliding lines "
        "phi_i = 0 and the quasi-sliding band (cf. Caballero et al. 2004, Fig. 22)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig22_phase_portraits")


def _tilt_panel(ax, result, case, loop="closed"):
    log = result.log(case.name, loop)
    t, p = _thin(np.asarray(log.t), np.asarray(log["platform_motion"])[0])
    ax.plot(t, p, color="C2", label="platform tilt")
    _finish(ax, "platform tilt [rad] (heel down +)")
    ax.legend(fontsize=7)


def _trunk_panel(ax, result, case, loops=("closed",), label_prefix=""):
    centre = _trunk_centre(result, case)
    for loop in loops:
        if (case.name, loop) not in result.runs:
            continue
        log = result.log(case.name, loop)
        t, r = _thin(np.asarray(log.t), np.asarray(log["trunk_motor_reference"])[0])
        ax.plot(t, r - centre, label=f"{label_prefix}{loop} loop set point", **_LOOP_STYLE[loop])
    lo, hi = result.metrics[case.name].loops[loops[0]].trunk_set_point.limits_motor_rad
    for k, v in enumerate((lo, hi)):
        if np.isfinite(v):
            ax.axhline(
                v - centre, color="r", lw=0.6, ls=":", label="travel limit" if k == 0 else None
            )
    _finish(ax, SET_POINT_LABEL)
    ax.legend(fontsize=7)


def fig23_platform_step(result, out_dir):
    """Platform step: ZMP open vs closed, tilt, trunk set point (Caballero et al. 2004,
    Fig. 23)."""
    case = result.scenario_set.cases[0]
    fig, axes = _figure(3, 1, (8.0, 8.5), sharex=True)
    zref = _zmp_panel(axes[0][0], result, case)
    ev = result.metrics[case.name].closed.steps[0]
    axes[0][0].fill_between(
        ev.window_s,
        zref - ev.band,
        zref + ev.band,
        color="g",
        alpha=0.15,
        lw=0,
        label=f"settling band \u00b1{ev.band:.2g}",
    )
    ts = "not settled" if ev.settling_time_s is None else f"{ev.settling_time_s:.2f} s"
    axes[0][0].set_title(f"settling into \u00b1{ev.band:.2g} (closed loop): {ts}", fontsize=9)
    _finish(axes[0][0], ZMP_LABEL)
    axes[0][0].legend(fontsize=7)
    _tilt_panel(axes[1][0], result, case)
    _trunk_panel(axes[2][0], result, case, ("closed", "open"))
    axes[2][0].legend(fontsize=7)
    tilt = case.disturbances.platform_steps[0].amplitude_rad
    fig.suptitle(
        f"E2: ZMP after a {tilt:.4f} rad platform tilt step, open vs closed loop "
        "(cf. Caballero et al. 2004, Fig. 23)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig23_platform_step")


def fig24_platform_sinusoid(result, out_dir):
    """Platform sinusoid: ZMP open vs closed for each case, tilt (Caballero et al. 2004,
    Fig. 24)."""
    cases = result.scenario_set.cases
    fig, axes = _figure(3, len(cases), (6.5 * len(cases), 8.5))
    for j, case in enumerate(cases):
        ax = axes[0][j]
        _zmp_panel(ax, result, case)
        cm = result.metrics[case.name]
        a, b = cm.closed.analysis_window_s
        ax.axvspan(a, b, color="0.85", alpha=0.4, lw=0, label="analysis window")
        ax.set_title(
            f"{case.name}: margin open {_margin(cm, 'open')}, closed {_margin(cm, 'closed')}",
            fontsize=9,
        )
        _finish(ax, ZMP_LABEL)
        ax.legend(fontsize=7)
        _tilt_panel(axes[1][j], result, case)
        _trunk_panel(axes[2][j], result, case)
    freqs = sorted({x.frequency_hz for c in cases for x in c.disturbances.platform_sinusoids})
    fig.suptitle(
        f"E3: ZMP under a {'/'.join(f'{f:g}' for f in freqs)} Hz platform tilt sinusoid, open "
        "vs closed loop (cf. Caballero et al. 2004, Fig. 24)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig24_platform_sinusoid")


def fig25_combined(result, out_dir):
    """Platform rotation plus masses: ZMP, tilt, loads, trunk set point (Caballero et al.
    2004, Fig. 25)."""
    case = result.scenario_set.cases[0]
    fig, axes = _figure(4, 1, (8.0, 10.0), sharex=True)
    _zmp_panel(axes[0][0], result, case)
    cm = result.metrics[case.name]
    for k, v in enumerate((0.1, -0.1)):
        axes[0][0].axhline(
            cm.closed.zmp_reference + v,
            color="r",
            lw=0.6,
            ls=":",
            label="claim: 0.1" if k == 0 else None,
        )
    axes[0][0].set_title(
        f"margin: closed {_margin(cm, 'closed')}, open "
        f"{_margin(cm, 'open')} (claim: at most 0.1, red)",
        fontsize=9,
    )
    _finish(axes[0][0], ZMP_LABEL)
    axes[0][0].legend(fontsize=7)
    _tilt_panel(axes[1][0], result, case)
    log = result.log(case.name, "closed")
    t, loads = _thin(np.asarray(log.t), np.asarray(log["foot_loads"]))
    axes[2][0].plot(t, loads[0], label="slot 1 mass")
    axes[2][0].plot(t, loads[2], label="slot 2 mass")
    _finish(axes[2][0], "mass on the foot [kg]")
    axes[2][0].legend(fontsize=7)
    _trunk_panel(axes[3][0], result, case)
    fig.suptitle(
        f"E4: platform motion combined with "
        f"{', '.join(f'{ld.mass_kg:g} kg at {ld.position_m:+.2f} m' for ld in case.disturbances.foot_loads)} "
        "(cf. Caballero et al. 2004, Fig. 25)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig25_combined")


def fig26_ankle_feedforward(result, out_dir):
    """Ankle sinusoid with and without feedforward (Caballero et al. 2004, Fig. 26)."""
    cases = result.scenario_set.cases
    fig, axes = _figure(3, 1, (8.5, 9.0), sharex=True)
    ax = axes[0][0]
    first = cases[0]
    if (first.name, "open") in result.runs:
        log = result.log(first.name, "open")
        t, z = _thin(np.asarray(log.t), _zmp(log))
        ax.plot(t, z, color="0.5", ls="--", lw=1.0, label="open loop")
    colours = {c.name: f"C{k}" for k, c in enumerate(cases)}
    for case in cases:
        log = result.log(case.name, "closed")
        t, z = _thin(np.asarray(log.t), _zmp(log))
        m = result.metrics[case.name].closed.margin
        ax.plot(
            t,
            z,
            lw=1.1,
            color=colours[case.name],
            label=f"{case.name}: closed, K_FF = {case.effective_k_ff:+g} (margin {m:.3f})",
        )
    a, b = result.metrics[first.name].closed.analysis_window_s
    ax.axvspan(a, b, color="0.85", alpha=0.4, lw=0)
    _finish(ax, ZMP_LABEL)
    ax.legend(fontsize=7)
    log = result.log(first.name, "closed")
    t, ar = _thin(np.asarray(log.t), np.asarray(log["ankle_reference"])[0])
    axes[1][0].plot(t, ar, color="C2", label=f"{first.name}: ankle reference")
    _finish(axes[1][0], "ankle motor reference [motor rad]")
    axes[1][0].legend(fontsize=7)
    centre = _trunk_centre(result, first)
    for case in cases:
        log = result.log(case.name, "closed")
        t, r = _thin(np.asarray(log.t), np.asarray(log["trunk_motor_reference"])[0])
        axes[2][0].plot(
            t,
            r - centre,
            lw=1.0,
            color=colours[case.name],
            label=f"{case.name}: K_FF = {case.effective_k_ff:+g}",
        )
    _finish(axes[2][0], SET_POINT_LABEL)
    axes[2][0].legend(fontsize=7)
    fig.suptitle(
        f"E5: ZMP under an ankle sinusoid of "
        f"{first.disturbances.ankle_sinusoid.amplitude_motor_rad:.0f} motor rad at "
        f"{first.disturbances.ankle_sinusoid.frequency_hz:g} Hz, with and without the "
        "feedforward K_FF (cf. Caballero et al. 2004, Fig. 26)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig26_ankle_feedforward")


def fig27_switching(result, out_dir):
    """Regulator switching: active regulator, trunk set point, ZMP (Caballero et al. 2004,
    Fig. 27)."""
    cases = result.scenario_set.cases
    fig, axes = _figure(3, 1, (8.5, 9.0), sharex=True)
    centre = _trunk_centre(result, cases[0])
    for k, case in enumerate(cases):
        log = result.log(case.name, "closed")
        t = np.asarray(log.t)
        colour = f"C{k}" if k == 0 else f"C{k + 1}"  # C1 is the open loop's
        axes[0][0].step(
            t,
            np.asarray(log["active_regulator"])[0],
            where="post",
            color=colour,
            label=f"{case.name} ({case.controller})",
        )
        tt, r = _thin(t, np.asarray(log["trunk_motor_reference"])[0])
        axes[1][0].plot(tt, r - centre, lw=1.0, color=colour, label=case.name)
        tt, z = _thin(t, _zmp(log))
        axes[2][0].plot(tt, z, lw=1.0, color=colour, label=f"{case.name}, closed loop")
    first = cases[0]
    if (first.name, "open") in result.runs:
        log = result.log(first.name, "open")
        tt, z = _thin(np.asarray(log.t), _zmp(log))
        axes[2][0].plot(tt, z, ls="--", lw=1.0, color="C1", label="open loop")
    zref = result.metrics[first.name].closed.zmp_reference
    axes[2][0].axhline(zref, color="k", lw=0.6)
    axes[0][0].set_yticks([0, 1])
    axes[0][0].set_yticklabels(["C_red_C (centre)", "C_red_E (end)"])
    _finish(axes[0][0], "active regulator [-]")
    axes[0][0].legend(fontsize=7)
    # Region boundaries of the scheduler (hysteresis band) around the trunk centre.
    p = ZmpControllerParams()
    for k, d in enumerate((p.switch_to_end_motor_rad, p.switch_to_centre_motor_rad)):
        axes[1][0].axhline(
            d, color="0.5", lw=0.6, ls=":", label="switching thresholds" if k == 0 else None
        )
    _finish(axes[1][0], SET_POINT_LABEL)
    axes[1][0].legend(fontsize=7)
    _finish(axes[2][0], ZMP_LABEL)
    axes[2][0].legend(fontsize=7)
    fig.suptitle(
        "E6: centre/end regulator switching outside the flat SMART region "
        "(cf. Caballero et al. 2004, Fig. 27)",
        fontsize=10,
    )
    return save_figure(fig, out_dir, "fig27_switching")


def plot_generic(result, out_dir):
    """Any scenario file: ZMP (open and closed) and trunk set point of every case."""
    cases = result.scenario_set.cases
    fig, axes = _figure(2, len(cases), (6.0 * len(cases), 6.5))
    for j, case in enumerate(cases):
        _zmp_panel(axes[0][j], result, case)
        axes[0][j].set_title(case.name, fontsize=9)
        _finish(axes[0][j], ZMP_LABEL)
        axes[0][j].legend(fontsize=7)
        loops = [l for l in ("closed", "open") if (case.name, l) in result.runs]
        _trunk_panel(axes[1][j], result, case, tuple(loops))
    fig.suptitle(f"{result.scenario_set.name}: measured ZMP and trunk set point", fontsize=10)
    return save_figure(fig, out_dir, f"{result.scenario_set.name}")


_BY_EXPERIMENT = {
    "E1": (fig21_load_steps, fig22_phase_portraits),
    "E2": (fig23_platform_step,),
    "E3": (fig24_platform_sinusoid,),
    "E4": (fig25_combined,),
    "E5": (fig26_ankle_feedforward,),
    "E6": (fig27_switching,),
}


def plot_experiment(result, out_dir) -> list:
    """All figures of one experiment result; returns the paths (PNG and SVG)."""
    paths = []
    for fn in _BY_EXPERIMENT.get(result.scenario_set.experiment, (plot_generic,)):
        paths.extend(fn(result, out_dir))
    return paths
