"""Benchmarks: how fast the cascade simulates, on every path it has.

:func:`run_benchmarks` measures, prints a table and writes ``bench.json``:

a. the E1 closed loop on the reference Drake diagram, its C++ variant, the scalar batch
   path and the compiled kernel (real-time factors; the kernel's compile time, cold and
   warm);
b. the same loop as a python-control ``nlsys`` interconnection
   (:mod:`biped_zmp.bench.peer_python_control`) and the ratios a/b and kernel/b;
c. the identification sweep on the batch path, planned over the worker processes, and the
   sweep of :func:`biped_zmp.sysid.sine_sweep.identify_prototype` on the kernel;
d. 200 perturbed closed-loop E1 runs with :func:`biped_zmp.simulation.batch.simulate_batch`
   on the batch path and on the kernel, and a 10,000-sample campaign on the kernel;
e. ``biped-zmp reproduce`` end to end in a fresh process, numba's cache empty;
f. the command line: ``--help`` and the light commands, the first line of ``simulate``.

What each measures, the targets and where the time goes: ``docs/speed.md``.
"""

from __future__ import annotations

import dataclasses
import io
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import control
import numpy as np

from biped_zmp.bench.peer_python_control import e1_config, run_peer
from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.experiments.campaign import CampaignSpec, read_results, run_campaign
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.batch import BatchCascade, simulate_batch
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
from biped_zmp.simulation.kernel import (
    compile_kernel,
    kernel_benchmark,
    simulate_kernel,
)
from biped_zmp.sysid.identification import (
    SineExperimentConfig,
    extract_harmonic,
    identify_prototype,
    measurement_window,
)

__all__ = [
    "VECTOR_STEP_S",
    "VECTOR_COPY_S",
    "SCALAR_COPY_S",
    "e1_config",
    "machine_info",
    "load_average",
    "timed",
    "bench_e1",
    "bench_peer",
    "sweep_windows",
    "plan_sweep",
    "identification_sweep",
    "perturbed_configs",
    "bench_batch",
    "bench_kernel_e1",
    "kernel_first_call_s",
    "bench_kernel_compile",
    "bench_kernel_sweep",
    "bench_kernel_batch",
    "bench_campaign",
    "profile_e1",
]


#: Per-step CPU costs used to plan the sweep (measured on the 2-core machine, loaded): a
#: vectorised batch step costs about VECTOR_STEP_S + VECTOR_COPY_S per copy, a copy stepped
#: in floats about SCALAR_COPY_S.
VECTOR_STEP_S = 0.75e-3
VECTOR_COPY_S = 4e-6
SCALAR_COPY_S = 80e-6


def machine_info() -> dict:
    """Cores, Python and library versions, platform: recorded with every timing."""
    try:
        drake_version = version("drake")
    except PackageNotFoundError:  # pragma: no cover - pydrake built from source
        drake_version = "unknown"
    return {
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "drake": drake_version,
        "control": control.__version__,
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
    }


def load_average() -> list:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:  # pragma: no cover
        return []


def timed(fn, repeats: int = 3) -> dict:
    """Run ``fn()`` ``repeats`` times: best / worst wall seconds, spread, CPU seconds of this
    process (children excluded), load averages; ``value`` is the last return value."""
    walls, cpus, value = [], [], None
    load_before = load_average()
    for _ in range(max(1, int(repeats))):
        t0, c0 = time.perf_counter(), time.process_time()
        value = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    best = min(walls)
    return {
        "best_wall_s": best,
        "worst_wall_s": max(walls),
        "walls_s": walls,
        "spread": (max(walls) - best) / best,
        "best_cpu_s": min(cpus),
        "load_before": load_before,
        "load_after": load_average(),
        "value": value,
    }


# ----------------------------------------------------------------------------- (a), (b)
def bench_e1(duration_s: float = 20.0, repeats: int = 3) -> dict:
    """(a): the E1 closed loop on the reference Drake diagram, the C++ variant and the
    scalar batch path; real-time factors from the best wall time (and from CPU time)."""
    from biped_zmp.simulation.cxx import build_cascade_diagram_cxx  # C++ variant: compiles

    config = e1_config()
    paths = {
        "drake_reference": build_cascade_diagram(config).simulate,
        "drake_cxx": build_cascade_diagram_cxx(config).simulate,
        "batch_scalar": lambda d: BatchCascade([config]).simulate(d, mode="scalar"),
    }
    results = {}
    for name, run in paths.items():
        r = timed(lambda run=run: run(duration_s), repeats)
        log = r.pop("value")
        zmp = log["zmp"][0] if log["zmp"].ndim == 2 else log["zmp"][0, 0]
        results[name] = dict(
            r,
            simulated_s=duration_s,
            real_time_factor=duration_s / r["best_wall_s"],
            real_time_factor_cpu=duration_s / r["best_cpu_s"],
            final_zmp=float(zmp[-1]),
        )
    return results


