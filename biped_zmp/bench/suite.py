"""The benchmark suite: every measurement of :mod:`biped_zmp.bench.benchmarks` and
:mod:`biped_zmp.bench.latency` in one run, each figure with its target and verdict, printed
as a table and written to ``bench.json`` (what each measures: ``docs/speed.md``)."""

from __future__ import annotations

from pathlib import Path

from biped_zmp.bench.benchmarks import (
    bench_batch,
    bench_campaign,
    bench_e1,
    bench_kernel_batch,
    bench_kernel_compile,
    bench_kernel_e1,
    bench_kernel_sweep,
    bench_peer,
    e1_config,
    identification_sweep,
    load_average,
    machine_info,
)
from biped_zmp.bench.c_step import bench_c_step
from biped_zmp.bench.latency import bench_cli, bench_reproduce, reproduce_shares
from biped_zmp.simulation.kernel import kernel_inputs
from biped_zmp.simulation.kernel_floor import floor_ns_per_sample
from biped_zmp.util.jsonio import write_json
from biped_zmp.util.progress import Progress

__all__ = ["TARGETS", "run_benchmarks", "format_table"]

#: The targets on a 2-core machine (docs/speed.md).
TARGETS = {
    "a_e1_real_time_factor": (">=", 25.0),
    "a_over_b": (">=", 30.0),
    "c_sweep_wall_s": ("<=", 60.0),
    "d_batch_copy_s_per_wall_s": (">=", 200.0),
    "e_reproduce_wall_s": ("<=", 90.0),
    "kernel_rtf": (">=", 1000.0),
    "kernel_over_peer": (">=", 300.0),
    "kernel_sweep_wall_s": ("<=", 10.0),
    "kernel_batch_copy_s_per_wall_s": (">=", 3000.0),
    "campaign_10000_wall_s": ("<=", 60.0),
    "cli_help_wall_s": ("<=", 1.0),
}


# ---------------------------------------------------------------------------------- all
def _verdict(value, target) -> str:
    op, bound = target
    ok = value >= bound if op == ">=" else value <= bound
    return "met" if ok else "missed"


