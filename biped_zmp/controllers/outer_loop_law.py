"""The outer loop's law for one sample: region, limited speed set point, regulator states.

One pure function of floats and arrays, :func:`outer_loop_law`, for any number of regions
(Caballero et al. 2004, secs. 9-10): the Drake system
(:class:`biped_zmp.controllers.zmp_controller.ZmpHinfController`), the batched path and the
compiled kernel all run it; :func:`outer_loop_constants` packs what it reads.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from biped_zmp.controllers.bumpless_transfer import TAIL_HORIZON_S, transfer_maps
from biped_zmp.controllers.outer_loop_params import BUMPLESS_TRANSFERS, ZmpControllerParams

__all__ = [
    "TRANSFER_NONE",
    "TRANSFER_CONDITIONING",
    "TRANSFER_OBSERVABILITY",
    "OuterLoopConstants",
    "NEVER_S",
    "outer_loop_constants",
    "region_of",
    "regulator_output",
    "outer_loop_law",
    "outer_loop_law_into",
    "CORE_FUNCTIONS",
]

#: ``OuterLoopConstants.transfer`` codes, in the order of ``BUMPLESS_TRANSFERS``.
TRANSFER_OBSERVABILITY, TRANSFER_CONDITIONING, TRANSFER_NONE = (
    BUMPLESS_TRANSFERS.index("observability"),
    BUMPLESS_TRANSFERS.index("conditioning"),
    BUMPLESS_TRANSFERS.index("none"),
)


class OuterLoopConstants(NamedTuple):
    """What :func:`outer_loop_law` reads (:func:`outer_loop_constants`).

    The regulators' states are stacked, regulator ``j`` in ``offsets[j]:offsets[j + 1]``,
    and after them (entry ``offsets[k]``) the previous sample's error, which the transfer's
    prediction reads, and (entry ``offsets[k] + 1``, the last of ``n``) 1 once it holds one:
    every backend starts the state at zeros, so the first sample's error increment is 0, not
    the first error itself; matrices are flattened row-major (one index per entry:
    what numba, Python and a C table index alike).
    """

    T: float  # sample period [s]
    lo: float  # travel limits of the position set point [motor rad]
    hi: float
    centre: float  # trunk centre [motor rad]
    vlim: float  # speed limit [motor rad/s]
    up: np.ndarray  # per boundary: inner -> outer hand-over distance [motor rad]
    down: np.ndarray  # per boundary: outer -> inner hand-over distance [motor rad]
    freeze_from_s: float  # no switching from this time on [s] (NEVER_S: never frozen)
    transfer: int  # TRANSFER_* code
    k: int  # regulators
    n: int  # stacked states: the regulators', the previous error and its flag
    m: int  # the largest regulator order (at least 1)
    offsets: np.ndarray  # int64 (k + 1,)
    A_minus_I: np.ndarray  # (n * n,) the block-diagonal A - I: the update in delta form
    B: np.ndarray  # (n,)
    C: np.ndarray  # (n,) each regulator's output row in its own block
    D: np.ndarray  # (k,)
    K: np.ndarray  # (n,) conditioning gains
    can_condition: np.ndarray  # int64 (k,): 1 when the regulator has a state to correct
    # Bumpless maps x_in = P[l, o, i] x_out + R[l, o, i] x_trk + q[l, o, i] e
    # + p[l, o, i] (e - e_prev) (l = 1: a limit is active at the switch; x_trk the incoming
    # regulator's tracked state).
    P: np.ndarray  # (2 * k * k * m * m,)
    R: np.ndarray  # (2 * k * k * m * m,)
    q: np.ndarray  # (2 * k * k * m,)
    p: np.ndarray  # (2 * k * k * m,)


#: ``freeze_from_s`` of a run that switches throughout [s] (finite in single precision).
NEVER_S = 1e30


def outer_loop_constants(regulators, params: ZmpControllerParams) -> OuterLoopConstants:
    """The constants for ``regulators`` (discretised, innermost region first; one regulator:
    no scheduling) switched as ``params`` says."""
    k = len(regulators)
    orders = [r.order for r in regulators]
    offsets = np.concatenate(([0], np.cumsum(orders))).astype(np.int64)
    n = int(offsets[-1]) + 2  # the regulators' states, the previous error, its flag
    m = max([1] + orders)
    A = np.zeros((n, n))
    B = np.zeros(n)
    C = np.zeros(n)
    K = np.zeros(n)
    for j, r in enumerate(regulators):
        sl = slice(int(offsets[j]), int(offsets[j + 1]))
        A[sl, sl] = r.A
        B[sl], C[sl], K[sl] = r.B, r.C, r.K
    # The slow poles put entries of A within 1e-7 of 1; A - I keeps them in single precision.
    # (The previous error's and its flag's rows and columns are never read.)
    A_minus_I = A - np.eye(n)
    scheduled = k >= 2
    window = max(2, int(round(params.bumpless_window_s / params.sample_period_s)))
    if scheduled and params.bumpless_transfer == "observability":
        tail = int(math.ceil(TAIL_HORIZON_S / params.sample_period_s))
        P, R, q, p = transfer_maps(regulators, window, tail)
    else:  # nothing to transfer
        P, R = np.zeros((2, k, k, m, m)), np.zeros((2, k, k, m, m))
        q, p = np.zeros((2, k, k, m)), np.zeros((2, k, k, m))
    freeze = params.freeze_region_from_s
    return OuterLoopConstants(
        float(params.sample_period_s),
        float(params.trunk_min_motor_rad),
        float(params.trunk_max_motor_rad),
        float(params.trunk_centre_motor_rad),
        float(params.speed_limit_motor_rad_per_s),
        np.array(params.region_switch_up_motor_rad if scheduled else (), dtype=float),
        np.array(params.region_switch_down_motor_rad if scheduled else (), dtype=float),
        NEVER_S if freeze is None else float(freeze),
        BUMPLESS_TRANSFERS.index(params.bumpless_transfer),
        k,
        n,
        m,
        offsets,
        np.ascontiguousarray(A_minus_I.ravel()),
        B,
        C,
        np.array([float(r.D) for r in regulators]),
        K,
        np.array([int(bool(np.any(r.K))) for r in regulators], dtype=np.int64),
        np.ascontiguousarray(P.ravel()),
        np.ascontiguousarray(R.ravel()),
        np.ascontiguousarray(q.ravel()),
        np.ascontiguousarray(p.ravel()),
    )


def region_of(up, down, prev_active, d):
    """The region after one sample at distance ``d`` from the centre, coming from
    ``prev_active``: outward past every boundary ``i`` with ``d > up[i]``, inward past every
    boundary with ``d < down[i]``; non-overlapping bands make the two directions exclusive."""
    active = prev_active
    while active < len(up) and d > up[active]:
        active += 1
    while active > 0 and d < down[active - 1]:
        active -= 1
    return active


def regulator_output(O, j, e, x):
    """Regulator ``j``'s output ``C_j x_j + D_j e`` from the stacked state ``x``."""
    v = O.D[j] * e
    for i in range(O.offsets[j], O.offsets[j + 1]):
        v += O.C[i] * x[i]
    return v


