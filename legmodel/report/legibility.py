"""Whether a figure's text can be read at the size the book shows it.

A figure is shown at its drawn width (its tight bounding box at the figure's dpi, 100 CSS px per
inch), or narrower where it is wider than the text column (``plots.COLUMN_PX``): the browser
scales it, and its text with it. Text under ``MIN_TEXT_PX`` there is unreadable at 1280 px. In a
notebook's kernel every figure shown is measured (``watch``); one too small says so in a warning
under it, on the page, which the book's tests look for (``ILLEGIBLE``).
"""

from __future__ import annotations

import warnings

from .plots import COLUMN_PX

__all__ = ["MIN_TEXT_PX", "ILLEGIBLE", "smallest_text", "watch"]

#: The smallest text a figure may show [CSS px] at the column's width (the issue's 9 px).
MIN_TEXT_PX = 9.0
#: The words that start the warning under a figure whose text is too small.
ILLEGIBLE = "Figure text too small"


def smallest_text(fig) -> tuple[float, str]:
    """The smallest visible text of ``fig`` in CSS px as the book shows it, and that text."""
    from matplotlib.text import Text

    fig.draw_without_rendering()  # the layout without the pixels: the PNG is rendered once, after
    shown_px = fig.get_tightbbox().width * fig.dpi
    scale = min(1.0, COLUMN_PX / shown_px) if shown_px > 0 else 1.0
    texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
    if not texts:
        return float("inf"), ""
    small = min(texts, key=lambda t: t.get_fontsize())
    return float(small.get_fontsize() / 72 * fig.dpi * scale), small.get_text()


def watch() -> None:
    """In an IPython kernel: every figure shown as PNG is measured first, and a warning names one
    whose text is under ``MIN_TEXT_PX``. Call after the PNG format is chosen (``page.crisp_figures``)."""
    from IPython import get_ipython
    from matplotlib.figure import Figure

    shell = get_ipython()
    if shell is None:
        return
    png = shell.display_formatter.formatters["image/png"]
    show = png.lookup_by_type(Figure)
    if getattr(show, "measured", False):
        return

    def measured(fig, *args, **kwargs):
        px, text = smallest_text(fig)
        if px < MIN_TEXT_PX:
            warnings.warn(f"{ILLEGIBLE}: {px:.1f} px at the column's width (under {MIN_TEXT_PX:g}), "
                          f"in {text[:40]!r}", stacklevel=2)
        return show(fig, *args, **kwargs)

    measured.measured = True
    png.for_type(Figure, measured)
