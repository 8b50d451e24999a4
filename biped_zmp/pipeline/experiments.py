"""``biped-zmp simulate``: one experiment end to end, its runs, figures, claims and metrics."""

from __future__ import annotations

from pathlib import Path

from biped_zmp.experiments.runs import run_experiment
from biped_zmp.report.experiment_figures import plot_experiment
from biped_zmp.util.jsonio import to_jsonable, write_json

__all__ = ["run_and_report"]


def run_and_report(name, out_dir, progress=print, jobs: int = 1) -> dict:
    """Run one experiment (a shipped name, a YAML file or a ScenarioSet), open and closed loop.

    The runs are cached under ``out_dir``; the figures (PNG and SVG, Caballero et al. 2004,
    Figs. 21-27 for E1-E6) and ``<name>_metrics.json`` are written into ``out_dir``; each
    claim's verdict is passed to ``progress`` (None: silent).  Returns the summary, in plain
    JSON types.
    """
    out_dir = Path(out_dir)
    result = run_experiment(name, out_dir, progress, jobs)
    summary = result.summary()
    summary["figures"] = [str(p) for p in plot_experiment(result, out_dir)]
    metrics_path = write_json(out_dir / f"{result.name}_metrics.json", summary)
    if progress is not None:
        for c in result.claims:
            progress(f"[{c['verdict'].upper()}] {c['id']}: {c['model']}")
            if c["note"]:
                progress(f"    note: {c['note']}")
        progress(f"wrote {len(summary['figures'])} figure files (PNG and SVG) and "
                 f"{metrics_path}")
    return to_jsonable(summary)
