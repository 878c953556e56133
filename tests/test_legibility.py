"""A figure's smallest text is measured as the book shows it: scaled down with a figure wider than
the column, and a figure too small to read says so under it in the kernel."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from legmodel.report.legibility import MIN_TEXT_PX, smallest_text  # noqa: E402
from legmodel.report.plots import COLUMN_PX, FIGURE_WIDTH_IN  # noqa: E402


def _figure(width_in: float, points: float):
    fig, ax = plt.subplots(figsize=(width_in, 3), layout="constrained")
    ax.plot([0, 1], [0, 1])
    ax.set_title("a title", fontsize=12)
    ax.tick_params(labelsize=points)
    return fig


def test_text_at_the_column_width_is_its_size_at_100_px_per_inch():
    fig = _figure(FIGURE_WIDTH_IN, 7)
    px, text = smallest_text(fig)
    plt.close(fig)
    assert abs(px - 7 / 72 * 100) < 0.05 and text.strip()  # a tick label, not the title
    assert px >= MIN_TEXT_PX


def test_a_figure_wider_than_the_column_shrinks_its_text_with_it():
    narrow, wide = _figure(FIGURE_WIDTH_IN, 7), _figure(2 * FIGURE_WIDTH_IN, 7)
    (a, _), (b, _) = smallest_text(narrow), smallest_text(wide)
    plt.close(narrow)
    plt.close(wide)
    assert b < MIN_TEXT_PX <= a and abs(b / a - 0.5) < 0.05  # twice the width, half the size
    assert COLUMN_PX == 100 * FIGURE_WIDTH_IN


def test_a_figure_without_text_is_not_measured_as_small():
    fig = plt.figure(figsize=(3, 3))
    assert smallest_text(fig)[0] == float("inf")
    plt.close(fig)
