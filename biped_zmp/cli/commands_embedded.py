"""``biped-zmp export-c``: the generated C99 controller module (``docs/embedded.md``)."""

from __future__ import annotations

import shutil
from pathlib import Path

from biped_zmp.cli.arguments import say
from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.embedded.build import check_compiles
from biped_zmp.embedded.codegen import generate_module, write_module
from biped_zmp.embedded.numbers import controller_numbers, export_config
from biped_zmp.pipeline.experiments import read_controller

__all__ = ["cmd_export_c"]


def _controller(choice):
    """(what export_config takes, its description): a name as it is; a YAML file as a
    schedule.yaml when it reads as one, else as a controller file (JSON/YAML)."""
    if not isinstance(choice, Path):
        return choice, choice
    if choice.suffix.lower() in (".yaml", ".yml"):
        try:
            load_regulator_schedule(choice)
            return choice, f"schedule {choice.name}"
        except ValueError as schedule_error:
            try:
                return read_controller(choice), f"controller file {choice.name}"
            except ValueError:
                raise schedule_error from None
    return read_controller(choice), f"controller file {choice.name}"


def cmd_export_c(args) -> int:
    """Generate, write and (with a compiler) strictly compile the module."""
    out = say(args)
    controller, description = _controller(args.controller)
    numbers = controller_numbers(export_config(controller), description)
    module = generate_module(numbers, float32=args.float32, sensor_filter=args.sensor_filter)
    paths = write_module(module, args.out)
    for p in paths:
        out(f"wrote {p}")
    for language, tool in (("c", "cc"), ("c++", "g++")):
        if shutil.which(tool) is None:
            out(f"{tool} not on PATH: the {language} compile check was skipped")
            continue
        check_compiles(args.out, language)
        for obj in Path(args.out).glob("*.o"):
            obj.unlink()
        out(f"compiles cleanly as {language} ({tool}, -Werror -pedantic)")
    out(
        f"{description}: {numbers.regulators} regulator(s) of order {list(numbers.orders)}, "
        f"{numbers.states} states, {'float' if args.float32 else 'double'}, "
        f"{args.sensor_filter} sensor filter"
    )
    return 0
