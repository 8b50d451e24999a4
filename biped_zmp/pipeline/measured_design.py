"""The design chain on measured frequency responses, put together: the nominal fit of
:func:`biped_zmp.sysid.nominal_fit.fit_nominal_model` (the one ``biped-zmp identify`` runs,
with the same per-point weights when the data come from its CSV), then the design layer's
cover, synthesis, reduction and unscaling (:func:`biped_zmp.design.measured_chain.design_from_nominal`).
Caballero et al. 2004, secs. 7.1-7.2 and 10; ``docs/measured_design.md``.
"""

from __future__ import annotations

import numpy as np

from biped_zmp.design.frd import operating_point_label
from biped_zmp.design.measured_chain import MeasuredDesign, design_from_nominal, small_gain_text
from biped_zmp.design.measured_config import DesignConfig, check_config_against_data
from biped_zmp.design.measured_schedule import regulator_schedule, schedule_switching
from biped_zmp.sysid.frd_csv import MeasuredPoint
from biped_zmp.sysid.nominal_fit import NominalFit, fit_nominal_model
from biped_zmp.util.validation import fail

__all__ = [
    "MeasuredDesign",
    "fit_measured_nominal",
    "design_from_families",
    "design_operating_points",
    "regulator_schedule",
    "schedule_switching",
]


def fit_measured_nominal(
    families: dict, config: DesignConfig, *, quality=None, where: str = ""
) -> NominalFit:
    """:func:`~biped_zmp.sysid.nominal_fit.fit_nominal_model` with the config's band, roll-off
    corner and nominal form (``rigid``: eq. 9's poles; ``general``: a fitted denominator of
    ``denominator_order``, which must come out stable).  ``quality``: per-point weights in
    the pooled order (:meth:`MeasuredPoint.fit_quality`); None: every point weighs 1."""
    general = config.nominal == "general"
    try:
        nominal = fit_nominal_model(
            families,
            band_rad_s=config.band_rad_s,
            rigid_corner_rad_s=config.rigid_corner_rad_s,
            denominator="fit" if general else "eq9",
            denominator_band_rad_s=config.band_rad_s,
            denominator_order=config.denominator_order,
            quality=quality,
        )
    except ValueError as error:
        raise ValueError(f"{where}{' '.join(str(error).split())}") from None
    if general:
        poles = np.roots(nominal.denominator)
        if not (np.all(np.isfinite(nominal.denominator)) and np.all(poles.real < 0)):
            fail(
                f"{where}DesignConfig.nominal",
                "data whose fitted denominator of order "
                f"{config.denominator_order} is stable (poles "
                f"{np.round(np.sort_complex(poles), 4).tolist()}); use 'rigid' or another "
                "denominator_order",
                config.nominal,
            )
    return nominal


def design_from_families(
    families,
    config: DesignConfig | None = None,
    *,
    include_left_out: bool = False,
    operating_point=None,
    source: str | None = None,
) -> MeasuredDesign:
    """One operating point's design: ``families`` (amplitude -> FRD, every point weighing 1)
    or a :class:`~biped_zmp.sysid.frd_csv.MeasuredPoint` of a CSV, whose points the fit
    weighs as identify did (left-out points at 0 unless ``include_left_out``).

    Raises
    ------
    ValueError
        Data or choices that do not fit (one line naming the source, the operating point and
        the field).
    RuntimeError
        No stabilising controller for these weights and this cover.
    """
    config = DesignConfig() if config is None else config
    label = operating_point_label(operating_point) if operating_point is not None else None
    where = "".join(f"{p}: " for p in (source, label and f"operating point {label}") if p)
    quality = left_out = None
    if isinstance(families, MeasuredPoint):
        quality = families.fit_quality(include_left_out)
        left_out = families.left_out
        families = families.families
    check_config_against_data(config, families, where=where)
    nominal = fit_measured_nominal(families, config, quality=quality, where=where)
    return design_from_nominal(
        families,
        nominal,
        config,
        left_out=left_out,
        operating_point=operating_point,
        source=source,
    )


def design_operating_points(
    data_by_point: dict,
    config: DesignConfig | None = None,
    *,
    include_left_out: bool = False,
    source: str | None = None,
    progress=None,
) -> dict:
    """:func:`design_from_families` for every operating point; ``{point: MeasuredDesign}``."""
    if not data_by_point:
        fail(
            f"{source + ': ' if source else ''}operating points",
            "at least one operating point with data",
            data_by_point,
        )
    out = {}
    for point, data in data_by_point.items():
        out[point] = design_from_families(
            data,
            config,
            include_left_out=include_left_out,
            operating_point=point,
            source=source,
        )
        if progress is not None:
            d = out[point]
            progress(
                f"operating point {d.label}: c3 = {d.nominal.c3:.4g}, c0 = "
                f"{d.nominal.c0:.4g}, zero {d.nominal.rhp_zero_rad_s:.4g} rad/s, gamma = "
                f"{d.regulator.gamma:.4g}, {small_gain_text(d.small_gain)}"
            )
    return out