def run_benchmarks(
    out: str | Path | None = "bench.json",
    *,
    quick: bool = False,
    repeats: int | None = None,
    workers: int = 2,
    print_table: bool = True,
    parts: str = "abcdef",
    progress=None,
) -> dict:
    """Measure (a)-(f) (``parts`` picks some), print the table, write ``out`` (JSON).

    ``progress``, if given, is called with one line as each part finishes (a
    :class:`~biped_zmp.util.progress.Progress` advances one step per part).

    ``quick``: short runs (a smoke test, not the figures of docs/speed.md): 2 s E1, 1 s
    peer, a 3 x 3 sweep at 2-30 rad/s with 0.5 s settling, 8 copies x 1 s, a campaign of
    100 samples x 1 s, no reproduce.
    """
    repeats = (1 if quick else 3) if repeats is None else repeats
    report = {
        "machine": machine_info(),
        "quick": quick,
        "load_start": load_average(),
        "timing": (
            "best of the repeats; spread = (worst - best) / best; CPU is this "
            "process's only (worker processes excluded); the machine was "
            "shared with other jobs: see the load averages"
        ),
        "figures": {},
        "details": {},
    }
    figs, det = report["figures"], report["details"]
    e1_s = 2.0 if quick else 20.0

    def done(message: str) -> None:
        # Each part's figures are written as it finishes: an interrupted run keeps them.
        if out is not None:
            write_json(out, report)
        if isinstance(progress, Progress):
            progress.advance(1, message)
        elif progress is not None:
            progress(message)

    def fig(key, value, unit, note=""):
        figs[key] = {"value": value, "unit": unit, "note": note}
        if key in TARGETS:
            op, bound = TARGETS[key]
            figs[key].update(target=f"{op} {bound:g}", verdict=_verdict(value, TARGETS[key]))

    if "a" in parts:
        det["a_e1"] = bench_e1(e1_s, repeats)
        for name, r in det["a_e1"].items():
            fig(
                f"a_e1_rtf_{name}",
                r["real_time_factor"],
                "simulated s / wall s",
                f"{e1_s:g} s E1, best of {repeats}, spread {r['spread']:.0%}, "
                f"CPU-time RTF {r['real_time_factor_cpu']:.2f}",
            )
        best_name = max(det["a_e1"], key=lambda k: det["a_e1"][k]["real_time_factor"])
        fig(
            "a_e1_real_time_factor",
            det["a_e1"][best_name]["real_time_factor"],
            "simulated s / wall s",
            f"fastest full-cascade path: {best_name}",
        )
        kern = bench_kernel_e1(e1_s, repeats)
        det["a_kernel"] = kern
        fig(
            "kernel_rtf",
            kern["real_time_factor"],
            "simulated s / wall s",
            f"{e1_s:g} s E1 on the compiled kernel, one core, warm, set-up included, best of "
            f"{repeats}; the loop alone {kern['loop_real_time_factor']:.0f} "
            f"({kern['us_per_sample']:.2f} us per 0.9 ms sample)",
        )
        floor_ns = floor_ns_per_sample(kernel_inputs(e1_config()))
        det["a_kernel_floor_ns"] = floor_ns
        fig(
            "kernel_ns_per_sample",
            1e3 * kern["us_per_sample"],
            "ns per 0.9 ms sample",
            f"the compiled loop alone, {e1_s:g} s E1, one core, warm",
        )
        fig(
            "kernel_floor_ns_per_sample",
            floor_ns,
            "ns per step",
            "one plant evaluation + one controller step, compiled, nothing else, measured "
            "the same way",
        )
        fig(
            "kernel_over_floor",
            1e3 * kern["us_per_sample"] / floor_ns,
            "ratio",
            "the loop's sample over the floor; third-order Runge-Kutta's three plant "
            "evaluations put its least near 2.5",
        )
        # A cold compile takes 20-35 s: not in a smoke run.
        compile_s = bench_kernel_compile(cold=not quick)
        det["a_kernel_compile"] = compile_s
        if compile_s["cold_s"] is not None:
            fig(
                "kernel_compile_cold_s",
                compile_s["cold_s"],
                "wall s",
                "first call in a fresh process, empty numba cache",
            )
        fig(
            "kernel_compile_warm_s",
            compile_s["warm_s"],
            "wall s",
            "first call in a fresh process, the cache warm (a load)",
        )
        det["a_c_step"] = c = bench_c_step(100_000 if quick else 1_000_000)
        for name in ("double", "float32"):
            fig(f"c_step_ns{'' if name == 'double' else '_float32'}", c[f"c_step_ns_{name}"],
                "ns per call", f"generated C bzc_step ({name}, -O2), median over {c['calls']} "
                f"calls; the kernel's whole sample {c['kernel_ns_per_sample']:.0f} ns")  # fmt: skip
        done("a: E1 real-time factor on each path")
    if "b" in parts:
        peer = bench_peer(1.0 if quick else 5.0, max(1, min(repeats, 2)))
        det["b_peer"] = peer
        fig(
            "b_peer_rtf",
            peer["real_time_factor"],
            "simulated s / wall s",
            f"{peer['simulated_s']:g} s, python-control nlsys interconnection, "
            f"CPU-time RTF {peer['real_time_factor_cpu']:.2f}",
        )
        if "a" in parts:
            for name, r in det["a_e1"].items():
                fig(
                    f"a_over_b_{name}",
                    r["real_time_factor"] / peer["real_time_factor"],
                    "ratio",
                    "real-time factors",
                )
            fig(
                "a_over_b",
                figs["a_e1_real_time_factor"]["value"] / peer["real_time_factor"],
                "ratio",
                "fastest path over the peer",
            )
            fig(
                "kernel_over_peer",
                figs["kernel_rtf"]["value"] / peer["real_time_factor"],
                "ratio",
                "kernel_rtf / b_peer_rtf, the same run",
            )
        done("b: python-control peer")
    if "c" in parts:
        if quick:
            sweep = identification_sweep(
                (20.0, 50.0, 100.0),
                [2.0, 8.0, 30.0],
                workers=workers,
                settle_time_s=0.5,
                min_measure_time_s=0.5,
            )
        else:
            sweep = identification_sweep(workers=workers)
        det["c_sweep"] = sweep
        fig(
            "c_sweep_wall_s",
            sweep["wall_s"],
            "wall s",
            f"{sweep['points']} points, {sweep['simulated_copy_s']:.0f} simulated copy-s, "
            f"{workers} workers, {len(sweep['jobs'])} jobs, {sweep['jobs_cpu_s']:.0f} CPU-s "
            f"in the workers (planned makespan {sweep['planned_cpu_makespan_s']:.0f} CPU-s)",
        )
        ksweep = bench_kernel_sweep(workers, quick)
        det["c_kernel_sweep"] = ksweep
        fig(
            "kernel_sweep_wall_s",
            ksweep["wall_s"],
            "wall s",
            f"identify_prototype on the kernel, {ksweep['points']} points, "
            f"{ksweep['simulated_copy_s']:.0f} simulated copy-s, {workers} workers, no cache",
        )
        done("c: identification sweep")
    if "d" in parts:
        n, d = (8, 1.0) if quick else (200, 10.0)
        batch = bench_batch(n, d, workers, repeats=max(1, min(repeats, 2)))
        det["d_batch"] = batch
        fig(
            "d_batch_copy_s_per_wall_s",
            batch["copy_s_per_wall_s"],
            "simulated copy-s / wall s",
            f"{n} perturbed E1 copies x {d:g} s, {workers} "
            f"workers, best of {len(batch['walls_s'])}, spread {batch['spread']:.0%}; "
            f"{batch['copy_s_per_worker_cpu_s']:.0f} per worker-CPU second (idle-machine rate)",
        )
        kbatch = bench_kernel_batch(n, d, workers, repeats=max(1, min(repeats, 2)))
        det["d_kernel_batch"] = kbatch
        fig(
            "kernel_batch_copy_s_per_wall_s",
            kbatch["copy_s_per_wall_s"],
            "simulated copy-s / wall s",
            f"{n} perturbed E1 copies x {d:g} s on the kernel, {workers} workers, best of "
            f"{len(kbatch['walls_s'])}, spread {kbatch['spread']:.0%}; "
            f"{kbatch['copy_s_per_worker_cpu_s']:.0f} per worker-CPU second (idle-machine rate)",
        )
        n_camp, d_camp = (100, 1.0) if quick else (10000, 10.0)
        camp = bench_campaign(n_camp, d_camp, workers)
        det["d_campaign"] = camp
        fig(
            "campaign_10000_wall_s" if not quick else "campaign_quick_wall_s",
            camp["wall_s"],
            "wall s",
            f"{n_camp} sampled prototypes x {d_camp:g} s on E1 with load-cell noise, "
            f"{workers} workers, paths {camp['paths']}, {camp['falls']} falls; the workers' "
            f"CPU time per worker {camp['idle_machine_wall_s']:.0f} s (idle-machine wall)",
        )
        done("d: batched perturbed copies")
    if "e" in parts and not quick:
        rep = bench_reproduce()
        det["e_reproduce"] = rep
        steps = reproduce_shares(rep)
        fig(
            "e_reproduce_wall_s",
            rep["best_wall_s"],
            "wall s",
            f"biped-zmp reproduce --out DIR --quiet, fresh process, empty numba cache; {steps}",
        )
        done("e: reproduce in a fresh process")
    if "f" in parts:
        cli = bench_cli(1 if quick else 3)
        det["f_cli"] = cli
        fig(
            "cli_help_wall_s",
            cli["help_wall_s"],
            "wall s",
            f"python -m biped_zmp --help, fresh process; --version {cli['version_wall_s']:.2f} "
            f"s, scenarios {cli['scenarios_wall_s']:.2f} s, simulate --help "
            f"{cli['simulate_help_wall_s']:.2f} s",
        )
        for backend in ("drake", "kernel"):
            fig(
                f"simulate_first_line_s_{backend}",
                cli[f"simulate_first_line_s_{backend}"],
                "wall s",
                f"simulate E1 --backend {backend}, fresh process, to its first progress line",
            )
        done("f: the command line's latency")
    report["load_end"] = load_average()
    if isinstance(progress, Progress):
        progress.close()  # end the bar's line before the table
    if print_table:
        print(format_table(report))
    if out is not None:
        write_json(out, report)
    return report


def format_table(report: dict) -> str:
    """The figures of :func:`run_benchmarks` as a plain-text table, then the machine."""
    lines = [f"{'figure':34s} {'value':>10s}  {'unit':26s} {'target':>9s}  verdict"]
    for key, f in report["figures"].items():
        lines.append(
            f"{key:34s} {f['value']:10.3g}  {f['unit']:26s} {f.get('target', ''):>9s}"
            f"  {f.get('verdict', '')}"
        )
    m = report["machine"]
    lines.append(
        f"machine: {m['cores']} cores, python {m['python']}, numpy {m['numpy']}, "
        f"drake {m['drake']}, control {m['control']}; load {report['load_start']} -> "
        f"{report.get('load_end')}"
    )
    return "\n".join(lines)