def bench_peer(duration_s: float = 5.0, repeats: int = 2) -> dict:
    """(b): the python-control peer of the E1 loop (:func:`run_peer`)."""
    r = timed(lambda: run_peer(duration_s), repeats)
    t, zmp, _ = r.pop("value")
    return dict(
        r,
        simulated_s=duration_s,
        real_time_factor=duration_s / r["best_wall_s"],
        real_time_factor_cpu=duration_s / r["best_cpu_s"],
        final_zmp=float(zmp[-1]),
    )


# ---------------------------------------------------------------------------------- (c)
def _harmonic(t, y, w, t_start, n_periods):
    """Complex amplitude at ``w`` and the fundamental fraction (:func:`extract_harmonic`)."""
    fit = extract_harmonic(t, y, w, t_start=t_start, n_periods=n_periods)
    return fit.phasor, fit.fundamental_fraction


def sweep_windows(frequencies, settle_time_s: float = 4.0, min_measure_time_s: float = 4.0):
    """(t_start, n_periods, t_end) per frequency: after ``settle_time_s``, a whole number of
    periods covering at least ``min_measure_time_s`` (identification.measurement_window's
    rule)."""
    out = []
    for w in frequencies:
        period = 2 * math.pi / w
        n = max(1, int(math.ceil(min_measure_time_s / period - 1e-9)))
        out.append((settle_time_s, n, settle_time_s + n * period))
    return out


def plan_sweep(points, workers: int, sample_period_s: float = 0.9e-3):
    """Split sweep points ``(amplitude, frequency, duration)`` into jobs.

    The longest points run in floats, one frequency (all its amplitudes) per job, each for
    its own duration; the rest run as one or two vectorised batches to the longest duration
    among them.  Every split of the points sorted by duration is costed with
    :data:`VECTOR_STEP_S`, :data:`VECTOR_COPY_S`, :data:`SCALAR_COPY_S` and the jobs
    assigned longest first to ``workers``; the plan with the shortest makespan wins.
    Returns ``(jobs, makespan_estimate_s)``, each job ``(mode, [point indices], duration)``.
    """
    order = sorted(range(len(points)), key=lambda i: -points[i][2])

    def steps(d):
        return d / sample_period_s

    def vector_job(idx):
        d = max(points[i][2] for i in idx)
        return ("vectorized", idx, d, steps(d) * (VECTOR_STEP_S + VECTOR_COPY_S * len(idx)))

    best = None
    for split in range(len(order) + 1):
        scalar_idx, rest = order[:split], order[split:]
        jobs = []
        by_freq = {}
        for i in scalar_idx:
            by_freq.setdefault(points[i][1], []).append(i)
        for idx in by_freq.values():
            d = max(points[i][2] for i in idx)
            jobs.append(("scalar", idx, d, steps(d) * SCALAR_COPY_S * len(idx)))
        variants = [[]]
        if rest:
            variants = [[vector_job(rest)]]
            for cut in range(1, len(rest)):
                variants.append([vector_job(rest[:cut]), vector_job(rest[cut:])])
        for extra in variants:
            all_jobs = sorted(jobs + extra, key=lambda j: -j[3])
            loads = [0.0] * max(1, workers)
            for job in all_jobs:
                k = loads.index(min(loads))
                loads[k] += job[3]
            makespan = max(loads)
            if best is None or makespan < best[1]:
                best = (all_jobs, makespan)
    jobs, makespan = best
    return [(mode, idx, d) for mode, idx, d, _ in jobs], makespan


