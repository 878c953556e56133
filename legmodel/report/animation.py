"""The motion as a kernel-free animation: every configuration side by side, play button and time slider.

A plotly figure with one frame per time step. The muscles are drawn where Fig. 3 draws them
(``plots.muscle_path``) and coloured by the force they carry; the CoM, the ZMP and the base of
support (the foot, heel to toe) are marked. Configurations whose motion ends earlier hold
their final pose.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import plotly.graph_objects as go
import xarray as xr
from plotly.colors import sample_colorscale
from plotly.subplots import make_subplots

from ..model.actuators import is_sea
from ..model.leg import get_leg
from ..results import spec_of
from .plots import muscle_path

__all__ = ["muscle_forces", "animate", "FORCE_SCALE", "CONFIG"]

#: plotly's options for the animation: no mode bar over the panels' titles.
CONFIG = {"displayModeBar": False, "typesetMath": False, "displaylogo": False}

#: Colours of a muscle from no force (grey: a slack cable still shows) to the largest force of the figure.
FORCE_SCALE = [[0.0, "#c8c8c8"], [0.4, "#f2b134"], [1.0, "#a50f15"]]


def muscle_forces(ds: xr.Dataset) -> dict[str, np.ndarray]:
    """Each muscle's cable force [N] over time, from its joint torques: tau_j = r_j F (eq. 5)."""
    out = {}
    for a in ds.actuator.values:
        name = str(a)
        if is_sea(name):
            continue
        r = ds.r.sel(actuator=a).values
        out[name] = np.abs(ds.tau.sel(actuator=a).values @ r) / float(r @ r)
    return out


def _frames_at(ds: xr.Dataset, times: np.ndarray) -> xr.Dataset:
    return ds.interp(time=np.minimum(times, float(ds.time[-1])))


def animate(data: Mapping[str, xr.Dataset], frames: int = 60) -> go.Figure:
    """The animation of every result in ``data`` (label -> result), ``frames`` steps over the longest
    motion, each drawn with the configuration and leg its run specification names."""
    labels = list(data)
    specs = {c: spec_of(data[c]) for c in labels}
    t_end = max(float(ds.time[-1]) for ds in data.values())
    times = np.linspace(0.0, t_end, frames)
    sampled = {c: _frames_at(data[c], times) for c in labels}
    forces = {c: {m: np.interp(times, data[c].time.values, f) for m, f in muscle_forces(data[c]).items()}
              for c in labels}
    f_max = max([float(np.max(f)) for fc in forces.values() for f in fc.values()] + [1e-9])
    fig = make_subplots(rows=1, cols=len(labels), subplot_titles=[f"config {c}" for c in labels],
                        horizontal_spacing=0.02)

    def traces(i: int) -> list[go.Scatter]:
        """Every moving trace of frame i, configuration by configuration (the frames' order)."""
        out = []
        for j, c in enumerate(labels):
            q, leg = sampled[c].q.values[i], get_leg(specs[c].leg)
            pts = np.array(leg.points(q))
            com = np.array(leg.com(q)).ravel()
            first = j == 0
            out.append(go.Scatter(x=pts[0], y=pts[1], mode="lines+markers", line={"color": "black", "width": 4},
                                  marker={"size": [6, 6, 6, 14], "symbol": ["circle"] * 3 + ["square"]},
                                  name="leg and load", showlegend=first, legendgroup="leg", hoverinfo="skip"))
            for a in specs[c].config.actuators[3:]:  # the muscles, after the three SEAs
                m = a.name
                path, f = muscle_path(a, q, specs[c].leg), forces[c][m][i]
                out.append(go.Scatter(x=path[:, 0], y=path[:, 1], mode="lines", showlegend=False,
                                      line={"color": sample_colorscale(FORCE_SCALE, [f / f_max])[0], "width": 5},
                                      name=m, hovertemplate=f"{m}: {f:.0f} N<extra></extra>"))
            out.append(go.Scatter(x=[com[0]], y=[com[1]], mode="markers", name="CoM", showlegend=first,
                                  legendgroup="com", marker={"symbol": "x", "size": 10, "color": "crimson"}))
            out.append(go.Scatter(x=[float(sampled[c].x_zmp.values[i])], y=[0.0], mode="markers", name="ZMP",
                                  showlegend=first, legendgroup="zmp",
                                  marker={"symbol": "triangle-up", "size": 12, "color": "purple"}))
        return out

    n_static = 0
    for j, c in enumerate(labels):  # static: each leg's base of support
        foot = specs[c].leg
        fig.add_trace(go.Scatter(x=[foot.x_heel, foot.x_toe], y=[0, 0], mode="lines", name="base of support",
                                 line={"color": "saddlebrown", "width": 8}, showlegend=j == 0, hoverinfo="skip"),
                      row=1, col=j + 1)
        n_static += 1
    bar = {"title": {"text": "muscle force [N]", "side": "top"}, "orientation": "h", "thickness": 10, "len": 0.5,
           "x": 0.0, "xanchor": "left", "y": -0.52, "yanchor": "top"}
    fig.add_trace(go.Scatter(x=[None], y=[None], mode="markers", name="muscle force", showlegend=False,
                             marker={"colorscale": FORCE_SCALE, "cmin": 0, "cmax": f_max, "color": [0],
                                     "colorbar": bar}), row=1, col=1)
    n_static += 1
    first = traces(0)
    cols = [k for k, c in enumerate(labels) for _ in range(3 + len(specs[c].config.muscles))]
    for tr, col in zip(first, cols, strict=True):
        fig.add_trace(tr, row=1, col=col + 1)
    moving = list(range(n_static, n_static + len(first)))
    fig.frames = [go.Frame(data=traces(i), traces=moving, name=f"{t:.2f}") for i, t in enumerate(times)]
    steps = [{"method": "animate", "label": f"{t:.2f}",
              "args": [[f"{t:.2f}"], {"mode": "immediate", "frame": {"duration": 0, "redraw": False},
                                      "transition": {"duration": 0}}]} for t in times]
    play = {"label": "Play", "method": "animate",
            "args": [None, {"frame": {"duration": 80, "redraw": False}, "fromcurrent": True,
                            "transition": {"duration": 0}}]}
    pause = {"label": "Pause", "method": "animate",
             "args": [[None], {"mode": "immediate", "frame": {"duration": 0, "redraw": False}}]}
    fig.update_layout(  # from the top: panels, buttons, slider, legend and colour bar (no overlap at 400 px)
        height=600, margin={"t": 30, "b": 10, "l": 10, "r": 10}, plot_bgcolor="white",
        legend={"orientation": "h", "x": 0.0, "y": -0.3, "yanchor": "top"},
        updatemenus=[{"type": "buttons", "buttons": [play, pause], "x": 0.0, "y": -0.01, "xanchor": "left",
                      "yanchor": "top", "direction": "left", "showactive": False}],
        sliders=[{"steps": steps, "x": 0.0, "len": 1.0, "y": -0.11, "yanchor": "top", "pad": {"t": 0},
                  "font": {"color": "rgba(0,0,0,0)"},  # the ticks' labels hidden: the current time says it
                  "currentvalue": {"prefix": "time ", "suffix": " s", "xanchor": "right", "font": {"color": "black"}}}],
    )
    fig.update_annotations(font_size=12)  # the subplot titles
    for j in range(len(labels)):
        axis = "" if j == 0 else str(j + 1)
        fig.update_xaxes(range=[-0.45, 0.6], visible=False, row=1, col=j + 1)
        fig.update_yaxes(range=[-0.05, 1.35], visible=False, scaleanchor=f"x{axis}", row=1, col=j + 1)
    return fig
