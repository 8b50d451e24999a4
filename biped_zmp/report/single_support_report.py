"""The report's single-support section (Caballero et al. 2004, sec. 4, Fig. 3): the table of
the largest trunk push each loop survives, per push duration, and the figure of the runs at
the thresholds."""

from __future__ import annotations

import math

from biped_zmp.report.report_tables import Table, fmt

__all__ = ["single_support_table", "impulse_study_figure"]

_LOOPS = (("open_loop", "inner loop only"), ("closed_loop", "with the ZMP loop"))


def single_support_table(metrics: dict) -> Table | None:
    """Largest survived push per duration, both loops, the closed:open ratio and the bound
    of the trunk's static authority (``metrics['single_support']['durations']``)."""
    sec = (metrics or {}).get("single_support")
    if not isinstance(sec, dict) or not sec.get("durations"):
        return None
    rows = []
    for row in sec["durations"]:
        rows.append(
            [
                fmt(row.get("push_duration_s")),
                fmt(row.get("open_loop", {}).get("largest_survived_N_s")),
                fmt(row.get("closed_loop", {}).get("largest_survived_N_s")),
                fmt(row.get("closed_over_open"), 3),
                fmt(row.get("static_bound_N_s")),
                fmt(row.get("trajectory_bound_N_s")),
                fmt((row.get("fraction_of_trajectory_bound") or {}).get("closed_loop"), 2),
            ]
        )
    push = sec.get("push", {})
    short = []
    for row in sec["durations"]:
        # Quasi-static pushes (1 s and longer) where the ZMP loop takes less than without it.
        d, b = row.get("push_duration_s"), row.get("trajectory_bound_N_s")
        o = row.get("open_loop", {}).get("largest_survived_N_s")
        c = row.get("closed_loop", {}).get("largest_survived_N_s")
        if None in (d, o, c) or d < 1.0 or c >= o:
            continue
        short.append(
            f"At {fmt(d)} s the ZMP loop takes {fmt(c)} N s, less than the inner loop alone "
            f"({fmt(o)} N s), and no bound excludes better: some trunk motion takes "
            f"{fmt(b)} N s."
        )
    checks = [c for c in sec.get("replanning_check") or [] if isinstance(c, dict)]
    if checks:
        # The verdict itself is the typed claim's (S4.quasi_static_push), not this note's.
        short.append(
            "The re-planning loop "
            f"({checks[0].get('variant')}, docs/single_support.md) at the inner loop alone's "
            "first failing impulse (its bisection above): "
            + "; ".join(
                f"{fmt(c.get('push_duration_s'))} s at {fmt(c.get('impulse_N_s'))} N s, "
                + ("the foot stays flat" if c.get("survived") else "the foot tips")
                for c in checks
            )
            + " (claims S4.quasi_static_push and S4.quasi_static_push_zmp_loop)."
        )
    return Table(
        "Single support: the largest trunk push survived without the foot rotating "
        "(Caballero et al. 2004, sec. 4, Fig. 3)",
        [
            "push duration [s]",
            "inner loop only [N s]",
            "with the ZMP loop [N s]",
            "with / without",
            "static authority bound [N s]",
            "any trunk motion, LP bound [N s]",
            "ZMP loop / LP bound",
        ],
        rows,
        note=(
            f"A {push.get('shape', 'half-sine')} push on the trunk, bracketed to "
            f"{fmt(100 * sec.get('relative_tolerance', 0.0), 2)} %. Inner loop: the printed "
            f"gains with E_RK x {fmt(sec.get('inner_loop_gain_scale'), 4)} (the stiffest "
            "sampled loop with no sign-alternating mode). ZMP loop: the set point's "
            f"acceleration limited to {fmt(sec.get('trunk_acceleration_limit_motor_rad_s2'))} "
            f"motor rad/s^2 (eq. 2's alpha_3 moves the ZMP by at most "
            f"{fmt(sec.get('trunk_acceleration_zmp_budget'))} of the half-foot). Bound: the "
            f"inner-loop-only threshold x (1 + {fmt(sec.get('heel_reach'), 3)}), the trunk's "
            "static reach toward the heel on one foot; it bounds quasi-static pushes only. "
            "LP bound: the largest push some trunk trajectory takes on eq. 2 (exact statics, "
            "the acceleration term and the motors' 12 V at the upright posture), the trunk "
            "at rest until the push starts (docs/single_support.md). " + " ".join(short)
        ).strip(),
        numeric={0, 1, 2, 3, 4, 5, 6},
    )


def impulse_study_figure(study, logs: dict, *, path=None):
    """True ZMP, foot angle and trunk motor angle against time for the largest survived and
    the first failing push of each loop (``logs`` from
    :func:`biped_zmp.experiments.impulse_study.impulse_example_logs`), titled from the
    study's push.  Returns the matplotlib figure."""
    # Optional and heavy: only the figure needs it; a bare Figure leaves pyplot's state alone.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(3, 2, sharex=True)
    for col, th in enumerate((study.open_loop, study.closed_loop)):
        for impulse, style in ((th.largest_survived_N_s, "-"), (th.first_failing_N_s, "--")):
            log = logs.get((th.closed_loop, impulse))
            if log is None or not math.isfinite(impulse):
                continue
            label = f"{impulse:.3g} N s"
            axes[0, col].plot(log.t, log["true_zmp"][0], style, label=label)
            axes[1, col].plot(log.t, log["foot_angle"][0], style, label=label)
            axes[2, col].plot(log.t, log["motor_state"][1], style, label=label)
        axes[0, col].set_title(
            "with the ZMP loop" if th.closed_loop else "inner loop only (open ZMP loop)"
        )
        axes[0, col].axhline(1.0, color="k", lw=0.5)
        axes[0, col].axhline(-1.0, color="k", lw=0.5)
        axes[0, col].set_ylabel("true ZMP [-]")
        axes[1, col].set_ylabel("foot angle [rad]")
        axes[2, col].set_ylabel("trunk motor angle [motor rad]")
        axes[2, col].set_xlabel("time [s]")
        axes[0, col].legend()
    fig.suptitle(
        f"Single support, {study.push_duration_s:g} s {study.push_shape.replace('_', '-')} "
        "trunk push: the thresholds (Caballero et al. 2004, sec. 4, Fig. 3)"
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig
