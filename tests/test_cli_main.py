"""The ``biped-zmp`` entry point: one parser, every subcommand, --version, python -m."""

import argparse
import importlib
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import biped_zmp
from biped_zmp.cli.commands_campaign import spec_from_args
from biped_zmp.cli.commands_simulate import select_scenarios
from biped_zmp.cli.main import EXAMPLES, build_parser, load_registered, main
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.design.chain import paper_regulator
from biped_zmp.pipeline.experiments import read_controller, write_controller
from biped_zmp.sysid.identification import identify_lti
from biped_zmp.sysid.linearize import linearize_prototype

SUBCOMMANDS = {
    "reproduce",
    "simulate",
    "scenarios",
    "loadstep",
    "linearize",
    "identify",
    "nyquist",
    "synthesize",
    "bench",
    "campaign",
    "design",
    "export-c",
    "robustness",
    "hil",
}


def _subcommands(parser):
    (action,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices


def test_one_parser_holds_every_subcommand_with_an_example():
    subs = _subcommands(build_parser())
    assert set(subs) == SUBCOMMANDS == set(EXAMPLES)
    for name, sub in subs.items():
        assert sub.epilog == f"example: {EXAMPLES[name]}"
        dests = {a.dest for a in sub._actions}
        assert {"out", "quiet", "func"} <= dests | set(sub._defaults), name


def test_campaign_options_keep_their_aliases():
    args = build_parser().parse_args(["campaign", "--scenario", "E1", "--jobs", "3"])
    assert args.scenarios == ["E1"] and args.workers == 3
    handler = load_registered(COMMANDS[args.command].handler)
    assert handler.__module__ == "biped_zmp.cli.commands_campaign"


def test_version(capsys):
    assert biped_zmp.__version__ and isinstance(biped_zmp.__version__, str)
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"biped-zmp {biped_zmp.__version__}"


def test_importing_main_module_does_not_run_the_cli(monkeypatch):
    monkeypatch.setattr(sys, "argv", ["biped-zmp", "frobnicate"])
    module = importlib.import_module("biped_zmp.__main__")
    assert module.main is main


def test_python_dash_m_runs_the_cli():
    result = subprocess.run(
        [sys.executable, "-m", "biped_zmp", "--version"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"biped-zmp {biped_zmp.__version__}"


def _all_parsers():
    parser = build_parser()
    return {"biped-zmp": parser, **_subcommands(parser)}


def test_every_help_shows_its_defaults_and_no_rst_markup():
    for name, parser in _all_parsers().items():
        text = parser.format_help()
        for mark in ("``", ":func:", ":class:", ":mod:", ":meth:", ".. "):
            assert mark not in text, (name, mark)
        formatter = parser._get_formatter()
        for action in parser._actions:
            if not action.option_strings or action.nargs == 0:
                continue  # positionals and flags (store_true, --help, --version)
            assert "default" in formatter._expand_help(action), (name, action.dest)


def test_scenarios_prints_the_files_to_copy(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("e1_load_steps", "e6_switching"):
        assert name in out
    files = [line.split("file: ", 1)[1] for line in out.splitlines() if "file: " in line]
    assert len(files) == 6 and all(Path(f).is_file() for f in files)
    assert "E2 = e2_platform_step:tilt_step" in out and "cases: m05_front" in out


def test_loadstep_prints_the_band_writes_a_figure_and_null_for_never(tmp_path, capsys):
    """metrics.json holds plain JSON: no NaN literal; a run that has not settled is null, and
    the printout says so in words, with the band."""
    out = tmp_path / "load"
    assert main(["loadstep", "--duration", "1.2", "--band", "0.02", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "settling into +-0.02 of the reference: not settled by t = 1.20 s" in printed
    assert "None" not in printed and "nan" not in printed.lower()
    text = (out / "metrics.json").read_text()
    assert "NaN" not in text
    data = json.loads(text)
    assert {"open_loop", "closed_loop", "settling_band", "load"} <= set(data)
    for loop in ("open_loop", "closed_loop"):
        assert data[loop]["margin"] > 0 and data[loop]["settling_band"] == 0.02
    # 0.2 s after the load: the closed loop (about 0.9 s to settle) has not settled yet.
    assert data["closed_loop"]["settling_time_s"] is None and "null" in text
    assert (out / "loadstep.png").stat().st_size > 0 and (out / "loadstep.svg").exists()


SHORT = (
    "name: short_push\nduration_s: 1.2\nopen_loop_counterpart: true\n"
    "disturbances:\n  foot_loads:\n"
    "    - {mass_kg: 1.0, position_m: 0.09, place_time_s: 0.5}\n"
)


def test_simulate_a_case_of_a_file_with_a_controller_file(tmp_path, capsys):
    """NAME:CASE of a user's file, the duration and a controller file (the eq. 16 regulator
    as written by write_controller): metrics only, every settling time with its band."""
    path = tmp_path / "short.yaml"
    path.write_text(SHORT)
    ctrl = write_controller(tmp_path / "c.json", paper_regulator("eq16"), description="eq16")
    assert read_controller(ctrl).nstates == paper_regulator("eq16").nstates
    out = tmp_path / "out"
    assert (
        main(
            [
                "simulate",
                f"{path}:short_push",
                "--duration",
                "1.1",
                "--controller",
                str(ctrl),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert f"controller from {ctrl}" in printed
    assert "placed at +0.090 m: settling into +-0.0029 of the reference:" in printed
    metrics = json.loads((out / "short_push_1_1s_c_metrics.json").read_text())
    assert metrics["claims"] == [] and set(metrics["cases"]["short_push"]["loops"]) == {
        "closed",
        "open",
    }


def test_simulate_and_campaign_take_the_same_names():
    sset, shipped, changed = select_scenarios("e2_platform_step")
    assert [c.name for c in sset.cases] == ["tilt_step", "fixed_tilt"] and not changed
    assert sset.experiment == "E2"  # the whole shipped experiment: its claims are judged
    for name in ("E2", "e2_platform_step:tilt_step"):
        sset, shipped, changed = select_scenarios(name)
        # One case picked out of the two: renamed, no claims judged on it.
        assert [c.name for c in sset.cases] == ["tilt_step"] and changed
        assert sset.experiment == ""
    for name in ("E2", "e2_platform_step", "e2_platform_step:tilt_step"):
        args = build_parser().parse_args(["campaign", "--scenarios", name, "--samples", "2"])
        assert spec_from_args(args).scenarios
    sset, shipped, changed = select_scenarios("E1", duration_s=2.0, controller="ours")
    assert changed and sset.experiment == "" and sset.name == "e1_load_steps_m1_front_2s_ours"
    assert sset.cases[0].duration_s == 2.0 and sset.cases[0].controller == "ours"


def test_nyquist_reuses_the_identification_of_identify(tmp_path, capsys):
    """identify --out D writes D/identify; nyquist --out D reads it and runs no sweep."""
    g = linearize_prototype().minimal_trunk_to_zmp()
    w = np.logspace(-1, math.log10(30), 6)
    res = identify_lti(
        g,
        (20.0, 50.0),
        w,
        settle_time_s=2.0,
        min_measure_time_s=1.0,
        samples_per_period=64,
        max_sample_period_s=0.02,
    )
    (tmp_path / "identify").mkdir()
    res.save_npz(tmp_path / "identify" / "identification.npz")
    assert main(["nyquist", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert f"using the identification in {tmp_path / 'identify'}" in printed
    assert "running the identification sweep" not in printed
    assert not (tmp_path / "nyquist" / "identification.npz").exists()
    assert "min |1 + L|" in printed and "{" not in printed


def test_linearize_and_synthesize_print_a_table_not_json(tmp_path, capsys):
    assert main(["linearize", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "{" not in printed and "RHP zero" in printed and "eq. 10" in printed
    assert json.loads((tmp_path / "linearize" / "metrics.json").read_text())["models"]
    assert main(["synthesize", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "{" not in printed and "BST a-priori error bound" in printed
    assert "gamma: optimal" in printed and "||W_G T||" in printed
    # Eq. 14's nine states plus the roll-off weight's one; BST to eq. 16's six.
    for key, states in (("ours_full", 10), ("ours_reduced", 6)):
        path = tmp_path / "synthesize" / f"controller_{key}.json"
        assert read_controller(path).nstates == states and str(path) in printed
