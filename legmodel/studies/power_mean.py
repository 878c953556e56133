"""What Table IV's mean power P_mean could mean: candidate definitions, computed from our results.

The paper's P_mean is not its E / T: config 0 has 138.3 W against 1096 J / 12.33 s = 88.9 W, and
the ratio P_mean / (E / T) runs from 0.87 (config 2) to 1.69 (config 4). Its SEA and MA means add
up to its total. A definition that reproduces those ratios on our results would tell us how the
paper averaged; one that does not rules itself out.

Every candidate is computed from a result file's collocation points (knots and midpoints; Simpson
per segment where time enters), with the positive part per actuator as in eq. (31).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import xarray as xr

from ..model.actuators import is_sea
from ..model.paper import TABLE_IV
from ..ocp.verify import simpson

__all__ = ["CANDIDATES", "candidates", "paper_ratios", "ratio_table", "verdict"]

#: The candidates, in the order of the table, each with what it assumes of the paper's averaging.
CANDIDATES = dict([
    ("E / T", "energy over total time (our Table IV)"),
    ("mean of the tasks' means", "each task's E_j / T_j, averaged over the tasks (each task counts once)"),
    ("mean over the points", "P+ averaged over the collocation points, each counted once (short tasks weigh more)"),
    ("mean over the knots", "as above, the knots only"),
    ("mean while drawing", "E over the time in which some actuator draws power (P+ > 0.1 W)"),
    ("the cost's smoothed P+", "the cost's tanh-smoothed P+ (width ε of the result's weights), averaged over time"),
    ("P+ of the summed power", "max(sum of the actuators' P, 0) over time: one shared supply that recovers"),
])


def candidates(ds: xr.Dataset, kind: str = "total") -> dict[str, float]:
    """Every candidate P_mean [W] of Table IV for one result, for the actuators of ``kind`` (SEA, MA
    or total); P+ is eq. (31)'s positive part, smoothed as the result's own cost smoothed it."""
    if kind not in ("SEA", "MA", "total"):
        raise ValueError(f"kind {kind!r}: choose SEA, MA or total")
    names = [str(a) for a in ds.actuator.values]
    pick = [i for i, n in enumerate(names) if kind == "total" or (kind == "SEA") == is_sea(n)]
    t = ds.time.values
    P = ds.power.values[:, pick].T  # (actuators, points)
    plus = np.maximum(P, 0.0).sum(axis=0)
    T = float(np.sum(ds.T_task.values))
    E = simpson(t, plus)
    task = ds.task.values
    per_task = []
    for j in range(ds.T_task.size):
        idx = np.nonzero(task == j)[0]
        if not ds.knot.values[idx[0]]:  # a task owns its closing knot; its opening one is the last task's
            idx = np.arange(idx[0] - 1, idx[-1] + 1)
        per_task.append(simpson(t[idx], plus[idx]) / float(ds.T_task.values[j]))
    knots = ds.knot.values.astype(bool)
    drawing = (plus > 0.1).astype(float)
    eps = json.loads(ds.attrs["weights"])["eps_power"] if isinstance(ds.attrs["weights"], str) else \
        ds.attrs["weights"]["eps_power"]
    smooth = (0.5 * P * (1 + np.tanh(P / eps))).sum(axis=0)  # path.PathModel's smoothing of eq. (31)
    return {"E / T": E / T, "mean of the tasks' means": float(np.mean(per_task)),
            "mean over the points": float(np.mean(plus)), "mean over the knots": float(np.mean(plus[knots])),
            "mean while drawing": E / max(simpson(t, drawing), 1e-12),
            "the cost's smoothed P+": simpson(t, smooth) / T,
            "P+ of the summed power": simpson(t, np.maximum(P.sum(axis=0), 0.0)) / T}


def paper_ratios(kind: str = "total") -> dict[str, float]:
    """The paper's P_mean / (E / T) per configuration (Table IV)."""
    out = {}
    for c, p in TABLE_IV[f"P_mean_{kind}"].items():
        e, t = TABLE_IV[f"E_{kind}"][c], TABLE_IV["T_total"][c]
        if p is not None and e:
            out[str(c)] = p / (e / t)
    return out


def ratio_table(results: dict[str, xr.Dataset], kind: str = "total") -> pd.DataFrame:
    """Each candidate's ratio to E / T per configuration, the paper's ratio in the last row, each
    candidate's largest error against it and in how many configurations it lies on the paper's
    side of 1 (above or below E / T: a weaker test, since our motions are not the paper's)."""
    paper = paper_ratios(kind)
    rows = {}
    for c, ds in results.items():
        values = candidates(ds, kind)
        rows[c] = {name: v / values["E / T"] for name, v in values.items()}
    table = pd.DataFrame(rows)
    shared = [c for c in table.columns if c in paper]
    table["largest error [%]"] = [max((100 * abs(table.loc[n, c] / paper[c] - 1) for c in shared), default=math.nan)
                                  for n in table.index]
    table["same side of 1 as the paper"] = [sum((table.loc[n, c] - 1) * (paper[c] - 1) > 0 for c in shared)
                                            for n in table.index]
    table.loc["the paper's P_mean", shared] = [paper[c] for c in shared]
    table.columns = [f"config {c}" if c in results else c for c in table.columns]
    return table


def verdict(table: pd.DataFrame, within: float = 10.0) -> str:
    """One sentence: which candidate, if any, reproduces the paper's ratios within ``within`` %."""
    err = table["largest error [%]"].drop("the paper's P_mean").dropna()
    if err.empty:
        return "No configuration here has a paper value to compare with."
    best = err.idxmin()
    paper = table.loc["the paper's P_mean"]
    n = len([c for c in table.columns if c.startswith("config ") and not math.isnan(paper[c])])
    side = f" It lies on the paper's side of E / T in {int(table.loc[best, 'same side of 1 as the paper'])} of {n}."
    if err[best] <= within:
        return (f"'{best}' reproduces the paper's ratios within {err[best]:.0f} % for every configuration shown: "
                "it is a candidate for how the paper averaged." + side)
    return (f"No candidate reproduces the paper's ratios within {within:g} %: the closest, '{best}', is off by up to "
            f"{err[best]:.0f} %." + side
            + " On our motions, the paper's P_mean stays unexplained by these definitions.")
