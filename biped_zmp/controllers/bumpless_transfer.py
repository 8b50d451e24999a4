"""Bumpless transfer between sampled regulators: the incoming state from the outgoing one.

At a switch the incoming regulator's state is set so that, with the error predicted to keep
its last increment (a ramp), its outputs continue the outgoing regulator's: the output and its
first difference exactly, the outputs over a window in least squares on the incoming regulator's
observability matrix (the state initialisation of switched linear controllers; Graebe and
Ahlen 1996, "Dynamic transfer among alternative controllers and its relation to
antiwindup controller design", IEEE TCST 4(1)).  While a set-point limit is active the
outgoing prediction carries its wind-up, so the limited map also pulls the incoming
regulator's free response after the window onto its tracked (conditioned) state's.  Every
map is linear, ``x_in = P x_out + R x_trk + q e + p (e - e_prev)``, computed once per ordered
pair.
"""

from __future__ import annotations

import numpy as np

from biped_zmp.controllers.discrete_regulator import DiscreteRegulator
from biped_zmp.util.validation import fail

__all__ = [
    "EXACT_SAMPLES",
    "error_slope_profile",
    "error_slope_response",
    "TAIL_HORIZON_S",
    "tail_gramian",
    "limited_transfer_map",
    "observability_matrix",
    "held_error_response",
    "predicted_outputs",
    "transfer_map",
    "transfer_maps",
]

#: Outputs matched exactly at a switch: the output and its first difference.
EXACT_SAMPLES = 2
#: How far past the window the limited map weighs the incoming free response [s]: long
#: against the slowest regulator mode the package designs (0.02 rad/s, 50 s), finite so that
#: a mode on the unit circle (eq. 15's, cancelled by its zero) keeps the sum finite.
TAIL_HORIZON_S = 100.0


def observability_matrix(reg: DiscreteRegulator, samples: int) -> np.ndarray:
    """``[C; C A; ...; C A^(samples-1)]``, shape (samples, order)."""
    n = reg.order
    rows = np.zeros((samples, n))
    r = np.array(reg.C, dtype=float)
    for j in range(samples):
        rows[j] = r
        r = r @ reg.A
    return rows


def held_error_response(reg: DiscreteRegulator, samples: int) -> np.ndarray:
    """The outputs from a zero state under an error held at 1: ``h_j = D + sum_{m<j} C A^m
    B`` (the sampled step response), shape (samples,)."""
    h = np.zeros(samples)
    x = np.zeros(reg.order)
    for j in range(samples):
        h[j] = float(reg.C @ x) + reg.D if reg.order else reg.D
        x = reg.A @ x + reg.B if reg.order else x
    return h


def error_slope_profile(samples: int) -> np.ndarray:
    """``rho_j = j``: the error's predicted change ``j`` samples after the switch per unit of
    its last increment, ``e_j = e + rho_j (e - e_prev)`` (a ramp)."""
    return np.arange(max(samples, 0), dtype=float)


def error_slope_response(reg: DiscreteRegulator, samples: int) -> np.ndarray:
    """The outputs from a zero state under the error ``rho_j`` (:func:`error_slope_profile`),
    shape (samples,): with :func:`held_error_response`, the prediction of an error that
    keeps its last increment."""
    rho = error_slope_profile(samples)
    out = np.zeros(samples)
    x = np.zeros(reg.order)
    for j in range(samples):
        out[j] = (float(reg.C @ x) if reg.order else 0.0) + reg.D * rho[j]
        x = reg.A @ x + reg.B * rho[j] if reg.order else x
    return out


def predicted_outputs(
    reg: DiscreteRegulator, x, e: float, samples: int, slope: float = 0.0
) -> np.ndarray:
    """The regulator's next ``samples`` outputs from state ``x`` with the error at ``e`` and
    changing by ``slope`` per sample (:func:`error_slope_profile`; 0: held): ``O x + h e +
    g slope``."""
    y = observability_matrix(reg, samples) @ np.asarray(x, float)
    y = y + held_error_response(reg, samples) * float(e)
    if slope:
        y = y + error_slope_response(reg, samples) * float(slope)
    return y


