"""The switching certificate against simulation: the sampled scheduled loop run sample by sample
with the outer loop's own law (:func:`~biped_zmp.controllers.zmp_controller.
regional_outer_loop_law`, conditioning and hand-over included) on eq. 9's plant under a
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

from biped_zmp.controllers.zmp_controller import RegionalLoopConstants, regional_outer_loop_law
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


def _forced_constants(n_regions: int, target: int, g: float, T: float, can_condition):
    up = tuple(_FAR - 1.0 if i < target else _FAR + 1.0 for i in range(n_regions - 1))
    down = tuple(_FAR + 1.0 if i >= target else _FAR - 1.0 for i in range(n_regions - 1))
    return RegionalLoopConstants(
        T, -math.inf, math.inf, g - _FAR, up, down, math.inf, True, tuple(can_condition)
    )


def forced_switching_run(
    regulators,
    gains,
    period_samples: int,
    *,
    duration_s: float = 2.0,
    initial_zmp: float = 0.05,
    plant=None,
    record: bool = False,
):
    """Run the scheduled loop switching region every ``period_samples`` samples (0, 1, ...,
    N-1, 0, ...), each region's plant at its SMART gain ratio; returns a
    :class:`ForcedSwitchingRun` (and the state trajectory when ``record``)."""
    period = check_int("period_samples", period_samples, 1)
    regs = list(regulators)
    T = regs[0].sample_period_s
    gd = ct.sample_system(ct.ss(pm.plant_gp() if plant is None else plant), T, method="zoh")
    ap, bp, cp = np.asarray(gd.A), np.asarray(gd.B).ravel(), np.asarray(gd.C).ravel()
    # Initial state: the plant's output at initial_zmp, at rest along its own output direction.
    p = np.linalg.pinv(cp[None, :]).ravel() * initial_zmp
    g_prev, s_prev = 0.0, 0.0
    xs = [np.zeros(r.order) for r in regs]
    can = [bool(r.order) for r in regs]
    n_steps = int(round(duration_s / T))
    active = 0
    peak, switches = abs(initial_zmp), 0
    traj = [] if record else None

    def state():
        return np.concatenate([p, [g_prev, s_prev], *xs])

    z0 = np.linalg.norm(state())
    for k in range(n_steps):
        target = (k // period) % len(regs)
        y = gains[active] * float(cp @ p)  # the plant of the region in charge this sample
        e = y  # e = zmp - zmp_ref, reference 0 (ERROR_SIGN -1)
        v = [r.output(x, e) for r, x in zip(regs, xs)]
        g_new = g_prev + T * s_prev
        consts = _forced_constants(len(regs), target, g_new, T, can)
        g, s, new_active, dv = regional_outer_loop_law(consts, g_prev, s_prev, active, 0.0, v)
        for j, r in enumerate(regs):
            if r.order:
                xs[j] = r.A @ (xs[j] + r.K * dv[j]) + r.B * e
        p = ap @ p + bp * g_prev  # the inner loop follows the previous sample's set point
        g_prev, s_prev = g, s
        switches += int(new_active != active)
        active = new_active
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
    return (run, np.asarray(traj)) if record else run


def switching_checks(regulators, gains, dwell_samples, *, duration_s: float = 2.0) -> dict:
    """Forced switching at the proven dwell time (if any) and at 1, 2, 5 and 50 samples."""
    periods = [1, 2, 5, 50]
    if dwell_samples:
        periods.append(int(dwell_samples))
    return {
        int(k): forced_switching_run(regulators, gains, k, duration_s=duration_s).to_dict()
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
