"""``biped-zmp campaign``: run (or resume) a Monte Carlo campaign and write its summary.

``biped-zmp campaign --scenarios E1 E3 --samples 200 --seed 1 --out campaign`` writes
``campaign/results.jsonl`` (one line per finished run; rerunning the same command resumes),
``campaign_summary.json`` and ``campaign_summary.{png,svg}``.  ``--dask tcp://host:8786``
runs on a Dask cluster, ``--dask-local N`` on a local Dask cluster of N worker processes,
``--workers N`` on a local process pool (default).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from biped_zmp.cli.arguments import add_command, float_in, int_in
from biped_zmp.cli.commands_simulate import load_name
from biped_zmp.experiments.campaign import (
    CAMPAIGN_PATHS,
    SCENARIO_ALIASES,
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

EXAMPLE = "biped-zmp campaign --scenarios E1 E3 --samples 200 --out campaign"

#: (option, ParameterRanges field) of the relative half-ranges, each in [0, 1).
_RELATIVE_RANGES = (
    ("--mass-rel", "mass_rel"),
    ("--inertia-rel", "inertia_rel"),
    ("--friction-rel", "friction_rel"),
    ("--mode-frequency-rel", "mode_frequency_rel"),
    ("--mode-damping-rel", "mode_damping_rel"),
)
_RANGE_FIELDS = tuple(f for _, f in _RELATIVE_RANGES) + (
    "backlash_max_rad",
    "force_noise_max_N",
    "smart_length_tol_m",
)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``campaign`` to an ``add_subparsers()`` object; returns its parser."""
    d = ParameterRanges()
    spec = CampaignSpec()
    p = add_command(
        subparsers,
        "campaign",
        "Monte Carlo campaign over sampled true prototypes (resumable)",
        run,
        EXAMPLE,
        description="Sample true prototypes over documented ranges, run the scenarios, "
        "append each finished run to OUT/results.jsonl (rerun to resume) and write "
        "the summary (fraction stable, falls, settling time into --settling-band "
        "and margin distributions, small-gain prediction).  Scenario names are the "
        "same as biped-zmp simulate's.",
    )
    p.add_argument(
        "--scenarios",
        "--scenario",
        dest="scenarios",
        nargs="+",
        default=["E1", "E3"],
        metavar="NAME",
        help="scenario names: the aliases "
        + ", ".join(f"{k} = {v}" for k, v in SCENARIO_ALIASES.items())
        + ", NAME:CASE of a shipped file or a YAML file, or a file name alone "
        "(all its cases)",
    )
    p.add_argument(
        "--samples", type=int_in(1, 100000), default=200, help="number of sampled prototypes"
    )
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0, help="campaign seed")
    p.add_argument(
        "--chunk-size", type=int_in(1, 1000), default=25, help="samples per task / batch"
    )
    p.add_argument(
        "--path",
        choices=CAMPAIGN_PATHS,
        default="auto",
        help="simulation path: auto is the compiled kernel (noise, faults, tipping stops); "
        "batch the numpy path (no noise); drake the reference diagram",
    )
    p.add_argument(
        "--duration",
        type=float_in(0.0, 600.0, lo_open=True, unit="s"),
        default=None,
        help="simulated time per run [s], at most 600 (default: the scenario's)",
    )
    p.add_argument(
        "--settling-band",
        "--band",
        dest="settling_band",
        type=float_in(0.0, 1.0, lo_open=True, hi_open=True),
        default=spec.settling_band,
        help="settling band: half-width around the ZMP "
        "reference, in normalised ZMP (+-1 = the foot edges), for every run",
    )
    for opt, field in _RELATIVE_RANGES:
        p.add_argument(
            opt,
            dest=field,
            type=float_in(0.0, 1.0, hi_open=True),
            default=getattr(d, field),
            help="relative half-range [fraction], in [0, 1)",
        )
    p.add_argument(
        "--backlash-max",
        dest="backlash_max_rad",
        type=float_in(0.0, 0.05),
        default=d.backlash_max_rad,
        help="joint free play U(0, max) [rad], at most 0.05",
    )
    p.add_argument(
        "--noise-max",
        dest="force_noise_max_N",
        type=float_in(0.0, 50.0),
        default=d.force_noise_max_N,
        help="load-cell noise std U(0, max) [N], at most 50 (not on --path batch)",
    )
    p.add_argument(
        "--smart-tol",
        dest="smart_length_tol_m",
        type=float_in(0.0, 5e-3),
        default=d.smart_length_tol_m,
        help="SMART length tolerance +- [m], at most 0.005",
    )
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        "--jobs",
        dest="workers",
        type=int_in(1, 1024),
        default=None,
        help="local worker processes (default: the machine's cores)",
    )
    where.add_argument(
        "--dask",
        metavar="ADDRESS",
        default=None,
        help="run on the Dask scheduler at ADDRESS (tcp://host:port) (default: no Dask)",
    )
    where.add_argument(
        "--dask-local",
        type=int_in(1, 256),
        default=None,
        metavar="N",
        help="run on a local Dask cluster of N worker processes (default: no Dask)",
    )
    p.add_argument("--no-figure", action="store_true", help="skip the histogram figure")
    return p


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
        for name in scenarios:
            resolve_scenario(name)  # a bad name is a one-line error before anything starts
    except ValueError as error:
        raise ValueError(f"--scenarios: {error}") from None
    ranges = ParameterRanges(**{k: getattr(args, k) for k in _RANGE_FIELDS})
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
    except OSError as error:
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

    client, cluster = _dask_client(args)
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
