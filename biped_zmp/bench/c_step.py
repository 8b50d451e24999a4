"""The generated controller's cost: ``bzc_step`` in nanoseconds, double and float32, beside the
kernel's per-sample time.

A small C driver replays sensor frames of an E1 closed loop (the kernel's plant through the
module) and times blocks of calls with ``clock_gettime``; the figure is the median over the
blocks of the time per call.  ``docs/embedded.md`` has the readings.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import numpy as np

from biped_zmp.embedded.build import C_FLAGS, compiler, run_compiler
from biped_zmp.embedded.check import in_process_controller, module_stepper, scenario_case
from biped_zmp.embedded.codegen import generate_module, write_module
from biped_zmp.embedded.numbers import controller_numbers
from biped_zmp.embedded.plant_side import PlantSide, run_in_loop
from biped_zmp.experiments.scenarios import scenario_to_config
from biped_zmp.simulation.kernel import kernel_benchmark
from biped_zmp.util.validation import check_positive

__all__ = ["DRIVER_SOURCE", "bench_c_step"]

DRIVER_SOURCE = r"""/* Times bzc_step: BLOCKS blocks of BLOCK calls over recorded frames. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "biped_zmp_controller.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return 1e9 * (double)ts.tv_sec + (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    FILE *f;
    long n, i, b, blocks, block;
    double *raw, *per_call, sink = 0.0;
    bzc_inputs *in;
    bzc_state s;
    bzc_outputs out;
    if (argc != 4) return 2;
    blocks = atol(argv[2]);
    block = atol(argv[3]);
    f = fopen(argv[1], "rb");
    if (!f) return 1;
    fseek(f, 0, SEEK_END);
    n = ftell(f) / (long)(10 * sizeof(double));
    fseek(f, 0, SEEK_SET);
    raw = (double *)malloc((size_t)n * 10 * sizeof(double));
    in = (bzc_inputs *)malloc((size_t)n * sizeof(bzc_inputs));
    per_call = (double *)malloc((size_t)blocks * sizeof(double));
    if (fread(raw, sizeof(double), (size_t)n * 10, f) != (size_t)n * 10) return 1;
    fclose(f);
    for (i = 0; i < n; ++i) {
        const double *r = raw + 10 * i;
        in[i].cell_force_N[0] = (bzc_real)r[0]; in[i].cell_force_N[1] = (bzc_real)r[1];
        in[i].motor_rad[0] = (bzc_real)r[2]; in[i].motor_rad[1] = (bzc_real)r[3];
        in[i].motor_rad_per_s[0] = (bzc_real)r[4]; in[i].motor_rad_per_s[1] = (bzc_real)r[5];
        in[i].ankle_reference[0] = (bzc_real)r[6]; in[i].ankle_reference[1] = (bzc_real)r[7];
        in[i].ankle_reference[2] = (bzc_real)r[8]; in[i].zmp_reference = (bzc_real)r[9];
    }
    bzc_init(&s);
    bzc_reset(&s, in[0].motor_rad[1], in[0].cell_force_N);
    for (b = 0; b < blocks; ++b) {
        double t0 = now_ns();
        for (i = 0; i < block; ++i) {
            bzc_step(&s, &in[(b * block + i) % n], &out);
            sink += (double)out.motor_voltage_V[0];
        }
        per_call[b] = (now_ns() - t0) / (double)block;
        if (((b + 1) * block) % n == 0) bzc_reset(&s, in[0].motor_rad[1], in[0].cell_force_N);
    }
    qsort(per_call, (size_t)blocks, sizeof(double), cmp);
    printf("%.6f %.6f %.6f %.17g\n", per_call[blocks / 2], per_call[0], per_call[blocks - 1], sink);
    return 0;
}
"""


def _frames(duration_s: float) -> np.ndarray:
    """(samples, 10) sensor inputs of an E1 closed loop (1 kg at the front from 1 s)."""
    case = scenario_case("e1_load_steps", "m1_front", duration_s)
    config = scenario_to_config(case)
    ctl, _ = in_process_controller(config)
    plant = PlantSide(config)
    ctl.reset(plant.initial_trunk_motor_rad, plant.initial_cells_N)
    run = run_in_loop(config, duration_s, module_stepper(ctl), plant=plant)
    return np.ascontiguousarray(run.frames[1:11].T)


def bench_c_step(calls: int = 1_000_000, block: int = 1000, frames_s: float = 6.0) -> dict:
    """``bzc_step`` of the eq. 16 module [ns per call], double and float32 (``-O2``, no
    fast-math), the median over ``calls / block`` blocks, with the kernel's per-sample time of
    a 20 s E1 run (plant, sensor filter and controller in one compiled loop)."""
    check_positive("calls", calls)
    frames = _frames(frames_s)
    config = scenario_to_config(scenario_case("e1_load_steps", "m1_front", frames_s))
    numbers = controller_numbers(config, "eq16, E1")
    out = {"calls": int(calls), "block": int(block), "frames": int(frames.shape[0])}
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "frames.bin"
        frames.astype("<f8").tofile(data)
        for name, f32 in (("double", False), ("float32", True)):
            build = Path(tmp) / name
            write_module(generate_module(numbers, float32=f32), build)
            (build / "bench.c").write_text(DRIVER_SOURCE)
            exe = build / "bench"
            run_compiler([compiler("cc"), *C_FLAGS, "-O2", str(build / "bench.c"),
                          str(build / "biped_zmp_controller.c"), "-o", str(exe), "-lm"])  # fmt: skip
            done = subprocess.run(
                [str(exe), str(data), str(calls // block), str(block)],
                capture_output=True, text=True, check=True,
            )  # fmt: skip
            median, best, worst, _ = (float(v) for v in done.stdout.split())
            out[f"c_step_ns_{name}"] = median
            out[f"c_step_ns_{name}_min"] = best
            out[f"c_step_ns_{name}_max_block"] = worst
    kern = kernel_benchmark(20.0, cold=False)
    out["kernel_ns_per_sample"] = 1e3 * kern["us_per_sample"]
    return out
