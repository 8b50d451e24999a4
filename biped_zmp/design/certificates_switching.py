"""Stability of the scheduled outer loop under its own switching (Caballero et al. 2004, sec. 10,
Fig. 27): the sampled loop at 0.9 ms linearized at each region's operating point, one mode per
region, then a common quadratic Lyapunov function (an LMI, cvxpy + Clarabel) or, failing that,
a dwell-time bound from per-mode Lyapunov functions.

Mode i is what ``outer_loop_law`` runs with region i in charge and no limit reached: the plant
k_i G_P (eq. 9 at region i's SMART gain ratio) under a zero-order hold, the position set point
the forward-Euler integral of the speed, read by the inner loop one sample later, and the
regulator's state driven by the error. How a switch i -> j sets the incoming state is the
outer loop's bumpless transfer: ``"observability"`` (the default: x_j = P_ij x_i + q_ij e +
p_ij (e - e_prev), the incoming-regulator state map with no limit active; the mode state holds
the active regulator and the previous error only, since the standby regulators' tracking does not feed back into the loop until a limited
switch, which is not a mode of the linear loop; the switch sample is a step of its own, S_ij) or ``"conditioning"`` (every standby regulator tracks the
applied speed each sample; the mode state stacks all regulators and a switch adds no step of
its own). The certificate is of this linear loop only, not of the limited one
(:data:`SWITCHING_SCOPE`). Method and readings: ``docs/robustness.md``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import control as ct
import cvxpy as cp
import numpy as np
import scipy.linalg

from biped_zmp.controllers.bumpless_transfer import transfer_map
from biped_zmp.controllers.discrete_regulator import DiscreteRegulator
from biped_zmp.controllers.outer_loop_params import ZmpControllerParams
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_choice, check_number, fail

__all__ = [
    "TRANSFERS",
    "SWITCHING_SCOPE",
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
#: A mode whose spectral radius is within this of 1 counts as marginal, not stable.
MARGINAL_RADIUS = 1e-9


#: The transfers analysed (the outer loop's ``bumpless_transfer`` values with a state map).
TRANSFERS = ("observability", "conditioning")
#: What a certificate is about (every certificate's ``scope``, printed with it): the modes are
#: linear, so a limited loop's sample (a clipped speed set point) is none of them.
SWITCHING_SCOPE = (
    "the linear loop only: each mode is the outer loop's law with no set-point limit active, "
    "on eq. 9 linearized at its region's operating point. Not modelled: the speed and travel "
    "limits of the set point (a clipped speed set point, the conditioning it triggers and the "
    "limited transfer maps of a switch under a limit), and the prototype's backlash dead "
    "zone, voltage saturation and relay inner loop. It certifies nothing about the limited "
    "loop."
)


@dataclass(frozen=True, eq=False)
class SwitchedLoop:
    """The modes of the sampled scheduled loop and the steps of its switches.

    State of mode i: (plant, set point gamma_{k-1}, speed s_{k-1}, regulator states): the
    active regulator's and the previous error (``"observability"``) or all the regulators'
    (``"conditioning"``).
    """

    names: tuple
    gains: tuple  # SMART gain ratio of each mode's plant
    modes: tuple  # z+ = A_i z, one matrix per region
    sample_period_s: float
    switch_steps: dict = field(default_factory=dict)  # (i, j) -> S_ij: the switch sample
    transfer: str = "observability"

    @property
    def order(self) -> int:
        return self.modes[0].shape[0]

    @property
    def same_order(self) -> bool:
        return len({a.shape[0] for a in self.modes}) == 1

    def spectral_radii(self) -> list[float]:
        return [float(np.max(np.abs(np.linalg.eigvals(a)))) for a in self.modes]

    def step(self, i: int, j: int) -> np.ndarray:
        """The state map of the sample at which region i hands over to j (mode i's own step
        when the switch adds none)."""
        return self.switch_steps.get((i, j), self.modes[i])


def _plant(plant, T):
    g = ct.ss(pm.plant_gp() if plant is None else plant)
    gd = ct.sample_system(g, T, method="zoh")
    return np.asarray(gd.A), np.asarray(gd.B).ravel(), np.asarray(gd.C).ravel()


def _loop_rows(ap, bp, cp, k, T, n):
    """The plant, set-point and error rows shared by every mode (state starts with the plant,
    then gamma_{k-1}, s_{k-1})."""
    n_p = ap.shape[0]
    a = np.zeros((n, n))
    a[:n_p, :n_p] = ap
    a[:n_p, n_p] = bp  # the plant follows the set point of the previous sample
    a[n_p, n_p] = 1.0
    a[n_p, n_p + 1] = T  # gamma_k = gamma_{k-1} + T s_{k-1}
    e_row = np.zeros(n)
    e_row[:n_p] = k * cp  # e = zmp - zmp_ref (ERROR_SIGN -1, reference 0)
    return a, e_row


def _observability_loop(regs, gains, ap, bp, cp, T, window):
    n_p = ap.shape[0]
    modes, steps = [], {}
    for i, (ri, ki) in enumerate(zip(regs, gains)):
        n = n_p + 3 + ri.order  # ..., the regulator's states, the previous error
        a, e_row = _loop_rows(ap, bp, cp, ki, T, n)
        xi = slice(n_p + 2, n - 1)
        v_row = e_row * ri.D
        v_row[xi] += ri.C
        a[n_p + 1] = v_row  # s_k = v_i
        a[xi] += np.outer(ri.B, e_row)
        a[xi, xi] += ri.A
        a[n - 1] = e_row  # kept for the transfer's error slope
        modes.append(a)
        for j, rj in enumerate(regs):
            if j == i:
                continue
            # The switch sample: the outgoing regulator sets the speed, the incoming state is
            # P x_i + q e + p (e - e_prev), then the incoming regulator advances
            # (outer_loop_law).
            pm_, q, p = transfer_map(ri, rj, window, with_slope=True)
            m = np.zeros((n_p + 3 + rj.order, n))
            m[: n_p + 2] = a[: n_p + 2]
            xj = slice(n_p + 2, n_p + 2 + rj.order)
            x_in = np.zeros((rj.order, n))
            x_in[:, xi] = pm_
            x_in += np.outer(q + p, e_row)
            x_in[:, n - 1] -= p
            m[xj] = rj.A @ x_in + np.outer(rj.B, e_row)
            m[-1] = e_row
            steps[(i, j)] = m
    return modes, steps


def _conditioning_loop(regs, gains, ap, bp, cp, T):
    n_p = ap.shape[0]
    orders = [r.order for r in regs]
    offs = np.concatenate(([0], np.cumsum(orders))).astype(int) + n_p + 2
    n = int(offs[-1])
    modes = []
    for i, (ri, ki) in enumerate(zip(regs, gains)):
        a, e_row = _loop_rows(ap, bp, cp, ki, T, n)
        xi = slice(offs[i], offs[i + 1])
        v_row = e_row * ri.D
        v_row[xi] += ri.C
        a[n_p + 1] = v_row
        for j, rj in enumerate(regs):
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
    return modes, {}


def switched_loop(
    regulators,
    gains,
    *,
    names=None,
    plant=None,
    sample_period_s: float = pm.SAMPLE_PERIOD_S,
    transfer: str = "observability",
    window_s: float | None = None,
) -> SwitchedLoop:
    """The per-region modes of the sampled loop and the steps of its switches.

    Parameters
    ----------
    regulators : sequence of DiscreteRegulator
        Unscaled speed regulators (``zmp_error`` -> trunk speed set point [motor rad/s]), at
        ``sample_period_s``, innermost region first (a schedule's ``regulators``).
    gains : sequence of float
        SMART gain ratio of the plant in each region (1 at the centre).
    plant : LTI, optional
        Unscaled continuous plant at the centre; default eq. 9.
    transfer : {"observability", "conditioning"}
        The outer loop's bumpless transfer (``ZmpControllerParams.bumpless_transfer``).
    window_s : float, optional
        The observability transfer's window; default ``ZmpControllerParams``'.
    """
    regulators = list(regulators)
    gains = [float(g) for g in gains]
    if not regulators or len(regulators) != len(gains):
        fail("gains", f"{len(regulators)} values (one per regulator)", len(gains))
    check_choice("transfer", transfer, TRANSFERS)
    for r in regulators:
        if not isinstance(r, DiscreteRegulator):
            fail("regulators", "DiscreteRegulator entries", type(r).__name__)
        if abs(r.sample_period_s - sample_period_s) > 1e-12:
            fail("regulator sample_period_s", f"{sample_period_s} s", r.sample_period_s)
    T = check_number("sample_period_s", sample_period_s, 0.0, lo_open=True, unit="s")
    ap, bp, cp = _plant(plant, T)
    if transfer == "observability":
        w = ZmpControllerParams().bumpless_window_s if window_s is None else window_s
        window = max(2, int(round(w / T)))  # as outer_loop_constants
        modes, steps = _observability_loop(regulators, gains, ap, bp, cp, T, window)
    else:
        modes, steps = _conditioning_loop(regulators, gains, ap, bp, cp, T)
    names = tuple(names) if names is not None else tuple(f"region_{i}" for i in range(len(gains)))
    return SwitchedLoop(names, tuple(gains), tuple(modes), T, steps, transfer)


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
    scope: str = SWITCHING_SCOPE  # what the certificate is about: the linear loop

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
            "scope": self.scope,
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
    for m in loop.switch_steps.values():
        mt = si @ m @ s
        cons.append(mt.T @ p @ mt - p << -margin * np.eye(n))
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


def _lyapunov_matrices(loop: SwitchedLoop, qs) -> list[np.ndarray]:
    """P_i with A_i' P_i A_i - P_i = -Q_i (scipy), symmetrised."""
    out = []
    for a, q in zip(loop.modes, qs):
        p = scipy.linalg.solve_discrete_lyapunov(a.T, q)
        out.append(0.5 * (p + p.T))
    return out


def _gen_max(a: np.ndarray, b: np.ndarray) -> float:
    """Largest lambda with a x = lambda b x (b > 0): max of x'a x / x'b x."""
    return float(scipy.linalg.eigh(0.5 * (a + a.T), b, eigvals_only=True).max())


def _held_ratio(loop: SwitchedLoop, ps, powers) -> float:
    """max over switches i -> j of max_x V_j(S_ij A_i^(N-1) x)/V_i(x) (``powers``: A_i^(N-1)):
    < 1 proves dwell N (N samples in region i, the last one the switch sample)."""
    worst = 0.0
    for i, (p_i, a_n) in enumerate(zip(ps, powers)):
        for j, p_j in enumerate(ps):
            if i != j:
                m = loop.step(i, j) @ a_n
                worst = max(worst, _gen_max(m.T @ p_j @ m, p_i))
    return worst


def _q_choices(loop: SwitchedLoop) -> list[list[np.ndarray]]:
    """Per-mode Q: the identity, and the identity after rescaling every state to a comparable
    size in its mode's response to its own initial conditions (the set point is ~1e2 motor
    rad, the plant states ~1e-4)."""
    eye, scaled = [], []
    for a in loop.modes:
        n = a.shape[0]
        w = scipy.linalg.solve_discrete_lyapunov(a, np.eye(n))
        eye.append(np.eye(n))
        scaled.append(np.diag(1.0 / np.maximum(np.diag(w), 1e-300)))
    return [eye, scaled]


def dwell_time_bound(loop: SwitchedLoop, max_samples: int = 2_000_000):
    """Dwell times proven by per-mode Lyapunov functions V_i = x' P_i x (A_i' P_i A_i - P_i = -Q).

    Two bounds from the same P_i: the standard one, N > 1 + ln(mu)/(-ln lam) with lam the
    worst per-sample decay max V_i(A_i x)/V_i(x) and mu the worst ratio max V_j(S_ij x)/V_i(x)
    across a switch sample; and the held-mode condition V_j(S_ij A_i^(N-1) x) < V_i(x) for
    every switch i -> j (Geromel and Colaneri's discrete dwell-time condition), which the
    standard bound implies and which is much less conservative. Q is tried as the identity in
    the loop's coordinates and in diagonally rescaled ones; the smallest N wins.
    Returns ``(N_held, N_standard, lam, mu)`` or None when a mode is unstable.
    """
    if max(loop.spectral_radii()) >= 1.0 - MARGINAL_RADIUS:
        return None
    best = None
    for q in _q_choices(loop):
        ps = _lyapunov_matrices(loop, q)
        lam = max(_gen_max(a.T @ p @ a, p) for a, p in zip(loop.modes, ps))
        mu = max(
            _gen_max(loop.step(i, j).T @ ps[j] @ loop.step(i, j), ps[i])
            for i in range(len(ps))
            for j in range(len(ps))
            if i != j
        )
        mu = max(mu, 1.0)
        # lam^(N-1) mu < 1: N - 1 samples in the mode, then the switch sample.
        n_std = 1 + math.ceil(math.log(mu) / -math.log(lam)) if lam < 1.0 else None

        # smallest N with the held-mode condition: doubling, then bisection
        def ok(k, ps=ps):
            powers = [np.linalg.matrix_power(a, k - 1) for a in loop.modes]
            return _held_ratio(loop, ps, powers) < 1.0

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
    # Within 1e-9 of the unit circle is marginal to rounding (the speed form's cancellation
    # below lands on either side of 1 by a few ulps): not asymptotically stable.
    stable = all(r < 1.0 - MARGINAL_RADIUS for r in radii)
    if not stable:
        worst = max(radii)
        why = f"a mode has spectral radius {worst:.12g} (not below 1 - {MARGINAL_RADIUS:g})"
        if abs(worst - 1.0) < MARGINAL_RADIUS:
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
    if loop.same_order:
        p, status = common_lyapunov(loop)
    else:
        p, status = None, "modes of different orders: no common quadratic function on one state"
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
        m = loop.step(i, j) @ np.linalg.matrix_power(a, k - 1) @ m
    return float(np.max(np.abs(np.linalg.eigvals(m))))
