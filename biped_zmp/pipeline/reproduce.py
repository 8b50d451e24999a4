"""``biped-zmp reproduce``: the whole paper on built-in defaults, in one command.

Steps (each writes under ``out_dir``; finished simulations are cached, so an interrupted run
resumes where it stopped), Caballero et al. 2004 figure numbers in brackets:

1. the SMART transmission against eq. 1 (Figs. 1-2);
2. the frequency domain of sec. 7: linearization and Bode against eq. 9, identification of
   the families (Figs. 13-14), nominal fit and uncertainty cover (Fig. 15), Nyquist (Fig. 19),
   full against reduced controller (Fig. 18), the small-gain table;
3. stochastic balanced truncation compared with eq. 16 (sec. 7.2.4);
4. the six experiments E1-E6 open and closed loop with their claims (Figs. 21-27), on the
   compiled kernel by default (figures from its logs), one case of each also on the Drake
   diagram as a cross-check (:mod:`biped_zmp.pipeline.backend_check`); ``backend="drake"``
   runs them all on the diagram;
5. the models of sec. 4: eq. 2 against the full prototype along every run (Fig. 5), and the
   single-support impulse study (Fig. 3);
6. a Monte Carlo campaign over the prototype's uncertainty;
7. ``metrics.json``, ``report.md`` and ``report.html`` with the cascade diagram and animations.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from biped_zmp.design.reduction_comparison import reduction_comparison
from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.experiments.calibration_summary import calibration_entry
from biped_zmp.experiments.campaign import CampaignSpec, ParameterRanges, run_campaign
from biped_zmp.experiments.results import SCHEMA_VERSION, to_json
from biped_zmp.experiments.runs import EXPERIMENTS, _versions, model_fingerprint, run_experiment
from biped_zmp.model.calibrations import CALIBRATIONS, DEFAULT_CALIBRATION
from biped_zmp.pipeline import frequency as analysis
from biped_zmp.pipeline.backend_check import cross_check, prefetch_drake_runs
from biped_zmp.pipeline.experiments import experiment_figures
from biped_zmp.pipeline.reduced_order import (
    eq2_examples_figure,
    reduced_order_section,
    single_support_section,
)
from biped_zmp.pipeline.robustness import robustness_step
from biped_zmp.report.campaign_figures import summarize_with_figure
from biped_zmp.report.claim_tables import verdict_counts
from biped_zmp.report.html_report import write_report_bundle
from biped_zmp.report.markdown_report import write_report_md
from biped_zmp.report.reduction_report import format_comparison
from biped_zmp.report.smart_figures import smart_transmission_figure
from biped_zmp.simulation.cascade import build_cascade_diagram
from biped_zmp.util.jsonio import to_jsonable, write_json
from biped_zmp.util.progress import Progress
from biped_zmp.util.validation import check_choice

# write_report_md lives in biped_zmp.report.markdown_report; re-exported for its callers.
__all__ = [
    "REPRODUCE_BACKENDS",
    "reproduce",
    "report_line",
    "run_default_campaign",
    "write_report_md",
]

#: Where :func:`reproduce` runs the experiments: the compiled kernel (default, with a Drake
#: cross-check of one case per experiment) or everything on the Drake diagram.
REPRODUCE_BACKENDS = ("kernel", "drake")


def _steps(frequency: bool, backend: str = "kernel") -> int:
    """Steps of :func:`reproduce` that advance its progress bar."""
    # smart figure, reduction, the experiments, the other calibrations, eq. 2, single support,
    # campaign, metrics, html report; plus linearize, identify, nyquist, synthesize; plus the
    # cross-check on the kernel.
    extra = (4 if frequency else 0) + (1 if backend == "kernel" else 0)
    return 7 + len(EXPERIMENTS) + len(CALIBRATIONS) + extra  # 7: robustness included


def report_line(out_dir, metrics: dict) -> str:
    """``report: OUT/report.html (9 claims: 3 pass, 6 fail)``: where and how many."""
    claims = metrics.get("claims") or []
    counts = ", ".join(f"{n} {verdict}" for verdict, n in verdict_counts(claims))
    return f"report: {Path(out_dir) / 'report.html'} ({len(claims)} claims" + (
        f": {counts})" if counts else ")"
    )


def run_default_campaign(
    out_dir: Path, *, jobs: int = 2, say=print, n_samples: int = 200, seed: int = 2024
) -> dict:
    """The default campaign: ``n_samples`` sampled prototypes on E1 and E3, batched path.

    Sensor noise is left out (the batched path has none; noisy samples would need the Drake
    path, about 4 s CPU each).  Resumes from ``out_dir/results.jsonl``.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    spec = CampaignSpec(
        scenarios=("E1", "E3"),
        n_samples=n_samples,
        seed=seed,
        chunk_size=50,
        ranges=ParameterRanges(force_noise_max_N=0.0),
    )
    path = out_dir / "results.jsonl"
    run_campaign(spec, path, max_workers=jobs)
    summary = summarize_with_figure(path, out_dir)
    say(f"Monte Carlo campaign: {n_samples} prototypes on E1 and E3")
    return summary