def _exact_rows(O_in: np.ndarray, order: int):
    """``(E_pinv, Z)``: the pseudo-inverse of the exactly matched rows and their null space."""
    m = min(EXACT_SAMPLES, order)
    E = O_in[:m]
    _, sv, vt = np.linalg.svd(E)
    rank = int(np.sum(sv > 1e-12 * max(sv.max(initial=0.0), 1e-300)))
    return np.linalg.pinv(E), vt[rank:].T, m


def _targets(outgoing, incoming, window_samples):
    """The window's targets as maps of ``(x_out, e, d)`` (``d = e - e_prev``): ``O_out x_out
    + (h_out - h_in) e + (g_out - g_in) d``, shape (window, n_out + 2)."""
    h_in = held_error_response(incoming, window_samples)
    h_out = held_error_response(outgoing, window_samples)
    g_in = error_slope_response(incoming, window_samples)
    g_out = error_slope_response(outgoing, window_samples)
    O_out = (
        observability_matrix(outgoing, window_samples)
        if outgoing.order
        else np.zeros((window_samples, 0))
    )
    return np.hstack([O_out, (h_out - h_in)[:, None], (g_out - g_in)[:, None]])


def transfer_map(
    outgoing: DiscreteRegulator,
    incoming: DiscreteRegulator,
    window_samples: int,
    *,
    with_slope: bool = False,
) -> tuple:
    """``(P, q)`` with ``x_in = P x_out + q e`` the incoming state at a switch; with
    ``with_slope``, ``(P, q, p)`` with ``x_in = P x_out + q e + p (e - e_prev)``.

    With the error at ``e`` (held, or changing by its last increment ``d = e - e_prev``:
    :func:`error_slope_profile`), the outgoing regulator's next outputs are ``r = O_out x_out
    + h_out e + g_out d`` (:func:`predicted_outputs`).  The incoming state solves ``O_in x +
    h_in e + g_in d = r`` on its first :data:`EXACT_SAMPLES` rows exactly (output and first
    difference continue) and on the remaining rows of the ``window_samples`` window in least
    squares: ``x = x_p + Z y`` with ``x_p`` the minimum-norm solution of the exact rows, ``Z``
    their null space and ``y`` the least-squares solution of the rest.  Each column of the map
    is its own problem, so ``P`` and ``q`` do not depend on ``with_slope``.  An incoming
    regulator of order below :data:`EXACT_SAMPLES` matches as many outputs as it has states.
    """
    if window_samples < EXACT_SAMPLES:
        fail("window_samples", f">= {EXACT_SAMPLES}", window_samples)
    n_in, n_out = incoming.order, outgoing.order
    if n_in == 0:
        X = np.zeros((0, n_out + 2))
    else:
        O_in = observability_matrix(incoming, window_samples)
        E_pinv, Z, m = _exact_rows(O_in, n_in)
        T = _targets(outgoing, incoming, window_samples)
        X = E_pinv @ T[:m]
        F = O_in[m:]
        if Z.shape[1] and F.shape[0]:
            X = X - Z @ np.linalg.pinv(F @ Z, rcond=1e-12) @ (F @ X - T[m:])
    P, q, p = X[:, :n_out], X[:, n_out], X[:, n_out + 1]
    return (P, q, p) if with_slope else (P, q)


def tail_gramian(reg: DiscreteRegulator, start: int, horizon_samples: int) -> np.ndarray:
    """``sum_{j=start}^{start+N-1} (C A^j)^T (C A^j)`` with ``N`` the smallest power of two
    >= ``horizon_samples`` (by doubling: ``S_2N = S_N + (A^N)^T S_N A^N``): the energy of the
    free response from ``start`` samples on, as a quadratic form of the state."""
    if reg.order == 0:
        return np.zeros((0, 0))
    S = np.outer(reg.C, reg.C)
    An = np.array(reg.A, dtype=float)
    N = 1
    while N < horizon_samples:
        S = S + An.T @ S @ An
        An = An @ An
        N *= 2
    A0 = np.linalg.matrix_power(np.asarray(reg.A, float), start)
    return A0.T @ S @ A0


