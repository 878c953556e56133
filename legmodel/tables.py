"""Tables III and IV from computed results, side by side with the paper's values."""

from __future__ import annotations

import pandas as pd

from .configurations import configuration
from .paper import TABLE_III, TABLE_IV

__all__ = ["table_iii", "table_iv", "reductions"]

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
