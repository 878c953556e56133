"""Weight sliders: static (plotly, from the build-time sweep) and live (ipywidgets, re-solving).

The static figures work in the rendered book with no kernel: every slider position is a sweep
point computed at build time. The live panel needs a running kernel; it re-solves the chosen
configuration warm-started from its base result when a slider is released.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from ..model.params import ActuatorParams
from ..studies.sweep import largest_change
from .plots import colour

__all__ = ["other_optimum", "slider_figure", "html", "slider_html", "live_explorer", "step_table", "influence",
           "largest_change", "LABELS", "BARELY"]

LABELS = {"w_time": "w_Time", "w_zmp": "w_ZMP", "w_delta_ma": "w_Delta_MA"}
CONFIG_COLOURS = {"0": colour("SEA1"), "1": colour("SOL"), "2": colour("GAS"), "3": colour("RF"), "4": colour("HAM")}


def slider_figure(data: dict, weight: str) -> go.Figure:
    """Each configuration's change of energy against its own at the paper's weight, and their knee
    trajectories, one slider step per sweep value.

    The bars are changes in per cent on a linear axis, labelled with the energy in J: the energies
    differ tenfold between configurations, and on one log axis of joules a 23 % change was invisible.
    The two panels are stacked, the legend above them and the slider below: the same figure reads
    at 1280 px and on a phone (side by side, the panels' titles and the legend collided at 400 px).
    """
    points = [p for p in data["points"] if p["weight"] == weight]
    values = sorted({p["value"] for p in points})
    configs = sorted({p["config"] for p in points})
    by = {(p["config"], p["value"]): p for p in points}
    fig = make_subplots(rows=2, cols=1, row_heights=[0.45, 0.55], vertical_spacing=0.14)
    base = min(values, key=lambda v: abs(v - data["base_weights"][weight]))

    def change(c: str, v: float) -> float:
        return 100 * (by[(c, v)]["E_total"] / by[(c, base)]["E_total"] - 1)

    def bar_text(v: float) -> list[str]:
        return [f"{by[(c, v)]['E_total']:.4g} J" + ("" if by[(c, v)]["converged"] else " (not converged)")
                for c in configs]

    fig.add_trace(go.Bar(x=[f"config {c}" for c in configs], y=[change(c, base) for c in configs],
                         text=bar_text(base), textposition="outside", cliponaxis=False,
                         marker_color=[CONFIG_COLOURS.get(c, "#8c564b") for c in configs], showlegend=False),
                  row=1, col=1)
    for c in configs:
        p = by[(c, base)]
        fig.add_trace(go.Scatter(x=p["t"], y=np.array(p["q"])[:, 1], mode="lines", name=f"config {c}",
                                 line={"color": CONFIG_COLOURS.get(c, "#8c564b")}), row=2, col=1)
    steps = []
    for v in values:
        ys = [[change(c, v) for c in configs]] + [np.array(by[(c, v)]["q"])[:, 1].tolist() for c in configs]
        xs = [[f"config {c}" for c in configs]] + [by[(c, v)]["t"] for c in configs]
        steps.append({"method": "update", "label": f"{v:g}",
                      "args": [{"y": ys, "x": xs, "text": [bar_text(v)] + [None] * len(configs)}]})
    changes = [change(c, v) for c in configs for v in values]
    lo, hi = min(min(changes), 0.0), max(max(changes), 0.0)
    pad = 0.25 * max(hi - lo, 2.0)  # room for the labels above the bars
    fig.update_layout(
        sliders=[{"active": values.index(base), "steps": steps, "currentvalue": {"prefix": f"{LABELS[weight]} = "},
                  "pad": {"t": 50}}],
        height=640, margin={"t": 70, "b": 10, "l": 60, "r": 10},
        yaxis={"title": f"E_total against {LABELS[weight]} = {base:g} [%]<br>"
                        f"({data.get('segments', '?')} segments per task)",
               "range": [lo - pad, hi + pad], "zeroline": True, "zerolinecolor": "#888"},
        yaxis2={"title": "knee angle [rad]"}, xaxis2={"title": "time [s]"},
        legend={"orientation": "h", "x": 0, "y": 1.02, "yanchor": "bottom"},
    )
    return fig


def _figure_html(fig: go.Figure, config: dict | None = None, div_id: str | None = None) -> str:
    # typesetMath off: plotly would call the MathJax 2 API on the book's MathJax 3
    # auto_play off: an animation starts when its reader presses Play, not off screen on page load
    return fig.to_html(full_html=False, include_plotlyjs=False, include_mathjax=False, div_id=div_id,
                       auto_play=False, config={"typesetMath": False, "displaylogo": False, **(config or {})})


#: plotly.js rejects an animation's promise, with no reason, when Pause interrupts it, and its buttons
#: do not catch it: the page then logs an uncaught error. This handler drops exactly those.
_QUIET_INTERRUPTS = ("<script>if (!window.legmodelQuiet) { window.legmodelQuiet = true;"
                     " window.addEventListener('unhandledrejection', function (e) {"
                     " if (e.reason === undefined) e.preventDefault(); }); }</script>")


def html(fig: go.Figure, config: dict | None = None):
    """A figure as HTML that uses the book's local plotly.js (no CDN); ``config``: plotly's options.
    An animation (a figure with frames) comes with the handler that keeps Pause from logging an error."""
    from IPython.display import HTML

    return HTML((_QUIET_INTERRUPTS if fig.frames else "") + _figure_html(fig, config))


def slider_html(fig: go.Figure, label: str):
    """A slider figure as HTML (``html``) with a keyboard-operable range input under it: the
    arrow keys move the plotly slider, which has no keyboard control of its own."""
    import uuid

    from IPython.display import HTML

    div = f"sweep-{uuid.uuid4().hex[:8]}"
    n, active = len(fig.layout.sliders[0].steps), fig.layout.sliders[0].active or 0
    plot = _figure_html(fig, div_id=div)
    # both ways: the range input moves the plotly slider, the plotly slider moves the range input
    script = (f"<script>(function () {{ var input = document.getElementById('{div}-keys');"
              f" var gd = document.getElementById('{div}');"
              " input.addEventListener('input', function () {"
              " var i = parseInt(input.value); var step = gd.layout.sliders[0].steps[i];"
              " Plotly.update(gd, step.args[0], {'sliders[0].active': i}); });"
              " gd.on('plotly_sliderchange', function (e) {"
              " var i = (e && e.step && e.step._index !== undefined) ? e.step._index : gd.layout.sliders[0].active;"
              " input.value = i; }); })();</script>")
    keys = (f'<label class="sweep-keys">{label} (arrow keys): <input type="range" id="{div}-keys" min="0" '
            f'max="{n - 1}" step="1" value="{active}" aria-label="{label}"></label>')
    return HTML(plot + keys + script)


def live_explorer(results: str | Path, config: int | str = 2):
    """ipywidgets sliders that re-solve ``config`` for new weights (needs a live kernel).

    The first move builds the configuration's problem on the sweep's mesh (about a second);
    every later move reuses it (weights are NLP parameters), so a re-solve costs IPOPT's time.
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    from ..results import ResultsFolder
    from ..studies.sweep import FACTORS, point_job, solve_point

    base = ResultsFolder(results).read(config)
    lo, hi = np.log10(min(FACTORS)), np.log10(max(FACTORS))  # the static sweep's range
    sliders = {w: widgets.FloatLogSlider(value=1.0, base=10, min=lo, max=hi, step=(hi - lo) / 16,
                                         description=LABELS[w], continuous_update=False)
               for w in ("w_time", "w_zmp", "w_delta_ma")}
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


def _fmt(v: float) -> str:
    return f"{v:.3g}".replace("e+0", "e").replace("e+", "e")  # 5.98e3, not 5.98e+03


#: The design flags of ``tables.design_flag``, short enough for a table cell.
SHORT_FLAGS = {"switched off": "off", "k at k_max": "k max", "n at n_max": "n max", "n at n_min": "n min"}


def _pct(ratio: float) -> str:
    x = 100 * (ratio - 1)
    return "0 %" if abs(x) < 0.01 else f"{x:+.2g} %"


def step_table(data: dict, weight: str, bounds: Mapping[str, ActuatorParams] | None = None) -> str:
    """Every slider step of ``weight``, one row per configuration: E_total and T_total with their
    change against the paper's weights, and each muscle's k [N/m] and n [rad/m], flagged against
    its configuration's bounds of eq. (46) (``bounds``: label -> actuator parameters, by default
    the package's): what the slider figure shows one step at a time, and the design."""
    from .tables import design_flag

    bounds = bounds or {}

    points = [p for p in data["points"] if p["weight"] == weight]
    values = sorted({p["value"] for p in points})
    configs = sorted({p["config"] for p in points})
    by = {(p["config"], p["value"]): p for p in points}
    ref = data["base_weights"][weight]
    nb = lambda text: text.replace(" ", "\u00a0")  # noqa: E731  (a line of a cell never breaks)
    rows = []
    for v in values:
        for i, c in enumerate(configs):
            p, b = by[(c, v)], by[(c, ref)]
            design = []
            for m, k in (p.get("k") or {}).items():
                ap = bounds.get(c, ActuatorParams())
                flag = ", ".join(SHORT_FLAGS.get(f, f) for f in design_flag(ap, k, p["n"][m]).split(", ") if f)
                design.append(nb(f"{m} {_fmt(k)}, {_fmt(p['n'][m])}" + (f" ({flag})" if flag else "")))
            paper = "<br>(the paper's weight)" if v == ref else ""
            step = f'<th rowspan="{len(configs)}">{v:g}{paper}</th>' if i == 0 else ""
            status = "" if p["converged"] else " <b>not converged</b>"
            rows.append(f"<tr>{step}<td>{c}</td><td>{_fmt(p['E_total'])}{status}</td>"
                        f"<td>{nb(_pct(p['E_total'] / b['E_total']))}</td><td>{_fmt(p['T_total'])}</td>"
                        f"<td>{nb(_pct(p['T_total'] / b['T_total']))}</td><td>{'<br>'.join(design) or '-'}</td></tr>")
    head = (f"<tr><th>{LABELS[weight]}</th><th>config</th><th>E_total [J]</th><th>change</th><th>T_total [s]</th>"
            "<th>change</th><th>design: k [N/m], n [rad/m]</th></tr>")
    style = "<style>.sweep-steps td, .sweep-steps th {padding: 0.2em 0.45em; font-size: 0.85em}</style>"
    return (f'{style}<div class="table-wrapper"><table class="table sweep-steps"><thead>{head}</thead>'
            f"<tbody>{''.join(rows)}</tbody></table></div>")


#: A weight whose sweep moves no configuration's E_total by more than this fraction barely matters.
BARELY = 0.01


def influence(data: dict, weight: str) -> str:
    """One sentence from the sweep: how far ``weight`` moves E_total over its range, and whether it matters."""
    worst, change = largest_change(data, weight)
    values = [p["value"] for p in data["points"] if p["weight"] == weight]
    verdict = "it barely matters on these tasks" if change < BARELY else "it moves the result"
    return (f"Over {LABELS[weight]} = {min(values):g} to {max(values):g} the largest change of E_total is "
            f"{100 * change:.2g} % (config {worst}): {verdict}.")


def other_optimum(sweep: dict, sens: dict | None, weight: str = "w_time", config: str = "0") -> str:
    """Where the fidelity chapter's search of one setting of ``weight`` (``sens``, the sensitivity
    map) and this page's slider solve the same problem (config 0, the same mesh) and end apart: a
    sentence saying that they are two local optima, and which is lower where both objectives are
    recorded; "" where they agree, do not overlap or did not both converge."""
    if sens is None or sens.get("segments") != sweep.get("segments"):
        return ""
    out = []
    for p in sens["points"]:
        if list(p["changes"]) != [weight] or not (p["converged"] and p.get("verified", True)):
            continue
        value = p["changes"][weight]
        here = [q for q in sweep["points"] if q["config"] == config and q["weight"] == weight
                and abs(q["value"] - value) <= 1e-9 * max(1.0, abs(value)) and q["converged"]]
        if not here or abs(here[0]["T_total"] / p["T_total"] - 1) < 0.02:
            continue
        q = here[0]
        text = (f"At {weight} = {value:g} this slider's config {config} ends at T_total = {q['T_total']:.3g} s and "
                f"E_total = {q['E_total']:.4g} J, warm-started from the result at the paper's weights; the fidelity "
                f"chapter's search of the same problem (the same mesh), from its own start, ends at "
                f"{p['T_total']:.3g} s and {p['E_total']:.4g} J. Both converged, so they are two local optima of one "
                "problem")
        if q.get("objective") is not None:
            lower, other = ("the fidelity chapter's", "this slider's") if p["objective"] < q["objective"] else \
                ("this slider's", "the fidelity chapter's")
            text += (f", and {lower} is the better one: objective {min(p['objective'], q['objective']):.5g} against "
                     f"{other} {max(p['objective'], q['objective']):.5g}")
        out.append(text + ".")
    return " ".join(out)
