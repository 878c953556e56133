"""What this build finds, claim by claim: the first page's findings box.

Each of the paper's five headline claims (the savings of Table IV, the ranking, GAS as the energy
carrier, the passive muscles, the times) is tested on the build's results, and Section V's remark on
a bias of its tasks on the bias test's archive, and every sentence of the
box is chosen by the condition it states: a verdict is computed, never written in advance, and the
line on why this build differs is said only where the fact it names holds (a muscle switched off, a
ratio in a range). A quick build says so, and judges the claims on its test tasks only.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import pandas as pd

from ..model.configurations import configuration
from ..model.paper import GAS_POWER_SHARE, TABLE_III, TABLE_IV
from ..search.basins import findings as ranking_findings
from .tables import design_flag

__all__ = ["Claim", "VERDICTS", "SAVINGS_WITHIN", "PASSIVE_SHARE", "claims", "bias_claim", "findings_markdown"]

#: The verdicts a claim can get: at the paper's sizes, and (second) in a quick build.
VERDICTS = {"reproduced": "holds here", "partly": "partly here", "refuted": "fails here",
            "depends on the basin": "depends on the basin", "not tested": "not tested"}
#: A saving counts as the paper's when it is within this many percentage points of it.
SAVINGS_WITHIN = 10.0


@dataclasses.dataclass(frozen=True)
class Claim:
    """One claim of the paper: in its words, what this build finds, the verdict (a key of
    ``VERDICTS``), one line on why the two differ (empty where they agree) and the chapter with
    the evidence (a document path of the book, relative to its root page)."""

    name: str
    paper: str
    ours: str
    verdict: str
    why: str
    evidence: tuple[str, str]


def _pct(x: float) -> str:
    return f"{x:.0f} %"


def _co(summary: Mapping[str, Mapping]) -> list[str]:
    return [c for c in ("1", "2", "3", "4") if c in summary]


def _saving(summary: Mapping[str, Mapping], c: str) -> float:
    return 100 * (1 - float(summary[c]["E_total"]) / float(summary["0"]["E_total"]))


def _flag(summary: Mapping[str, Mapping], c: str, muscle: str) -> str:
    ap = configuration(int(c)).params
    return design_flag(ap, float(summary[c]["k"][muscle]), float(summary[c]["n"][muscle]))


def _savings(summary: Mapping[str, Mapping], quick: bool) -> Claim | None:
    """Table IV: about 80 % less E_total on average against config 0, about 90 % at best."""
    co = _co(summary)
    if "0" not in summary or not co:
        return None
    ours = {c: _saving(summary, c) for c in co}
    paper = {c: 100 * (1 - TABLE_IV["E_total"][int(c)] / TABLE_IV["E_total"][0]) for c in co}
    best = max(ours, key=ours.get)
    text = (f"{_pct(np.mean(list(ours.values())))} on average, {_pct(ours[best])} at best (config {best}), "
            f"from {summary['0']['E_total']:.4g} J for config 0")
    mean_ok = abs(np.mean(list(ours.values())) - np.mean(list(paper.values()))) <= SAVINGS_WITHIN
    best_ok = abs(ours[best] - max(paper.values())) <= SAVINGS_WITHIN
    verdict = "reproduced" if mean_ok and best_ok else "partly" if min(ours.values()) > 0 else "refuted"
    ratio = [float(summary[c]["E_total"]) / TABLE_IV["E_total"][int(c)] for c in ("0", *co)]
    why = ""
    if max(ratio) < 1 and not quick:
        why = (f"Our energies are {min(ratio):.2f} to {max(ratio):.2f} times the paper's in every configuration, "
               "so the ratios agree where the joules do not; the fidelity chapter sets each reading the paper "
               "leaves open to its alternatives to see what moves them.")
    top = max(paper, key=paper.get)
    return Claim("Savings", f"{_pct(np.mean(list(paper.values())))} less E_total on average, "
                 f"{_pct(paper[top])} at best (config {top}), against the SEAs alone", text, verdict, why,
                 ("generated/fidelity", "Why our numbers are half the paper's") if why else
                 ("generated/results", "Results, Table IV"))


def _ranking(summary: Mapping[str, Mapping], starts: pd.DataFrame, quick: bool) -> Claim | None:
    """Config 2 (one biarticular GAS) is best of all, and beats mono-compliance (config 1)."""
    co = _co(summary)
    if "2" not in summary or len(co) < 2:
        return None
    order = sorted(co, key=lambda c: float(summary[c]["E_total"]))
    e = {c: float(summary[c]["E_total"]) for c in co}
    tied = [c for c in co if c != "2" and abs(e[c] / e["2"] - 1) < 1e-3]
    rows = ranking_findings(summary, starts, paper_sizes=not quick)
    counts = rows.verdict.value_counts().to_dict() if not rows.empty else {}
    ours = (" < ".join(f"config {c}" for c in order) + " in E_total"
            + (f" (config 2 ties with config {', '.join(tied)}: within 0.1 %)" if tied else ""))
    if counts:
        ours += ("; the paper's pairwise rankings, here: "
                 + ", ".join(f"{v} {n}" for v, n in sorted(counts.items(), key=lambda vn: -vn[1])))
    if order[0] == "2" and not tied:
        verdict = "reproduced" if counts.get("depends on the basin", 0) == 0 else "depends on the basin"
    else:
        verdict = "refuted"
    why = ""
    if verdict == "refuted" and "GAS" in summary["2"]["k"] and _flag(summary, "2", "GAS") == "switched off":
        why = "Config 2 is best in the paper because of GAS, and GAS is switched off here (next claim)."
    paper = " < ".join(f"config {c}" for c in sorted(co, key=lambda c: TABLE_IV["E_total"][int(c)]))
    return Claim("Ranking", f"config 2, one biarticular GAS, is best: {paper} in E_total", ours, verdict, why,
                 ("generated/results", "Results, the paper's findings across basins"))


def _gas(summary: Mapping[str, Mapping], quick: bool) -> Claim | None:
    """GAS carries config 2's saving: energy from the knee to the ankle, 99 % of its MAs' power."""
    with_gas = [c for c in _co(summary) if "GAS" in summary[c]["k"]]
    if "2" not in with_gas:
        return None
    off = [c for c in with_gas if _flag(summary, c, "GAS") == "switched off"]
    share = {c: 100 * float(summary[c]["E_per_actuator"]["GAS"]) / max(float(summary[c]["E_MA"]), 1e-12)
             for c in with_gas if summary[c].get("E_per_actuator")}
    if off:
        ks = ", ".join(f"{float(summary[c]['k']['GAS']):.2g}" for c in off)
        ours = f"GAS is switched off (k = {ks} N/m) in config(s) {', '.join(off)}"
    else:
        ours = "GAS is used in every configuration with it"
    if share:
        ours += "; its share of the MAs' energy: " + ", ".join(
            (f"{share[c]:.0f} %" if share[c] >= 1 else "under 1 %") + f" (config {c})" for c in share)
    verdict = "refuted" if "2" in off else "reproduced" if share.get("2", 0) >= 50 else "partly"
    why = ""
    if "2" in off:
        same = "1" in summary and "SOL" in summary["1"]["k"] and _flag(summary, "1", "SOL") == "switched off"
        why = ("On our tasks, reconstructed from the paper's Fig. 6, the optimiser finds no use for GAS"
               + (", so configs 1 and 2 end as the same machine: the SEAs and VAS" if same else "")
               + ". The search chapter maps what a stiff GAS costs config 2 here; the chapter beyond the paper "
               "asks which tasks make GAS pay.")
    paper = ("GAS carries most of the muscles' energy (the ranking is the claim above): it draws "
             + ", ".join(f"{v:g} %" for c, v in GAS_POWER_SHARE.items() if str(c) in with_gas)
             + " of the MAs' power in configs " + ", ".join(str(c) for c in GAS_POWER_SHARE if str(c) in with_gas))
    return Claim("GAS", paper, ours, verdict, why, ("generated/search", "How global are the optima?"))


#: A muscle acts as a passive spring when its motor's positive energy is below this share of E_total.
PASSIVE_SHARE = 0.01


def _passive(summary: Mapping[str, Mapping], quick: bool) -> Claim | None:
    """Table III's muscles with n at n_max (VAS in configs 1 and 2, GMAX in config 3) act as springs:
    their motors barely move, so they use practically no energy (Section IV-B)."""
    named = [(str(c), m) for c, d in TABLE_III.items() for m, (_, n) in d.items() if n is None and str(c) in summary]
    if not named or not all(summary[c].get("E_per_actuator") for c, _ in named):
        return None
    def energy(cm: tuple[str, str]) -> float:
        return float(summary[cm[0]]["E_per_actuator"][cm[1]])
    off = [cm for cm in named if _flag(summary, *cm) == "switched off"]
    passive = [cm for cm in named if cm not in off and energy(cm) < PASSIVE_SHARE * float(summary[cm[0]]["E_total"])]
    name = lambda cm: f"{cm[1]} (config {cm[0]})"  # noqa: E731
    detail = lambda cm: (f"{name(cm)}: {energy(cm):.2g} J, n at "  # noqa: E731
                         f"{100 * float(summary[cm[0]]['n'][cm[1]]) / configuration(int(cm[0])).params.n_max:.1f} %"
                         " of n_max")
    listed = "; ".join(map(detail, passive)) or "none"
    ours = (f"passive, the motor under {100 * PASSIVE_SHARE:g} % of E_total: {listed}"
            + (f"; switched off: {', '.join(map(name, off))}" if off else ""))
    verdict = "reproduced" if len(passive) == len(named) else "partly" if passive else "refuted"
    return Claim("Passive muscles", f"{', '.join(map(name, named))} end with n at n_max and use practically no "
                 "power: passive springs", ours, verdict, "", ("generated/results", "Results, Table III"))


def _times(summary: Mapping[str, Mapping], quick: bool) -> Claim | None:
    """Config 0 is fastest; the co-designed configurations take about twice as long (Table IV)."""
    co = _co(summary)
    if "0" not in summary or not co:
        return None
    t = {c: float(summary[c]["T_total"]) for c in ("0", *co)}
    slower = [c for c in co if t[c] > t["0"]]
    ours = f"config 0 takes {t['0']:.3g} s, the others {min(t[c] for c in co):.3g}-{max(t[c] for c in co):.3g} s"
    verdict = "reproduced" if len(slower) == len(co) else "partly" if slower else "refuted"
    why = ""
    if not quick:
        ratio = [t[c] / TABLE_IV["T_total"][int(c)] for c in t]
        if max(ratio) < 0.9:
            why = (f"Our motions take {min(ratio):.2f} to {max(ratio):.2f} times the paper's time; the fidelity "
                   "chapter sets the tasks and each reading the paper leaves open to their alternatives.")
    paper = (f"config 0 is fastest ({TABLE_IV['T_total'][0]:g} s); the others take "
             f"{min(TABLE_IV['T_total'][int(c)] for c in co):g}-{max(TABLE_IV['T_total'][int(c)] for c in co):g} s")
    return Claim("Times", paper, ours, verdict, why,
                 ("generated/fidelity", "Why our numbers are half the paper's") if why else
                 ("generated/results", "Results, Table IV"))


def bias_claim(archive: Mapping | None) -> Claim | None:
    """Section V's suspicion that the tasks favour config 2, judged by ``bias_stats.verdict`` on the
    bias test's archive (computed once, so the same in every build, quick or not); None without an
    archive or a counted drawn sequence."""
    from ..studies.bias_stats import TIE, best_counts, config_names, verdict

    v = verdict(archive) if archive else None
    if v is None or not v.n:
        return None
    drawn = sum(e["name"].startswith("random-") for e in archive["sequences"])
    alone = f", {v.alone} of them alone" if v.alone < v.wins else ""
    counts = {lb: n for lb, n in best_counts(archive).items() if lb != "2" and n}
    top = max(counts, key=lambda lb: counts[lb], default=None)
    most = f"; config {top} on {counts[top]}" if top is not None and counts[top] > v.wins else ""
    others = [lb for lb in (v.paper or ()) if lb != "2"]
    where = ("" if v.paper is None else ", but not on our reconstruction of its tasks" if "2" not in v.paper
             else f"; and on our reconstruction of its tasks, tied with {config_names(others)}" if others
             else "; and on our reconstruction of its tasks")
    ours = (f"in the bias test's archive (computed once, at its own size) config 2 is among the least-energy "
            f"configurations (within {100 * TIE:g} %) on {v.wins} of the {v.n} fully verified random task sequences "
            f"of the paper's kind (of {drawn} drawn){alone}{most}{where}")
    return Claim("Tasks biased towards config 2 (Section V)",
                 "config 2 did best every time; the tasks may be biased towards it", ours, v.key, "",
                 ("generated/beyond", "Beyond the paper, the bias test"))


def claims(summary: Mapping[str, Mapping], starts: pd.DataFrame, quick: bool,
           archive: Mapping | None = None) -> list[Claim]:
    """The paper's claims this build can test (``summary``: label -> summary entry; ``starts``: the
    start records as ``basins.starts_table``; ``archive``: the bias test's), each with its verdict."""
    out = [_savings(summary, quick), _ranking(summary, starts, quick), _gas(summary, quick),
           _passive(summary, quick), _times(summary, quick), bias_claim(archive)]
    return [c for c in out if c is not None]


