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

import shutil
import sys
import tempfile
import time
from pathlib import Path

from numba.core.event import TimingListener, install_listener

from biped_zmp.design.reduction_comparison import reduction_comparison
from biped_zmp.experiments.authority import trunk_authority
from biped_zmp.experiments.calibration_summary import calibration_entry
from biped_zmp.experiments.campaign import CampaignSpec, ParameterRanges, run_campaign
from biped_zmp.experiments.results import SCHEMA_VERSION, to_json
from biped_zmp.experiments.runs import EXPERIMENTS, _versions, model_fingerprint, run_experiment
from biped_zmp.model.calibrations import CALIBRATIONS, DEFAULT_CALIBRATION
from biped_zmp.model.params import PrototypeParams
from biped_zmp.pipeline import frequency as analysis
from biped_zmp.pipeline.backend_check import checked_case, cross_check, prefetch_drake_runs
from biped_zmp.pipeline.background import Lane, claim, single_threaded_blas
from biped_zmp.pipeline.experiments import experiment_figures
from biped_zmp.pipeline.reduced_order import (
    eq2_examples_figure,
    held_out_checks,
    reduced_order_section,
    single_support_section,
    trunk_sine_run,
)
from biped_zmp.pipeline.robustness import (
    e6_switch_times,
    robustness_certificates,
    robustness_step,
)
from biped_zmp.report.campaign_figures import summarize_with_figure
from biped_zmp.report.claim_tables import verdict_count_text
from biped_zmp.report.html_report import write_report_bundle
from biped_zmp.report.markdown_report import write_report_md
from biped_zmp.report.reduction_report import format_comparison
from biped_zmp.report.smart_figures import smart_transmission_figure
from biped_zmp.simulation.cascade import build_cascade_diagram
from biped_zmp.simulation.single_support import SingleSupportConfig
from biped_zmp.simulation.single_support_fast import prepare_fast
from biped_zmp.util.jsonio import to_jsonable, write_json
from biped_zmp.util.progress import Progress
from biped_zmp.util.validation import check_choice

# write_report_md lives in biped_zmp.report.markdown_report; re-exported for its callers.
__all__ = [
    "LANE_HELD_OUT_CHECKS",
    "REPRODUCE_BACKENDS",
    "STEPS_FILE",
    "compile_single_support",
    "reproduce",
    "report_line",
    "run_default_campaign",
    "shared_drake_runs",
    "write_report_md",
]

#: Where :func:`reproduce` runs the experiments: the compiled kernel (default, with a Drake
#: cross-check of one case per experiment) or everything on the Drake diagram.
REPRODUCE_BACKENDS = ("kernel", "drake")
#: Whether the second process runs sec. 4's held-out single-support checks (their
#: bisections and re-planning runs: about 5 CPU-s, needing nothing of the table).  The two
#: processes' finishing times are evened out by the cross-check's Drake runs, which each
#: takes one at a time when its other steps are done (:func:`shared_drake_runs`).
LANE_HELD_OUT_CHECKS = True
#: Which steps of a reproduction are done, with their wall and CPU seconds (rewritten after
#: each step: an interrupted run leaves it saying how far it got).
STEPS_FILE = "steps.json"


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
    counts = verdict_count_text(claims)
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

    ``backend`` (:data:`REPRODUCE_BACKENDS`): where the experiments run.  With ``jobs`` > 1
    the steps that need nothing of this process's memory (the robustness certificates, the
    cross-check's Drake runs) run in a second process beside the others
    (:class:`~biped_zmp.pipeline.background.Lane`); the metrics are assembled in one fixed
    order, so they are those of ``jobs=1``."""
    check_choice("backend", backend, REPRODUCE_BACKENDS)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    # Plain lines (stdout, timestamped) off a terminal, as the logs have always read.
    bar = Progress(_steps(frequency, backend), "reproduce", sys.stdout, quiet, timestamps=True)
    compiling = TimingListener()  # numba's compilations (cache misses) in this process
    with single_threaded_blas(), install_listener("numba:compile", compiling):
        # The lane's fork server imports this module (so the whole package) while this
        # process starts on the first steps: its worker, and the impulse study's workers
        # later forked from the same server, then import nothing.
        lane = Lane(jobs > 1, preload=(__name__,))
        try:
            return _reproduce(
                out,
                bar,
                lane,
                compiling,
                jobs=jobs,
                quiet=quiet,
                frequency=frequency,
                animations=animations,
                backend=backend,
            )
        finally:
            lane.close()
            bar.close()


def _timed(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` with its wall and CPU seconds (of the process it ran in)."""
    t, c = time.perf_counter(), time.process_time()
    value = fn(*args, **kwargs)
    return value, {"wall_s": time.perf_counter() - t, "cpu_s": time.process_time() - c}


