"""Weight sliders: static (plotly, from the build-time sweep) and live (ipywidgets, re-solving).

The static figures work in the rendered book with no kernel: every slider position is a sweep
point computed at build time. The live panel needs a running kernel; it re-solves the chosen
configuration warm-started from its base result when a slider is released.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from .plots import colour

__all__ = ["slider_figure", "html", "live_explorer", "LABELS"]

LABELS = {"w_time": "w_Time", "w_zmp": "w_ZMP", "w_delta_ma": "w_Delta_MA"}
CONFIG_COLOURS = {"0": colour("SEA1"), "1": colour("SOL"), "2": colour("GAS"), "3": colour("RF"), "4": colour("HAM")}


def slider_figure(data: dict, weight: str) -> go.Figure:
    """Energy of every configuration and their knee trajectories, one slider step per sweep value."""
    points = [p for p in data["points"] if p["weight"] == weight]
    values = sorted({p["value"] for p in points})
    configs = sorted({p["config"] for p in points})
    by = {(p["config"], p["value"]): p for p in points}
    fig = make_subplots(rows=1, cols=2, column_widths=[0.35, 0.65],
                        subplot_titles=(f"E_total [J] ({data.get('segments', '?')} segments per task)",
                                        "knee angle [rad]"))

    def bar_text(v: float) -> list[str]:
        return [f"{by[(c, v)]['E_total']:.4g} J" + ("" if by[(c, v)]["converged"] else " (not converged)")
                for c in configs]

    base = min(values, key=lambda v: abs(v - data["base_weights"][weight]))
    fig.add_trace(go.Bar(x=[f"config {c}" for c in configs], y=[by[(c, base)]["E_total"] for c in configs],
                         text=bar_text(base), textposition="outside",
                         marker_color=[CONFIG_COLOURS.get(c, "#8c564b") for c in configs], showlegend=False),
                  row=1, col=1)
    for c in configs:
        p = by[(c, base)]
        fig.add_trace(go.Scatter(x=p["t"], y=np.array(p["q"])[:, 1], mode="lines", name=f"config {c}",
                                 line={"color": CONFIG_COLOURS.get(c, "#8c564b")}), row=1, col=2)
    steps = []
    for v in values:
        ys = [[by[(c, v)]["E_total"] for c in configs]] + [np.array(by[(c, v)]["q"])[:, 1].tolist() for c in configs]
        xs = [[f"config {c}" for c in configs]] + [by[(c, v)]["t"] for c in configs]
        steps.append({"method": "update", "label": f"{v:g}",
                      "args": [{"y": ys, "x": xs, "text": [bar_text(v)] + [None] * len(configs)}]})
    fig.update_layout(
        sliders=[{"active": values.index(base), "steps": steps, "currentvalue": {"prefix": f"{LABELS[weight]} = "},
                  "pad": {"t": 40}}],
        height=470, margin={"t": 80, "b": 10, "l": 50, "r": 10},
        yaxis={"type": "log", "title": "E_total [J] (log)"}, xaxis2={"title": "time [s]"},
        legend={"orientation": "h", "x": 0.36, "y": 1.18},
    )
    return fig


def html(fig: go.Figure, config: dict | None = None):
    """A figure as HTML that uses the book's local plotly.js (no CDN); ``config``: plotly's options."""
    from IPython.display import HTML

    # typesetMath off: plotly would call the MathJax 2 API on the book's MathJax 3
    return HTML(fig.to_html(full_html=False, include_plotlyjs=False, include_mathjax=False,
                            config={"typesetMath": False, "displaylogo": False, **(config or {})}))


def live_explorer(results: str | Path, config: int | str = 2):
    """ipywidgets sliders that re-solve ``config`` for new weights (needs a live kernel).

    The first move builds the configuration's problem on the sweep's mesh (about a second);
    every later move reuses it (weights are NLP parameters), so a re-solve costs IPOPT's time.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    from .results import ResultsFolder
    from .sweep import point_job, solve_point

    base = ResultsFolder(results).read(config)
    sliders = {w: widgets.FloatLogSlider(value=1.0, base=10, min=-1, max=1, step=0.1, description=LABELS[w],
                                         continuous_update=False) for w in ("w_time", "w_zmp", "w_delta_ma")}
    out = widgets.Output()
    status = widgets.HTML("Move a slider: the configuration is re-solved, warm-started from its base result.")

    def on_change(change: dict) -> None:
        name = next(w for w, s in sliders.items() if s is change["owner"])
        status.value = f"solving config {config} with {LABELS[name]} = {change['new']:.3g} ..."
        p = solve_point(point_job(base, name, change["new"], change["new"]))
        flag = "" if p["converged"] else " <b>NOT CONVERGED</b>"
        status.value = (f"{LABELS[name]} = {change['new']:.3g}: E_total = {p['E_total']:.4g} J, "
                        f"T_total = {p['T_total']:.3g} s ({p['status']}, {p['wall_s'] + p['build_s']:.1f} s){flag}")
        with out:
            out.clear_output(wait=True)
            fig, ax = plt.subplots(figsize=(7, 2.6))
            q = np.array(p["q"])
            for j, name_ in enumerate(("ankle", "knee", "hip")):
                ax.plot(p["t"], q[:, j], label=name_)
            ax.set_xlabel("time [s]")
            ax.set_ylabel("angle [rad]")
            ax.legend(fontsize=8)
            plt.show()

    for s in sliders.values():
        s.observe(on_change, names="value")
    return widgets.VBox([*sliders.values(), status, out])
