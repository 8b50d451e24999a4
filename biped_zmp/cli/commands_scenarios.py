"""``biped-zmp scenarios``: the shipped scenario files with their aliases, cases and paths.

Light: it reads the files' names, descriptions and case names as plain YAML (the full,
validated load is ``biped-zmp simulate``'s), so the listing needs no Drake.
"""

from __future__ import annotations

from biped_zmp.cli.arguments import add_command, say
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.experiments.catalog import (
    EXPERIMENT_CASES,
    EXPERIMENT_OPTIONAL_CASES,
    SCENARIO_ALIASES,
    SCENARIO_DIR,
    list_scenarios,
)
from biped_zmp.experiments.describe import describe_disturbances
from biped_zmp.util.yaml_files import load_yaml

__all__ = ["add_parsers", "scenario_summary", "cmd_scenarios"]


def add_parsers(subparsers) -> None:
    """Add ``scenarios``."""
    add_command(
        subparsers,
        "scenarios",
        COMMANDS["scenarios"].help,
        None,
        COMMANDS["scenarios"].example,
        out_default=None,
        out_help="also write the listing to OUT/scenarios.txt (an existing directory, or a "
        "new one inside an existing directory) (default: print it only)",
    )


def scenario_summary(name: str) -> dict:
    """``{"name", "description", "experiment", "paper_figure", "cases"}`` of a shipped file."""
    raw = load_yaml(SCENARIO_DIR / f"{name}.yaml", "scenario file") or {}
    cases = raw.get("cases") if isinstance(raw.get("cases"), list) else [raw]
    return {
        "name": raw.get("name") or name,
        "description": raw.get("description") or "",
        "experiment": raw.get("experiment") or "",
        "paper_figure": raw.get("paper_figure") or "",
        "cases": [str(c.get("name", "")) for c in cases if isinstance(c, dict)],
        "applied": {
            str(c.get("name", "")): describe_disturbances(
                c.get("disturbances") or {}, c.get("amplitude_rule")
            )
            for c in cases
            if isinstance(c, dict)
        },
    }


def _claim_cases(experiment: str) -> str:
    """The cases an experiment's claims read, in words (for a user's copy of the file)."""

    def name(key):
        return {"*": "every case", "[0]": "the first case"}.get(key, key)

    text = ", ".join(name(k) for k in EXPERIMENT_CASES.get(experiment, {}))
    optional = list(EXPERIMENT_OPTIONAL_CASES.get(experiment, {}))
    return text + (f" (and, if present, {', '.join(optional)})" if optional else "")


def cmd_scenarios(args) -> int:
    """``biped-zmp scenarios``: each shipped file with its aliases, cases and path."""
    by_file = {}
    for alias, target in SCENARIO_ALIASES.items():
        by_file.setdefault(target.split(":")[0], []).append(f"{alias} = {target}")
    lines = []
    p = lines.append
    for name in list_scenarios():
        sset = scenario_summary(name)
        first = str(sset["description"]).strip().splitlines()
        experiment, figure = sset["experiment"], sset["paper_figure"]
        p(f"{name}" + (f"  ({experiment}, paper Fig. {figure})" if experiment and figure else ""))
        if first:
            p(f"    {first[0]}")
        p(f"    cases: {', '.join(sset['cases'])}")
        for case, text in sset["applied"].items():
            p(f"      {case}: {text}")
        if experiment:
            p(f"    the {experiment} claims read: {_claim_cases(experiment)}")
        if name in by_file:
            p(f"    alias: {'; '.join(by_file[name])}")
        p(f"    file: {SCENARIO_DIR / (name + '.yaml')}")
    p("")
    p("To run your own: copy a file, edit it, run it (every field: docs/scenario_reference.md):")
    p(f"    cp {SCENARIO_DIR / 'e1_load_steps.yaml'} my.yaml && biped-zmp simulate my.yaml")
    text = "\n".join(lines) + "\n"
    say(args)(text, end="")
    if args.out is not None:
        args.out.mkdir(exist_ok=True)
        (args.out / "scenarios.txt").write_text(text)
        say(args)(f"wrote {args.out / 'scenarios.txt'}")
    return 0
