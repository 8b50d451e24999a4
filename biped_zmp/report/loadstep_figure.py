"""The figure of ``biped-zmp loadstep``: the ZMP of the open and the closed loop against time
after a mass is placed on the foot, with the settling band and the load instant (cf.
Caballero et al. 2004, sec. 8, Fig. 21)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from biped_zmp.report.figures import save_figure

__all__ = ["plot_loadstep"]


def plot_loadstep(
    runs: dict,
    out: Path,
    *,
    mass_kg: float,
    position_m: float,
    place_time_s: float,
    zmp_reference: float,
    band: float,
    band_text: str,
) -> list:
    """``runs``: label -> (t [s], ZMP [normalised], settling time after the placement [s] or
    None); writes ``loadstep.png`` / ``.svg`` under ``out`` and returns the paths."""
    fig = Figure(figsize=(7.5, 4.0))
    ax = fig.subplots()
    ax.axhspan(
        zmp_reference - band,
        zmp_reference + band,
        color="tab:green",
        alpha=0.15,
        lw=0,
        label=f"settling band +-{band_text}",
    )
    ax.axvline(place_time_s, color="0.4", lw=0.8, ls=":", label="load placed")
    for label, (t, z, ts) in runs.items():
        (line,) = ax.plot(t, z, lw=1.0, label=label.replace("_", " "))
        if ts is not None:
            ax.axvline(place_time_s + ts, color=line.get_color(), lw=0.8, ls="--")
    ax.axhline(zmp_reference, color="k", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("ZMP [normalised, +-1 = foot edges]")
    ax.set_title(
        f"{mass_kg:g} kg placed at {position_m:+.3f} m at t = {place_time_s:g} s "
        "(dashed: settled; cf. Caballero et al. 2004, Fig. 21)",
        fontsize=10,
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, out, "loadstep")