class _Steps:
    """Each step's wall and CPU seconds in this process, and ``steps.json``: which steps are
    done (rewritten after each, so an interrupted run says how far it got)."""

    def __init__(self, out: Path):
        self.path = out / STEPS_FILE
        self.wall, self.cpu, self.background = {}, {}, {}
        self._t = self._c = None

    def start(self) -> None:
        self._t, self._c = time.perf_counter(), time.process_time()

    def done(self, name: str) -> None:
        self.wall[name] = self.wall.get(name, 0.0) + time.perf_counter() - self._t
        self.cpu[name] = self.cpu.get(name, 0.0) + time.process_time() - self._c
        self.write()

    def write(self) -> None:
        write_json(
            self.path,
            {
                "done": list(self.wall),
                "wall_s": self.wall,
                "cpu_s": self.cpu,
                "background": self.background,
            },
        )


def _reproduce(
    out: Path,
    bar: Progress,
    lane: Lane,
    compiling: TimingListener,
    *,
    jobs,
    quiet,
    frequency,
    animations,
    backend,
) -> dict:
    """The steps of :func:`reproduce`, each advancing ``bar``."""

    def say(message: str) -> None:
        bar.advance(1, message)

    steps = _Steps(out)
    parts: dict = {"claims": [], "experiments": {}}
    # The background lane, in this order: numba's compile of the single-support loop (into
    # the on-disk cache, beside this process's compile of the double-support kernel: sec. 4
    # then loads it), eq. 2's fitting run, sec. 4's held-out single-support checks (on the
    # loop it compiled), the certificates against eq. 10 (design inputs only); after the
    # experiments, the rest of the robustness step, then its share of the cross-check's
    # Drake runs (into the run cache).
    single_support_compile = None
    if lane.parallel and backend == "kernel":
        single_support_compile = lane.submit(
            "single-support compile", _timed, compile_single_support
        )
    fit_run = None  # needed after the experiments: before the certificates
    if lane.parallel:
        fit_run = lane.submit("eq. 2 fitting run", _timed, trunk_sine_run, PrototypeParams())
    held_out = None  # needed at sec. 4, as the fitting run
    if lane.parallel and backend == "kernel" and LANE_HELD_OUT_CHECKS:
        held_out = lane.submit("held-out single-support checks", _timed, held_out_checks)
    certificates = lane.submit(
        "robustness certificates", _timed, robustness_certificates, str(out / "robustness")
    )

    steps.start()
    smart_transmission_figure(out / "figures")
    steps.done("smart figure")
    say("SMART transmission figure (Figs. 1-2)")

    if frequency:
        steps.start()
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
        parts["frequency"] = {
            "linearize": lin,
            "identify": ident,
            "nyquist": nyq,
            "synthesize": syn,
        }
        steps.done("frequency domain")

    steps.start()
    rows = reduction_comparison()
    parts["reduction"] = {"rows": rows, "table": format_comparison(rows)}
    (out / "reduction.txt").write_text(parts["reduction"]["table"] + "\n")
    steps.done("reduction")
    say("stochastic balanced truncation of eq. 15 and ours against eq. 16")

    logs = {}
    results = []
    steps.start()
    for i, name in enumerate(EXPERIMENTS, 1):
        result = run_experiment(name, out / "experiments", bar.note, jobs, backend=backend)
        results.append(result)
        figures = experiment_figures(result, out / "figures")
        parts["experiments"][result.name] = result.summary(backend, figures)
        parts["claims"].extend(result.claims)
        for case, loop in result.runs:
            z = result.log(case, loop)["true_zmp"]
            parts.setdefault("experiment_falls", 0)
            parts["experiment_falls"] += int(abs(z).max() >= 1.0)
        cases = list(result.metrics)
        if cases:
            logs[f"{result.name}_{cases[0]}"] = result.log(cases[0])
        say(f"experiment {i}/{len(EXPERIMENTS)}: {result.name}")
    parts["calibration"] = DEFAULT_CALIBRATION
    parts["authority"] = trunk_authority(DEFAULT_CALIBRATION).to_dict()
    parts["backend"] = backend
    parts["calibrations"] = {
        DEFAULT_CALIBRATION: calibration_entry(DEFAULT_CALIBRATION, parts["claims"], backend)
    }
    steps.done("experiments")
    # Its last inputs are here (the cover, E6's switch times): the rest of the robustness
    # step runs in the background lane after the certificates.
    cover_entry = ((parts.get("frequency") or {}).get("identify") or {}).get(
        "cover_relative_to_eq9"
    )
    robustness = lane.submit(
        "robustness",
        _timed,
        robustness_step,
        str(out / "robustness"),
        cover_entry,
        e6_switch_times(results),
        say=_silent,
    )
    prefetch = drake_claims = None
    if backend == "kernel":
        # Both processes take the cross-check's Drake runs one at a time, longest first,
        # when their other steps are done (this one after the campaign, the lane after the
        # robustness step).
        drake_claims = tempfile.mkdtemp(prefix="drake-claims-", dir=out / "experiments")
        order = _longest_checked_first(results)
        prefetch = lane.submit(
            "Drake cross-check runs",
            _timed,
            shared_drake_runs,
            order,
            str(out / "experiments"),
            drake_claims,
        )

    steps.start()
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
        parts["calibrations"][calibration] = calibration_entry(calibration, claims, "kernel")
        say(f"the experiments' claims under the {calibration} calibration (kernel)")
    steps.done("other calibrations")

    steps.start()
    if single_support_compile is not None:  # the loop in numba's cache before its first call
        _, steps.background["single-support compile"] = single_support_compile.result(bar.note)
    sine_run = None
    if fit_run is not None:
        sine_run, steps.background["eq. 2 fitting run"] = fit_run.result(bar.note)
    section = reduced_order_section(
        results, (parts.get("frequency") or {}).get("identify"), fit_run=sine_run
    )
    section["figures"] = eq2_examples_figure(
        results, out / "figures", section["validity_band_rad_s"]["centre"][1]
    )
    parts["reduced_order_model"] = section
    say("eq. 2 against the full prototype (sec. 4, Fig. 5)")
    held_out_rows = None
    if held_out is not None:
        held_out_rows, steps.background["held-out single-support checks"] = held_out.result(
            bar.note
        )
    parts["single_support"], single_support_claims = single_support_section(
        out / "figures", jobs=jobs, backend=backend, held_out=held_out_rows
    )
    # After the experiments' claims: the report's tables show sec. 4 after secs. 8-10. The
    # single-support model has no calibration variants: its claims join the default's column.
    parts["claims"].extend(single_support_claims)
    parts["calibrations"][DEFAULT_CALIBRATION]["claims"].extend(single_support_claims)
    say("single support: trunk impulses open and closed loop (sec. 4, Fig. 3)")
    steps.done("section 4 models")

    steps.start()
    parts["campaign"] = run_default_campaign(out / "campaign", jobs=jobs, say=say)
    steps.done("campaign")

    if prefetch is not None:
        steps.start()
        # The runs the second process has not taken run here, one after another; once its
        # task is done, all are in the run cache (a run taken by a worker that failed is
        # computed by the cross-check itself).
        shared_drake_runs(order, str(out / "experiments"), drake_claims)
        _, steps.background["Drake cross-check runs"] = prefetch.result(bar.note)
        shutil.rmtree(drake_claims, ignore_errors=True)
        parts["backend_check"] = cross_check(results, out / "experiments", bar.note, jobs)
        steps.done("Drake cross-check")
        failed = sum(not r["passed"] for r in parts["backend_check"]["rows"])
        say(
            f"cross-check on the Drake diagram: {len(parts['backend_check']['rows'])} "
            f"metrics, {failed} outside tolerance"
        )

    steps.start()
    if lane.parallel:  # done before the task below started (one worker, in order)
        _, steps.background["robustness certificates"] = certificates.result(bar.note)
    parts["robustness"], steps.background["robustness"] = robustness.result(bar.note)
    steps.done("robustness")
    say("robustness certificates: mu, disk margins, switching (docs/robustness.md)")

    # One order of the sections whatever order the steps ran in.
    metrics = {k: parts[k] for k in _SECTION_ORDER if k in parts}
    metrics["versions"] = _versions()
    metrics["model_fingerprint"] = model_fingerprint()
    metrics["timing_s"] = dict(steps.wall)
    metrics = to_json({"schema_version": SCHEMA_VERSION, **metrics})
    write_json(out / "metrics.json", metrics)
    write_report_md(out, metrics)
    say(f"wrote {out / 'metrics.json'} and {out / 'report.md'}")

    steps.start()
    write_report_bundle(
        out,
        metrics,
        logs=logs if animations else None,
        diagram=build_cascade_diagram().diagram,
        progress=bar.note,
    )
    steps.done("html report")
    total = sum(steps.wall.values())
    metrics["timing_s"] = {**to_jsonable(steps.wall), "total": total}
    metrics["timing_cpu_s"] = {**to_jsonable(steps.cpu), "total": sum(steps.cpu.values())}
    metrics["timing_background_s"] = to_jsonable(steps.background)
    # Inside the steps above: numba compiling from an empty cache (the kernels' first calls).
    metrics["timing_compile_s"] = compiling.duration if compiling.done else 0.0
    write_json(out / "metrics.json", metrics)
    say(f"reproduce finished in {total:.1f} s wall")
    return metrics


