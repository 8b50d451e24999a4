"""Stability of the scheduled outer loop under its own switching (Caballero et al. 2004, sec. 10,
Fig. 27): the sampled loop at 0.9 ms linearized at each region's operating point, one mode per
region, then a common quadratic Lyapunov function (an LMI, cvxpy + Clarabel) or, failing that,
a dwell-time bound from per-mode Lyapunov functions.

Mode i is what ``ZmpHinfController`` runs with region i active and no limit reached: the
plant k_i G_P (eq. 9 at region i's SMART gain ratio) under a zero-order hold, the position set
point the forward-Euler integral of the speed, read by the inner loop one sample later, the
active regulator's state driven by the error, and every standby regulator conditioned each
sample to the applied speed (``x_j <- x_j + K_j (v_active - v_j)``, the package's bumpless
transfer). All regulators keep their states, so every mode acts on one state vector and a
switch adds no jump of its own; a state map applied at a switch can be given
(``transfer_maps``). Method and readings: ``docs/robustness.md``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
import cvxpy as cp
import numpy as np
import scipy.linalg

from biped_zmp.controllers.discrete_regulator import DiscreteRegulator
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_number, fail

__all__ = [
    "SwitchedLoop",
    "switched_loop",
    "SwitchingCertificate",
    "common_lyapunov",
    "dwell_time_bound",
    "switching_certificate",
    "periodic_switching_radius",
]

#: Strictness of the LMIs relative to the normalised P (I <= P): well above Clarabel's 1e-8
#: tolerances, well below the per-sample decay of the loop (1 - |z| ~ T x 0.5 rad/s ~ 5e-4).
LMI_MARGIN = 1e-7


@dataclass(frozen=True, eq=False)
class SwitchedLoop:
    """The modes of the sampled scheduled loop on one state vector.

    State: (plant, set point gamma_{k-1}, speed s_{k-1}, every regulator's state).
    """

    names: tuple
    gains: tuple  # SMART gain ratio of each mode's plant
    modes: tuple  # x+ = A_i x, one matrix per region
    sample_period_s: float
    transfer_maps: dict = field(default_factory=dict)  # (i, j) -> state map at a switch i -> j
    transfer: str = "conditioning"  # what the switch does to the incoming regulator

    @property
    def order(self) -> int:
        return self.modes[0].shape[0]

    def spectral_radii(self) -> list[float]:
        return [float(np.max(np.abs(np.linalg.eigvals(a)))) for a in self.modes]

    def jump(self, i: int, j: int) -> np.ndarray:
        return self.transfer_maps.get((i, j), np.eye(self.order))


def switched_loop(
    regulators,
    gains,
    *,
    names=None,
    plant=None,
    sample_period_s: float = pm.SAMPLE_PERIOD_S,
    transfer_maps: dict | None = None,
    transfer: str = "conditioning",
) -> SwitchedLoop:
    """The per-region modes of the sampled loop.

    Parameters
    ----------
    regulators : sequence of DiscreteRegulator
        Unscaled speed regulators (``zmp_error`` -> trunk speed set point [motor rad/s]), at
        ``sample_period_s``, innermost region first (a schedule's ``regulators``).
    gains : sequence of float
        SMART gain ratio of the plant in each region (1 at the centre).
    plant : LTI, optional
        Unscaled continuous plant at the centre; default eq. 9.
    transfer_maps : dict, optional
        ``(i, j) -> matrix`` applied to the state at a switch from region i to j.
    """
    regulators = list(regulators)
    gains = [float(g) for g in gains]
    if not regulators or len(regulators) != len(gains):
        fail("gains", f"{len(regulators)} values (one per regulator)", len(gains))
    for r in regulators:
        if not isinstance(r, DiscreteRegulator):
            fail("regulators", "DiscreteRegulator entries", type(r).__name__)
        if abs(r.sample_period_s - sample_period_s) > 1e-12:
            fail("regulator sample_period_s", f"{sample_period_s} s", r.sample_period_s)
    T = check_number("sample_period_s", sample_period_s, 0.0, lo_open=True, unit="s")
    g = ct.ss(pm.plant_gp() if plant is None else plant)
    gd = ct.sample_system(g, T, method="zoh")
    ap, bp, cp = np.asarray(gd.A), np.asarray(gd.B).ravel(), np.asarray(gd.C).ravel()
    n_p = ap.shape[0]
    orders = [r.order for r in regulators]
    offs = np.concatenate(([0], np.cumsum(orders))).astype(int) + n_p + 2
    n = int(offs[-1])
    ig, is_ = n_p, n_p + 1
    modes = []
    for i, (ri, ki) in enumerate(zip(regulators, gains)):
        a = np.zeros((n, n))
        a[:n_p, :n_p] = ap
        a[:n_p, ig] = bp  # the plant follows the set point of the previous sample
        a[ig, ig] = 1.0
        a[ig, is_] = T  # gamma_k = gamma_{k-1} + T s_{k-1}
        e_row = np.zeros(n)
        e_row[:n_p] = ki * cp  # e = zmp - zmp_ref (ERROR_SIGN -1, reference 0)
        xi = slice(offs[i], offs[i + 1])
        v_row = e_row * ri.D
        v_row[xi] += ri.C  # v_i = C_i x_i + D_i e
        a[is_] = v_row  # s_k = v_i
        for j, rj in enumerate(regulators):
            xj = slice(offs[j], offs[j + 1])
            if not rj.order:
                continue
            if j == i:
                a[xj] += np.outer(rj.B, e_row)
                a[xj, xj] += rj.A
                continue
            # standby: x_j <- x_j + K_j (v_i - C_j x_j - D_j e); then x_j+ = A_j x_j + B_j e
            cond = np.zeros((rj.order, n))
            cond[:, xj] = np.eye(rj.order) - np.outer(rj.K, rj.C)
            cond += np.outer(rj.K, v_row - rj.D * e_row)
            a[xj] = rj.A @ cond + np.outer(rj.B, e_row)
        modes.append(a)
    names = tuple(names) if names is not None else tuple(f"region_{i}" for i in range(len(gains)))
    return SwitchedLoop(names, tuple(gains), tuple(modes), T, dict(transfer_maps or {}), transfer)


@dataclass(frozen=True)
class SwitchingCertificate:
    """What can be proven about the switched loop."""

    certificate: str  # "common_lyapunov", "dwell_time" or "none"
    dwell_time_s: float | None  # 0 for arbitrary switching; None when nothing is proven
    dwell_time_samples: int | None
    dwell_time_standard_s: float | None  # ln(mu)/(-ln lam) samples from the same P_i
    modes_stable: bool
    spectral_radii: tuple
    decay_per_sample: float | None  # lam: V_i(A_i x) <= lam V_i(x)
    lyapunov_ratio: float | None  # mu: V_j <= mu V_i
    common_lyapunov_status: str
    every_sample_radius: float | None  # spectral radius of switching at every sample
    transfer: str

    def to_dict(self) -> dict:
        return {
            "certificate": self.certificate,
            "dwell_time_s": self.dwell_time_s,
            "dwell_time_samples": self.dwell_time_samples,
            "dwell_time_standard_s": self.dwell_time_standard_s,
            "modes_stable": self.modes_stable,
            "spectral_radii": list(self.spectral_radii),
            "decay_per_sample": self.decay_per_sample,
            "lyapunov_ratio": self.lyapunov_ratio,
            "common_lyapunov_status": self.common_lyapunov_status,
            "every_sample_switching_radius": self.every_sample_radius,
            "transfer": self.transfer,
        }


def _balancing(loop: SwitchedLoop) -> np.ndarray:
    """A state scaling that makes mode 0's own Lyapunov matrix the identity: the LMIs are then
    posed on states of comparable size (the set point is ~1e2, the plant states ~1e-4)."""
    a = loop.modes[0]
    if np.max(np.abs(np.linalg.eigvals(a))) >= 1.0:
        return np.eye(loop.order)
    p = scipy.linalg.solve_discrete_lyapunov(a.T, np.eye(loop.order))
    p = 0.5 * (p + p.T)
    w, v = np.linalg.eigh(p)
    return v @ np.diag(1.0 / np.sqrt(np.maximum(w, 1e-300))) @ v.T  # x = S xt


def _solve(problem) -> str:
    try:
        with warnings.catch_warnings():
            # "Solution may be inaccurate": reported through the status, which is returned.
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cp.CLARABEL)
    except cp.SolverError as error:
        return f"solver error: {error}"
    return str(problem.status)


def common_lyapunov(loop: SwitchedLoop, margin: float = LMI_MARGIN):
    """P with A_i' P A_i - P < 0 for every mode (and J' P J <= P at every switch), I <= P.

    Returns ``(P or None, status)``: P in the loop's own coordinates when feasible.
    """
    s = _balancing(loop)
    si = np.linalg.inv(s)
    n = loop.order
    p = cp.Variable((n, n), symmetric=True)
    cons = [p >> np.eye(n)]
    for a in loop.modes:
        at = si @ a @ s
        cons.append(at.T @ p @ at - p << -margin * np.eye(n))
    for j in loop.transfer_maps.values():
        jt = si @ j @ s
        cons.append(jt.T @ p @ jt - p << 0)
    prob = cp.Problem(cp.Minimize(cp.trace(p)), cons)
    status = _solve(prob)
    if status != "optimal" or p.value is None:
        return None, status
    pt = 0.5 * (p.value + p.value.T)
    # Verify in numpy: the certificate must hold without the solver's tolerance.
    for a in loop.modes:
        at = si @ a @ s
        if np.max(np.linalg.eigvalsh(at.T @ pt @ at - pt)) >= 0:
            return None, "solver optimal but the check in numpy failed"
    return si.T @ pt @ si, status


def _lyapunov_matrices(loop: SwitchedLoop, q: np.ndarray) -> list[np.ndarray]:
    """P_i with A_i' P_i A_i - P_i = -Q (scipy), symmetrised."""
    out = []
    for a in loop.modes:
        p = scipy.linalg.solve_discrete_lyapunov(a.T, q)
        out.append(0.5 * (p + p.T))
    return out


def _gen_max(a: np.ndarray, b: np.ndarray) -> float:
    """Largest lambda with a x = lambda b x (b > 0): max of x'a x / x'b x."""
    return float(scipy.linalg.eigh(0.5 * (a + a.T), b, eigvals_only=True).max())


def _held_ratio(loop: SwitchedLoop, ps, powers) -> float:
    """max over switches i -> j of max_x V_j(J A_i^N x)/V_i(x): < 1 proves dwell N."""
    worst = 0.0
    for i, (p_i, a_n) in enumerate(zip(ps, powers)):
        for j, p_j in enumerate(ps):
            if i != j:
                m = loop.jump(i, j) @ a_n
                worst = max(worst, _gen_max(m.T @ p_j @ m, p_i))
    return worst


def dwell_time_bound(loop: SwitchedLoop, q_choices=None, max_samples: int = 2_000_000):
    """Dwell times proven by per-mode Lyapunov functions V_i = x' P_i x (A_i' P_i A_i - P_i = -Q).

    Two bounds from the same P_i: the standard one, N > ln(mu)/(-ln lam) with lam the worst
    per-sample decay max V_i(A_i x)/V_i(x) and mu the worst ratio max V_j/V_i; and the
    held-mode condition V_j(A_i^N x) < V_i(x) for every switch i -> j (Geromel and Colaneri's
    discrete dwell-time condition), which the standard bound implies and which is much less
    conservative. ``q_choices``: the Q matrices tried (default: the identity in the loop's
    coordinates and in a diagonally rescaled one); the smallest N wins.
    Returns ``(N_held, N_standard, lam, mu)`` or None when a mode is unstable.
    """
    if max(loop.spectral_radii()) >= 1.0:
        return None
    n = loop.order
    if q_choices is None:
        # Rescale so that every state has a comparable size in mode 0's response to its own
        # initial conditions (the set point is ~1e2 motor rad, the plant states ~1e-4).
        w = np.sqrt(
            np.maximum(
                np.diag(scipy.linalg.solve_discrete_lyapunov(loop.modes[0], np.eye(n))), 1e-300
            )
        )
        q_choices = [np.eye(n), np.diag(1.0 / w**2)]
    best = None
    for q in q_choices:
        ps = _lyapunov_matrices(loop, q)
        lam = max(_gen_max(a.T @ p @ a, p) for a, p in zip(loop.modes, ps))
        mu = max(_gen_max(ps[j], ps[i]) for i in range(len(ps)) for j in range(len(ps)) if i != j)
        mu = max(mu, 1.0)
        n_std = math.ceil(math.log(mu) / -math.log(lam)) if lam < 1.0 else None

        # smallest N with the held-mode condition: doubling, then bisection
        def ok(k, ps=ps):
            return _held_ratio(loop, ps, [np.linalg.matrix_power(a, k) for a in loop.modes]) < 1.0

        hi = 1
        while hi <= max_samples and not ok(hi):
            hi *= 2
        if hi > max_samples:
            continue
        lo = hi // 2
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if ok(mid):
                hi = mid
            else:
                lo = mid
        cand = (hi, n_std, float(lam), float(mu))
        if best is None or cand[0] < best[0]:
            best = cand
    return best


def switching_certificate(loop: SwitchedLoop) -> SwitchingCertificate:
    """Common Lyapunov function if one exists, else the dwell-time bound, else none.

    Before the LMI, switching at every sample and every other sample is tried: a spectral
    radius above 1 there is a diverging switching sequence, which proves no common quadratic
    (or any) Lyapunov function exists.
    """
    radii = tuple(loop.spectral_radii())
    stable = all(r < 1.0 for r in radii)
    if not stable:
        worst = max(radii)
        why = f"a mode has spectral radius {worst:.12g} >= 1"
        if abs(worst - 1.0) < 1e-9:
            # A position controller without a pole at s = 0 (eq. 15, ours: -0.02) run through
            # its speed form s C(s): the speed regulator's zero at s = 0 cancels the position
            # accumulator, whose offset nothing then corrects.
            why += (
                " (z = 1: the speed regulator s C(s) has a zero at s = 0 that cancels the "
                "set-point accumulator, so an offset of the set point is never corrected)"
            )
        return SwitchingCertificate(
            "none", None, None, None, False, radii, None, None, why, None, loop.transfer
        )
    if len(loop.modes) == 1:
        return SwitchingCertificate(
            "common_lyapunov",
            0.0,
            0,
            0.0,
            True,
            radii,
            None,
            None,
            "one mode",
            None,
            loop.transfer,
        )
    fast = {k: periodic_switching_radius(loop, k) for k in (1, 2)}
    diverging = [k for k, r in fast.items() if r >= 1.0]
    p, status = common_lyapunov(loop)
    if p is not None and not diverging:
        return SwitchingCertificate(
            "common_lyapunov",
            0.0,
            0,
            0.0,
            True,
            radii,
            None,
            None,
            status,
            fast[1],
            loop.transfer,
        )
    if diverging:
        k = diverging[0]
        status = (
            f"impossible: switching every {k} sample(s) diverges (radius {fast[k]:.6g}); "
            f"LMI: {status}"
        )
    bound = dwell_time_bound(loop)
    if bound is None:
        return SwitchingCertificate(
            "none", None, None, None, True, radii, None, None, status, fast[1], loop.transfer
        )
    n, n_std, lam, mu = bound
    T = loop.sample_period_s
    return SwitchingCertificate(
        "dwell_time",
        n * T,
        n,
        None if n_std is None else n_std * T,
        True,
        radii,
        lam,
        mu,
        status,
        fast[1],
        loop.transfer,
    )


def periodic_switching_radius(loop: SwitchedLoop, samples_per_mode) -> float:
    """Spectral radius of one period of switching through every mode in order, each held
    ``samples_per_mode`` samples (> 1: that switching diverges)."""
    m = np.eye(loop.order)
    k = int(samples_per_mode)
    for i, a in enumerate(loop.modes):
        j = (i + 1) % len(loop.modes)
        m = loop.jump(i, j) @ np.linalg.matrix_power(a, k) @ m
    return float(np.max(np.abs(np.linalg.eigvals(m))))
