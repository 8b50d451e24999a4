"""The switching certificate against simulation: the sampled scheduled loop run sample by sample
with the outer loop's own law (:func:`~biped_zmp.controllers.outer_loop_law.
outer_loop_law`, its bumpless transfer and hand-over included) on eq. 9's plant under a
zero-order hold, with the region forced to change every ``period`` samples, faster or slower
than the proven dwell time (Caballero et al. 2004, sec. 10).

The law picks the region from the set point's distance to the centre; to force it, each
sample gets constants whose boundaries put the set point exactly in the wanted region (the
distance is made large and the boundaries placed around it). Limits are off: the
certificate is about the linear loop.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

import control as ct
import numpy as np

from biped_zmp.controllers.outer_loop_law import outer_loop_constants, outer_loop_law
from biped_zmp.controllers.outer_loop_params import ZmpControllerParams
from biped_zmp.design.chain import end_regulator, paper_regulator
from biped_zmp.experiments.metrics import switching_events
from biped_zmp.experiments.scenarios import load_scenario, scenario_to_config
from biped_zmp.paper import equations as pm
from biped_zmp.simulation.cascade import default_outer_loop_params, simulate_cascade
from biped_zmp.simulation.kernel import simulate_cascade_kernel
from biped_zmp.util.validation import check_int

__all__ = [
    "ForcedSwitchingRun",
    "forced_switching_run",
    "switching_checks",
    "n_region_switch_times",
    "e6_switch_times",
]

#: Distance the forced set point is placed at [motor rad] (only its relation to the
#: boundaries matters).
_FAR = 1.0e6


@dataclass(frozen=True)
class ForcedSwitchingRun:
    """One forced-switching run from a ZMP offset of the plant's state."""

    period_samples: int
    duration_s: float
    switches: int
    growth: float  # ||z(end)|| / ||z(0)|| in the balanced coordinates of the modes
    peak_zmp: float  # largest |ZMP| [normalised] along the run
    final_zmp: float
    diverged: bool  # growth > 1e3 or non-finite

    def to_dict(self) -> dict:
        return asdict(self)


def _forced(constants, target: int, g: float):
    """``constants`` with boundaries around a set point ``_FAR`` from a moved centre, so that
    the law's own region rule lands in ``target``; limits off."""
    n_b = constants.k - 1
    up = np.array([_FAR - 1.0 if i < target else _FAR + 1.0 for i in range(n_b)])
    down = np.array([_FAR + 1.0 if i >= target else _FAR - 1.0 for i in range(n_b)])
    return constants._replace(
        lo=-math.inf, hi=math.inf, vlim=math.inf, centre=g - _FAR, up=up, down=down
    )


