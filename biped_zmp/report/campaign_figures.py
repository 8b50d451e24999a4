"""The figure of a Monte Carlo campaign's summary: per scenario the histograms of settling
time and ZMP margin, titled with the fraction stable, the falls and the small-gain test
(Caballero et al. 2004, sec. 7, eq. 10); :func:`summarize_with_figure` writes the summary
(:func:`biped_zmp.experiments.campaign_summary.summarize`) and draws it.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window: pick the backend before pyplot loads
import matplotlib.pyplot as plt  # noqa: E402

from biped_zmp.experiments.campaign_results import read_results  # noqa: E402
from biped_zmp.experiments.campaign_sampling import CampaignSpec  # noqa: E402
from biped_zmp.experiments.campaign_summary import summarize  # noqa: E402

__all__ = ["plot_campaign_summary", "summarize_with_figure"]


def summarize_with_figure(
    results_path, out_dir, *, figure: bool = True, small_gain: bool = True
) -> dict:
    """:func:`~biped_zmp.experiments.campaign_summary.summarize` into ``out_dir`` and, with
    ``figure``, its histograms there (their paths under ``"figures"``)."""
    summary = summarize(results_path, out_dir, small_gain=small_gain)
    if figure:
        header, runs = read_results(results_path)
        spec = CampaignSpec.from_dict(header["spec"])
        paths = plot_campaign_summary(summary, runs, spec, Path(out_dir))
        summary["figures"] = [str(p) for p in paths]
    return summary


def plot_campaign_summary(summary: dict, runs: dict, spec, out: Path) -> list:
    """The histograms of settling time and margin per scenario, with the small-gain test
    in the titles: ``campaign_summary.png`` / ``.svg`` under ``out``; the paths."""
    scen = list(spec.scenarios)
    fig, axes = plt.subplots(len(scen), 2, figsize=(10, 3.2 * len(scen)), squeeze=False)
    for row, name in enumerate(scen):
        s = summary["scenarios"][name]
        recs = [runs[(name, i)] for i in range(spec.n_samples) if (name, i) in runs]
        st = [r["metrics"].get("settling_time_s") for r in recs]
        st = [v for v in st if v is not None]
        mg = [r["metrics"].get("margin") for r in recs]
        mg = [v for v in mg if v is not None]
        ax = axes[row][0]
        if st:
            ax.hist(st, bins=30, color="tab:blue", alpha=0.8)
        ax.set_xlabel(f"settling time into +-{spec.settling_band:g} [s]")
        ax.set_ylabel("runs")
        frac = s["fraction_stable"]
        ax.set_title(
            f"{name} ({s['label']}): {s['n_runs']} runs, "
            f"stable {0 if frac is None else 100 * frac:.1f} %, falls {s['falls']}, "
            f"settled {0 if s['fraction_settled'] is None else 100 * s['fraction_settled']:.0f} %",
            fontsize=9,
        )
        ax = axes[row][1]
        if mg:
            ax.hist(mg, bins=30, color="tab:orange", alpha=0.8)
        ax.set_xlabel("ZMP stability margin max|zmp - ref| [normalised]")
        ax.set_ylabel("runs")
        sg = summary.get("small_gain")
        if sg:
            ax.set_title(
                f"small gain: ||W_G T|| = {sg['test']['peak']:.2f} "
                f"({'passes' if sg['test']['passes'] else 'fails'}); sample index < 1: "
                f"{100 * (sg['fraction_index_below_1'] or 0):.0f} %",
                fontsize=9,
            )
        for a in axes[row]:
            a.grid(True, alpha=0.3)
    fig.suptitle(f"Monte Carlo campaign: {spec.n_samples} sampled prototypes, seed {spec.seed}")
    fig.tight_layout()
    paths = []
    for ext in ("png", "svg"):
        p = out / f"campaign_summary.{ext}"
        fig.savefig(p, dpi=110)
        paths.append(p)
    plt.close(fig)
    return paths
