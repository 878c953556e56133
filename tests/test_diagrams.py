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
