"""The command line answers at once: ``--help``, ``--version``, ``scenarios`` and every
subcommand's ``--help`` import none of Drake, numba, matplotlib, python-control or scipy
(measured with ``python -X importtime``, whose report lists every module imported)."""

import subprocess
import sys

import pytest

from biped_zmp.cli.registry import COMMANDS

HEAVY = ("pydrake", "numba", "matplotlib", "control", "scipy")


def _imported(argv, *, module: str = "biped_zmp.cli.main", marker=None) -> set:
    result = subprocess.run(
        [sys.executable, "-X", "importtime", *(["-m", module] if module else []), *argv],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    names = set()
    for line in result.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip())
    assert (marker or "biped_zmp.cli.registry") in names  # the report is read, not empty
    return names


def _heavy(names: set) -> list:
    return sorted(n for n in names if n.split(".")[0] in HEAVY)


@pytest.mark.parametrize(
    "argv", [["--help"], ["--version"], ["scenarios"]] + [[c, "--help"] for c in sorted(COMMANDS)]
)
def test_answers_without_heavy_imports(argv):
    assert _heavy(_imported(argv)) == [], argv


def test_the_check_sees_a_heavy_import():
    # A command's own module (what runs it) imports Drake: the check reports it (it can
    # fail).
    names = _imported(
        ["-c", "import biped_zmp.cli.commands_loadstep"],
        module="",
        marker="biped_zmp.cli.commands_loadstep",
    )
    assert "pydrake" in {n.split(".")[0] for n in names}


def test_light_commands_cover_the_required_ones():
    assert {"reproduce", "bench", "simulate", "scenarios", "loadstep", "design"} <= set(COMMANDS)
