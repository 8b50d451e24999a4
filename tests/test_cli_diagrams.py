"""The scripts in diagrams/: each builds, prints, draws and simulates one Drake diagram."""

import runpy
from pathlib import Path

import pytest

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"

#: script -> (short-run arguments, text its output must hold)
SCRIPTS = {
    "cascade.py": (
        ["--duration", "1.5"],
        ["biped_plant", "zmp_hinf_controller", "peak |ZMP - reference|", "settling time"],
    ),
    "inner_loop.py": (
        ["--duration", "0.3"],
        ["motor_space_plant", "sliding_mode_controller", "within 2% of the step"],
    ),
    "identification_rig.py": (
        ["--frequency", "5", "--settle", "0.5", "--measure", "0.5"],
        ["force_sensor_zmp_estimator", "eq. 9 G_P(jw)", "measured / eq. 9"],
    ),
}


def test_the_folder_holds_exactly_these_scripts():
    assert sorted(p.name for p in DIAGRAMS.glob("*.py")) == sorted(SCRIPTS)


@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_script_runs_and_writes_its_diagram(script, tmp_path, capsys):
    args, expected = SCRIPTS[script]
    main = runpy.run_path(str(DIAGRAMS / script), run_name="diagram_script")["main"]
    assert main(["--out", str(tmp_path), *args]) == 0
    out = capsys.readouterr().out
    for text in expected:
        assert text in out, out
    stem = Path(script).stem
    dot = (tmp_path / f"{stem}.dot").read_text()
    assert dot.startswith("digraph") and "->" in dot
    assert f"wrote {tmp_path / (stem + '.dot')}" in out
