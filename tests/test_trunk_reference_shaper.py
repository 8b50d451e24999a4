"""The acceleration-limited trunk set point: bounded acceleration, braking inside the travel,
transparent to a slow set point, scalar conversion."""

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd

from biped_zmp.controllers.trunk_reference_shaper import (
    TrunkReferenceShaper,
    TrunkReferenceShaper_,
    TrunkReferenceShaperParams,
    shaped_reference_step,
)

P = TrunkReferenceShaperParams(
    acceleration_limit_motor_rad_s2=240.0,
    speed_limit_motor_rad_per_s=250.0,
    min_motor_rad=-90.0,
    max_motor_rad=560.0,
    initial_motor_rad=270.0,
)


def _run(command, n):
    state = (P.initial_motor_rad, 0.0, 0.0)
    out = []
    for k in range(n):
        pos, speed = command(k * P.sample_period_s)
        state = shaped_reference_step(P, state, pos, speed)
        out.append(state)
    return np.array(out)


def test_a_set_point_that_stops_at_the_travel_limit_is_braked_inside_it():
    """The command runs to the limit at 250 motor rad/s and stops there in one sample: the
    shaped set point never exceeds the acceleration limit nor the travel."""

    def command(t):
        pos = min(270.0 + 250.0 * t, P.max_motor_rad)
        return pos, (250.0 if pos < P.max_motor_rad else 0.0)

    out = _run(command, 4000)
    assert np.max(np.abs(out[:, 2])) <= P.acceleration_limit_motor_rad_s2 + 1e-9
    assert np.max(out[:, 0]) <= P.max_motor_rad
    assert np.max(np.abs(out[:, 1])) <= P.speed_limit_motor_rad_per_s + 1e-9
    assert out[-1, 0] == pytest.approx(P.max_motor_rad, abs=0.5) and abs(out[-1, 1]) < 1.0


def test_a_slow_set_point_passes_through():
    """A 0.5 rad/s sinusoid of 50 motor rad (peak acceleration 12.5, far inside the limit)
    is followed within 0.1 motor rad once the start-up is over."""

    def command(t):
        return 270.0 + 50.0 * np.sin(0.5 * t), 25.0 * np.cos(0.5 * t)

    out = _run(command, 6000)
    t = np.arange(1, 6001) * P.sample_period_s
    late = t > 1.0
    assert np.max(np.abs(out[late, 0] - (270.0 + 50.0 * np.sin(0.5 * t[late])))) < 0.1


def test_the_system_matches_the_step_and_converts_to_autodiff():
    system = TrunkReferenceShaper(P)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, [300.0, 10.0, 0.0])
    update = system.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector()
    assert np.allclose(update, shaped_reference_step(P, (270.0, 0.0, 0.0), 300.0, 10.0))
    ad = system.ToAutoDiffXd()
    assert isinstance(ad, TrunkReferenceShaper_[AutoDiffXd])


def test_bad_limits_name_the_field():
    with pytest.raises(ValueError, match="max_motor_rad"):
        TrunkReferenceShaperParams(240.0, 250.0, 10.0, 0.0, 5.0)
    with pytest.raises(ValueError, match="acceleration_limit_motor_rad_s2"):
        TrunkReferenceShaperParams(0.0, 250.0, 0.0, 10.0, 5.0)
