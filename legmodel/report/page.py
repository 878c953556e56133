"""What every chapter of the book shows first: which build this is and with which parameters.

A reader must never mistake the quick build (three tasks, ten segments, for tests) for the
reproduction, and must see the parameters a page was computed with, not the defaults of the
notebook's first cell (papermill's injected cell holds paths of the build machine).
"""

from __future__ import annotations

import html
from pathlib import Path

__all__ = ["crisp_figures", "header", "quick_box", "parameter_table", "n_tasks", "LABELS"]

#: What each notebook parameter is, in the reader's words.
LABELS = {
    "configs": "configurations",
    "tasks": "task sequence",
    "segments": "collocation segments per task",
    "t_max": "bound on the total time [s]",
    "w_time": "weight on the total time",
    "w_zmp": "weight on the ZMP barrier",
    "w_delta_ma": "weight on the MA elongation rate",
    "overrides": "other run parameters",
    "sweep_segments": "segments per task of the slider sweep",
    "landscape_size": "landscape grid points per axis",
    "map_size": "sensitivity map points per axis",
}


def _value(key: str, value: object) -> str:
    if key == "configs":
        return ", ".join(str(c) for c in value)
    if key == "tasks":
        return Path(str(value)).name  # a task file by its name, never a path of the build machine
    if key == "overrides":
        return ", ".join(f"{k} = {v}" for k, v in value.items()) if value else "none (the defaults)"
    return "default" if value is None else str(value)


def parameter_table(params: dict) -> str:
    """The parameters the page was computed with, as a small HTML table (no machine paths)."""
    rows = "".join(f"<tr><td>{html.escape(LABELS[k])}</td><td><code>{k}</code></td>"
                   f"<td>{html.escape(_value(k, params[k]))}</td></tr>" for k in LABELS if k in params)
    return ('<table class="table parameters"><thead><tr><th>parameter</th><th>name</th><th>value</th></tr>'
            f"</thead><tbody>{rows}</tbody></table>")


def n_tasks(params: dict) -> int:
    """Tasks of the page's sequence."""
    from ..model.tasks import load_tasks

    return load_tasks(params["tasks"]).n_tasks


def quick_box(params: dict) -> str:
    """The admonition that labels a quick build, with its sizes; empty for a full build."""
    if not params.get("quick"):
        return ""
    tasks, paper = f"{n_tasks(params)} tasks", n_tasks({"tasks": "paper"})
    return ('<div class="admonition warning quick-build"><p class="admonition-title">Quick build</p><p>'
            f"This page was built at the test sizes ({tasks}, {params['segments']} segments per task, "
            f"T_max = {params['t_max']:g} s), not at the paper's ({paper} tasks, 50 segments). Its numbers show that "
            "the pipeline runs; they are not the reproduction and are not comparable with the paper's. "
            "<code>make book</code> builds the full book.</p></div>")


def crisp_figures() -> None:
    """In a notebook's kernel: figures as PNG at twice the screen's resolution (200 dpi), so that they
    stay sharp on dense screens and in the enlarge overlay; nothing outside IPython."""
    from IPython import get_ipython

    if get_ipython() is None:
        return
    from matplotlib_inline.backend_inline import set_matplotlib_formats

    set_matplotlib_formats("retina")
    from .legibility import watch

    watch()  # a figure whose text is too small at its shown size says so under it


def header(params: dict) -> str:
    """The quick-build box (if any) and the parameter table, folded behind a summary line. Every
    chapter shows it first, so it also sets the chapter's figures crisp (``crisp_figures``)."""
    crisp_figures()
    return (quick_box(params)
            + '<details class="effective-parameters"><summary>Parameters of this page</summary>'
            + parameter_table(params) + "</details>")
