"""The run cache key: computed from the import closure of the simulation's root modules, so a
change to any module a simulation runs (and only those) recomputes the runs."""

import shutil

import pytest

from biped_zmp.experiments import runs
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.util import fingerprint


def test_the_closure_holds_the_monitors_the_sensor_faults_and_the_plant():
    closure = fingerprint.imported_modules(runs.SIMULATION_ROOTS)
    for module in (
        "biped_zmp.simulation.monitors",
        "biped_zmp.simulation.sensor_chain",
        "biped_zmp.model.sensor_faults",
        "biped_zmp.model.plant",
        "biped_zmp.model.prototype",
        "biped_zmp.simulation.cascade",
    ):
        assert module in closure, module
    # Plotting and reporting never change a simulation.
    assert not [m for m in closure if m.startswith(("biped_zmp.report", "biped_zmp.pipeline"))]


@pytest.fixture
def package_copy(tmp_path, monkeypatch):
    """A copy of the package, with util.fingerprint reading the copy."""
    copy = tmp_path / "biped_zmp"
    shutil.copytree(
        fingerprint.PACKAGE_ROOT, copy, ignore=shutil.ignore_patterns("__pycache__", "*.pyc")
    )
    monkeypatch.setattr(fingerprint, "PACKAGE_ROOT", copy)
    return copy


def _edit_a_comment(path):
    """Edit the first comment line of ``path`` (append one if it has none)."""
    lines = path.read_text().splitlines(keepends=True)
    k = next((i for i, line in enumerate(lines) if line.lstrip().startswith("# ")), None)
    if k is None:
        lines.append("# (edited)\n")
    else:
        lines[k] = lines[k].replace("# ", "# (edited) ", 1)
    path.write_text("".join(lines))


def test_editing_a_comment_of_a_model_module_changes_the_key(package_copy):
    case = load_scenario("e2_platform_step").cases[0]
    fp = runs.model_fingerprint()
    key = runs.run_key(case, "closed")
    _edit_a_comment(package_copy / "model" / "plant.py")
    assert runs.model_fingerprint() != fp
    assert runs.run_key(case, "closed") != key
    assert runs.run_key(case, "open") != runs.run_key(case, "open", fp)


def test_editing_a_module_outside_the_closure_keeps_the_key(package_copy):
    case = load_scenario("e2_platform_step").cases[0]
    key = runs.run_key(case, "closed")
    _edit_a_comment(package_copy / "report" / "html_report.py")
    assert runs.run_key(case, "closed") == key