def reproduce(
    out_dir,
    *,
    jobs: int = 2,
    quiet: bool = False,
    frequency: bool = True,
    animations: bool = True,
    backend: str = "kernel",
) -> dict:
    """Run everything; return the metrics dictionary (also written to ``metrics.json``).

    ``backend`` (:data:`REPRODUCE_BACKENDS`): where the experiments run."""
    check_choice("backend", backend, REPRODUCE_BACKENDS)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # Plain lines (stdout, timestamped) off a terminal, as the logs have always read.
    bar = Progress(_steps(frequency, backend), "reproduce", sys.stdout, quiet, timestamps=True)
    pool = prefetch = None
    if backend == "kernel" and jobs > 1:
        # The cross-check's Drake runs in a background process from the start: they overlap
        # the frequency domain and the kernel's experiments instead of following them.
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        prefetch = pool.submit(prefetch_drake_runs, tuple(EXPERIMENTS), str(out / "experiments"))
    try:
        return _reproduce(
            out,
            bar,
            jobs=jobs,
            quiet=quiet,
            frequency=frequency,
            animations=animations,
            backend=backend,
            prefetch=prefetch,
        )
    finally:
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)
        bar.close()


def _reproduce(
    out: Path, bar: Progress, *, jobs, quiet, frequency, animations, backend, prefetch=None
) -> dict:
    """The steps of :func:`reproduce`, each advancing ``bar``."""

    def say(message: str) -> None:
        bar.advance(1, message)

    timing = {}
    metrics: dict = {"claims": [], "experiments": {}}

    t = time.perf_counter()
    smart_transmission_figure(out / "figures")
    timing["smart figure"] = time.perf_counter() - t
    say("SMART transmission figure (Figs. 1-2)")

    if frequency:
        t = time.perf_counter()
        freq_dir = out / "frequency"
        lin = analysis.linearize_command(freq_dir / "linearize")
        say("linearization and Bode against eq. 9")
        ident = analysis.identify_command(freq_dir / "identify", quiet=quiet)
        say("identification, nominal fit, uncertainty cover (Figs. 13-15)")
        nyq = analysis.nyquist_command(freq_dir / "nyquist", identification=freq_dir / "identify")
        say("Nyquist (Fig. 19) and full/reduced Bode (Fig. 18)")
        syn = analysis.synthesize_command(
            freq_dir / "synthesize", identification=freq_dir / "identify"
        )
        say("synthesis and small-gain table")
        metrics["frequency"] = {
            "linearize": lin,
            "identify": ident,
            "nyquist": nyq,
            "synthesize": syn,
        }
        timing["frequency domain"] = time.perf_counter() - t

    t = time.perf_counter()
    rows = reduction_comparison()
    metrics["reduction"] = {"rows": rows, "table": format_comparison(rows)}
    (out / "reduction.txt").write_text(metrics["reduction"]["table"] + "\n")
    timing["reduction"] = time.perf_counter() - t
    say("stochastic balanced truncation of eq. 15 and ours against eq. 16")

    logs = {}
    results = []
    t = time.perf_counter()
    for i, name in enumerate(EXPERIMENTS, 1):
        result = run_experiment(name, out / "experiments", bar.note, jobs, backend=backend)
        results.append(result)
        figures = experiment_figures(result, out / "figures")
        metrics["experiments"][result.name] = result.summary(backend, figures)
        metrics["claims"].extend(result.claims)
        for case, loop in result.runs:
            z = result.log(case, loop)["true_zmp"]
            metrics.setdefault("experiment_falls", 0)
            metrics["experiment_falls"] += int(abs(z).max() >= 1.0)
        cases = list(result.metrics)
        if cases:
            logs[f"{result.name}_{cases[0]}"] = result.log(cases[0])
        say(f"experiment {i}/{len(EXPERIMENTS)}: {result.name}")
    metrics["calibration"] = DEFAULT_CALIBRATION
    metrics["authority"] = trunk_authority(DEFAULT_CALIBRATION).to_dict()
    metrics["backend"] = backend
    metrics["calibrations"] = {
        DEFAULT_CALIBRATION: calibration_entry(DEFAULT_CALIBRATION, metrics["claims"], backend)
    }
    timing["experiments"] = time.perf_counter() - t
    if backend == "kernel":
        t = time.perf_counter()
        if prefetch is not None:
            try:
                prefetch.result()
            except Exception as error:  # noqa: BLE001 -- the check then runs them itself
                bar.note(f"cross-check: the background Drake runs failed ({error}); rerunning")
        metrics["backend_check"] = cross_check(results, out / "experiments", bar.note, jobs)
        timing["Drake cross-check"] = time.perf_counter() - t
        failed = sum(not r["passed"] for r in metrics["backend_check"]["rows"])
        say(
            f"cross-check on the Drake diagram: {len(metrics['backend_check']['rows'])} "
            f"metrics, {failed} outside tolerance"
        )
    t = time.perf_counter()
    # The other calibrations' numbers come from the compiled kernel: no figure is drawn from
    # them, and it gives the Drake diagram's metrics within the relay loop's roundoff.
    for calibration in CALIBRATIONS:
        if calibration == DEFAULT_CALIBRATION:
            continue
        claims = []
        for name in EXPERIMENTS:
            other = run_experiment(
                name, out / "experiments", bar.note, jobs, calibration, backend="kernel"
            )
            claims.extend(other.claims)
        metrics["calibrations"][calibration] = calibration_entry(calibration, claims, "kernel")
        say(f"the experiments' claims under the {calibration} calibration (kernel)")
    timing["other calibrations"] = time.perf_counter() - t

    t = time.perf_counter()
    section = reduced_order_section(results, (metrics.get("frequency") or {}).get("identify"))
    section["figures"] = eq2_examples_figure(
        results, out / "figures", section["validity_band_rad_s"]["centre"][1]
    )
    metrics["reduced_order_model"] = section
    say("eq. 2 against the full prototype (sec. 4, Fig. 5)")
    metrics["single_support"] = single_support_section(out / "figures", jobs=jobs, backend=backend)
    say("single support: trunk impulses open and closed loop (sec. 4, Fig. 3)")
    timing["section 4 models"] = time.perf_counter() - t

    t = time.perf_counter()
    metrics["robustness"] = robustness_step(out / "robustness", metrics, results, say=bar.note)
    timing["robustness"] = time.perf_counter() - t
    say("robustness certificates: mu, disk margins, switching (docs/robustness.md)")

    t = time.perf_counter()
    metrics["campaign"] = run_default_campaign(out / "campaign", jobs=jobs, say=say)
    timing["campaign"] = time.perf_counter() - t

    metrics["versions"] = _versions()
    metrics["model_fingerprint"] = model_fingerprint()
    metrics["timing_s"] = timing
    metrics = to_json({"schema_version": SCHEMA_VERSION, **metrics})
    write_json(out / "metrics.json", metrics)
    write_report_md(out, metrics)
    say(f"wrote {out / 'metrics.json'} and {out / 'report.md'}")

    t = time.perf_counter()
    write_report_bundle(
        out,
        metrics,
        logs=logs if animations else None,
        diagram=build_cascade_diagram().diagram,
        progress=bar.note,
    )
    timing["html report"] = time.perf_counter() - t
    total = sum(timing.values())
    metrics["timing_s"] = {**to_jsonable(timing), "total": total}
    write_json(out / "metrics.json", metrics)
    say(f"reproduce finished in {total:.1f} s wall")
    return metrics
