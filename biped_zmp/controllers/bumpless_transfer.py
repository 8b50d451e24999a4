"""Bumpless transfer between sampled regulators: the incoming state from the outgoing one.

At a switch the incoming regulator's state is set so that, with the error held at its value
at the switch, its outputs continue the outgoing regulator's: the output and its first
difference exactly, the outputs over a window in least squares on the incoming regulator's
observability matrix (the state initialisation of switched linear controllers; Graebe and
Ahlen 1996, "Dynamic transfer among alternative controllers and its relation to
antiwindup controller design", IEEE TCST 4(1)).  Every map is linear,
``x_in = P x_out + q e``, so it is computed once per ordered pair of regulators.
"""

from __future__ import annotations

import numpy as np

from biped_zmp.controllers.discrete_regulator import DiscreteRegulator
from biped_zmp.util.validation import fail

__all__ = [
    "EXACT_SAMPLES",
    "observability_matrix",
    "held_error_response",
    "predicted_outputs",
    "transfer_map",
    "transfer_maps",
]

#: Outputs matched exactly at a switch: the output and its first difference.
EXACT_SAMPLES = 2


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


def predicted_outputs(reg: DiscreteRegulator, x, e: float, samples: int) -> np.ndarray:
    """The regulator's next ``samples`` outputs from state ``x`` with the error held at
    ``e``: ``O x + h e``."""
    return observability_matrix(reg, samples) @ np.asarray(x, float) + held_error_response(
        reg, samples
    ) * float(e)


def transfer_map(
    outgoing: DiscreteRegulator, incoming: DiscreteRegulator, window_samples: int
) -> tuple:
    """``(P, q)`` with ``x_in = P x_out + q e`` the incoming state at a switch.

    With the error held at ``e``, the outgoing regulator's next outputs are ``r = O_out x_out
    + h_out e`` (:func:`predicted_outputs`).  The incoming state solves ``O_in x = r`` on its
    first :data:`EXACT_SAMPLES` rows exactly (output and first difference continue) and on
    the remaining rows of the ``window_samples`` window in least squares: ``x = x_p + Z y``
    with ``x_p`` the minimum-norm solution of the exact rows, ``Z`` their null space and ``y``
    the least-squares solution of the rest.  An incoming regulator of order below
    :data:`EXACT_SAMPLES` matches as many outputs as it has states (least squares over them).
    """
    if window_samples < EXACT_SAMPLES:
        fail("window_samples", f">= {EXACT_SAMPLES}", window_samples)
    n_in, n_out = incoming.order, outgoing.order
    if n_in == 0:
        return np.zeros((0, n_out)), np.zeros(0)
    O_in = observability_matrix(incoming, window_samples)
    m = min(EXACT_SAMPLES, n_in)
    E, F = O_in[:m], O_in[m:]
    E_pinv = np.linalg.pinv(E)
    # Null space of the exact rows (right singular vectors beyond their rank).
    _, sv, vt = np.linalg.svd(E)
    rank = int(np.sum(sv > 1e-12 * max(sv.max(initial=0.0), 1e-300)))
    Z = vt[rank:].T
    S1 = np.zeros((m, window_samples))
    S1[:, :m] = np.eye(m)
    S2 = np.zeros((window_samples - m, window_samples))
    S2[:, m:] = np.eye(window_samples - m)
    G = E_pinv @ S1
    if Z.shape[1] and F.shape[0]:
        FZ_pinv = np.linalg.pinv(F @ Z, rcond=1e-12)
        G = G + Z @ FZ_pinv @ (S2 - F @ E_pinv @ S1)
    h_in = held_error_response(incoming, window_samples)
    h_out = held_error_response(outgoing, window_samples)
    O_out = (
        observability_matrix(outgoing, window_samples) if n_out else np.zeros((window_samples, 0))
    )
    return G @ O_out, G @ (h_out - h_in)


def transfer_maps(regulators, window_samples: int) -> tuple:
    """The maps of every ordered pair, padded to the largest order ``m`` (at least 1):
    ``P`` of shape (k, k, m, m) and ``q`` of shape (k, k, m), entry ``[o, i]`` the switch from
    regulator ``o`` to ``i`` (zero on the diagonal)."""
    k = len(regulators)
    m = max([1] + [r.order for r in regulators])
    P = np.zeros((k, k, m, m))
    q = np.zeros((k, k, m))
    for o, ro in enumerate(regulators):
        for i, ri in enumerate(regulators):
            if o == i:
                continue
            Pi, qi = transfer_map(ro, ri, window_samples)
            P[o, i, : ri.order, : ro.order] = Pi
            q[o, i, : ri.order] = qi
    return P, q
