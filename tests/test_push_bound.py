"""The linear program's bound on the push some trunk motion takes on one foot (Caballero et
al. 2004, sec. 4, eq. 2): its envelopes bound the exact statics, its optimum is feasible
when re-evaluated outside the solver, and it contains the trunk held still (the push's lever
in closed form)."""

import dataclasses
import math

import numpy as np
import pytest

from biped_zmp.experiments.push_bound import largest_push_any_trunk_motion, static_zmp_envelopes
from biped_zmp.model.params import MotorParams
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import single_support_eq2
from biped_zmp.simulation.single_support import SingleSupportConfig, TrunkPush
from biped_zmp.simulation.single_support_fast import prepare_fast

P = SingleSupportParams()


def test_the_envelopes_bound_the_exact_static_zmp():
    lower, upper, (g, z) = static_zmp_envelopes(P)
    c = P.motor_centres_rad
    # Between the hull's sample points too.
    mid = 0.5 * (g[1:] + g[:-1])
    zm = np.array([single_support_eq2(P, (c[0], v, c[2])).zmp_static for v in mid])
    for gg, zz in ((g, z), (mid, zm)):
        below = np.max(lower[:, 0] * gg[:, None] + lower[:, 1], axis=1)
        above = np.min(upper[:, 0] * gg[:, None] + upper[:, 1], axis=1)
        assert np.all(below <= zz + 1e-12) and np.all(zz <= above + 1e-12)
    # The trunk leaned fully back reaches 0.43 of the half-foot toward the heel (heel_reach).
    assert z[-1] == pytest.approx(-0.434, abs=2e-3)


@pytest.fixture(scope="module")
def bound():
    return largest_push_any_trunk_motion(0.3, params=P, step_s=0.01, settle_s=1.0)


def test_the_bound_contains_the_trunk_held_still(bound):
    """With the motors held the robot is one rigid body: a force F at h = 0.06 + 0.72 + 0.40 m
    above the sole moves the centre of pressure by F h / (m g), so the foot tips at
    F = (L/2) m g / h; the half-sine of that peak has the impulse 2 F T / pi.  Holding the
    trunk still is one of the LP's trajectories, so its bound is at least that."""
    h = P.foot.ankle_height_m + P.leg.length_m + P.push_height_above_hip_m
    peak = 0.5 * P.foot.length_m * P.total_mass_kg * P.gravity_m_per_s2 / h
    held = 2.0 * peak * 0.3 / math.pi
    assert held == pytest.approx(9.55, abs=0.05)
    assert bound.largest_push_N_s >= held
    anticipating = largest_push_any_trunk_motion(
        0.3, params=P, step_s=0.01, settle_s=1.0, anticipating=True
    )
    assert anticipating.largest_push_N_s >= bound.largest_push_N_s - 1e-9


def test_the_optimum_is_feasible_outside_the_solver(bound):
    """The returned trajectory keeps the ZMP's toe-side envelope within the foot and the
    trunk's voltage within 12 V (to the solver's feasibility tolerance), and is at rest
    until the push starts."""
    assert np.max(bound.zmp_upper) <= 1.0 + 1e-6
    assert np.max(np.abs(bound.trunk_voltage_V)) <= 12.0 + 1e-6
    before = bound.t_s <= 0.3
    assert np.all(bound.trunk_motor_rad[before] == pytest.approx(P.motor_centres_rad[1]))


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="push_duration_s"):
        largest_push_any_trunk_motion(0.0)
    with pytest.raises(ValueError, match="envelope_lines"):
        largest_push_any_trunk_motion(0.3, envelope_lines=1)


def test_a_held_program_is_the_inner_loop_alone():
    """A trunk program that holds the centre gives the run without one, sample by sample."""
    cfg = SingleSupportConfig(params=P, closed_loop=False, push=TrunkPush(impulse_N_s=2.5))
    fast = prepare_fast(cfg)
    table = np.zeros((3, 10))
    table[0] = P.motor_centres_rad[1]
    a = fast.simulate(cfg.push, 0.6)
    b = fast.simulate(cfg.push, 0.6, trunk_program=(0.1, table))
    for name in ("true_zmp", "motor_state", "motor_voltage_V"):
        assert np.array_equal(a[name], b[name])
    with pytest.raises(ValueError, match="trunk_program"):
        prepare_fast(SingleSupportConfig(params=P)).simulate(
            cfg.push, 0.6, trunk_program=(0.1, table)
        )


def test_the_hip_strategy_takes_a_one_second_push_the_inner_loop_alone_cannot():
    """On the nonlinear robot (the compiled cascade, the inner loop tracking the program): the
    LP's trunk motion for a 1 s push, planned with margins (ZMP within 0.8, 8 V), keeps the
    foot flat under 38.8 N s (0.9 of that plan's 43.1), where the trunk held tips; the inner
    loop alone takes 31.2 N s at 1 s (docs/single_support.md)."""
    volts = {
        f"{j}_motor": dataclasses.replace(MotorParams(), voltage_limit_V=8.0)
        for j in ("ankle", "trunk", "swing")
    }
    plan = largest_push_any_trunk_motion(1.0, params=P.replace(**volts), zmp_limit=0.8)
    # At least the trunk held still (rigid body, closed form of the 0.3 s case above), which
    # the inner loop alone already nearly reaches; the runs below show the LP's margin is real.
    h = P.foot.ankle_height_m + P.leg.length_m + P.push_height_above_hip_m
    held_still_N_s = (
        2.0 * (0.5 * P.foot.length_m * P.total_mass_kg * P.gravity_m_per_s2 / h) / math.pi
    )
    assert plan.largest_push_N_s > held_still_N_s
    impulse = 0.9 * plan.largest_push_N_s
    cfg = SingleSupportConfig(params=P, closed_loop=False, push=TrunkPush(duration_s=1.0))
    fast = prepare_fast(cfg)
    push = dataclasses.replace(cfg.push, impulse_N_s=impulse)
    held = fast.simulate(push, 3.3)
    hip = fast.simulate(push, 3.3, trunk_program=plan.trunk_program())
    assert held.mode_state[2] > 0  # tipped
    assert hip.mode_state[2] == 0 and np.max(np.abs(hip["true_zmp"])) < 0.97
    # The trunk leans back first, then is thrown forward with the push.
    trunk = hip["motor_state"][1]
    assert np.max(trunk) > 285.0 and np.min(trunk) < 100.0
