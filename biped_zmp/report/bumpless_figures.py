"""The bumpless transfer before and after (Caballero et al. 2004, sec. 10, Fig. 27), PNG and SVG.

One row per switch: the speed set point with each transfer technique against its
counterfactual (the outgoing regulator kept on), the same as a difference from the
counterfactual, and the ZMP difference, in the window the evaluation judges
(:mod:`biped_zmp.experiments.bumpless`).
"""

from __future__ import annotations

from biped_zmp.report.figures import save_figure

__all__ = ["bumpless_figure"]

_STYLE = {
    "observability": dict(lw=1.4, color="tab:green"),
    "conditioning": dict(lw=1.0, color="tab:orange"),
    "none": dict(lw=0.9, color="tab:red", ls=":"),
}
_NAMES = {
    "observability": "observability transfer",
    "conditioning": "tracking mode only (before)",
    "none": "no transfer",
}


def bumpless_figure(evaluations, out_dir, stem: str, run_title: str) -> list:
    """Draw ``evaluations`` (:func:`~biped_zmp.experiments.bumpless.compare_transfers` of one
    run, every technique with the same switches) into ``out_dir/stem.{png,svg}``;
    ``run_title`` names the run (its scenario and schedule).  Returns the paths written."""
    from matplotlib.figure import Figure  # heavy, and only when a figure is drawn

    evaluations = [ev for ev in evaluations if ev.switches]
    if not evaluations:
        raise ValueError("evaluations must hold at least one run with a switch")
    rows = max(len(ev.switches) for ev in evaluations)
    fig = Figure(figsize=(13.0, 2.9 * rows + 0.8))
    axes = fig.subplots(rows, 3, squeeze=False)
    window = evaluations[0].thresholds.window_s
    for i in range(rows):
        ax_s, ax_d, ax_z = axes[i]
        first = None
        for ev in evaluations:
            if i >= len(ev.switches):
                continue
            sw = ev.switches[i]
            tr = sw.trace
            first = first or sw
            t = tr.t - sw.time_s
            style = _STYLE.get(ev.transfer, {})
            label = (
                f"{_NAMES.get(ev.transfer, ev.transfer)}: largest increment after "
                f"{sw.increment_after:.2f}"
            )
            ax_s.plot(t, tr.speed, label=label, **style)
            ax_d.plot(t, tr.speed - tr.speed_counterfactual, **style)
            ax_z.plot(t, tr.zmp - tr.zmp_counterfactual, **style)
        tr = first.trace
        ax_s.plot(
            tr.t - first.time_s,
            tr.speed_counterfactual,
            color="k",
            lw=0.8,
            ls="--",
            label=f"counterfactual (region {first.from_region} kept): "
            f"{first.counterfactual_increment_after:.2f}; before {first.increment_before:.2f}",
        )
        ax_s.set_title(
            f"switch {first.from_region} -> {first.to_region} at {first.time_s:.3f} s", fontsize=9
        )
        ax_s.set_ylabel("speed set point [motor rad/s]")
        ax_d.set_ylabel("speed - counterfactual [motor rad/s]")
        ax_z.set_ylabel("ZMP - counterfactual [norm.]")
        ax_s.legend(fontsize=7, loc="best")
        for ax in (ax_s, ax_d, ax_z):
            ax.axvline(0.0, color="0.5", lw=0.6)
            ax.set_xlim(-window, window)
            ax.set_xlabel("time from the switch [s]")
            ax.grid(True, alpha=0.3)
    fig.suptitle(
        f"Bumpless transfer at every regulator switch, {run_title} "
        f"(cf. Caballero et al. 2004, Fig. 27); {window:g} s either side",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    return save_figure(fig, out_dir, stem)
