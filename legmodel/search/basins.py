"""What the global search found: the local optima per configuration, and the paper's findings
judged against them (issue 12, items 3 and 6).

A finding such as "config 2 uses less energy than config 1" is checked twice: at the best optima
(the reported results) and across basins, i.e. over every pair of converged coarse optima of the
two configurations. A finding that holds at the best optima but only in a minority of basin pairs
is reported as depending on the basin.
"""

from __future__ import annotations

import json
from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..model.paper import TABLE_IV

__all__ = ["starts_table", "basin_summary", "FINDINGS", "findings", "ROBUST", "rebuilt", "seeds_table", "unstarred"]

#: The paper's ranking claims (Table IV, Section V): (better, worse, in its words).
FINDINGS = (
    ("2", "1", "biarticulation (config 2) beats mono-compliance (config 1)"),
    ("2", "3", "config 2 beats the double biarticulation (config 3)"),
    ("2", "4", "config 2 beats the triple biarticulation (config 4)"),
    ("3", "1", "config 3 beats config 1"),
    ("1", "4", "config 1 beats config 4"),
    ("3", "4", "config 3 beats config 4"),
    *((c, "0", f"config {c} saves energy against the SEAs alone (config 0)") for c in ("1", "2", "3", "4")),
)
#: Share of basin pairs above which a finding counts as robust across basins (below 1 - ROBUST: refuted).
ROBUST = 0.75


def starts_table(starts: Mapping[str, list[dict]]) -> pd.DataFrame:
    """One row per start of every configuration (``starts``: label -> a result file's start records)."""
    rows = []
    for label, recs in starts.items():
        for r in recs:
            rows.append({"config": label, "start": r["index"], "kind": r["kind"], "converged": r["converged"],
                         "objective": r["objective"], "E_total": r.get("E_total"), "T_total": r["T_total"],
                         "middle_objective": r.get("middle_objective"),
                         "refined_objective": r.get("refined_objective"), "chosen": r["chosen"],
                         "wall_s": r["wall_s"]})
    return pd.DataFrame(rows)


def rebuilt(attrs: Mapping) -> bool:
    """Whether a result (its file's attributes) was rebuilt from a search's archive."""
    return str(attrs.get("optimum_source", "")).startswith("archive:")


def seeds_table(results: Mapping[str, Mapping]) -> pd.DataFrame:
    """Per rebuilt configuration (``results``: label -> a result file's attributes) and archive: the
    search's seed, starts, how many it carried to the ranking level, the rank agreement there
    (Kendall's tau against the first mesh), its best on the level, its own final result, and this
    build's (the same problem, re-derived)."""
    rows = []
    for label, attrs in results.items():
        if not rebuilt(attrs):
            continue
        stages = attrs["stages"] if isinstance(attrs["stages"], list) else json.loads(attrs["stages"])
        for a in json.loads(attrs["search_archives"]):
            rows.append({"config": label, "archive": a["archive"], "seed": a["seed"], "starts": a["starts"],
                         "carried to the level": a["carried"], "level [segments]": a["level"],
                         "Kendall's tau": a["kendall_tau"], "best on the level": a["best_level"],
                         "the search's final": a["final"], "this build's final": float(stages[-1]["objective"])})
    return pd.DataFrame(rows)


def unstarred(table: pd.DataFrame, results: Mapping[str, Mapping]) -> str:
    """Why a configuration of ``table`` (``starts_table``) has no start marked as the reported one:
    its result came from another configuration's (``results``: label -> a result file's attributes),
    by the nesting certificate's repair here or in the archive's search; "" where every one has its star."""
    out = []
    for label, g in table.groupby("config", sort=True):
        if g.chosen.any():
            continue
        attrs = results.get(label, {})
        origin, seeded = str(attrs.get("optimum_origin") or ""), attrs.get("seeded_from")
        if seeded:
            out.append(f"Config {label} has no star: its reported result was solved from config {seeded}'s by the "
                       "repair of the nesting certificate (below), not from one of these starts.")
        elif ", from config " in origin:
            source = origin.rsplit(", from config ", 1)[1]
            out.append(f"Config {label} has no star: the archive's search ended it from config {source}'s result, "
                       "by the repair of the nesting certificate, not from one of these starts.")
        else:
            out.append(f"Config {label} has no star: none of these starts is recorded as the one behind its result.")
    return " ".join(out)