def forced_switching_run(
    regulators,
    gains,
    period_samples: int,
    *,
    duration_s: float = 2.0,
    initial_zmp: float = 0.05,
    transfer: str = "observability",
    plant=None,
    record: bool = False,
):
    """Run the scheduled loop switching region every ``period_samples`` samples (0, 1, ...,
    N-1, 0, ...) with the outer loop's law and bumpless ``transfer``, the plant at the SMART
    gain ratio of the region in charge; returns a :class:`ForcedSwitchingRun` (and, when
    ``record``, the states (plant, set point, speed, the active regulator's state and, with
    observability, the law's previous error) after each sample)."""
    period = check_int("period_samples", period_samples, 1)
    regs = list(regulators)
    T = regs[0].sample_period_s
    k = len(regs)
    params = ZmpControllerParams(
        sample_period_s=T,
        bumpless_transfer=transfer,
        switch_thresholds_motor_rad=tuple(100.0 * (i + 1) for i in range(k - 1)) or None,
        switch_hysteresis_bands_motor_rad=tuple(10.0 for _ in range(k - 1)) or None,
    )
    base = outer_loop_constants(regs, params)
    gd = ct.sample_system(ct.ss(pm.plant_gp() if plant is None else plant), T, method="zoh")
    ap, bp, cp = np.asarray(gd.A), np.asarray(gd.B).ravel(), np.asarray(gd.C).ravel()
    # Initial state: the plant's output at initial_zmp, along its own output direction.
    p = np.linalg.pinv(cp[None, :]).ravel() * initial_zmp
    g_prev, s_prev = 0.0, 0.0
    x = np.zeros(base.n)
    x_next = np.zeros(base.n)
    n_steps = int(round(duration_s / T))
    active = 0
    peak, switches = abs(initial_zmp), 0
    traj = [] if record else None

    def state():
        sl = slice(int(base.offsets[active]), int(base.offsets[active + 1]))
        if transfer == "observability":  # the law's previous error, as the certificate's modes
            ie = int(base.offsets[base.k])
            return np.concatenate([p, [g_prev, s_prev], x[sl], x[ie : ie + 1]])
        return np.concatenate([p, [g_prev, s_prev], x[sl]])

    z0 = np.linalg.norm(state())
    for step in range(n_steps):
        target = (step // period) % k
        y = gains[active] * float(cp @ p)  # the plant of the region in charge this sample
        e = y  # e = zmp - zmp_ref, reference 0 (ERROR_SIGN -1)
        consts = _forced(base, target, g_prev + T * s_prev) if k > 1 else base
        g, s, new_active = outer_loop_law(
            consts, step * T, g_prev, s_prev, active, 0.0, e, x, x_next
        )
        x, x_next = x_next, x
        p = ap @ p + bp * g_prev  # the inner loop follows the previous sample's set point
        g_prev, s_prev = g, s
        switches += int(new_active != active)
        active = int(new_active)
        peak = max(peak, abs(y))
        if record:
            traj.append(state())
        if not np.all(np.isfinite(p)) or abs(y) > 1e6:
            break
    growth = float(np.linalg.norm(state()) / z0)
    y_end = gains[active] * float(cp @ p)
    run = ForcedSwitchingRun(
        period,
        n_steps * T,
        switches,
        growth,
        float(peak),
        float(y_end),
        bool(not math.isfinite(growth) or growth > 1e3),
    )
    return (run, traj) if record else run


def switching_checks(
    regulators, gains, dwell_samples, *, duration_s: float = 2.0, transfer="observability"
) -> dict:
    """Forced switching at the proven dwell time (if any) and at 1, 2, 5 and 50 samples."""
    periods = [1, 2, 5, 50]
    if dwell_samples:
        periods.append(int(dwell_samples))
    return {
        int(k): forced_switching_run(
            regulators, gains, k, duration_s=duration_s, transfer=transfer
        ).to_dict()
        for k in sorted(set(periods))
    }


def n_region_switch_times(points_motor_rad=(0.0, 125.0, 250.0), hysteresis_motor_rad=20.0):
    """E6's scenario with eq. 16 scheduled over N regions (each region's regulator eq. 16
    divided by the SMART gain ratio at its point, boundaries midway), on the Drake diagram
    (the kernel runs two regions at most): ``{"N-region E6 (N = ..)": shortest time between
    switches [s]}`` (empty if it switched fewer than twice)."""
    scenario = next(c for c in load_scenario("e6_switching").cases if c.name == "scheduled")
    config = scenario_to_config(scenario)
    pts = tuple(float(d) for d in points_motor_rad)
    regs = tuple(end_regulator("eq16", d).regulator if d else paper_regulator("eq16") for d in pts)
    base = config.outer_loop or default_outer_loop_params(config.prototype)
    outer = dataclasses.replace(
        base,
        switch_thresholds_motor_rad=tuple(0.5 * (a + b) for a, b in zip(pts[:-1], pts[1:])),
        switch_hysteresis_bands_motor_rad=(float(hysteresis_motor_rad),) * (len(pts) - 1),
    )
    config = dataclasses.replace(
        config, regulator_centre=None, regulator_end=None, regulators=regs, outer_loop=outer
    )
    log = simulate_cascade(config, scenario.duration_s)
    events = switching_events(log.t, log.signals["active_regulator"])
    times = sorted(e["time_s"] for e in events)
    if len(times) < 2:
        return {}
    return {f"N-region E6 (N = {len(pts)})": min(b - a for a, b in zip(times[:-1], times[1:]))}


def e6_switch_times() -> dict:
    """E6's scheduled case (eq. 16 with C_red_E, closed loop) on the compiled kernel:
    ``{"E6 scheduled": shortest time between switches [s]}`` (empty if fewer than two)."""
    scenario = next(c for c in load_scenario("e6_switching").cases if c.name == "scheduled")
    log = simulate_cascade_kernel(scenario_to_config(scenario), scenario.duration_s)
    times = sorted(e["time_s"] for e in switching_events(log.t, log.signals["active_regulator"]))
    if len(times) < 2:
        return {}
    return {"E6 scheduled": min(b - a for a, b in zip(times[:-1], times[1:]))}