def findings_markdown(found: list[Claim], summary: Mapping[str, Mapping], quick: bool) -> str:
    """The first page's box: one item per claim, its verdict first; unconverged or unverified
    results named above it."""
    bad = [c for c in summary if not summary[c].get("converged")]
    failed = [c for c in summary if c not in bad and not (summary[c].get("verification") or {}).get("passed")]
    lines = ["````{admonition} What this build finds", ":class: tip findings", ""]
    if quick:
        lines += ["This is a **quick build** (the short test tasks on a coarse mesh): each verdict says whether the "
                  "paper's claim holds on these test tasks, not whether the paper is reproduced. The full build "
                  "(`make book`) tests them at the paper's sizes.", ""]
    if bad or failed:
        lines += ["**Not every result is verified:** "
                  + "; ".join(x for x in (f"config(s) {', '.join(bad)} did not converge" if bad else "",
                                          f"config(s) {', '.join(failed)} failed a check" if failed else "") if x)
                  + ". The verdicts that use them are not findings.", ""]
    counts = {v: sum(c.verdict == v for c in found) for v in VERDICTS}
    label = (lambda v: VERDICTS[v]) if quick else (lambda v: v)
    lines += ["Of the paper's " + str(len(found)) + " claims tested here: "
              + ", ".join(f"{n} {label(v)}" for v, n in counts.items() if n) + ".", ""]
    for c in found:
        lines.append(f"- **{c.name}: {label(c.verdict)}.** "
                     + (f"Paper: {c.paper}. " if c.paper else "") + f"This build: {c.ours}. "
                     + (f"{c.why} " if c.why else "") + f"[{c.evidence[1]}]({c.evidence[0]})")
    lines += ["", "````", ""]
    return "\n".join(lines)