def _distinct(values: np.ndarray, rtol: float = 1e-3) -> int:
    """How many different optima ``values`` holds (equal within ``rtol``)."""
    out: list[float] = []
    for v in np.sort(values):
        if not out or v > out[-1] * (1 + rtol) + 1e-12:
            out.append(float(v))
    return len(out)


def basin_summary(table: pd.DataFrame, reported: Mapping[str, float] | None = None) -> pd.DataFrame:
    """Per configuration: starts, converged, distinct coarse optima, their range, how many went on
    to the middle mesh, and the reported objective (``reported``: label -> objective). The spread is
    rounded to 0.01 %: one optimum reached twice differs only by IPOPT's tolerance, not by a basin."""
    rows = []
    for label, g in table.groupby("config", sort=True):
        ok = g[g.converged]
        obj = ok.objective.to_numpy(float)
        rows.append({"config": label, "starts": len(g), "converged": len(ok), "distinct optima": _distinct(obj),
                     "best (coarse)": obj.min() if obj.size else np.nan,
                     "worst (coarse)": obj.max() if obj.size else np.nan,
                     "spread [%]": round(100 * (obj.max() / obj.min() - 1), 2) if obj.size else np.nan,
                     "compared further": int(g.middle_objective.notna().sum() or g.refined_objective.notna().sum()),
                     "reported (final mesh)": (reported or {}).get(label, np.nan)})
    return pd.DataFrame(rows).set_index("config")


def _percent(d: float) -> str:
    """A difference in %, one decimal below 10 % (no "-0 %")."""
    text = f"{d:+.1f} %" if abs(d) < 10 else f"{d:+.0f} %"
    return text.replace("-0.0 %", "0.0 %").replace("+0.0 %", "0.0 %")


def findings(summary: Mapping[str, Mapping], table: pd.DataFrame, paper_sizes: bool = True) -> pd.DataFrame:
    """Each of the paper's ranking claims: in the paper, at our best optima, across basins, verdict.

    Off the paper's sizes (``paper_sizes`` False, a quick build) nothing is said about the paper:
    the verdict says whether the ranking holds on these tasks, and the paper's energies are left out."""
    rows = []
    paper = {str(k): v for k, v in TABLE_IV["E_total"].items()}
    for a, b, words in FINDINGS:
        if a not in summary or b not in summary:
            continue
        ea, eb = float(summary[a]["E_total"]), float(summary[b]["E_total"])
        ta = table[(table.config == a) & table.converged].E_total.dropna().to_numpy(float)
        tb = table[(table.config == b) & table.converged].E_total.dropna().to_numpy(float)
        share = float(np.mean(ta[:, None] < tb[None, :])) if ta.size and tb.size else np.nan
        best = ea < eb
        if best and share >= ROBUST:
            verdict = "reproduced" if paper_sizes else "holds here"
        elif not best and share <= 1 - ROBUST:
            verdict = "refuted" if paper_sizes else "fails here"
        else:
            verdict = "depends on the basin"
        rows.append({"finding": words, **({"paper [J]": f"{paper[a]:g} < {paper[b]:g}"} if paper_sizes else {}),
                     "ours, best optima [J]": f"{ea:.4g} vs {eb:.4g}", "difference": _percent(100 * (ea / eb - 1)),
                     "basin pairs where it holds": f"{share:.0%} of {ta.size * tb.size}" if ta.size and tb.size
                     else "-", "verdict": verdict})
    return pd.DataFrame(rows)