def _sweep_job(args):
    mode, amps, freqs, duration, windows, sample_period_s = args
    t0, c0 = time.perf_counter(), time.process_time()
    # At least 100 log samples per period of the fastest excitation, at most 10 steps apart.
    every = int(min(10, max(1, math.floor(2 * math.pi / max(freqs) / (100 * sample_period_s)))))
    configs = [CascadeConfig(closed_loop=False, log_period_s=every * sample_period_s) for _ in amps]
    # Run past the window's end by two log samples so that the last period is complete.
    duration = duration + 2 * every * sample_period_s
    log = BatchCascade(configs, trunk_excitation=(amps, freqs)).simulate(
        duration, mode=mode, log_signals=("zmp", "trunk_motor_reference", "state")
    )
    out = []
    for i, (a, w) in enumerate(zip(amps, freqs)):
        t_start, n, _ = windows[i]
        r, _ = _harmonic(log.t, log["trunk_motor_reference"][i, 0], w, t_start, n)
        g, _ = _harmonic(log.t, log["state"][i, 1], w, t_start, n)
        z, frac = _harmonic(log.t, log["zmp"][i, 0], w, t_start, n)
        out.append(
            {
                "amplitude_motor_rad": a,
                "frequency_rad_s": w,
                "g_ref": _cpx(z / r),
                "g_motor": _cpx(z / g),
                "servo": _cpx(g / r),
                "zmp_fundamental_fraction": frac,
            }
        )
    return out, {
        "mode": mode,
        "copies": len(amps),
        "duration_s": duration,
        "frequencies_rad_s": sorted(set(freqs)),
        "wall_s": time.perf_counter() - t0,
        "cpu_s": time.process_time() - c0,
    }


def _cpx(z: complex) -> list:
    return [float(z.real), float(z.imag)]


def identification_sweep(
    amplitudes=(20.0, 50.0, 100.0),
    frequencies=None,
    *,
    workers: int = 2,
    settle_time_s: float = 4.0,
    min_measure_time_s: float = 4.0,
    executor=None,
) -> dict:
    """(c): the sinusoidal identification sweep on the batch path.

    Every (amplitude, frequency) is one copy of the open-loop cascade
    (``CascadeConfig(closed_loop=False)``, trunk set point ``centre + A sin(w t)`` through
    ``BatchCascade(trunk_excitation=...)``) simulated for ``settle_time_s`` plus a whole
    number of periods covering ``min_measure_time_s``; :func:`plan_sweep` groups the copies
    into jobs (long, low frequencies in floats, the rest vectorised) run on ``workers``
    processes.  Returns the complex responses ``g_ref`` (ZMP per trunk set point),
    ``g_motor`` (per measured trunk motor angle), ``servo``, and the timing.
    """
    T = SlidingModeGains().sample_period_s
    if frequencies is None:
        frequencies = np.logspace(-1.0, math.log10(30.0), 20)
    frequencies = [float(w) for w in frequencies]
    amplitudes = [float(a) for a in amplitudes]
    windows = sweep_windows(frequencies, settle_time_s, min_measure_time_s)
    points = [(a, w, windows[j][2]) for j, w in enumerate(frequencies) for a in amplitudes]
    point_window = [windows[j] for j, _ in enumerate(frequencies) for _ in amplitudes]
    t0 = time.perf_counter()
    jobs, estimate = plan_sweep(points, workers, T)
    args = [
        (
            mode,
            [points[i][0] for i in idx],
            [points[i][1] for i in idx],
            d,
            [point_window[i] for i in idx],
            T,
        )
        for mode, idx, d in jobs
    ]
    if workers <= 1 and executor is None:
        results = [_sweep_job(a) for a in args]
    elif executor is not None:
        results = list(executor.map(_sweep_job, args))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            results = list(pool.map(_sweep_job, args))
    wall = time.perf_counter() - t0
    rows = sorted(
        (row for res, _ in results for row in res),
        key=lambda r: (r["frequency_rad_s"], r["amplitude_motor_rad"]),
    )
    return {
        "wall_s": wall,
        "points": len(points),
        "workers": workers,
        "planned_cpu_makespan_s": estimate,
        "jobs_cpu_s": float(sum(info["cpu_s"] for _, info in results)),
        "simulated_copy_s": float(sum(p[2] for p in points)),
        "jobs": [info for _, info in results],
        "rows": rows,
    }


# ---------------------------------------------------------------------------------- (d)
def perturbed_configs(n: int = 200, seed: int = 0, spread: float = 0.10):
    """E1 configs whose trunk mass, leg inertia and motor friction are scaled by independent
    uniform factors in [1 - spread, 1 + spread] (seeded)."""
    rng = np.random.default_rng(seed)
    base = PrototypeParams()
    configs = []
    for _ in range(n):
        f_mass, f_inertia, f_friction = 1.0 + spread * rng.uniform(-1.0, 1.0, 3)
        motor = lambda m, f=f_friction: dataclasses.replace(  # noqa: E731
            m, viscous_friction_N_m_s_per_rad=m.viscous_friction_N_m_s_per_rad * f
        )
        p = dataclasses.replace(
            base,
            trunk=dataclasses.replace(base.trunk, mass_kg=base.trunk.mass_kg * f_mass),
            leg=dataclasses.replace(
                base.leg, inertia_about_com_kg_m2=(base.leg.inertia_about_com_kg_m2 * f_inertia)
            ),
            ankle_motor=motor(base.ankle_motor),
            trunk_motor=motor(base.trunk_motor),
        )
        configs.append(e1_config(prototype=p))
    return configs


