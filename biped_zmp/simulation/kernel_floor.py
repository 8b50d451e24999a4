"""The compiled loop's physical floor: the time of one plant evaluation plus one controller
step (the sensor's ZMP, the estimated motor terms, the sliding-mode law and the outer-loop
step), with nothing else, measured the way the loop is (compiled, warm, per sample).

The loop takes three plant evaluations per 0.9 ms sample (third-order Runge-Kutta), so its
time over this floor cannot fall below about 2.5 (three plant evaluations and one controller
step over one of each); what lies above that is the loop's own overhead.
"""

from __future__ import annotations

import time

import numpy as np

from biped_zmp.simulation.kernel_compile import NUMBA_CORE, kernel_jit_nrt_free
from biped_zmp.simulation.kernel_outer import outer_loop_step

__all__ = ["floor_loop", "floor_ns_per_sample"]

_prototype_tilted = NUMBA_CORE.prototype_tilted
_sensor_filtered = NUMBA_CORE.sensor_filtered
_sensor_zmp = NUMBA_CORE.sensor_zmp
_sensor_rates = NUMBA_CORE.sensor_rates
_motor_terms = NUMBA_CORE.estimated_motor_terms
_smc_law = NUMBA_CORE.sliding_mode_law


@kernel_jit_nrt_free
def floor_loop(P, S, G, E, O, X, out, steps, T, ankle, trunk0, loads, xr, x_next, work):
    """``steps`` times: the controller at ``X`` and the plant's and estimator's derivatives
    into ``out``; ``X``'s first entry moves by 1e-12 each time, so no evaluation can be
    hoisted out of the loop.  Returns a sum of the results (kept live).  Without numba's
    runtime, as the loop runs (``xr, x_next, work``: the outer loop's scratch); the platform
    level, its tilt's cosine and sine given, as the loop gives them on a level platform."""
    acc = 0.0
    nf = S.n
    tg, ts, active = trunk0, 0.0, 0
    for _ in range(steps):
        X[0] += 1e-12
        rear_f, front_f = _sensor_filtered(S, X[8:])
        zmp, _valid = _sensor_zmp(S, rear_f, front_f, X[8 + 2 * nf])
        terms = _motor_terms(E, ankle, tg)
        u1, u2, _p1, _p2 = _smc_law(G, terms, ankle, tg, 0.0, ts, 0.0, 0.0, X[0], X[1], X[4], X[5])
        ng, ns, na, nactive = outer_loop_step(
            O, xr, x_next, work, 0.0, T, 1.0, 0.0, 0.0, True, zmp, 0.0, tg, ts, active
        )
        y = _prototype_tilted(
            P, (X[0], X[1], X[2], X[3], X[4], X[5], X[6], X[7]), (u1, u2), (0.0, 0.0, 0.0), 1.0,
            0.0, loads, True,
        )  # fmt: skip
        for i in range(8):
            out[i] = y[i]
        _sensor_rates(S, X[8:], y[10], y[11], out[8:])
        acc += out[4] + out[9] + ng + ns + na + nactive
    return acc


def floor_ns_per_sample(inputs: dict, steps: int = 100_000, repeats: int = 5) -> float:
    """Best of ``repeats`` of :func:`floor_loop` on the resting state of ``inputs``
    (:func:`~biped_zmp.simulation.kernel.kernel_inputs`) [ns per step]."""
    a = inputs
    X = a["X0"].copy()
    out = np.empty_like(X)
    args = (a["P"], a["S"], a["G"], a["E"], a["O"])
    T, ankle, trunk0 = a["loop"][0], a["ankle"][0], a["trunk0"]
    loads = (1.0, 0.09, 0.0, 0.0)
    n_reg = a["n_reg"]

    def scratch():
        return np.zeros(n_reg), np.zeros(n_reg), np.zeros(max(n_reg, 1))

    floor_loop(*args, X.copy(), out, 10, T, ankle, trunk0, loads, *scratch())  # compiled or loaded
    best = float("inf")
    for _ in range(repeats):
        Xr = X.copy()
        xr = scratch()
        t0 = time.perf_counter()
        floor_loop(*args, Xr, out, steps, T, ankle, trunk0, loads, *xr)
        best = min(best, time.perf_counter() - t0)
    return 1e9 * best / steps
