"""The report's tables and figure for the models of Caballero et al. 2004, sec. 4: eq. 2
against the full prototype, and the single-support impulse study."""

from biped_zmp.report.figures import save_figure
from biped_zmp.report.report_tables import Table, fmt
from biped_zmp.sysid.reduced_order import eq2_on_run, low_pass

__all__ = ["reduced_order_tables", "eq2_figure"]


def reduced_order_tables(metrics: dict) -> list[Table]:
    """Eq. 2's coefficients and its error per experiment (empty if the section is absent)."""
    sec = metrics.get("reduced_order_model")
    if not isinstance(sec, dict):
        return []
    cf, ls = sec.get("closed_form", {}), sec.get("least_squares", {})
    band = sec.get("validity_band_rad_s", {})
    worst = sec.get("worst_over_eq10_bound", {})
    rows = [
        [
            "alpha_1 [ZMP / motor rad]",
            fmt(cf.get("alpha_1_per_motor_rad")),
            fmt(ls.get("alpha_1_per_motor_rad")),
            "–",
        ],
        [
            "alpha_3 [ZMP / (motor rad/s^2)]",
            fmt(cf.get("alpha_3_per_motor_rad_s2")),
            fmt(ls.get("alpha_3_per_motor_rad_s2")),
            "–",
        ],
        [
            "alpha_3 / alpha_1 [s^2]",
            fmt(cf.get("alpha_3_over_alpha_1_s2")),
            fmt(ls.get("alpha_3_over_alpha_1_s2")),
            f"{fmt(sec.get('eq9_c3_over_c0_s2'))} (eq. 9); "
            f"{fmt(sec.get('identified_c3_over_c0_s2'))} (identified)",
        ],
        [
            "right-half-plane zero [rad/s]",
            fmt(cf.get("zero_rad_s")),
            fmt(ls.get("zero_rad_s")),
            "4.51 (eq. 9)",
        ],
    ]
    coefficients = Table(
        "Eq. 2 at the SMART centre: closed form (rigid two-pendulum model) and least squares "
        "on the full prototype",
        ["quantity", "closed form", "least squares", "c3/c0"],
        rows,
        note=(
            f"Least-squares run: {ls.get('run', '–')}. Eq. 2 holds within "
            f"{fmt(100 * sec.get('validity_tolerance', 0.0), 2)} % of the linearized "
            f"prototype up to {fmt((band.get('centre') or [None, None])[1])} rad/s at the "
            f"centre and {fmt((band.get('end') or [None, None])[1])} rad/s at +250 motor rad; "
            "the prototype stays inside eq. 2 with eq. 10's uncertainty over 0.1-30 rad/s "
            f"(worst {fmt(worst.get('centre'))} and {fmt(worst.get('end'))} of the bound)."
        ),
        numeric={1, 2},
    )
    runs = []
    for name, entry in (sec.get("experiments") or {}).items():
        runs.append(
            [
                name,
                fmt(entry.get("rms_error")),
                fmt(entry.get("max_error")),
                fmt(entry.get("rms_error_in_band")),
                fmt(entry.get("max_error_in_band")),
            ]
        )
    errors = Table(
        "Eq. 2 against the full prototype's true ZMP along every run (normalised ZMP)",
        ["experiment", "RMS error", "max error", "RMS error in band", "max error in band"],
        runs,
        note=(
            "Foot loads are added to eq. 2 statically; the platform's motion is not in eq. 2, "
            "so E2-E4 show what it leaves out. The raw error holds the inner loop's chatter, "
            "which eq. 2 sees in the motor acceleration but the compliant joints filter out; "
            "'in band' low-passes both signals at the band edge above."
        ),
        numeric={1, 2, 3, 4},
    )
    return [coefficients, errors]


def eq2_figure(runs: dict, out_dir, params_by_run: dict, band_rad_s: float):
    """Eq. 2 (raw and in band) against the true ZMP for the given runs: ``{label: log}``.
    Saved as ``eq2_against_full_zmp`` (PNG + SVG); returns the paths."""
    # Optional and heavy: only the figure needs matplotlib.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.2 * len(runs)))
    axes = fig.subplots(len(runs), 1, squeeze=False)[:, 0]
    for ax, (label, log) in zip(axes, runs.items()):
        run = eq2_on_run(
            params_by_run[label],
            log.t,
            log["state"],
            log["true_zmp"],
            log["foot_loads"],
            band_rad_s=band_rad_s,
        )
        ax.plot(run.t, run.true_zmp, "k", lw=1.0, label="full prototype (true ZMP)")
        ax.plot(run.t, run.eq2_zmp, color="C1", lw=0.4, alpha=0.5, label="eq. 2 (raw)")
        ax.plot(
            run.t,
            low_pass(run.t, run.eq2_zmp, band_rad_s),
            color="C0",
            lw=1.2,
            label=f"eq. 2 below {band_rad_s:.2g} rad/s",
        )
        ax.set_title(label)
        ax.set_ylabel("ZMP [half-foot]")
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle("Eq. 2 (Caballero et al. 2004, sec. 4, Fig. 5) against the full prototype")
    return save_figure(fig, out_dir, "eq2_against_full_zmp")
