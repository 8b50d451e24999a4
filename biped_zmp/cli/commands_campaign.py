"""``biped-zmp campaign``: run (or resume) a Monte Carlo campaign and write its summary.

``biped-zmp campaign --scenarios E1 E3 --samples 200 --seed 1 --out campaign`` writes
``campaign/results.jsonl`` (one line per finished run; rerunning the same command resumes),
``campaign_summary.json`` and ``campaign_summary.{png,svg}``.  ``--dask tcp://host:8786``
runs on a Dask cluster, ``--dask-local N`` on a local Dask cluster of N worker processes,
``--workers N`` on a local process pool (default).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from biped_zmp.cli.args_campaign import EXAMPLE, RANGE_FIELDS, add_parser
from biped_zmp.cli.commands_simulate import check_duration, load_name
from biped_zmp.experiments.campaign import (
    CampaignSpec,
    ParameterRanges,
    expand_scenarios,
    resolve_scenario,
    run_campaign,
)
from biped_zmp.pipeline.experiments import format_band
from biped_zmp.report.campaign_figures import summarize_with_figure
from biped_zmp.util.progress import Progress

__all__ = ["EXAMPLE", "add_parser", "spec_from_args", "run"]


def spec_from_args(args) -> CampaignSpec:
    """The :class:`CampaignSpec` the parsed options describe; errors name the options."""
    if args.path == "batch" and args.force_noise_max_N > 0:
        raise ValueError(
            f"--path = 'batch' is outside the allowed range: 'kernel', 'drake' or 'auto' "
            f"when --noise-max > 0 (the batched path has no sensor noise; "
            f"--noise-max is {args.force_noise_max_N:g})"
        )
    for name in args.scenarios:
        load_name(name, "--scenarios")  # the same names as simulate, the same errors
    try:
        scenarios = expand_scenarios(args.scenarios)
        cases = [resolve_scenario(name) for name in scenarios]  # one-line errors, up front
    except ValueError as error:
        raise ValueError(f"--scenarios: {error}") from None
    if args.duration is not None:
        # A run that ends before a scenario's last event reads no response to it, and one
        # whose stability window starts before it judges the samples before the event:
        # refused as simulate refuses the first, not run as "stable" with nothing settled.
        window = (CampaignSpec.stability_window_s, "window the stability verdict reads")
        for name, case in cases:
            check_duration(case, args.duration, name, window)
    ranges = ParameterRanges(**{k: getattr(args, k) for k in RANGE_FIELDS})
    return CampaignSpec(
        scenarios=scenarios,
        n_samples=args.samples,
        seed=args.seed,
        ranges=ranges,
        chunk_size=args.chunk_size,
        path=args.path,
        duration_s=args.duration,
        settling_band=args.settling_band,
    )


def _dask_client(args):
    """(client, cluster) for ``--dask`` / ``--dask-local``; (None, None) otherwise."""
    if not (args.dask or args.dask_local):
        return None, None
    try:
        from distributed import Client, LocalCluster  # optional dependency
    except ImportError:
        raise ValueError(
            "--dask needs the 'distributed' package (pip install "
            "distributed); allowed range: --workers N"
        ) from None
    if args.dask_local:
        cluster = LocalCluster(
            n_workers=args.dask_local, threads_per_worker=1, processes=True, dashboard_address=None
        )
        return Client(cluster), cluster
    try:
        return Client(args.dask, timeout="10s"), None
    except (OSError, ValueError) as error:  # unreachable, or not an address
        raise ValueError(f"--dask = {args.dask!r}: cannot reach the scheduler ({error})") from None


def _f(value, spec: str) -> str:
    """``value`` formatted by ``spec``; ``n/a`` when the summary has no number for it."""
    return "n/a" if value is None else format(value, spec)


def _print_summary(summary: dict, info: dict, results: Path, wall_s: float) -> None:
    print(
        f"{info['n_run']} runs now, {info['n_before']} resumed, {wall_s:.1f} s; results {results}"
    )
    band = format_band(summary["spec"]["settling_band"])
    for name, s in summary["scenarios"].items():
        st, mg = s["settling_time_s"] or {}, s["margin"] or {}
        median = st.get("median")
        settling = "no run settled" if median is None else f"median {median:.2f} s"
        print(
            f"{name}: {s['n_runs']} runs, stable {_f(s['fraction_stable'], '.3f')}, falls "
            f"{s['falls']}, numerical failures {s['numerical_failures']}, settling into "
            f"+-{band} of the reference: {settling} (fraction settled "
            f"{_f(s['fraction_settled'], '.3f')}), margin median "
            f"{_f(mg.get('median'), '.4f')} [p95 {_f(mg.get('p95'), '.4f')}]"
        )
    sg = summary.get("small_gain")
    if sg:
        below = sg["fraction_index_below_1"]
        print(
            f"small gain (eq. 16 on eq. 9, eq. 10 W_G): ||W_G T|| = "
            f"{sg['test']['peak']:.3f} ({'passes' if sg['test']['passes'] else 'fails'}); "
            f"sample index < 1 for {_f(None if below is None else 100 * below, '.1f')} % "
            "of samples"
        )
    for path in summary.get("figures", []):
        print("wrote", path)


def run(args) -> int:
    """``biped-zmp campaign``: run or resume, then summarise."""
    spec = spec_from_args(args)
    client, cluster = _dask_client(args)  # a bad --dask address is refused before any file
    out = Path(args.out)
    out.mkdir(exist_ok=True)
    results = out / "results.jsonl"
    t0 = time.perf_counter()
    # One plain line per finished chunk on stdout off a terminal, as always; a bar on one.
    bar = Progress(spec.n_samples * len(spec.scenarios), "campaign", sys.stdout, args.quiet)

    def progress(done, total, records):
        if bar.done == 0:  # runs resumed from results.jsonl: counted, not in the ETA's rate
            bar.skip(done - len(records))
        bar.total = total
        bar.advance(done - bar.done, f"{done}/{total} runs ({time.perf_counter() - t0:.0f} s)")

    try:
        executor = client.get_executor() if client is not None else None
        info = run_campaign(spec, results, executor, max_workers=args.workers, progress=progress)
    finally:
        bar.close()
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    summary = summarize_with_figure(results, out, figure=not args.no_figure)
    if not args.quiet:
        _print_summary(summary, info, results, time.perf_counter() - t0)
    return 0
