"""Saving figures: every figure of the package is written as PNG and SVG by :func:`save_figure`."""

from __future__ import annotations

from pathlib import Path

__all__ = ["FIGURE_DPI", "FIGURE_FORMATS", "PNG_COMPRESS_LEVEL", "save_figure"]

#: Resolution of the PNG files [dots per inch].
FIGURE_DPI = 120
#: The files written per figure, in this order.
FIGURE_FORMATS = ("png", "svg")
#: zlib level of the PNG files: the same pixels as Pillow's default 6 for about 60 % of its
#: CPU time, in files about 6 % larger (docs/speed.md, "Eighth round").
PNG_COMPRESS_LEVEL = 3


def save_figure(fig, out_dir, stem: str) -> list[Path]:
    """Write ``fig`` as ``out_dir/stem.png`` and ``out_dir/stem.svg`` and close it.

    The layout is tightened first (:meth:`matplotlib.figure.Figure.tight_layout`); the PNG is
    drawn at :data:`FIGURE_DPI` and compressed at :data:`PNG_COMPRESS_LEVEL`.  Works for
    pyplot figures and for bare :class:`matplotlib.figure.Figure` objects.  Returns the paths
    written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    paths = []
    for ext in FIGURE_FORMATS:
        path = out / f"{stem}.{ext}"
        options = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if ext == "png" else {}
        fig.savefig(path, dpi=FIGURE_DPI, **options)
        paths.append(path)
    if getattr(fig.canvas, "manager", None) is not None:
        import matplotlib.pyplot as plt  # optional, heavy: only for figures pyplot manages

        plt.close(fig)
    else:
        fig.clear()  # a bare Figure is not registered anywhere; free its artists now
    return paths
