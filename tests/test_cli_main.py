"""The ``biped-zmp`` entry point: one parser, every subcommand, --version, python -m."""

import argparse
import importlib
import json
import subprocess
import sys

import pytest

import biped_zmp
from biped_zmp.cli.main import EXAMPLES, build_parser, main

SUBCOMMANDS = {"reproduce", "simulate", "scenarios", "loadstep", "linearize", "identify",
               "nyquist", "synthesize", "bench", "campaign"}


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
    assert args.func.__module__ == "biped_zmp.cli.commands_campaign"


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
    result = subprocess.run([sys.executable, "-m", "biped_zmp", "--version"],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"biped-zmp {biped_zmp.__version__}"


def test_scenarios_lists_the_shipped_files(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for name in ("e1_load_steps", "e6_switching"):
        assert name in out


def test_loadstep_writes_null_for_what_never_settles(tmp_path, capsys):
    """metrics.json holds plain JSON: no NaN literal; a run that has not settled is null."""
    out = tmp_path / "load"
    assert main(["loadstep", "--duration", "1.2", "--out", str(out), "--quiet"]) == 0
    assert capsys.readouterr().out == ""
    text = (out / "metrics.json").read_text()
    assert "NaN" not in text
    data = json.loads(text)
    assert set(data) == {"open_loop", "closed_loop"}
    for loop in data.values():
        assert loop["margin"] > 0
    # 0.2 s after the load: the closed loop (about 0.9 s to settle) has not settled yet.
    assert data["closed_loop"]["settling_time_s"] is None and "null" in text
