"""The command line answers at once: ``--help``, ``--version``, ``scenarios`` and the light
subcommands' ``--help`` import none of Drake, numba, matplotlib or python-control
(measured with ``python -X importtime``, whose report lists every module imported)."""

import subprocess
import sys

import pytest

from biped_zmp.cli.registry import COMMANDS, LIGHT_PARSERS

HEAVY = ("pydrake", "numba", "matplotlib", "control", "scipy")


def _imported(argv) -> set:
    result = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "biped_zmp.cli.main", *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    names = set()
    for line in result.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip())
    assert "biped_zmp.cli.registry" in names  # the report is read, not empty
    return names


def _heavy(names: set) -> list:
    return sorted(n for n in names if n.split(".")[0] in HEAVY)


LIGHT_COMMANDS = sorted(name for name, c in COMMANDS.items() if c.parser in LIGHT_PARSERS)


@pytest.mark.parametrize(
    "argv", [["--help"], ["--version"], ["scenarios"]] + [[c, "--help"] for c in LIGHT_COMMANDS]
)
def test_answers_without_heavy_imports(argv):
    assert _heavy(_imported(argv)) == [], argv


def test_the_check_sees_a_heavy_import():
    # A command that needs Drake is reported as importing it (the check can fail).
    assert "pydrake" in {n.split(".")[0] for n in _imported(["loadstep", "--help"])}


def test_light_commands_cover_the_required_ones():
    assert {"reproduce", "bench", "simulate", "scenarios"} <= set(LIGHT_COMMANDS)