def _children_cpu_s() -> float:
    """CPU seconds of this process's terminated children (the pool workers)."""
    import resource  # POSIX only: loaded where it is used

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def bench_batch(
    n: int = 200, duration_s: float = 10.0, workers: int = 2, seed: int = 0, repeats: int = 2
) -> dict:
    """(d): ``simulate_batch`` of :func:`perturbed_configs` on ``workers`` processes.

    Besides the wall-clock rate, ``copy_s_per_worker_cpu_s`` divides the simulated copy-time
    by the workers' CPU seconds per worker: the rate an otherwise idle machine would give."""
    configs = perturbed_configs(n, seed)
    cpu = []

    def run():
        c0 = _children_cpu_s()
        log = simulate_batch(
            configs, duration_s, workers=workers, log_signals=("zmp", "state"), backend="batch"
        )
        cpu.append(_children_cpu_s() - c0)
        return log

    r = timed(run, repeats)
    log = r.pop("value")
    final = log["zmp"][:, 0, -1]
    per_worker = min(cpu) / max(1, workers) if workers > 1 else r["best_cpu_s"]
    return dict(
        r,
        copies=n,
        simulated_s=duration_s,
        workers=workers,
        copy_s_per_wall_s=n * duration_s / r["best_wall_s"],
        workers_cpu_s=cpu,
        copy_s_per_worker_cpu_s=n * duration_s / per_worker,
        final_zmp_mean=float(np.mean(final)),
        final_zmp_max_abs=float(np.abs(final).max()),
    )


# ------------------------------------------------------------------------- the kernel
def bench_kernel_e1(duration_s: float = 20.0, repeats: int = 3) -> dict:
    """(a): the E1 closed loop on the compiled kernel, one core, warm: the whole
    :func:`~biped_zmp.simulation.kernel.simulate_kernel` call (the Python set-up included)
    and the compiled loop alone."""
    config = e1_config()
    simulate_kernel(config, 0.01)  # compiled or loaded: the cost is reported apart
    r = timed(lambda: simulate_kernel(config, duration_s), repeats)
    log = r.pop("value")
    loop = kernel_benchmark(duration_s, cold=False)
    return dict(
        r,
        simulated_s=duration_s,
        real_time_factor=duration_s / r["best_wall_s"],
        real_time_factor_cpu=duration_s / r["best_cpu_s"],
        loop_real_time_factor=loop["real_time_factor"],
        us_per_sample=loop["us_per_sample"],
        completed=log.outcome.completed,
        final_zmp=float(log.zmp[-1]),
    )


def kernel_first_call_s(cache_dir=None) -> float:
    """Seconds of the kernel's first call in a fresh process whose numba cache is
    ``cache_dir`` (None: this process's) (the imports excluded): a compile when it is
    empty, a load when warm."""
    script = (
        "import time\n"
        "from biped_zmp.simulation import kernel as k\n"
        "t0 = time.perf_counter()\n"
        "k.compile_kernel()\n"
        "print(time.perf_counter() - t0)\n"
    )
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, check=True, capture_output=True, text=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def bench_kernel_compile(cold: bool = True) -> dict:
    """(a): the kernel's compile in a fresh process with an empty numba cache (cold), then
    its load from that cache in another fresh process (warm); without ``cold`` only the load
    from this process's cache (which :func:`bench_kernel_e1` has filled)."""
    if not cold:
        return {"cold_s": None, "warm_s": kernel_first_call_s()}
    with tempfile.TemporaryDirectory() as cache:
        cold_s = kernel_first_call_s(cache)
        warm_s = kernel_first_call_s(cache)
    return {"cold_s": cold_s, "warm_s": warm_s}


def bench_kernel_sweep(workers: int = 2, quick: bool = False) -> dict:
    """(c): :func:`~biped_zmp.sysid.sine_sweep.identify_prototype` on the kernel, no cache:
    3 amplitudes x 20 frequencies (``quick``: 3 x 3 at 2-30 rad/s, 0.5 s settling)."""
    if quick:
        config = SineExperimentConfig(
            frequencies_rad_s=(2.0, 8.0, 30.0), settle_time_s=0.5, min_measure_time_s=0.5
        )
    else:
        config = SineExperimentConfig()
    compile_kernel()
    t0 = time.perf_counter()
    res = identify_prototype(config, max_workers=workers)
    wall = time.perf_counter() - t0
    simulated = sum(
        measurement_window(w, config)[2] for _ in config.amplitudes_motor_rad for w in res.omega
    )
    return {
        "wall_s": wall,
        "points": len(res.points),
        "workers": workers,
        "simulated_copy_s": float(simulated),
        "points_wall_s": float(res.wall_s.sum()),
        "integration": config.integration,
    }


