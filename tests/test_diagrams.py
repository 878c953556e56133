"""The schematic figures drawn by code carry what they claim to show."""

import matplotlib

matplotlib.use("Agg")

from legmodel.report import diagrams  # noqa: E402


def _texts(fig) -> str:
    return " ".join(t.get_text() for ax in fig.axes for t in ax.texts)


def test_each_diagram_names_its_parts():
    assert all(f"θ{i}" in _texts(diagrams.leg_model()) for i in (1, 2, 3))
    assert "base of support" in _texts(diagrams.leg_model()) and "load m4" in _texts(diagrams.leg_model())
    assert "eq. (4)" in _texts(diagrams.actuator_model()) and "Δ = p + r·q" in _texts(diagrams.actuator_model())
    assert "task N_t" in _texts(diagrams.task_series(5)) and "task 4" in _texts(diagrams.task_series(5))
    assert "10 → 25 → 50" in _texts(diagrams.pipeline()) and "(d) co-design" in _texts(diagrams.pipeline())


def _smallest_text_px(fig) -> float:
    """The smallest text of ``fig`` in screen pixels as the book shows it at 1280 px: figures are
    drawn at 100 dpi and shrunk to the text column where wider."""
    import matplotlib.pyplot as plt

    from legmodel.report.plots import COLUMN_PX

    fig.canvas.draw()
    shrink = min(1.0, COLUMN_PX / (fig.get_figwidth() * 100))
    sizes = [t.get_fontsize() for t in fig.findobj(matplotlib.text.Text) if t.get_visible() and t.get_text().strip()]
    plt.close(fig)
    return min(sizes) * 100 / 72 * shrink


def test_the_configurations_and_the_tasks_are_drawn_legible_at_the_column_width():
    from legmodel.model.tasks import load_tasks
    from legmodel.report import plots

    for fig in (plots.plot_configurations(), plots.plot_tasks(load_tasks("paper"))):
        assert fig.get_figwidth() * 100 <= plots.COLUMN_PX + 1  # not shrunk by the page
        assert _smallest_text_px(fig) >= 9.0
    for fig in (diagrams.leg_model(), diagrams.actuator_model(), diagrams.task_series(5), diagrams.pipeline()):
        assert _smallest_text_px(fig) >= 9.0  # shrunk where wider, still legible
