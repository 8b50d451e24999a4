"""The named choices of a measured design (``DesignConfig.nominal``, ``.marginal``,
``.cover_order``): plain constants, importing nothing, so that ``biped-zmp design --help``
lists them at once; :mod:`biped_zmp.design.measured_config` re-exports them."""

__all__ = ["NOMINAL_FORMS", "MARGINALS", "COVER_ORDER_AUTO"]

#: ``DesignConfig.nominal``: eq. 9's rigid numerator over its four far poles, or the rigid
#: numerator over a fitted (Levy/Sanathanan-Koerner) denominator of ``denominator_order``.
NOMINAL_FORMS = ("rigid", "general")
#: ``DesignConfig.marginal``: how the BST treats the kept slow poles. "auto" is the chain's
#: "factor" (eq. 16 keeps the integrator as a factor), or "split" when the synthesised
#: controller's relative degree is too low for it (a cover that stays small above the data).
MARGINALS = ("auto", "factor", "split")
#: ``DesignConfig.cover_order`` value that scans the orders (:func:`_auto_cover`).
COVER_ORDER_AUTO = "auto"