def compile_single_support() -> None:
    """Compile (or load from numba's cache) the single-support loop with a 1 ms run, as
    the impulse study does before its workers fork; the same loop and signature, so a later
    first call in another process loads it from the cache."""
    config = SingleSupportConfig()
    prepare_fast(config).simulate(config.push, 1e-3)


def _longest_checked_first(results) -> tuple:
    """The experiments of ``results`` that have a cross-check case, the longest case first
    (taken in that order, the last runs are the short ones: the two processes end close)."""
    cases = [(r.name, checked_case(r.scenario_set)) for r in results]
    ranked = sorted((c for c in cases if c[1] is not None), key=lambda c: -c[1].duration_s)
    return tuple(name for name, _ in ranked)


def shared_drake_runs(names, out_dir, claims_dir) -> int:
    """The cross-check's Drake run of each experiment of ``names``, in that order, that no
    other process has taken (:func:`~biped_zmp.pipeline.background.claim` in
    ``claims_dir``), into the run cache under ``out_dir``; the number of runs made.  A Drake
    run is deterministic wherever it runs, so the cross-check reads the same numbers."""
    made = 0
    for name in names:
        if claim(claims_dir, name):
            made += prefetch_drake_runs((name,), out_dir)
    return made


def _silent(message: str) -> None:
    """Progress of a background task: not shown (its lines would interleave)."""


#: The sections of ``metrics.json`` in order (as the steps ran before they ran in parallel).
_SECTION_ORDER = (
    "claims",
    "experiments",
    "frequency",
    "reduction",
    "experiment_falls",
    "calibration",
    "authority",
    "backend",
    "calibrations",
    "backend_check",
    "reduced_order_model",
    "single_support",
    "robustness",
    "campaign",
)
