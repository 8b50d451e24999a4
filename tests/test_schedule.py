"""``schedule.yaml`` (written by ``biped-zmp design``) as the outer loop's regulators and region
boundaries: what the loader returns, and every malformed file as one line."""

from __future__ import annotations

import copy
import dataclasses
import math

import control as ct
import numpy as np
import pytest
import yaml

from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.controllers.zmp_controller import ZmpControllerParams, ZmpHinfController
from biped_zmp.design.frd import make_frd
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.measured_design import design_from_families
from biped_zmp.pipeline.measured_outputs import write_design_outputs
from biped_zmp.simulation.cascade import CascadeConfig, default_outer_loop_params

OMEGA = np.logspace(-1, math.log10(30.0), 20)
POINTS = (470.0, 270.0, 370.0)  # distances 200, 0, 100 from the trunk centre


def _families():
    """Eq. 9 with +-30 % high-frequency perturbations (as tests/test_measured_design.py)."""
    s = 1j * OMEGA
    g = np.polyval([7.1, 0.0, -144.1], s) / np.polyval(pm.G_P_DEN, s)
    return {
        a: make_frd(g * (1 + 0.3 * k * s / (s + 20.0)), OMEGA)
        for a, k in ((20, -1), (50, 0), (100, 1))
    }


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """One design reused at three operating points, written by the design outputs:
    (design, schedule.yaml path, parsed document)."""
    design = design_from_families(_families(), operating_point=270.0)
    designs = {p: dataclasses.replace(design, operating_point=p) for p in POINTS}
    out = tmp_path_factory.mktemp("design") / "design"
    write_design_outputs(designs, out, figures=False)
    path = out / "schedule.yaml"
    return design, path, yaml.safe_load(path.read_text())


def _write(tmp_path, doc) -> str:
    path = tmp_path / "schedule.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return str(path)


def test_schedule_loads_innermost_first_with_its_boundaries(written):
    design, path, _ = written
    base = default_outer_loop_params(CascadeConfig().prototype)
    sched = load_regulator_schedule(path, base)
    assert sched.names == ("270", "370", "470")
    assert sched.distances_motor_rad == (0.0, 100.0, 200.0)
    p = sched.params
    assert p.region_thresholds_motor_rad == (50.0, 150.0)
    assert p.region_hysteresis_motor_rad == (20.0, 20.0)
    assert p.error_sign == pm.ERROR_SIGN and p.sample_period_s == base.sample_period_s
    # everything else is the base's
    assert p.trunk_max_motor_rad == base.trunk_max_motor_rad and p.k_ff == base.k_ff
    for reg in sched.regulators:
        np.testing.assert_array_equal(reg.A, design.discrete.A)
        np.testing.assert_array_equal(reg.K, design.discrete.K)
        assert reg.D == design.discrete.D and reg.method == "tustin"
    controller = ZmpHinfController(params=p, regulators=list(sched.regulators))
    assert controller.region_count == 3
    fields = sched.cascade_fields()
    assert fields["outer_loop"] is p and fields["regulators"] == sched.regulators


def test_loaded_regulator_is_s_times_the_designed_controller(written):
    """The sampled speed regulator from the file against s C(s) of the design's continuous
    controller (an object the file never saw), on the unit circle at 1 rad/s."""
    design, path, _ = written
    reg = load_regulator_schedule(path).regulators[0]
    w, T = 1.0, reg.sample_period_s
    z = np.exp(1j * w * T)
    sampled = reg.D + reg.C @ np.linalg.solve(z * np.eye(reg.order) - reg.A, reg.B)
    target = 1j * w * complex(np.squeeze(ct.evalfr(design.controller, 1j * w)))
    # Tustin's warping at 1 rad/s, 0.9 ms: (w T / 2)^2 / 3 = 6.8e-8
    assert abs(sampled / target - 1) < 1e-6


def test_one_region_runs_its_regulator_alone(written, tmp_path):
    _, _, doc = written
    one = {"switching": None, "regions": [doc["regions"][1]]}
    sched = load_regulator_schedule(_write(tmp_path, one))
    assert sched.params.switch_thresholds_motor_rad is None and len(sched.regulators) == 1
    assert (
        ZmpHinfController(params=sched.params, regulators=list(sched.regulators)).region_count == 1
    )


def _edited(doc, edit):
    d = copy.deepcopy(doc)
    edit(d)
    return d


@pytest.mark.parametrize(
    ("edit", "field", "allowed"),
    [
        (lambda d: d["regions"][0].pop("K"), "regions[0] fields", "missing K"),
        (lambda d: d["regions"][0].update(B=[1.0, 2.0]), "region '270'.B", "shape"),
        (lambda d: d["regions"][0].update(D="x"), "region '270'.D", "a finite number"),
        (
            lambda d: d["regions"][0].update(regulator_output="position"),
            "regulator_output",
            "'speed'",
        ),
        (
            lambda d: d["regions"][0].update(error_sign=1),
            "error_sign",
            "one value for every region",
        ),
        # matrices sampled at 0.9 ms read as 1 ms no longer realise s C(s)
        (lambda d: d["regions"][0].update(sample_period_s=1e-3), "region '270'", "within 1 %"),
        (
            lambda d: d["regions"][0].update(D=2 * d["regions"][0]["D"] + 1e3),
            "sampled regulator",
            "within 1 %",
        ),
        (
            lambda d: d["regions"][0].update(K=[0.0] * len(d["regions"][0]["K"])),
            "region '270'.K",
            "C K = 1",
        ),
        (lambda d: d.update(switching=None), "switching", "distance from the trunk centre"),
        (
            lambda d: d["switching"].update(thresholds_motor_rad=[50.0]),
            "thresholds_motor_rad",
            "2 numbers",
        ),
        (
            lambda d: d["switching"].update(thresholds_motor_rad=[120.0, 150.0]),
            "thresholds_motor_rad[0]",
            "between regions '270' and '370'",
        ),
        (
            lambda d: d["switching"].update(hysteresis_motor_rad=[20.0, 190.0]),
            "switching",
            "do not overlap",
        ),
        (
            lambda d: d["switching"].update(region_order=["270", "470", "370"]),
            "thresholds_motor_rad[1]",
            "between",
        ),
        (
            lambda d: d["switching"].update(region_order=["270", "370"]),
            "region_order",
            "each region name once",
        ),
        (
            lambda d: d["switching"].update(trunk_centre_motor_rad=300.0),
            "trunk_centre_motor_rad",
            "270",
        ),
        (lambda d: d.update(regions=[]), "regions", "non-empty list"),
    ],
)
def test_malformed_schedule_is_one_line(written, tmp_path, edit, field, allowed):
    _, _, doc = written
    with pytest.raises(ValueError) as info:
        load_regulator_schedule(_write(tmp_path, _edited(doc, edit)))
    message = str(info.value)
    assert "\n" not in message and field in message and allowed in message
    assert str(tmp_path) in message


def test_file_and_base_mistakes_are_one_line(written, tmp_path):
    _, path, _ = written
    with pytest.raises(ValueError, match="schedule file .*missing.yaml. does not exist"):
        load_regulator_schedule(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("regions: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_regulator_schedule(bad)
    with pytest.raises(ValueError, match="the outer loop's 0.001 s"):
        load_regulator_schedule(path, ZmpControllerParams(sample_period_s=1e-3))
    with pytest.raises(ValueError, match="base_params"):
        load_regulator_schedule(path, {"sample_period_s": 9e-4})
