"""``biped-zmp loadstep``: one mass placed on the foot, open and closed loop (eq. 16).

Prints the peak ZMP deviation, the settling time into ``--band`` (the experiments' definition:
on the ZMP averaged over 0.5 s) and the limits the run hit for both loops, writes
``OUT/metrics.json`` and the figure ``OUT/loadstep.{png,svg}`` (cf. Caballero et al. 2004,
Fig. 21).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from biped_zmp.cli.args_loadstep import (
    EXAMPLE,
    MAX_DURATION_S,
    MAX_MASS_KG,
    PLACE_TIME_S,
    ZMP_REFERENCE,
    add_parser,
)
from biped_zmp.cli.arguments import say
from biped_zmp.experiments.metrics import settling_time, stability_margin
from biped_zmp.experiments.run_metrics import SETTLING_AVERAGE_S, limits_hit
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.pipeline.experiments import format_band, settling_text
from biped_zmp.report.loadstep_figure import plot_loadstep
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
from biped_zmp.util.jsonio import write_json

__all__ = [
    "EXAMPLE",
    "PLACE_TIME_S",
    "MAX_DURATION_S",
    "MAX_MASS_KG",
    "ZMP_REFERENCE",
    "add_parser",
    "cmd_loadstep",
]


def cmd_loadstep(args) -> int:
    """``biped-zmp loadstep``: one load step on the foot, open and closed loop."""
    out = Path(args.out)
    p = say(args)
    p(
        f"{args.mass:g} kg placed at {args.position:+.3f} m at t = {PLACE_TIME_S:g} s, "
        f"{args.duration:g} s simulated, ZMP reference {ZMP_REFERENCE:g}"
    )
    result = {
        "load": {"mass_kg": args.mass, "position_m": args.position, "place_time_s": PLACE_TIME_S},
        "duration_s": args.duration,
        "zmp_reference": ZMP_REFERENCE,
        "settling_band": args.band,
    }
    runs = {}
    for closed in (False, True):
        label = "closed_loop" if closed else "open_loop"
        t0 = time.perf_counter()
        config = CascadeConfig(
            foot_loads=[FootLoad(args.mass, args.position, PLACE_TIME_S)],
            closed_loop=closed,
            zmp_reference=ZMP_REFERENCE,
        )
        cascade = build_cascade_diagram(config)
        log = cascade.simulate(args.duration)
        t, z = np.asarray(log.t), np.asarray(log["zmp"])[0]
        ts = settling_time(
            t, z, ZMP_REFERENCE, args.band, t_start=PLACE_TIME_S, average_s=SETTLING_AVERAGE_S
        )
        outer = getattr(cascade.outer_loop, "params", None)
        hit = limits_hit(
            log,
            dataclasses.asdict(outer) if outer is not None else {},
            config.prototype.ankle_motor.voltage_limit_V,
            PLACE_TIME_S,
        )
        result[label] = {
            "margin": stability_margin(t, z, ZMP_REFERENCE, t_start=PLACE_TIME_S),
            "settling_time_s": ts,
            "settling_band": args.band,
            "final_zmp": float(z[-1]),
            "limits": hit,
            "wall_s": time.perf_counter() - t0,
        }
        runs[label] = (t, z, ts)
        r = result[label]
        p(
            f"  {label.replace('_', ' '):11s}  peak |ZMP - reference| {r['margin']:.4f}; "
            + settling_text(
                ts,
                args.band,
                window_end_s=float(t[-1]),
                final_deviation=r["final_zmp"] - ZMP_REFERENCE,
            )
            + f"; {r['wall_s']:.1f} s wall"
        )
        p("               limits hit: " + ("; ".join(hit.named()) or "none"))
    out.mkdir(exist_ok=True)
    figures = plot_loadstep(
        runs,
        out,
        mass_kg=args.mass,
        position_m=args.position,
        place_time_s=PLACE_TIME_S,
        zmp_reference=ZMP_REFERENCE,
        band=args.band,
        band_text=format_band(args.band),
    )
    result["figures"] = [str(f) for f in figures]
    path = write_json(out / "metrics.json", result)
    p(
        f"  (settling times count from the load instant, t = {PLACE_TIME_S:g} s, on the ZMP "
        f"averaged over {SETTLING_AVERAGE_S:g} s; limits: fraction of the time from it)"
    )
    p(f"wrote {path} and {', '.join(Path(f).name for f in result['figures'])}")
    return 0
