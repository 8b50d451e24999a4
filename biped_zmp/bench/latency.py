"""How long the command line takes to answer, each in a fresh process: ``--help`` (and the
light commands), the first progress line of a first ``simulate``, and ``reproduce`` end to
end with an empty numba cache (its compile included), with the share of each step."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = [
    "cli_wall_s",
    "first_progress_s",
    "bench_cli",
    "bench_reproduce",
    "reproduce_shares",
]


def _env(**extra) -> dict:
    return dict(os.environ, MPLBACKEND="Agg", **extra)


def cli_wall_s(argv, repeats: int = 3) -> float:
    """Best wall seconds of ``python -m biped_zmp ARGV`` in a fresh process (the
    interpreter's start included, as a user sees it)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "biped_zmp", *argv],
            check=True,
            capture_output=True,
            env=_env(),
        )
        best = min(best, time.perf_counter() - t0)
    return best


def first_progress_s(argv) -> tuple[float, str]:
    """Seconds from starting ``python -m biped_zmp ARGV`` to its first line on stdout, and
    that line (the process is then stopped)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-u", "-m", "biped_zmp", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=_env(),
    )
    try:
        line = proc.stdout.readline()
        return time.perf_counter() - t0, line.strip()
    finally:
        proc.kill()
        proc.wait()


def bench_cli(repeats: int = 3) -> dict:
    """``--help``, ``--version``, ``scenarios`` and ``simulate --help`` wall seconds, and the
    first progress line of ``simulate E1`` on each backend (an empty output directory)."""
    out = {
        "help_wall_s": cli_wall_s(["--help"], repeats),
        "version_wall_s": cli_wall_s(["--version"], repeats),
        "scenarios_wall_s": cli_wall_s(["scenarios"], repeats),
        "simulate_help_wall_s": cli_wall_s(["simulate", "--help"], repeats),
    }
    for backend in ("drake", "kernel"):
        with tempfile.TemporaryDirectory() as tmp:
            argv = ["simulate", "E1", "--backend", backend, "--out", str(Path(tmp) / "e1")]
            out[f"simulate_first_line_s_{backend}"], out[f"simulate_first_line_{backend}"] = (
                first_progress_s(argv)
            )
    return out


def bench_reproduce(repeats: int = 1, *, cold_numba_cache: bool = True) -> dict:
    """``python -m biped_zmp reproduce --out DIR --quiet`` as a fresh process, with an empty
    numba cache (every compiled function compiled in the run); each step's share from the
    run's own ``metrics.json`` (``timing_s``)."""
    walls, steps = [], {}
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out, tempfile.TemporaryDirectory() as cache:
            env = _env(**({"NUMBA_CACHE_DIR": cache} if cold_numba_cache else {}))
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "biped_zmp", "reproduce", "--out", out, "--quiet"],
                check=True,
                env=env,
            )
            walls.append(time.perf_counter() - t0)
            metrics = json.loads((Path(out) / "metrics.json").read_text())
            steps = metrics.get("timing_s") or {}
            cpu = metrics.get("timing_cpu_s") or {}
            background = metrics.get("timing_background_s") or {}
            compile_s = metrics.get("timing_compile_s")
            outputs = sorted(p.name for p in Path(out).iterdir())
    return {
        "best_wall_s": min(walls),
        "walls_s": walls,
        "cold_numba_cache": cold_numba_cache,
        "steps_s": steps,
        "steps_cpu_s": cpu,
        "background_s": background,
        "compile_s": compile_s,
        "outputs": outputs,
    }


def reproduce_shares(rep: dict) -> str:
    """Each step's wall seconds and share of the main process's wall time, its CPU seconds,
    the background lane's tasks and numba's compile time, from :func:`bench_reproduce`."""
    steps = {k: v for k, v in (rep.get("steps_s") or {}).items() if k != "total"}
    cpu = rep.get("steps_cpu_s") or {}
    total = sum(steps.values()) or float("nan")
    parts = [
        f"{k} {v:.0f} s ({100 * v / total:.0f} %" + (f", CPU {cpu[k]:.0f} s)" if k in cpu else ")")
        for k, v in steps.items()
    ]
    text = ", ".join(parts)
    background = rep.get("background_s") or {}
    if background:
        text += "; in the second process: " + ", ".join(
            f"{k} {v.get('wall_s', float('nan')):.0f} s (CPU {v.get('cpu_s', float('nan')):.0f} s)"
            for k, v in background.items()
        )
    if rep.get("compile_s") is not None:
        text += f"; numba compiling {rep['compile_s']:.0f} s of it in the main process" + (
            " (the single-support loop's compile is the second process's task above)"
            if "single-support compile" in background
            else ""
        )
    return text
