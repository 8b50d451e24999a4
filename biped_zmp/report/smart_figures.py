"""Figure of the SMART transmission (Caballero et al. 2004, Figs. 1-2, eq. 1): the exact
four-bar ratio against the fitted eq. 1."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.report.figures import save_figure

__all__ = ["smart_transmission_figure"]


def smart_transmission_figure(out_dir, params: PrototypeParams | None = None) -> list[Path]:
    """Write ``fig01_smart_transmission.{png,svg}``: q(gamma) and tr(q) for both joints, exact
    loop closure against the fitted eq. 1 and the controller's sin reading."""
    from matplotlib.figure import Figure  # heavy, and only when the figure is drawn

    p = PrototypeParams() if params is None else params
    fig = Figure(figsize=(10, 7))
    axes = fig.subplots(2, 2)
    for col, (name, lp, a) in enumerate(
        (("ankle", p.ankle_smart, 1 / 6), ("trunk", p.trunk_smart, 1 / 2))
    ):
        link = SmartLinkage(lp)
        lo, hi = link.toggle_motor_angles
        gamma = np.linspace(lo, hi, 801)[1:-1]
        q = np.array([link.joint_angle(g) for g in gamma])
        tr = np.array([link.transmission_ratio(g) for g in gamma])
        fit = link.fit_eq1()
        tr_eq1 = np.array([link.eq1_transmission_ratio(qq, fit) for qq in q])
        gc = lp.motor_angle_centre_rad
        ax = axes[0, col]
        ax.plot(gamma, q, label="exact four-bar")
        ax.plot(
            gamma,
            a * np.sin((gamma - gc) / lp.gear_ratio),
            "--",
            label=f"controller's reading {a:.3g} sin((gamma - {gc:g})/236)",
        )
        ax.set_xlabel("motor angle gamma [motor rad]")
        ax.set_ylabel("joint angle q [rad]")
        ax.set_title(f"{name}: q(gamma), travel between toggles")
        ax.legend(fontsize=8)
        ax = axes[1, col]
        inside = np.abs(q) < 0.995 * fit.q0_rad
        ax.semilogy(q[inside], tr[inside], label="exact dgamma/dq")
        ax.semilogy(
            q[inside],
            tr_eq1[inside],
            "--",
            label=f"eq. 1 fit (max rel. error {fit.max_relative_error:.1e} over "
            f"{fit.fit_fraction:.0%})",
        )
        ax.set_xlabel("joint angle q [rad]")
        ax.set_ylabel("transmission ratio tr [motor rad/rad]")
        ax.set_title(f"{name}: tr(q), unbounded at the toggles")
        ax.legend(fontsize=8)
        for a_ in axes[:, col]:
            a_.grid(True, alpha=0.3)
    fig.suptitle("SMART nonlinear transmission: exact kinematics vs eq. 1 (cf. paper Figs. 1-2)")
    return save_figure(fig, out_dir, "fig01_smart_transmission")
