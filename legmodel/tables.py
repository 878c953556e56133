"""Tables III and IV from computed results, side by side with the paper's values."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .configurations import configuration
from .paper import TABLE_III, TABLE_IV

__all__ = ["table_iii", "table_iv", "reductions", "stage_table", "verification_table", "muscle_table",
           "sensitivity_table"]

_UNITS = {"E_SEA": "J", "E_MA": "J", "E_total": "J", "P_mean_SEA": "W", "P_mean_MA": "W", "P_mean_total": "W",
          "T_total": "s"}


def _diff(ours: float | None, paper: float | None) -> float | None:
    if ours is None or paper in (None, 0):
        return None
    return 100.0 * (ours - paper) / paper


def table_iii(summary: dict[int, dict], n_max: float = 6.3e5) -> pd.DataFrame:
    """Co-designed k [N/m] and n [rad/m] per configuration and muscle, ours beside the paper's."""
    rows = []
    for c in sorted(summary):
        if c not in TABLE_III:
            continue
        for m in configuration(c).muscles:
            k_p, n_p = TABLE_III[c][m]
            n_p = n_max if n_p is None else n_p
            k, n = summary[c]["k"].get(m), summary[c]["n"].get(m)
            rows.append({"config": c, "muscle": m, "k ours [N/m]": k, "k paper [N/m]": k_p,
                         "k diff [%]": _diff(k, k_p), "n ours [rad/m]": n, "n paper [rad/m]": n_p,
                         "n diff [%]": _diff(n, n_p), "n at n_max": None if n is None else n >= 0.999 * n_max})
    return pd.DataFrame(rows).set_index(["config", "muscle"])


def table_iv(summary: dict[int, dict]) -> pd.DataFrame:
    """Energies, mean powers and total time per configuration: ours, the paper's, the difference."""
    cols = {}
    for c in sorted(summary):
        ours, paper, diff = [], [], []
        for key in TABLE_IV:
            o = summary[c].get(key)
            p = TABLE_IV[key].get(c)
            if c == 0 and key in ("E_MA", "P_mean_MA"):
                o = None
            ours.append(o)
            paper.append(p)
            diff.append(_diff(o, p))
        cols[(f"config {c}", "ours")] = ours
        cols[(f"config {c}", "paper")] = paper
        cols[(f"config {c}", "diff [%]")] = diff
    index = [f"{k} [{_UNITS[k]}]" for k in TABLE_IV]
    return pd.DataFrame(cols, index=index)


def reductions(summary: dict[int, dict]) -> pd.DataFrame:
    """Change of E_SEA, E_total, P_mean_SEA and P_mean_total against config 0 [%], ours and paper."""
    if 0 not in summary:
        raise ValueError("reductions need configuration 0 as the baseline")
    rows = {}
    for key in ("E_SEA", "E_total", "P_mean_SEA", "P_mean_total"):
        row = {}
        for c in sorted(summary):
            if c == 0:
                continue
            row[(f"config {c}", "ours")] = _diff(summary[c][key], summary[0][key])
            row[(f"config {c}", "paper")] = _diff(TABLE_IV[key][c], TABLE_IV[key][0])
        rows[f"{key} vs config 0 [%]"] = row
    return pd.DataFrame(rows).T


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def stage_table(results: dict) -> str:
    """Every solver stage of every result (Fig. 5 pipeline), as a Markdown table."""
    rows = []
    for c, ds in sorted(results.items()):
        for st in ds.attrs["stages"]:
            held = st.get("held") or []
            grad = st.get("held_gradient")
            free = f"; free: dual inf. {grad:.1e}" if held and grad is not None and np.isfinite(grad) else ""
            name = st["stage"] + (f" ({', '.join(held)} held{free})" if held else "")
            rows.append([str(c), name, str(st["segments"]), st["status"], str(st["iterations"]),
                         f"{st['wall_s']:.1f}", f"{st['build_s']:.1f}"])
    return _markdown(["config", "stage", "segments", "status", "iterations", "solve [s]", "build [s]"], rows)


def verification_table(summary: dict[int, dict]) -> str:
    """The verification figures of every configuration, with the tolerances, as Markdown."""
    cs = sorted(summary)
    ver = {c: summary[c]["verification"] for c in cs}

    def row(label: str, tol: str, get) -> list[str]:
        return [label, tol] + [get(ver[c]) for c in cs]

    rows = [row(name, f"{tol:g}", lambda v, n=name: f"{v['constraints'][n]:.2g}")
            for name, tol in ver[cs[0]]["tolerances"].items()]
    rows += [
        row("dynamics between points (scaled)", "-", lambda v: f"{v['constraints']['dynamics_fine_grid_scaled']:.2g}"),
        row("segment re-simulation, max joint error [rad]", "-",
            lambda v: f"{v['resimulation']['segment_max_q_error_rad']:.2g}"),
        row("open loop within 1 deg, shortest task [s]", "-",
            lambda v: f"{min(v['resimulation']['open_loop_within_1deg_s']):.2g}"),
        row("energy balance residual (relative)", "0.01", lambda v: f"{v['energy_balance']['relative_residual']:.2g}"),
        row("energy balance on the fine grid (relative)", "-",
            lambda v: f"{v['energy_balance']['fine_grid_relative_residual']:.2g}"),
        row("passed", "", lambda v: "yes" if v["passed"] else "**no**"),
    ]
    return _markdown(["check", "tolerance"] + [f"config {c}" for c in cs], rows)


def muscle_table() -> str:
    """The six muscle-like actuators: radii, what a pull does, where they are used."""
    from .actuators import MUSCLES, muscle
    from .configurations import CONFIGURATIONS

    rows = []
    for m in MUSCLES:
        a = muscle(m)
        used = ", ".join(str(c.number) for c in CONFIGURATIONS if m in c.muscles)
        rows.append([m, MUSCLES[m]["long"], str(a.r), a.role, used])
    return _markdown(["muscle", "name", "r = (ankle, knee, hip) [m]", "what a pull does", "configurations"], rows)


def sensitivity_table(runs: dict[str, dict], configs: list[int]) -> str:
    """E_total of each variant against the first one (the reference), as Markdown."""
    names = list(runs)
    ref = runs[names[0]]
    rows = []
    for name in names:
        cells = []
        for c in configs:
            e, e0 = runs[name][c]["E_total"], ref[c]["E_total"]
            cells.append(f"{e:.4g} ({100 * (e - e0) / e0:+.1f} %)")
        ok = all(runs[name][c]["converged"] for c in configs)
        rows.append([name, *cells, "yes" if ok else "**no**"])
    return _markdown(["variant", *[f"E_total config {c} [J]" for c in configs], "converged"], rows)
