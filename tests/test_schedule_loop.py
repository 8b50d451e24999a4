"""The scheduled loop over three trunk operating points in an E6-like run (Caballero et al.
2004, sec. 10, Fig. 27, with three regions instead of two): the trunk starts 250 motor rad out,
1 kg at the heel pulls it to the centre and its removal sends it back, through every region.

Fast: eq. 16 scaled by 1 / the SMART gain ratio at each point (the plant's trunk gain scales by
that ratio to first order, ``biped_zmp.design.chain.smart_gain_ratio``). Slow: the whole chain,
regulators designed on the prototype linearized at each point, written as ``schedule.yaml`` by
the design outputs and read back by :func:`load_regulator_schedule`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_zmp.design.chain import smart_gain_ratio
from biped_zmp.experiments.metrics import settling_time
from biped_zmp.experiments.scenarios import static_zmp
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import PrototypeParams
from biped_zmp.pipeline.designed_schedule_run import designed_three_region_run
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    build_cascade_diagram,
    default_outer_loop_params,
    default_regulator,
)

PROTOTYPE = PrototypeParams()
CENTRE = PROTOTYPE.trunk_smart.motor_angle_centre_rad
OFFSETS = (0.0, 125.0, 250.0)
#: Boundaries midway between the points' distances, 20 motor rad bands (the centre/end
#: default), as ``regulator_schedule`` writes them.
THRESHOLDS, BANDS = (62.5, 187.5), (20.0, 20.0)
START = CENTRE + 250.0
PLACE_S, REMOVE_S, DURATION_S = 1.0, 5.0, 9.0
#: The campaign's settling band on the ZMP error (CampaignSpec.settling_band).
BAND = 0.02


def _run(outer_loop, regulators):
    ankle = PROTOTYPE.ankle_smart.motor_angle_centre_rad
    zref = float(static_zmp(PROTOTYPE, ankle, START))
    config = CascadeConfig(
        prototype=PROTOTYPE,
        outer_loop=outer_loop,
        regulators=tuple(regulators),
        zmp_reference=zref,
        foot_loads=[FootLoad(1.0, -0.08, PLACE_S, REMOVE_S)],
        initial_trunk_motor_rad=START,
    )
    return build_cascade_diagram(config).simulate(DURATION_S), zref


def _check_scheduled_run(log, zref, params) -> dict:
    assert log.outcome.completed, log.outcome.reason
    t = log.t
    active = log["active_regulator"][0]
    gamma = log["trunk_motor_reference"][0]
    true_zmp = log["true_zmp"][0]
    zmp = log["zmp"][0]
    switches = np.flatnonzero(np.diff(active)) + 1
    path = [(int(active[k - 1]), int(active[k])) for k in switches]
    placed = [p for k, p in zip(switches, path) if t[k] < REMOVE_S]
    removed = [p for k, p in zip(switches, path) if t[k] >= REMOVE_S]
    # Every region, inward under the load and outward after it, one boundary at a time.
    assert placed == [(2, 1), (1, 0)] and removed == [(0, 1), (1, 2)]
    up, down = params.region_switch_up_motor_rad, params.region_switch_down_motor_rad
    for k, (a, b) in zip(switches, path):
        d = abs(gamma[k] - CENTRE)
        assert d > up[a] if b > a else d < down[b]
    # The ZMP stays inside the support (+-1 = the foot's edges).
    assert np.max(np.abs(true_zmp)) < 1.0
    # The position set point is continuous: at most the speed limit for the samples of one
    # log period (5 ms spans up to 6 samples of 0.9 ms).
    T = params.sample_period_s
    step = params.speed_limit_motor_rad_per_s * T * math.ceil((t[1] - t[0]) / T - 1e-9)
    assert np.max(np.abs(np.diff(gamma))) <= step + 1e-9
    # Stable: back inside the band after each event, and staying there.
    settle = [
        settling_time(t, zmp, zref, BAND, PLACE_S, REMOVE_S),
        settling_time(t, zmp, zref, BAND, REMOVE_S, None),
    ]
    assert all(s is not None for s in settle), settle
    return {
        "switch_times_s": [round(float(t[k]), 3) for k in switches],
        "settling_s": settle,
        "peak_error": float(np.max(np.abs(zmp - zref))),
        "final_error": float(zmp[-1] - zref),
        "max_abs_true_zmp": float(np.max(np.abs(true_zmp))),
        "trunk_distance_range": (
            float(np.min(np.abs(gamma - CENTRE))),
            float(np.max(np.abs(gamma - CENTRE))),
        ),
    }


def test_three_gain_scheduled_regions_in_an_e6_like_run():
    params = default_outer_loop_params(
        PROTOTYPE,
        switch_thresholds_motor_rad=THRESHOLDS,
        switch_hysteresis_bands_motor_rad=BANDS,
    )
    c16 = default_regulator()
    regulators = [c16 / smart_gain_ratio(CENTRE + o, PROTOTYPE) for o in OFFSETS]
    log, zref = _run(params, regulators)
    numbers = _check_scheduled_run(log, zref, params)
    print("gain-scheduled eq. 16, three regions:", numbers)


@pytest.mark.slow
def test_three_designed_regions_from_schedule_yaml_in_an_e6_like_run(tmp_path):
    """Fails with a transfer that continues the outgoing regulator's wound-up prediction at a
    switch under the speed limit: the trunk then runs through the centre (docs/bumpless.md)."""
    run = designed_three_region_run(tmp_path)
    designs, schedule = run.designs, run.schedule
    assert (tmp_path / "design" / "schedule.yaml").is_file()
    assert schedule.distances_motor_rad == OFFSETS
    assert schedule.params.region_thresholds_motor_rad == THRESHOLDS
    assert schedule.params.region_hysteresis_motor_rad == BANDS
    log, zref = _run(schedule.params, schedule.regulators)
    numbers = _check_scheduled_run(log, zref, schedule.params)
    numbers["small_gain"] = [round(d.small_gain.peak, 3) for d in designs.values()]
    numbers["c0"] = [round(d.nominal.c0, 2) for d in designs.values()]
    print("designed from schedule.yaml, three regions:", numbers)