def outer_loop_law(O, t, g_prev, s_prev, prev_active, ff, e, x, x_next, work=None):
    """:func:`outer_loop_law_into` with scratch ``work`` of at least ``O.m`` entries, allocated
    when None (a compiled caller passes one, so that no sample allocates)."""
    buf = np.empty(O.m) if work is None else work
    return outer_loop_law_into(O, t, g_prev, s_prev, prev_active, ff, e, x, x_next, buf)


def outer_loop_law_into(O, t, g_prev, s_prev, prev_active, ff, e, x, x_next, work):
    """One sample at time ``t`` [s]: returns ``(g, s, active)`` and writes the regulators'
    next stacked state into ``x_next`` (``x``: this sample's, not modified).

    ``g_prev, s_prev``: the last position and speed set points; ``prev_active``: the last
    region; ``ff``: the feedforward speed; ``e``: the error.  The position integrates the
    last speed (clamped to the travel limits); the region follows the position's distance
    from the centre (:func:`region_of`; frozen from ``O.freeze_from_s``); the outgoing
    regulator sets this sample's speed, clipped to the speed and travel limits.  The
    regulator in charge is conditioned when the limits changed its output (back-calculation,
    ``x <- x + K (v_applied - v)``).  With observability or conditioning the standby
    regulators track the applied output every sample the same way.  At a switch with
    observability the incoming state is ``P x_out + R x_trk + q e + p (e - e_prev)`` (the
    error predicted with its last increment, 0 on the first sample; the limited maps while a
    limit is active, :mod:`biped_zmp.controllers.bumpless_transfer`); with conditioning it is the tracked
    state; with none the standby regulator as it ran.  Then every regulator advances, ``x+ =
    A x + B e``, and ``e`` is kept as the next sample's ``e_prev`` (``x[offsets[k]]``, with
    ``x[offsets[k] + 1]`` set to 1).
    ``work``: scratch of at least ``O.m`` entries.
    """
    T = O.T
    g = g_prev + T * s_prev
    # Guard the accumulated position against roundoff past a limit.
    if g > O.hi:
        g = O.hi
    elif g < O.lo:
        g = O.lo
    active = prev_active
    if t < O.freeze_from_s:
        active = region_of(O.up, O.down, prev_active, abs(g - O.centre))
    v_out = regulator_output(O, prev_active, e, x)

    s_cmd = ff + v_out
    # Speed limit and travel limits (conditional integration).
    s_hi = (O.hi - g) / T
    s_lo = (O.lo - g) / T
    if s_hi > O.vlim:
        s_hi = O.vlim
    if s_lo < -O.vlim:
        s_lo = -O.vlim
    if s_cmd > s_hi:
        s = s_hi
    elif s_cmd < s_lo:
        s = s_lo
    else:
        s = s_cmd
    limited = s != s_cmd
    v_applied = s - ff if limited else v_out

    for i in range(O.n):
        x_next[i] = x[i]
    for j in range(O.k):
        if not O.can_condition[j]:
            continue
        if j == prev_active:
            if not limited:
                continue
            dv = v_applied - v_out
        elif O.transfer != TRANSFER_NONE:
            dv = v_applied - regulator_output(O, j, e, x)
        else:
            continue
        for i in range(O.offsets[j], O.offsets[j + 1]):
            x_next[i] += O.K[i] * dv
    if active != prev_active and O.transfer == TRANSFER_OBSERVABILITY:
        a_out = O.offsets[prev_active]
        a_in = O.offsets[active]
        n_in = O.offsets[active + 1] - a_in
        pair = prev_active * O.k + active
        if limited:
            pair += O.k * O.k  # the limited maps
        d = 0.0  # the error's last increment; none before the first sample
        if x[O.offsets[O.k] + 1] != 0.0:
            d = e - x[O.offsets[O.k]]
        for r in range(n_in):
            acc = O.q[pair * O.m + r] * e + O.p[pair * O.m + r] * d
            for c in range(O.offsets[prev_active + 1] - a_out):
                acc += O.P[(pair * O.m + r) * O.m + c] * x_next[a_out + c]
            for c in range(n_in):
                acc += O.R[(pair * O.m + r) * O.m + c] * x_next[a_in + c]
            work[r] = acc
        for r in range(n_in):
            x_next[a_in + r] = work[r]
    n = O.n
    for j in range(O.k):
        a = O.offsets[j]
        # The block's order and its rows by zero-based counters, read once (a compiled loop
        # would otherwise reload the bounds after every store into x_next).
        order = O.offsets[j + 1] - a
        for r in range(order):
            work[r] = x_next[a + r]
        for r in range(order):
            i = a + r
            row = i * n + a
            acc = O.B[i] * e
            for c in range(order):
                acc += O.A_minus_I[row + c] * work[c]
            x_next[i] = work[r] + acc
    x_next[O.offsets[O.k]] = e
    x_next[O.offsets[O.k] + 1] = 1.0
    return g, s, active


#: The outer loop's core functions, for :func:`biped_zmp.util.scalar.rebind`.
CORE_FUNCTIONS = (region_of, regulator_output, outer_loop_law_into, outer_loop_law)
