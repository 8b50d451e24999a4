"""``biped-zmp``: command-line entry point.

Subcommands
-----------
reproduce   the main job on built-in defaults: simulate the cascade on the paper's load step
            (1 kg at the foot front), open and closed loop; write figures and metrics.json.
simulate    one load-step run with options.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _load_step_figure(logs: dict, out: Path, title: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for label, log in logs.items():
        axes[0].plot(log.t, log["zmp"][0], label=f"{label}: measured (filtered)")
        axes[0].plot(log.t, log["true_zmp"][0], lw=0.6, alpha=0.6, label=f"{label}: true CoP")
        axes[1].plot(log.t, log["trunk_reference"][0], label=f"{label}: trunk set point")
        axes[1].plot(log.t, log["state"][1], lw=0.6, label=f"{label}: trunk motor")
        axes[2].plot(log.t, log["sliding_variables"][1], lw=0.5, label=f"{label}: phi_2")
    axes[0].set_ylabel("ZMP [normalised, +-1 = foot edge]")
    axes[1].set_ylabel("trunk motor angle [motor rad]")
    axes[2].set_ylabel("sliding variable phi_2 [motor rad/s]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(title)
    fig.tight_layout()
    paths = []
    for ext in ("png", "svg"):
        path = out / f"load_step.{ext}"
        fig.savefig(path, dpi=120)
        paths.append(path)
    plt.close(fig)
    return paths


def _run_load_step(mass_kg: float, position_m: float, duration_s: float, closed: bool):
    from biped_zmp.cascade import CascadeConfig, build_cascade_diagram
    from biped_zmp.disturbances import FootLoad

    config = CascadeConfig(foot_loads=[FootLoad(mass_kg, position_m, 1.0)], closed_loop=closed)
    return build_cascade_diagram(config).simulate(duration_s)


def _load_step_metrics(log, t_step: float = 1.0, band: float = 0.02) -> dict:
    import numpy as np

    t, z = log.t, log["zmp"][0]
    after = t >= t_step
    outside = np.nonzero(np.abs(z[after]) > band)[0]
    settle = float(t[after][outside[-1]] - t_step) if outside.size else 0.0
    return {"peak_abs_zmp": float(np.abs(z[after]).max()), "final_zmp": float(z[-1]),
            "settling_time_s": settle if (outside.size == 0 or outside[-1] < after.sum() - 1)
            else None, "band": band}


def cmd_simulate(args) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    logs, metrics = {}, {}
    for closed in (False, True):
        label = "closed loop" if closed else "open loop"
        t0 = time.perf_counter()
        logs[label] = _run_load_step(args.mass, args.position, args.duration, closed)
        metrics[label] = _load_step_metrics(logs[label])
        metrics[label]["wall_s"] = time.perf_counter() - t0
        if not args.quiet:
            print(f"{label}: peak |ZMP| {metrics[label]['peak_abs_zmp']:.4f}, final "
                  f"{metrics[label]['final_zmp']:.4f}, settling {metrics[label]['settling_time_s']}"
                  f" s ({metrics[label]['wall_s']:.1f} s wall)")
    paths = _load_step_figure(
        logs, out, f"Load step: {args.mass} kg at {args.position} m on the foot (cf. paper Fig. 21)")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if not args.quiet:
        print("wrote", ", ".join(str(p) for p in paths), "and", out / "metrics.json")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="biped-zmp", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for name, help_text in (("reproduce", "the main job on built-in defaults"),
                            ("simulate", "one load-step experiment, open and closed loop")):
        p = sub.add_parser(name, help=help_text,
                           epilog=f"example: biped-zmp {name} --out out")
        p.add_argument("--out", default="out", help="output directory (default: out)")
        p.add_argument("--mass", type=float, default=1.0, help="load mass [kg] (default 1)")
        p.add_argument("--position", type=float, default=0.09,
                       help="load position forward of the ankle [m] (default 0.09)")
        p.add_argument("--duration", type=float, default=5.0, help="simulated time [s]")
        p.add_argument("--quiet", action="store_true", help="print nothing but errors")
        p.set_defaults(func=cmd_simulate)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as error:  # user errors: one line, exit 2
        print(f"biped-zmp: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
