"""N-region scheduling of the outer loop (Caballero et al. 2004, sec. 10 generalised): the
region rule, a list of two regulators as the centre/end pair, hysteresis and bumpless transfer
at every boundary, and the one-line errors of the region parameters (the law against the
former centre/end law: tests/test_bumpless_transfer.py)."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

from biped_zmp.controllers.zmp_controller import (
    ZmpControllerParams,
    ZmpHinfController,
    discretize_regulator,
    paper_eq16_regulator,
    region_of,
)
from biped_zmp.paper.equations import SAMPLE_PERIOD_S

T = SAMPLE_PERIOD_S
C16 = paper_eq16_regulator()


def pi_position(kp=2.0, ki=5.0):
    """A PI speed regulator kp + ki/s written as a position regulator (kp s + ki)/s^2."""
    return ct.tf([kp, ki], [1.0, 0.0, 0.0])


class Stepper:
    """One sample per call, inputs fixed exactly (as tests/test_zmp_controller.py)."""

    def __init__(self, system):
        self.sys = system
        self.ctx = system.CreateDefaultContext()
        self.sys.get_zmp_measured_input_port().FixValue(self.ctx, [0.0])

    def step(self, reference):
        s, c = self.sys, self.ctx
        s.get_zmp_reference_input_port().FixValue(c, [reference])
        c.SetDiscreteState(s.EvalUniquePeriodicDiscreteUpdate(c))
        trunk = s.get_trunk_motor_reference_output_port().Eval(c).copy()
        return trunk, s.get_active_regulator_output_port().Eval(c)[0]

    def internal(self):
        return self.ctx.get_discrete_state(self.sys.internal_state_index()).get_value().copy()


# ------------------------------------------------------------------------------ the rule
def test_region_of_crosses_each_boundary_with_its_band():
    up, down = (60.0, 160.0), (40.0, 140.0)  # boundaries 50 +- 10 and 150 +- 10
    assert region_of(up, down, 0, 59.9) == 0 and region_of(up, down, 0, 60.1) == 1
    assert region_of(up, down, 1, 45.0) == 1 and region_of(up, down, 1, 39.9) == 0
    assert region_of(up, down, 1, 159.0) == 1 and region_of(up, down, 1, 160.5) == 2
    assert region_of(up, down, 2, 141.0) == 2 and region_of(up, down, 2, 139.0) == 1
    # A jump across both bands in one sample lands in the far region, both ways.
    assert region_of(up, down, 0, 170.0) == 2 and region_of(up, down, 2, 10.0) == 0
    assert region_of((), (), 0, 1e6) == 0  # one region: nothing to cross


def test_regulators_list_of_two_is_the_centre_end_controller_bit_for_bit():
    p = ZmpControllerParams(switch_threshold_motor_rad=30.0, switch_hysteresis_motor_rad=10.0)
    reg_e = pi_position(80.0, 30.0)
    a = Stepper(ZmpHinfController(60.0 * C16, reg_e, p))
    b = Stepper(ZmpHinfController(params=p, regulators=[60.0 * C16, reg_e]))
    errors = np.concatenate([np.full(3000, 1.0), np.full(3000, -1.0)])
    actives = set()
    for e in errors:
        ta, aa = a.step(e)
        tb, ab = b.step(e)
        assert np.array_equal(ta, tb) and aa == ab
        actives.add(aa)
    assert np.array_equal(a.internal(), b.internal())
    assert actives == {0.0, 1.0}  # the run crossed the boundary


# ------------------------------------------------------------------------------ N regions
THREE = dict(
    switch_thresholds_motor_rad=(40.0, 100.0),
    switch_hysteresis_bands_motor_rad=(10.0, 20.0),
)


def _three_regulators():
    return [60.0 * C16, pi_position(80.0, 30.0), pi_position(40.0, 60.0)]


def test_three_regions_hysteresis_bumpless_and_continuity():
    st = Stepper(
        ZmpHinfController(params=ZmpControllerParams(**THREE), regulators=_three_regulators())
    )
    rec = []

    def drive(e, until):
        for _ in range(100000):
            before = st.internal()
            trunk, act = st.step(e)
            rec.append((trunk[0], trunk[1], act, e, before))
            if until(trunk[0], act):
                return
        raise AssertionError("did not reach the target")

    drive(1.0, lambda g, a: a == 2 and g - 270.0 > 125.0)
    drive(-1.0, lambda g, a: a == 0 and g - 270.0 < 20.0)
    g = np.array([r[0] for r in rec])
    s = np.array([r[1] for r in rec])
    act = np.array([r[2] for r in rec])
    d = np.abs(g - 270.0)
    sw = np.flatnonzero(np.diff(act)) + 1
    assert act[sw].tolist() == [1, 2, 1, 0]
    up, down = (45.0, 110.0), (35.0, 90.0)
    for k, (boundary, outward) in zip(sw, ((0, True), (1, True), (1, False), (0, False))):
        if outward:
            assert d[k] > up[boundary] and d[k - 1] <= up[boundary]
        else:
            assert d[k] < down[boundary] and d[k - 1] >= down[boundary]
    # Held inside each band on the way back: the outer region below its up-switch distance.
    assert np.any((d < up[1]) & (act == 2)) and np.any((d < up[0]) & (act == 1))
    vlim = ZmpControllerParams().speed_limit_motor_rad_per_s
    assert np.max(np.abs(np.diff(g))) <= vlim * T + 1e-12
    regs, sl = st.sys.regulators, st.sys.regulator_state_slices()
    assert len(regs) == 3 and len(sl) == 3
    for k in sw:
        out = int(act[k - 1])
        x_out = rec[k][4][sl[out]]
        # The speed at the switch sample is the outgoing regulator's, from its own state.
        assert s[k] == pytest.approx(regs[out].output(x_out, rec[k][3]), rel=1e-12, abs=1e-12)
        # No bump: the step across the switch is of the size of the steps just before it.
        typical = np.max(np.abs(np.diff(s[k - 20 : k])))
        assert abs(s[k] - s[k - 1]) <= 2.0 * typical + 1e-9


def test_initial_region_and_region_count():
    p = ZmpControllerParams(**THREE, initial_trunk_motor_rad=270.0 + 70.0)
    sys = ZmpHinfController(params=p, regulators=_three_regulators())
    assert sys.region_count == 3 and sys.regulator_end is None
    ctx = sys.CreateDefaultContext()
    assert sys.get_active_regulator_output_port().Eval(ctx)[0] == 1
    for gamma, region in ((270.0, 0), (270.0 - 39.0, 0), (270.0 - 41.0, 1), (270.0 + 101.0, 2)):
        sys.set_initial_state(ctx, gamma)
        assert sys.get_active_regulator_output_port().Eval(ctx)[0] == region
    assert ZmpHinfController(C16).region_count == 1


def test_discrete_regulators_are_run_as_given():
    regs = _three_regulators()
    discrete = [discretize_regulator(r, T, "tustin", "position") for r in regs]
    p = ZmpControllerParams(**THREE)
    a = Stepper(ZmpHinfController(params=p, regulators=regs))
    b = Stepper(ZmpHinfController(params=p, regulators=discrete))
    for e in np.full(2000, 0.5):
        assert np.array_equal(a.step(e)[0], b.step(e)[0])
    with pytest.raises(ValueError, match=r"regulators\[1\].*sampled at the controller's period"):
        ZmpHinfController(
            params=p, regulators=[regs[0], discretize_regulator(regs[1], 2 * T), regs[2]]
        )


@pytest.mark.parametrize(
    ("params", "regulators", "field", "allowed"),
    [
        (
            dict(switch_thresholds_motor_rad=(100.0, 40.0)),
            3,
            "switch_thresholds_motor_rad",
            "strictly increasing",
        ),
        (dict(switch_thresholds_motor_rad=(0.0, 40.0)), 3, "switch_thresholds_motor_rad", "> 0"),
        (
            dict(switch_thresholds_motor_rad=(40.0, float("nan"))),
            3,
            "switch_thresholds_motor_rad",
            "finite",
        ),
        (
            dict(switch_thresholds_motor_rad=(40.0, 100.0, 150.0)),
            3,
            "switch_thresholds_motor_rad",
            "2 region boundaries for 3",
        ),
        (dict(), 3, "switch_thresholds_motor_rad", "2 region boundaries for 3"),
        (
            dict(switch_thresholds_motor_rad=(40.0, 100.0)),
            2,
            "switch_thresholds_motor_rad",
            "1 region boundaries for 2",
        ),
        (
            dict(
                switch_thresholds_motor_rad=(40.0, 50.0),
                switch_hysteresis_bands_motor_rad=(10.0, 12.0),
            ),
            3,
            "switch_hysteresis_bands_motor_rad",
            "do not overlap",
        ),
        (
            dict(switch_thresholds_motor_rad=(40.0, 50.0), switch_hysteresis_motor_rad=10.0),
            3,
            "switch_hysteresis_motor_rad",
            "do not overlap",
        ),
        (
            dict(switch_thresholds_motor_rad=(4.0, 50.0), switch_hysteresis_motor_rad=10.0),
            3,
            "switch_hysteresis_motor_rad",
            "first band",
        ),
        (
            dict(
                switch_thresholds_motor_rad=(40.0, 100.0), switch_hysteresis_bands_motor_rad=(10.0,)
            ),
            3,
            "switch_hysteresis_bands_motor_rad",
            "one width per region boundary",
        ),
        (
            dict(
                switch_thresholds_motor_rad=(40.0, 100.0),
                switch_hysteresis_bands_motor_rad=(10.0, -1.0),
            ),
            3,
            "switch_hysteresis_bands_motor_rad",
            ">= 0",
        ),
    ],
)
def test_region_parameters_fail_on_one_line(params, regulators, field, allowed):
    with pytest.raises(ValueError) as info:
        ZmpHinfController(
            params=ZmpControllerParams(**params), regulators=_three_regulators()[:regulators]
        )
    message = str(info.value)
    assert "\n" not in message and field in message and allowed in message


def test_regulator_arguments_fail_on_one_line():
    with pytest.raises(ValueError, match="either regulators or regulator_centre"):
        ZmpHinfController(C16, regulators=[C16])
    with pytest.raises(ValueError, match="a list of 1 to 16 controllers"):
        ZmpHinfController(regulators=[])
    with pytest.raises(ValueError, match="a list of 1 to 16 controllers"):
        ZmpHinfController(regulators=[C16, None, C16])
