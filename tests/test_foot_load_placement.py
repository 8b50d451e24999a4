"""Gradual placement of a foot load (Caballero et al. 2004, sec. 8.1: masses placed by hand)."""

import math

import numpy as np
import pytest

from biped_zmp.model.disturbances import FootLoad, FootLoadSource, foot_load_fraction
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.cascade import CascadeConfig, simulate_cascade


@pytest.mark.parametrize("shape", ["ramp", "cosine"])
def test_fraction_rises_and_falls_over_the_placement(shape):
    ld = FootLoad(2.0, 0.09, 1.0, 4.0, placement_s=0.5, placement_shape=shape)
    t = np.linspace(0.0, 6.0, 6001)
    f = np.array([ld.fraction_at(x) for x in t])
    assert f.min() == 0.0 and f.max() == 1.0
    assert np.all(np.diff(f[t < 4.0]) >= 0) and np.all(np.diff(f[t >= 4.0]) <= 0)
    # Halfway through the placement both shapes carry half the mass (linear: tau; half cosine:
    # (1 - cos(pi/2)) / 2 = 1/2).
    assert ld.fraction_at(1.25) == pytest.approx(0.5, abs=1e-12)
    assert ld.fraction_at(4.25) == pytest.approx(0.5, abs=1e-12)
    assert ld.fraction_at(1.5) == 1.0 and ld.fraction_at(4.5) == 0.0
    # A quarter of the way: linear 0.25, cosine (1 - cos(pi/4)) / 2 = 0.1464.
    quarter = 0.25 if shape == "ramp" else 0.5 * (1 - math.cos(math.pi / 4))
    assert ld.fraction_at(1.125) == pytest.approx(quarter, abs=1e-12)


def test_step_is_unchanged():
    assert foot_load_fraction(0.999, 1.0, 2.0, 0.0, 0) == 0.0
    assert foot_load_fraction(1.0, 1.0, 2.0, 0.0, 0) == 1.0
    assert foot_load_fraction(2.0, 1.0, 2.0, 0.0, 0) == 0.0


def test_source_scales_the_mass_in_its_slot():
    src = FootLoadSource([FootLoad(1.0, -0.08, 1.0, placement_s=0.4, placement_shape="ramp")])
    assert src.value_at(1.1) == pytest.approx([0.25, -0.08, 0.0, 0.0])
    assert src.value_at(2.0) == pytest.approx([1.0, -0.08, 0.0, 0.0])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"placement_s": 0.3}, "FootLoad.placement_s"),  # a step has no duration
        ({"placement_s": 0.3, "placement_shape": "smooth"}, "FootLoad.placement_shape"),
        ({"placement_s": -0.1, "placement_shape": "ramp"}, "FootLoad.placement_s"),
        ({"placement_s": 9.0, "placement_shape": "ramp"}, "FootLoad.placement_s"),
        ({"placement_s": 2.0, "placement_shape": "ramp", "remove_time_s": 2.0}, "remove_time_s"),
    ],
)
def test_bad_placement_names_the_field(kwargs, field):
    args = {"mass_kg": 1.0, "position_m": 0.09, "place_time_s": 1.0} | kwargs
    with pytest.raises(ValueError, match=field):
        FootLoad(**args)


def test_ramp_gives_the_closed_form_static_shift():
    """Open loop, 1 kg ramped onto the front over 0.3 s: once placed, the measured ZMP shift
    equals the statics m x / ((M + m) L/2) (the mass rests on the foot, which the platform
    carries rigidly) and the step placement's."""
    p = PrototypeParams()
    m, x = 1.0, 0.09
    expected = m * x / ((p.total_mass_kg + m) * 0.5 * p.foot.length_m)
    finals = []
    for kw in ({}, {"placement_s": 0.3, "placement_shape": "ramp"}):
        cfg = CascadeConfig(
            closed_loop=False, foot_loads=[FootLoad(m, x, 0.5, **kw)], log_period_s=0.01
        )
        log = simulate_cascade(cfg, 3.0)
        t, z = np.asarray(log.t), np.asarray(log["zmp"])[0]
        before = z[(t > 0.3) & (t < 0.5)].mean()
        after = z[t > 2.5].mean()
        finals.append(after - before)
    # The trunk held by the inner loop moves a little under the load's reaction: 2 %.
    assert finals[1] == pytest.approx(expected, rel=0.02)
    assert finals[1] == pytest.approx(finals[0], rel=1e-3)
