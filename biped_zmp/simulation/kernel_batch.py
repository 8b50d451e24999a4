"""Many copies of the compiled loop in one compiled call: the copies' arguments as typed
lists (a structure of arrays over the copies), ``numba.prange`` over them on the machine's
threads, each copy's log a slab of one array.  A copy runs wholly on one thread, seeded by
its own config, so its log is the same bits as :func:`~biped_zmp.simulation.kernel.run_kernel`
gives it alone, whatever the thread count."""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange
from numba.typed import List

from biped_zmp.simulation.kernel_log import KERNEL_SIGNALS, LOG_COLUMNS, KernelLog, run_outcome
from biped_zmp.simulation.kernel_loop import run_loop
from biped_zmp.util.validation import check_number, check_positive, fail

__all__ = ["run_copies", "excitation_tuple", "run_into", "run_kernels"]

# The arguments of run_loop that differ per copy, in its order (duration and log shared).
_PER_COPY = (
    "P", "S", "G", "E", "O", "n_reg", "loop", "profiles", "spline", "loads",
    "ankle", "excite", "faults", "fault_noise", "X0", "trunk0", "active0",
)  # fmt: skip
_AFTER = ("noise_std", "seed", "tipping", "guard")


@numba.njit(parallel=True, cache=True, error_model="numpy")
def run_copies(
    P, S, G, E, O, n_reg, loop, profiles, spline, loads, ankle, excite, faults,
    fault_noise, X0, trunk0, active0, steps, log_every, noise_std, seed, tipping, guard, logs,
    results,
):  # fmt: skip
    """:func:`~biped_zmp.simulation.kernel_loop.run_loop` for every copy ``i`` (each argument
    but ``steps`` and ``log_every`` a list over the copies), log into ``logs[i]``, and
    ``(rows, status, stop, cause, signal)`` into ``results[i]``."""
    for c in prange(len(P)):
        i = np.int64(c)  # prange counts unsigned; the lists index signed
        r = run_loop(
            P[i], S[i], G[i], E[i], O[i], n_reg[i], loop[i], profiles[i],
            spline[i], loads[i], ankle[i], excite[i], faults[i], fault_noise[i], X0[i],
            trunk0[i], active0[i], steps, log_every, noise_std[i], seed[i], tipping[i],
            guard[i], logs[i],
        )  # fmt: skip
        for j in range(5):
            results[i, j] = r[j]


def excitation_tuple(inputs: dict, trunk_excitation) -> tuple:
    """The loop's ``excite`` tuple for ``trunk_excitation`` (amplitude [motor rad],
    frequency [rad/s]) or None, checked as :func:`~biped_zmp.simulation.kernel.run_kernel`
    checks it."""
    if trunk_excitation is None:
        return (False, 0.0, 0.0, 1.0)
    amplitude, frequency = (float(v) for v in trunk_excitation)
    check_number("trunk_excitation amplitude", amplitude, unit="motor rad")
    check_positive("trunk_excitation frequency", frequency, unit="rad/s")
    if inputs["loop"][4]:
        fail(
            "trunk_excitation",
            "None with the outer loop on (closed_loop=False for a trunk excitation)",
            trunk_excitation,
        )
    return (True, float(inputs["trunk0"]), amplitude, frequency)


def run_into(inputs: dict, steps: int, log_every: int, log, trunk_excitation=None) -> tuple:
    """:func:`~biped_zmp.simulation.kernel_loop.run_loop` on one
    :func:`~biped_zmp.simulation.kernel.kernel_inputs` for ``steps`` samples, logging every
    ``log_every`` samples into the caller's ``log`` (``LOG_COLUMNS`` rows, at least
    ``steps // log_every + 2`` columns: a buffer a caller reuses); its ``(rows, status,
    stop_sample, cause, signal)``."""
    excite = excitation_tuple(inputs, trunk_excitation)
    before = [excite if k == "excite" else inputs[k] for k in _PER_COPY]
    return run_loop(*before, steps, log_every, *(inputs[k] for k in _AFTER), log)


def run_kernels(
    inputs_list, duration_s: float, log_period_s: float, *, excitations=None, threads=None
) -> list:
    """Run every :func:`~biped_zmp.simulation.kernel.kernel_inputs` of ``inputs_list`` for
    ``duration_s`` in one compiled call on ``threads`` threads (default: numba's), logging
    every ``round(log_period_s / T)`` samples; a :class:`KernelLog` per copy, in order.
    The copies share the sample period.  ``excitations``: one ``trunk_excitation`` (or None)
    per copy, as :func:`~biped_zmp.simulation.kernel.run_kernel`'s."""
    inputs_list = list(inputs_list)
    check_positive("duration_s", duration_s, unit="s")
    check_positive("log_period_s", log_period_s, unit="s")
    if not inputs_list:
        fail("inputs_list", "at least one copy", 0)
    T = inputs_list[0]["loop"][0]
    for i, a in enumerate(inputs_list):
        if a["loop"][0] != T:
            fail(f"inputs_list[{i}] sample period", f"{T} s, the first copy's", a["loop"][0])
    excitations = [None] * len(inputs_list) if excitations is None else list(excitations)
    steps = int(math.floor(duration_s / T + 1e-9))
    log_every = max(1, int(round(log_period_s / T)))
    n = len(inputs_list)
    logs = np.empty((n, LOG_COLUMNS, steps // log_every + 2))
    results = np.zeros((n, 5), dtype=np.int64)
    columns = {}
    for name in _PER_COPY + _AFTER:
        if name == "excite":
            values = [excitation_tuple(a, e) for a, e in zip(inputs_list, excitations)]
        else:
            values = [a[name] for a in inputs_list]
        columns[name] = List(values)
    previous = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
    try:
        # One copy at a time to whichever thread is free: the default splits the copies in
        # equal halves up front, so a thread the machine's other jobs slow down sets the wall
        # time.  A copy runs wholly on one thread either way (the same bits).
        with numba.parallel_chunksize(1):
            run_copies(
                *(columns[k] for k in _PER_COPY), steps, log_every,
                *(columns[k] for k in _AFTER), logs, results,
            )  # fmt: skip
    finally:
        numba.set_num_threads(previous)
    out = []
    for i in range(n):
        rows, status, stop, cause, signal = (int(v) for v in results[i])
        log = logs[i]
        signals = {name: log[cols, :rows] for name, cols in KERNEL_SIGNALS.items()}
        out.append(
            KernelLog(
                t=log[0, :rows],
                signals=signals,
                outcome=run_outcome(status, stop * T, cause, signal),
            )
        )
    return out
