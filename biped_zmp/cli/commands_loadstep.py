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

from biped_zmp.cli.arguments import add_command, float_in, say
from biped_zmp.experiments.metrics import settling_time, stability_margin
from biped_zmp.experiments.run_metrics import SETTLING_AVERAGE_S, limits_hit
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import FootParams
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

EXAMPLE = "biped-zmp loadstep --mass 2 --position -0.08 --band 0.01 --out load"

#: When the mass is placed [s]: after the start-up of the inner loop.
PLACE_TIME_S = 1.0
#: Longest simulated time [s] (the scenario files' limit; about 1 s of wall time each).
MAX_DURATION_S = 600.0
#: Heaviest load [kg] (FootLoad's range).
MAX_MASS_KG = 20.0
#: The ZMP reference of the run (normalised; the cascade's default).
ZMP_REFERENCE = 0.0


def add_parser(subparsers):
    """Add ``loadstep``; returns its parser."""
    foot = FootParams()
    rear, front = foot.rear_edge_position_m, foot.front_edge_position_m
    p = add_command(
        subparsers,
        "loadstep",
        "one mass placed on the foot, open and closed loop: ZMP peak, "
        "settling time into --band, figure",
        cmd_loadstep,
        EXAMPLE,
        description=f"Place --mass at --position on the foot at t = {PLACE_TIME_S:g} s and "
        "simulate the cascade with the ZMP loop off (open loop) and on (closed "
        "loop, eq. 16).  Prints, for each loop, the peak |ZMP - reference| after "
        "the load and the settling time: the time after placing the load from "
        "which |ZMP - reference| <= --band holds to the end of the run "
        "(biped_zmp.experiments.metrics.settling_time).  The experiments use a "
        "band per event instead (printed by biped-zmp simulate).",
    )
    p.add_argument(
        "--mass",
        type=float_in(0.0, MAX_MASS_KG, lo_open=True, unit="kg"),
        default=1.0,
        help=f"load mass [kg], at most {MAX_MASS_KG:g}",
    )
    p.add_argument(
        "--position",
        type=float_in(rear, front, unit="m (on the foot: heel edge to toe edge)"),
        default=0.09,
        help=f"load position forward of the ankle [m], from the heel "
        f"edge {rear:g} to the toe edge {front:g}",
    )
    p.add_argument(
        "--duration",
        type=float_in(PLACE_TIME_S + 0.1, MAX_DURATION_S, unit="s"),
        default=5.0,
        help=f"simulated time [s], {PLACE_TIME_S + 0.1:g} to "
        f"{MAX_DURATION_S:g} (about 1 s of wall time per simulated second and loop)",
    )
    p.add_argument(
        "--band",
        type=float_in(0.0, 1.0, lo_open=True, hi_open=True),
        default=0.02,
        help="settling band: half-width around the ZMP reference, in "
        "normalised ZMP (+-1 = the foot edges)",
    )
    return p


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
