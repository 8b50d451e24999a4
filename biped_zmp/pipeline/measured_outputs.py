"""The outputs of the design chain on measured data: figures (cf. Caballero et al. 2004,
Figs. 13-15, 18-19), ``design.md``, ``design.json`` and ``schedule.yaml``, written into place
only when everything succeeded; and :func:`run_measured_design`, the whole command.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
from pathlib import Path

import yaml

from biped_zmp.design.measured_chain import small_gain_text
from biped_zmp.design.measured_config import DesignConfig, _text
from biped_zmp.design.measured_schedule import SCHEDULE_HEADER, regulator_schedule
from biped_zmp.pipeline.measured_design import design_operating_points
from biped_zmp.report.measured_figures import design_figures
from biped_zmp.sysid.frd_csv import operating_point_label, read_frd_table
from biped_zmp.util.jsonio import write_json
from biped_zmp.util.validation import (
    fail,
    is_number,
)

__all__ = ["write_design_outputs", "run_measured_design"]


# ------------------------------------------------------------------------------ outputs
def _markdown(designs: dict, source: str | None) -> str:
    lines = [
        "# Regulator design from measured frequency responses",
        "",
        f"Data: `{source or 'families given in memory'}`, {len(designs)} operating "
        "point(s). Method: Caballero et al. 2004, secs. 7.1-7.2 and 10 "
        "(`docs/measured_design.md`). Error e = zmp - zmp_ref (normalised ZMP).",
        "",
    ]
    for d in designs.values():
        j = d.to_dict()
        nom, cov, syn, sg = j["nominal"], j["cover"], j["synthesis"], j["small_gain"]["reduced"]
        verdict = "passes" if sg["passes"] else "FAILS"
        gain = small_gain_text(d.small_gain).replace("|", r"\|")  # a table cell
        lines += [
            f"## Operating point {d.label}"
            + (" (trunk motor angle, motor rad)" if is_number(d.operating_point) else ""),
            "",
            "| quantity | value | unit |",
            "|---|---|---|",
            f"| families (amplitudes) | {', '.join(_text(a) for a in d.amplitudes)} | motor rad |",
            f"| frequencies, fit band | {j['data']['n_frequencies']} in "
            f"[{j['data']['frequency_range_rad_s'][0]:g}, "
            f"{j['data']['frequency_range_rad_s'][1]:g}]; band "
            f"[{d.config.band_rad_s[0]:g}, {d.config.band_rad_s[1]:g}] | rad/s |",
            f"| nominal G_P = (c3 s^2 - c0)/D(s), D {nom['denominator_source']} | "
            f"c3 = {nom['c3']:.5g}, c0 = {nom['c0']:.5g} (eq. 9: 7.1, 144.1) | "
            "ZMP/motor rad x (rad/s)^2, x (rad/s)^4 |",
            f"| DC gain -c0/a0 | {nom['dc_gain']:.5g} | normalised ZMP per motor rad |",
            f"| right-half-plane zero sqrt(c0/c3) | {nom['rhp_zero_rad_s']:.4g} | rad/s |",
            f"| cover W_G | order {cov['order']}, bounds every point: "
            f"{'yes' if cov['bounds_all_points'] else 'NO'}, largest deviation "
            f"{cov['largest_deviation']:.3g} | - |",
            f"| gamma_opt, gamma | {_fmt(syn['gamma_optimal'])}, {syn['gamma']:.4g} | - |",
            f"| reduced costs W_G T, W_P S, W_u C S | {syn['reduced_costs']['w_g_t']:.3f}, "
            f"{syn['reduced_costs']['w_p_s']:.3f}, {syn['reduced_costs']['w_u_c_s']:.3f} | - |",
            f"| regulator order (full -> BST) | {syn['full_order']} -> "
            f"{j['controller']['order']} (bound {syn['bst_error_bound']:.3g}, "
            f"{syn['bst_marginal']}) | - |",
            f"| small gain | {gain}: {verdict} | -, rad/s |",
            f"| sampled loop (ideal servo) | spectral radius "
            f"{j['discrete_loop']['spectral_radius']:.6f}, period "
            f"{d.config.sample_period_s * 1e3:g} ms, {d.config.discretization} | - |",
            "",
        ]
        if d.warnings:
            lines += ["Warnings:", ""] + [f"- {w}" for w in d.warnings] + [""]
    lines += [
        "Files: `design.json` (all numbers), `schedule.yaml` (the sampled regulator per "
        "region), `figures/` (Figs. 13-15, 18-19 per operating point).",
        "",
    ]
    return "\n".join(lines)


def _fmt(value) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _move_into_place(tmp: Path, out: Path) -> None:
    """Move the finished files from ``tmp`` into ``out`` (created if missing)."""
    if not out.exists():
        tmp.rename(out)
        return
    if not out.is_dir():
        fail("--out", "a directory (or a path that does not exist yet)", str(out))
    for item in tmp.iterdir():
        dest = out / item.name
        if dest.is_dir() and not dest.is_symlink():
            shutil.rmtree(dest)
        item.replace(dest)
    tmp.rmdir()


def write_design_outputs(
    designs: dict, out_dir, *, source: str | None = None, figures: bool = True
) -> list:
    """Write ``design.json``, ``design.md``, ``schedule.yaml`` and ``figures/`` under ``out_dir``.

    Everything is written into a temporary directory next to ``out_dir`` first and moved
    into place only when all of it succeeded. Returns the paths (relative to ``out_dir``).
    """
    if not designs:
        fail("designs", "at least one operating point's design", designs)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        fail("--out", "a directory (or a path that does not exist yet)", str(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        tmp.chmod(0o777 & ~_umask())  # mkdtemp makes it private; the result should not be
        doc = {
            "source": source,
            "method": "Caballero et al. 2004, secs. 7.1-7.2, 10",
            "units": {
                "frequency": "rad/s",
                "magnitude": "normalised ZMP per trunk motor rad",
                "operating_point": "trunk motor angle [motor rad] (or a label)",
                "controller": "zmp_error [normalised ZMP] -> trunk motor angle [motor rad]",
                "sample_period": "s",
            },
            "config": dataclasses.asdict(next(iter(designs.values())).config),
            "operating_points": {d.label: d.to_dict() for d in designs.values()},
        }
        write_json(tmp / "design.json", doc)
        (tmp / "design.md").write_text(_markdown(designs, source))
        (tmp / "schedule.yaml").write_text(
            SCHEDULE_HEADER
            + yaml.safe_dump(
                regulator_schedule(designs), sort_keys=False, default_flow_style=None, width=100
            )
        )
        if figures:
            for d in designs.values():
                design_figures(d, tmp / "figures")
        written = sorted(p.relative_to(tmp) for p in tmp.rglob("*") if p.is_file())
        _move_into_place(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return written


def run_measured_design(
    csv_path,
    out_dir,
    config: DesignConfig | None = None,
    *,
    operating_points=None,
    figures: bool = True,
    include_left_out: bool = False,
    progress=None,
) -> dict:
    """Read a measured CSV, design every (or the selected) operating point, write the outputs.

    ``operating_points``: labels or numbers to keep (default all). The fit leaves out the
    points the file flags (``left_out``), as identify's own fit did, unless
    ``include_left_out``. Nothing is written when any step fails. Returns
    ``{point: MeasuredDesign}``.
    """
    source = str(csv_path)
    data = read_frd_table(csv_path)
    if operating_points:
        data = _select(data, operating_points, source)
    designs = design_operating_points(
        data, config, include_left_out=include_left_out, source=source, progress=progress
    )
    write_design_outputs(designs, out_dir, source=source, figures=figures)
    return designs


def _select(data: dict, wanted, source: str) -> dict:
    labels = {operating_point_label(p): p for p in data}
    out = {}
    for w in wanted:
        key = operating_point_label(w)
        if key not in labels:
            try:
                key = operating_point_label(float(w))
            except (TypeError, ValueError):
                pass
        if key not in labels:
            fail(f"{source}: operating point", f"one with data in the file: {', '.join(labels)}", w)
        out[labels[key]] = data[labels[key]]
    return out