def limited_transfer_map(
    outgoing: DiscreteRegulator,
    incoming: DiscreteRegulator,
    window_samples: int,
    tail_samples: int,
    *,
    with_slope: bool = False,
) -> tuple:
    """``(P, R, q)`` with ``x_in = P x_out + R x_trk + q e``: the incoming state at a switch
    while a set-point limit is active (``x_trk``: the incoming regulator's state tracked on
    the applied set point, the ``"conditioning"`` technique's); with ``with_slope``, ``(P, R,
    q, p)`` and ``+ p (e - e_prev)`` (:func:`transfer_map`).

    The exact rows and the window's least squares are :func:`transfer_map`'s; added to the
    least squares, the incoming free response from the window's end over ``tail_samples``
    (:func:`tail_gramian`) is pulled onto the tracked state's, ``||L (x - x_trk)||^2`` with
    ``L^T L`` that Gramian.  Under the limit the outgoing prediction is its unsaturated,
    wound-up output, and a 0.2 s window cannot tell slow modes apart: without the tail the fit
    gives them values that cancel in the window and carry the wind-up on for seconds.
    """
    if window_samples < EXACT_SAMPLES:
        fail("window_samples", f">= {EXACT_SAMPLES}", window_samples)
    n_in, n_out = incoming.order, outgoing.order
    if n_in == 0:
        X = np.zeros((0, n_out + 2))
    else:
        O_in = observability_matrix(incoming, window_samples)
        E_pinv, Z, m = _exact_rows(O_in, n_in)
        # Unknown map columns: (x_out, e, d, x_trk).
        T = np.hstack(
            [_targets(outgoing, incoming, window_samples), np.zeros((window_samples, n_in))]
        )
        X = E_pinv @ T[:m]
        w, V = np.linalg.eigh(tail_gramian(incoming, window_samples, tail_samples))
        L = (V * np.sqrt(np.clip(w, 0.0, None))).T  # L^T L = the tail Gramian
        pick_trk = np.hstack([np.zeros((n_in, n_out + 2)), np.eye(n_in)])
        M = [L @ Z]
        b = [L @ (X - pick_trk)]
        F = O_in[m:]
        if F.shape[0]:
            M.insert(0, F @ Z)
            b.insert(0, F @ X - T[m:])
        if Z.shape[1]:
            X = X - Z @ np.linalg.pinv(np.vstack(M), rcond=1e-15) @ np.vstack(b)
    P, q, p, R = X[:, :n_out], X[:, n_out], X[:, n_out + 1], X[:, n_out + 2 :]
    return (P, R, q, p) if with_slope else (P, R, q)


def transfer_maps(regulators, window_samples: int, tail_samples: int) -> tuple:
    """The maps of every ordered pair, padded to the largest order ``m`` (at least 1):
    ``P`` and ``R`` of shape (2, k, k, m, m), ``q`` and ``p`` (the error slope's) of shape
    (2, k, k, m); entry ``[l, o, i]`` the switch from regulator ``o`` to ``i`` (zero on the
    diagonal), ``l = 0`` (:func:`transfer_map`, ``R = 0``) with no limit active at the
    switch, ``l = 1`` (:func:`limited_transfer_map`) with one."""
    k = len(regulators)
    m = max([1] + [r.order for r in regulators])
    P = np.zeros((2, k, k, m, m))
    R = np.zeros((2, k, k, m, m))
    q = np.zeros((2, k, k, m))
    p = np.zeros((2, k, k, m))
    for o, ro in enumerate(regulators):
        for i, ri in enumerate(regulators):
            if o == i:
                continue
            Pi, qi, pi = transfer_map(ro, ri, window_samples, with_slope=True)
            P[0, o, i, : ri.order, : ro.order] = Pi
            q[0, o, i, : ri.order] = qi
            p[0, o, i, : ri.order] = pi
            Pi, Ri, qi, pi = limited_transfer_map(
                ro, ri, window_samples, tail_samples, with_slope=True
            )
            P[1, o, i, : ri.order, : ro.order] = Pi
            R[1, o, i, : ri.order, : ri.order] = Ri
            q[1, o, i, : ri.order] = qi
            p[1, o, i, : ri.order] = pi
    return P, R, q, p
