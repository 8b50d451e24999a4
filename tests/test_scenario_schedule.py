"""A scenario naming a ``schedule.yaml`` as its controller (Caballero et al. 2004, sec. 10, the
regulators switched by operating region, generalised to N regions)."""

import dataclasses
import json
import math

import numpy as np
import pytest
import yaml

from biped_zmp.design.frd import make_frd
from biped_zmp.experiments import runs as X
from biped_zmp.experiments.scenarios import load_scenario, scenario_to_config
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.measured_design import design_from_families
from biped_zmp.pipeline.measured_outputs import write_design_outputs

OMEGA = np.logspace(-1, math.log10(30.0), 20)
POINTS = (270.0, 370.0, 470.0)  # the centre and 100, 200 motor rad out


@pytest.fixture(scope="module")
def schedule_path(tmp_path_factory):
    """Eq. 9 families with +-30 % high-frequency perturbations, one design reused at three
    trunk operating points, written as biped-zmp design writes it."""
    s = 1j * OMEGA
    g = np.polyval([7.1, 0.0, -144.1], s) / np.polyval(pm.G_P_DEN, s)
    families = {
        a: make_frd(g * (1 + 0.3 * k * s / (s + 20.0)), OMEGA)
        for a, k in ((20, -1), (50, 0), (100, 1))
    }
    design = design_from_families(families, operating_point=270.0)
    designs = {p: dataclasses.replace(design, operating_point=p) for p in POINTS}
    out = tmp_path_factory.mktemp("design") / "design"
    write_design_outputs(designs, out, figures=False)
    return out / "schedule.yaml"


def _scenario_file(tmp_path, controller: str):
    path = tmp_path / "scheduled.yaml"
    path.write_text(
        yaml.safe_dump(
            {
                "name": "scheduled",
                "duration_s": 2.0,
                "controller": controller,
                "initial_trunk_offset_motor_rad": 200.0,
                "zmp_reference": None,
                "disturbances": {
                    "foot_loads": [{"mass_kg": 1.0, "position_m": -0.08, "place_time_s": 0.5}]
                },
            }
        )
    )
    return path


def test_a_schedule_file_is_the_cascades_n_regulators(schedule_path, tmp_path):
    sset = load_scenario(_scenario_file(tmp_path, str(schedule_path)))
    cfg = scenario_to_config(sset.cases[0])
    assert cfg.regulators is not None and len(cfg.regulators) == len(POINTS)
    assert cfg.regulator_centre is None
    assert len(cfg.outer_loop.switch_thresholds_motor_rad) == len(POINTS) - 1
    # The open-loop counterpart has no controller.
    assert scenario_to_config(sset.cases[0], closed_loop=False).regulators is None


def test_the_schedules_content_keys_the_cache(schedule_path, tmp_path):
    sset = load_scenario(_scenario_file(tmp_path, str(schedule_path)))
    key = X.run_key(sset.cases[0], "closed", "f")
    doc = yaml.safe_load(schedule_path.read_text())
    copy = tmp_path / "copy.yaml"
    copy.write_text(yaml.safe_dump(doc, sort_keys=False) + "# edited\n")
    moved = dataclasses.replace(sset.cases[0], controller=str(copy))
    assert X.run_key(moved, "closed", "f") != key


def test_a_scheduled_scenario_runs_and_switches(schedule_path, tmp_path):
    result = X.run_experiment(_scenario_file(tmp_path, str(schedule_path)), tmp_path / "out")
    closed = result.metrics["scheduled"].closed
    assert np.isfinite(closed.margin) and closed.time_outside_support_s == 0.0
    # Starting 200 motor rad out, the loop starts in the outermost region.
    assert int(np.asarray(result.log("scheduled")["active_regulator"])[0][0]) == len(POINTS) - 1


def test_a_missing_schedule_is_one_line(tmp_path):
    with pytest.raises(ValueError, match="controller.*schedule.yaml"):
        load_scenario(_scenario_file(tmp_path, str(tmp_path / "nothing.yaml")))


def test_simulate_runs_a_schedule_given_as_the_controller(schedule_path, tmp_path, capsys):
    """``simulate FILE --controller schedule.yaml``: the schedule as every case's controller,
    as a scenario's ``controller:`` runs it (its N regulators and boundaries)."""
    from biped_zmp.cli.main import main

    scenario = _scenario_file(tmp_path, "eq16")
    out = tmp_path / "out"
    args = ["simulate", str(scenario), "--controller", str(schedule_path), "--out", str(out)]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert f"controller from {schedule_path.resolve()}" in printed
    metrics = json.loads(next(out.glob("*_metrics.json")).read_text())
    closed = metrics["cases"]["scheduled"]["loops"]["closed"]
    # Starting 200 motor rad out, the loop starts in the outermost of the schedule's regions.
    assert closed["switching"] and closed["switching"][0]["from"] == len(POINTS) - 1
    # A broken schedule is one line naming the option, before any simulation.
    bad = tmp_path / "bad.yaml"
    bad.write_text("regions: 3\n")
    assert main(["simulate", str(scenario), "--controller", str(bad), "--out", str(out)]) != 0
    err = capsys.readouterr().err
    assert "--controller" in err and "\n" not in err.strip()
