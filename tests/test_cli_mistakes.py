"""A table of user mistakes: each is refused with one line naming the flag (or the YAML / API
field) and its allowed range; at the command line with exit code 2 and nothing written."""

import json
import math
from pathlib import Path

import pytest

from biped_zmp.cli.design_command import EXAMPLE_DIR
from biped_zmp.cli.main import main as cli_main
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.model.disturbances import FootLoad, PlatformSinusoid, PlatformStep
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

#: YAML files the rows refer to as {yaml:KEY}: a short scenario with one change.
_LOAD = "disturbances:\n  foot_loads:\n    - {mass_kg: 1.0, position_m: 0.09, place_time_s: 0.1}\n"
YAML = {
    "position": "name: x\nduration_s: 1.0\ndisturbances:\n  foot_loads:\n"
    "    - {mass_kg: 1.0, position_m: 0.5, place_time_s: 0.1}\n",
    "mass": "name: x\nduration_s: 1.0\ndisturbances:\n  foot_loads:\n"
    "    - {mass_kg: 25.0, position_m: 0.05, place_time_s: 0.1}\n",
    "duration": "name: x\nduration_s: -1\n" + _LOAD,
    "duration_huge": "name: x\nduration_s: 1e9\n" + _LOAD,
    "unknown_key": "name: x\nduration_s: 1.0\ncolour: red\n",
    "controller": "name: x\nduration_s: 1.0\ncontroller: pid\n",
    "reference": "name: x\nduration_s: 1.0\nzmp_reference: 1.5\n",
    "tilt": "name: x\nduration_s: 1.0\ndisturbances:\n  platform_steps:\n"
    "    - {amplitude_rad: 5.0, start_time_s: 0.1}\n",
    "log_period": "name: x\nduration_s: 1.0\nlog_period_s: 0.0\n",
    "event_after_end": "name: x\nduration_s: 1.0\ndisturbances:\n  foot_loads:\n"
    "    - {mass_kg: 1.0, position_m: 0.05, place_time_s: 2.0}\n",
    "experiment_cases": "name: mine\nexperiment: E3\ncases:\n"
    "  - {name: a, duration_s: 0.2}\n  - {name: b, duration_s: 0.2}\n",
    "not_a_mapping": "- 1\n- 2\n",
    # The same key twice: refused naming both lines, not the second value taken silently.
    "duplicate": "name: x\nduration_s: 1.0\ndisturbances:\n  foot_loads:\n"
    "    - mass_kg: 0.7\n      mass_kg: 3.0\n      position_m: 0.05\n",
}
#: A controller file that is not strictly proper (it cannot give a position set point).
BIPROPER_CONTROLLER = {"num": [1.0, 2.0], "den": [1.0, 3.0]}
#: Controller files the rows refer to as {ctrl:KEY} (written as KEY.json).
CONTROLLER_FILES = {
    "empty_den": {"num": [1.0], "den": []},
    "empty_num": {"num": [], "den": [1.0, 2.0]},
    "zero_num": {"num": [0.0], "den": [1.0, 2.0]},
    "leading_zero_den": {"num": [1.0], "den": [0.0, 1.0, 2.0]},
    "biproper_state_space": {"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[1.0]]},
    "zero_state_space": {"A": [[0.0]], "B": [[0.0]], "C": [[1.0]], "D": [[0.0]]},
}
#: Controller files as YAML ({yaml:KEY}): read as controller files, not as schedules.
YAML.update(
    {
        "controller_empty_den": "num: [1]\nden: []\n",
        "controller_duplicate": "num: [1]\nden: [1, 2, 0]\nnum: [2]\n",
    }
)
#: The example CSV of ``design --help`` with one cell changed ({csv:KEY}): (old row, new row).
CSV_EDITS = {
    # Line 7's phase: 1e6 deg among phases near 179 deg (taken mod 360 it is -80 deg).
    "phase_outlier": ("270,20,0.1,1.216625e-04,179.4600", "270,20,0.1,1.216625e-04,1e6"),
}

#: (id, argv, flag or field the line names, allowed range text it holds).
#: {out}: a fresh output directory; {file}: an existing file; {missing}: a path whose parent
#: does not exist; {yaml:KEY}: a file of YAML[KEY]; {ctrl}: BIPROPER_CONTROLLER as JSON;
#: {bin}: a binary file named binary.yaml; {csv}: the example CSV of ``design --help``.
CLI_MISTAKES = [
    ("loadstep_off_the_foot", ["loadstep", "--position", "0.5"], "--position", "[-0.1, 0.1] m"),
    ("loadstep_behind_the_heel", ["loadstep", "--position", "-0.2"], "--position", "[-0.1, 0.1] m"),
    ("loadstep_duration_huge", ["loadstep", "--duration", "1e9"], "--duration", "[1.1, 600] s"),
    (
        "loadstep_duration_before_load",
        ["loadstep", "--duration", "0.5"],
        "--duration",
        "[1.1, 600] s",
    ),
    ("loadstep_duration_nan", ["loadstep", "--duration", "nan"], "--duration", "[1.1, 600]"),
    ("loadstep_mass_negative", ["loadstep", "--mass", "-1"], "--mass", "(0, 20] kg"),
    ("loadstep_mass_heavy", ["loadstep", "--mass", "25"], "--mass", "(0, 20] kg"),
    ("loadstep_mass_text", ["loadstep", "--mass", "abc"], "--mass", "not a number"),
    ("loadstep_band_zero", ["loadstep", "--band", "0"], "--band", "(0, 1)"),
    ("loadstep_band_wide", ["loadstep", "--band", "1.5"], "--band", "(0, 1)"),
    ("out_is_a_file", ["loadstep", "--out", "{file}"], "--out", "a directory (this is a file)"),
    (
        "out_parent_missing",
        ["loadstep", "--out", "{missing}"],
        "--out",
        "a directory inside an existing directory",
    ),
    ("simulate_out_is_a_file", ["simulate", "E2", "--out", "{file}"], "--out", "a directory"),
    (
        "campaign_out_parent_missing",
        ["campaign", "--out", "{missing}"],
        "--out",
        "inside an existing directory",
    ),
    (
        "synthesize_out_parent_missing",
        ["synthesize", "--out", "{missing}"],
        "--out",
        "inside an existing directory",
    ),
    ("simulate_unknown_name", ["simulate", "E9"], "NAME[:CASE]", "e1_load_steps"),
    ("simulate_unknown_case", ["simulate", "e1_load_steps:nope"], "NAME[:CASE]", "m1_front"),
    (
        "simulate_missing_file",
        ["simulate", "nowhere/my.yaml"],
        "'nowhere/my.yaml'",
        "does not exist",
    ),
    ("yaml_binary_file", ["simulate", "{bin}"], "binary.yaml", "is not UTF-8 text"),
    ("out_on_proc", ["loadstep", "--out", "/proc/x"], "--out", "a directory you can write to"),
    ("simulate_jobs_huge", ["simulate", "E1", "--jobs", "100000"], "--jobs", "[1, 1024]"),
    (
        "simulate_duration_before_events",
        ["simulate", "e1_load_steps", "--duration", "0.5"],
        "--duration",
        "(1, 600] s",
    ),
    ("simulate_duration_huge", ["simulate", "E1", "--duration", "1e9"], "--duration", "(0, 600] s"),
    (
        "simulate_duration_negative",
        ["simulate", "E1", "--duration", "-1"],
        "--duration",
        "(0, 600] s",
    ),
    (
        "simulate_unknown_controller",
        ["simulate", "E1", "--controller", "pid"],
        "--controller",
        "eq16, eq15, ours",
    ),
    (
        "simulate_controller_missing",
        ["simulate", "E1", "--controller", "nowhere.json"],
        "--controller",
        "an existing controller file",
    ),
    (
        "simulate_controller_biproper",
        ["simulate", "E1", "--controller", "{ctrl}"],
        "--controller",
        "strictly proper",
    ),
    ("simulate_jobs_zero", ["simulate", "E1", "--jobs", "0"], "--jobs", "[1, "),
    ("campaign_samples_zero", ["campaign", "--samples", "0"], "--samples", "[1, 100000]"),
    ("campaign_unknown_scenario", ["campaign", "--scenarios", "E9"], "--scenarios", "E1"),
    (
        "campaign_unknown_case",
        ["campaign", "--scenarios", "e1_load_steps:nope"],
        "--scenarios",
        "m1_front",
    ),
    ("campaign_mass_rel", ["campaign", "--mass-rel", "1.0"], "--mass-rel", "[0, 1)"),
    ("campaign_noise_nan", ["campaign", "--noise-max", "nan"], "--noise-max", "[0, 50]"),
    (
        "campaign_batch_with_noise",
        ["campaign", "--path", "batch"],
        "--path",
        "when --noise-max > 0 (the batched path has no sensor noise",
    ),
    ("campaign_duration_zero", ["campaign", "--duration", "0"], "--duration", "(0, 600] s"),
    ("campaign_settling_band", ["campaign", "--settling-band", "0"], "--settling-band", "(0, 1)"),
    ("campaign_seed_negative", ["campaign", "--seed", "-1"], "--seed", "[0, "),
    ("campaign_chunk_zero", ["campaign", "--chunk-size", "0"], "--chunk-size", "[1, 1000]"),
    ("identify_frequencies", ["identify", "--frequencies", "4"], "--frequencies", "[5, 200]"),
    ("design_missing_csv", ["design", "nowhere/m.csv"], "'nowhere/m.csv'", "does not exist"),
    ("design_binary_csv", ["design", "{bin}"], "binary.yaml", "is not UTF-8 text"),
    (
        "design_duplicate_config_key",
        ["design", "{csv}", "--config", "{yaml:duplicate}"],
        "'mass_kg' is given twice",
        "at line 5 and at line 6",
    ),
    ("bench_parts", ["bench", "--parts", "xyz"], "--parts", "abcdef"),
    ("bench_repeats", ["bench", "--repeats", "0"], "--repeats", "[1, 100]"),
    ("reproduce_jobs", ["reproduce", "--jobs", "0"], "--jobs", "[1, "),
    # YAML files: the field path and its range (the loader's rule, one line).
    (
        "yaml_load_off_the_foot",
        ["simulate", "{yaml:position}"],
        "foot_loads[0].position_m",
        "[-0.1, 0.1] m",
    ),
    ("yaml_load_heavy", ["simulate", "{yaml:mass}"], "foot_loads[0].mass_kg", "(0, 20]"),
    ("yaml_duration_negative", ["simulate", "{yaml:duration}"], "duration_s", "(0, 600]"),
    ("yaml_duration_huge", ["simulate", "{yaml:duration_huge}"], "duration_s", "allowed range"),
    ("yaml_unknown_key", ["simulate", "{yaml:unknown_key}"], "colour", "allowed fields"),
    ("yaml_controller", ["simulate", "{yaml:controller}"], "controller", "eq16"),
    ("yaml_zmp_reference", ["simulate", "{yaml:reference}"], "zmp_reference", "(-1, 1)"),
    (
        "yaml_tilt_step",
        ["simulate", "{yaml:tilt}"],
        "platform_steps[0].amplitude_rad",
        "[-0.5, 0.5]",
    ),
    ("yaml_log_period", ["simulate", "{yaml:log_period}"], "log_period_s", "(0, 0.1]"),
    (
        "yaml_event_after_end",
        ["simulate", "{yaml:event_after_end}"],
        "foot_loads[0].place_time_s",
        "duration_s = 1.0",
    ),
    ("yaml_not_a_mapping", ["simulate", "{yaml:not_a_mapping}"], "not_a_mapping.yaml", "mapping"),
    (
        "yaml_duplicate_key",
        ["simulate", "{yaml:duplicate}"],
        "'mass_kg' is given twice",
        "at line 5 and at line 6",
    ),
    ("yaml_experiment_case_names", ["simulate", "{yaml:experiment_cases}"], "cases", "level_mean"),
    # Controller files: each field named, before any simulation, code generation or file.
    *(
        (f"{command}_controller_{key}", [*argv, "--controller", f"{{ctrl:{key}}}"], field, allowed)
        for command, argv in (
            ("simulate", ["simulate", "E1"]),
            ("export_c", ["export-c"]),
            ("robustness", ["robustness"]),
        )
        for key, field, allowed in (
            ("empty_den", ": den = []", "at least one coefficient, the leading one nonzero"),
            ("empty_num", ": num = []", "at least one nonzero coefficient"),
        )
    ),
    ("controller_zero_num", ["export-c", "--controller", "{ctrl:zero_num}"], ": num", "nonzero"),
    (
        "controller_leading_zero_den",
        ["simulate", "E1", "--controller", "{ctrl:leading_zero_den}"],
        ": den = [0.0, 1.0, 2.0]",
        "the leading one nonzero",
    ),
    (
        "controller_biproper_state_space",
        ["export-c", "--controller", "{ctrl:biproper_state_space}"],
        ": D = [[1.0]]",
        "strictly proper",
    ),
    (
        "controller_zero_state_space",
        ["export-c", "--controller", "{ctrl:zero_state_space}"],
        ": A, B, C",
        "not zero",
    ),
    (
        "controller_yaml_empty_den",
        ["export-c", "--controller", "{yaml:controller_empty_den}"],
        ": den = []",
        "at least one coefficient",
    ),
    (
        "controller_yaml_duplicate_key",
        ["simulate", "E1", "--controller", "{yaml:controller_duplicate}"],
        "'num' is given twice",
        "at line 1 and at line 3",
    ),
    (
        "robustness_unknown_controller",
        ["robustness", "--controller", "nosuch"],
        "--controller",
        "eq15, eq16, ours, all, a schedule.yaml or a controller file",
    ),
    (
        "hil_duration_before_events",
        ["hil", "--duration", "1"],
        "--duration",
        "(1, 600] s for e1_load_steps:m1_front",
    ),
    (
        "hil_fault_after_the_run",
        ["hil", "--fault", "dropped", "--fault-time", "30"],
        "--fault-time",
        "(0, 20) s",
    ),
    ("hil_case_without_case", ["hil", "--case", "e1_load_steps"], "--case", "SET:CASE, one of"),
    ("hil_unknown_case", ["hil", "--case", "E1:x"], "--case", "e1_load_steps"),
    (
        "hil_drake_plant_in_real_time",
        ["hil", "--plant", "drake", "--realtime"],
        "--plant",
        "'kernel' with --realtime or --fault",
    ),
    (
        "design_phase_outlier",
        ["design", "{csv:phase_outlier}"],
        "line 7, column phase_deg = 1000000.0",
        "within 360 deg of the phase at the neighbouring frequency 0.167955 rad/s",
    ),
    (
        "campaign_dask_not_an_address",
        ["campaign", "--dask", "notanaddress"],
        "--dask",
        "cannot reach the scheduler",
    ),
    (
        "identify_export_csv_under_a_file",
        ["identify", "--export-csv", "{file}/x.csv"],
        "--export-csv",
        "is a file",
    ),
]


def _argv(row_argv, tmp_path):
    (tmp_path / "afile.txt").write_text("keep")
    (tmp_path / "biproper.json").write_text(json.dumps(BIPROPER_CONTROLLER))
    places = {
        "{out}": str(tmp_path / "out"),
        "{file}": str(tmp_path / "afile.txt"),
        "{missing}": str(tmp_path / "no" / "deeper" / "out"),
        "{ctrl}": str(tmp_path / "biproper.json"),
        "{bin}": str(tmp_path / "binary.yaml"),
        "{csv}": str(EXAMPLE_DIR / "measured.csv"),
    }
    # A binary file with a .yaml name (a PNG's signature bytes).
    (tmp_path / "binary.yaml").write_bytes(b"\x89PNG\r\n\x1a\n\xf0\x9f\x00\xff")
    argv = []
    for a in row_argv:
        if a.startswith("{ctrl:"):
            key = a[6:-1]
            path = tmp_path / f"{key}.json"
            path.write_text(json.dumps(CONTROLLER_FILES[key]))
            a = str(path)
        if a.startswith("{csv:"):
            key = a[5:-1]
            old, new = CSV_EDITS[key]
            text = (EXAMPLE_DIR / "measured.csv").read_text()
            assert text.count(old) == 1
            path = tmp_path / f"{key}.csv"
            path.write_text(text.replace(old, new))
            a = str(path)
        if a.startswith("{file}/"):
            a = str(tmp_path / "afile.txt") + a[6:]
        if a.startswith("{yaml:"):
            key = a[6:-1]
            path = tmp_path / f"{key}.yaml"
            path.write_text(YAML[key])
            a = str(path)
        argv.append(places.get(a, a))
    if "--out" not in argv:
        argv += ["--out", places["{out}"]]
    return argv


def _row(row):
    return pytest.param(*row[1:4], id=row[0])


def test_the_table_holds_at_least_thirty_mistakes():
    assert len(CLI_MISTAKES) + len(API_MISTAKES) >= 30 and len(CLI_MISTAKES) >= 30
    ids = [r[0] for r in CLI_MISTAKES + API_MISTAKES]
    assert len(set(ids)) == len(ids)


@pytest.mark.parametrize("argv, field, allowed", [_row(r) for r in CLI_MISTAKES])
def test_cli_mistake_is_one_line_exit_2_and_nothing_written(
    argv, field, allowed, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    argv = _argv(argv, tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    code = cli_main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2, captured.err
    assert len(lines) == 1, captured.err
    line = lines[0]
    assert line.startswith("biped-zmp") and "error:" in line
    assert field in line and allowed in line, line
    assert "Traceback" not in captured.err + captured.out
    assert captured.out == ""
    # Nothing written: no output directory, no new files, the existing file untouched.
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "afile.txt").read_text() == "keep"


# ------------------------------------------------------------------ the Python API
#: (id, call, field, allowed range text): the dataclasses share the YAML's ranges.
API_MISTAKES = [
    ("api_foot_load_heavy", lambda: FootLoad(mass_kg=25.0), "FootLoad.mass_kg", "(0, 20]"),
    ("api_foot_load_text", lambda: FootLoad(mass_kg="1"), "FootLoad.mass_kg", "(0, 20]"),
    (
        "api_cascade_reference_text",
        lambda: CascadeConfig(zmp_reference="0"),
        "CascadeConfig.zmp_reference",
        "(-1, 1)",
    ),
    (
        "api_cascade_reference_edge",
        lambda: CascadeConfig(zmp_reference=1.0),
        "CascadeConfig.zmp_reference",
        "(-1, 1)",
    ),
    (
        "api_platform_step_rise",
        lambda: PlatformStep(rise_time_s=0.0),
        "PlatformStep.rise_time_s",
        "> 0",
    ),
    (
        "api_foot_load_off_the_foot",
        lambda: CascadeConfig(foot_loads=[FootLoad(position_m=0.5)]),
        "position_m",
        "[-0.1, 0.1]",
    ),
    (
        "api_platform_step_amplitude",
        lambda: PlatformStep(amplitude_rad=5.0),
        "PlatformStep.amplitude_rad",
        "[-0.5, 0.5]",
    ),
    (
        "api_platform_sinusoid_amplitude",
        lambda: PlatformSinusoid(amplitude_rad=3.0),
        "PlatformSinusoid.amplitude_rad",
        "[-0.5, 0.5]",
    ),
    (
        "api_cascade_log_period",
        lambda: CascadeConfig(log_period_s=5.0),
        "CascadeConfig.log_period_s",
        "(0, 0.1]",
    ),
]


@pytest.mark.parametrize("make, field, allowed", [_row(r) for r in API_MISTAKES])
def test_api_mistake_is_one_value_error_naming_the_field(make, field, allowed):
    with pytest.raises(ValueError) as info:
        make()
    message = str(info.value)
    assert len(message.splitlines()) == 1
    assert field in message and allowed in message, message


def test_yaml_numbers_as_engineers_write_them(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("name: short\nduration_s: 1e-1\nlog_period_s: 5e-3\n")
    case = load_scenario(path).cases[0]
    assert math.isclose(case.log_period_s, 5e-3) and math.isclose(case.duration_s, 0.1)


def test_an_unknown_signal_lists_the_names():
    log = build_cascade_diagram(CascadeConfig()).simulate(0.02)
    with pytest.raises(KeyError) as info:
        log["nope"]
    assert "zmp" in str(info.value) and "true_zmp" in str(info.value)


def test_the_design_help_example_runs_as_printed(tmp_path, capsys, monkeypatch):
    """``biped-zmp design --help`` prints an example whose files ship with the package; run
    as printed (from a fresh directory) it designs the example and passes its checks."""
    import shlex

    from biped_zmp.cli.main import build_parser

    monkeypatch.chdir(tmp_path)
    epilog = build_parser()._subparsers._group_actions[0].choices["design"].epilog
    line = next(x for x in epilog.splitlines() if x.startswith("example: "))
    argv = shlex.split(line[len("example: ") :])
    assert argv[0] == "biped-zmp" and all(
        Path(a).is_file() for a in argv if a.endswith((".csv", ".yaml"))
    )
    assert cli_main(argv[1:] + ["--quiet", "--no-figures"]) == 0, capsys.readouterr().err
    doc = json.loads((tmp_path / "design" / "design.json").read_text())
    (point,) = doc["operating_points"].values()
    assert point["failed_checks"] == [] and point["small_gain"]["reduced"]["passes"]