def bench_kernel_batch(
    n: int = 200, duration_s: float = 10.0, workers: int = 2, seed: int = 0, repeats: int = 2
) -> dict:
    """(d): ``simulate_batch(backend="kernel")`` of :func:`perturbed_configs`: one compiled
    call over the copies on ``workers`` threads in this process (the set-up included)."""
    configs = perturbed_configs(n, seed)
    compile_kernel()
    simulate_batch(configs[:2], 0.01, workers=workers, backend="kernel")  # compiled or loaded
    cpu = []

    def run():
        log = simulate_batch(
            configs, duration_s, workers=workers, backend="kernel", log_signals=("zmp", "state")
        )
        return log

    r = timed(run, repeats)
    log = r.pop("value")
    final = log["zmp"][:, 0, -1]
    # This process's CPU time holds every thread's: shared over the threads.
    cpu = r["best_cpu_s"]
    per_worker = cpu / max(1, workers)
    return dict(
        r,
        copies=n,
        simulated_s=duration_s,
        workers=workers,
        copy_s_per_wall_s=n * duration_s / r["best_wall_s"],
        workers_cpu_s=cpu,
        copy_s_per_worker_cpu_s=n * duration_s / per_worker,
        completed=sum(o.completed for o in log.outcomes),
        final_zmp_mean=float(np.mean(final)),
    )


def bench_campaign(n_samples: int = 10000, duration_s: float = 10.0, workers: int = 2) -> dict:
    """(d): a campaign of ``n_samples`` sampled prototypes on E1 (load-cell noise included)
    for ``duration_s`` each on the kernel, ``workers`` local processes, from an empty results
    file to its last line (``run_campaign``; the summary not included).  Beside the wall
    time: the workers' and this process's CPU time (its compiles, its writing) and the wall
    time to the first task's records."""
    spec = CampaignSpec(scenarios=("E1",), n_samples=n_samples, duration_s=duration_s)
    first = []

    def progress(done, total, records):
        if not first:
            first.append(time.perf_counter())

    with tempfile.TemporaryDirectory() as out:
        t0, c0, p0 = time.perf_counter(), _children_cpu_s(), time.process_time()
        info = run_campaign(
            spec, Path(out) / "results.jsonl", max_workers=workers, progress=progress
        )
        wall = time.perf_counter() - t0
        own_cpu = time.process_time() - p0
        cpu = _children_cpu_s() - c0 if workers > 1 else own_cpu
        _, runs = read_results(Path(out) / "results.jsonl")
    return {
        "wall_s": wall,
        "workers_cpu_s": cpu,
        "parent_cpu_s": own_cpu if workers > 1 else 0.0,
        "first_records_s": first[0] - t0,
        # The wall time an otherwise idle machine would give: the workers' CPU time shared.
        "idle_machine_wall_s": cpu / max(1, workers),
        "samples": n_samples,
        "simulated_s": duration_s,
        "workers": workers,
        "runs": info["n_done"],
        "paths": sorted({r["path"] for r in runs.values()}),
        "falls": sum(bool(r["metrics"].get("fell")) for r in runs.values()),
        "copy_s_per_wall_s": n_samples * duration_s / wall,
    }


# ------------------------------------------------------------------------------- profile
def profile_e1(duration_s: float = 2.0, top: int = 25, which: str = "drake_reference") -> str:
    """cProfile of one E1 run (``drake_reference``, ``drake_cxx`` or ``batch_scalar``),
    sorted by internal time: where the time goes."""
    import cProfile  # profiling only
    import pstats

    from biped_zmp.simulation.cxx import build_cascade_diagram_cxx  # C++ variant: compiles

    config = e1_config()
    if which == "drake_reference":
        run = build_cascade_diagram(config).simulate
    elif which == "drake_cxx":
        run = build_cascade_diagram_cxx(config).simulate
    else:
        run = lambda d: BatchCascade([config]).simulate(d, mode="scalar")  # noqa: E731
    prof = cProfile.Profile()
    prof.enable()
    run(duration_s)
    prof.disable()
    buf = io.StringIO()
    pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(top)
    return buf.getvalue()
