"""What the bias test's archive says (``studies.bias``): which results count, which configuration is
best on each sequence, the savings against config 0, and the verdict on the paper's remark.

A sequence counts when all five results converged and passed every check and the nesting
certificate holds on it. Configurations within ``bias.TIE`` of the least E_total share the best
place: configs 1 and 2 are often the same machine (GAS or SOL switched off leaves VAS alone), and
a tie must not count as config 2's own win, so the verdict counts config 2's wins alone and shared.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from .bias import TIE, plan_of

__all__ = ["MIN_COUNTED", "verified", "fully_verified", "best", "counted", "best_counts", "savings", "cheapest",
           "Verdict", "verdict", "table", "answer", "experiment_line", "config_names", "TITLES"]

#: Fewest counted drawn sequences for a verdict (half the plan's default 12).
MIN_COUNTED = 6
#: The named sequences as a sentence names them.
TITLES = {"paper": "our reconstruction of the paper's tasks", "ankle-led": "the ankle-led sequence"}


def verified(entry: dict, label: str) -> bool:
    """A configuration's result on a sequence converged and passed every check."""
    c = entry["configs"].get(label)
    return bool(c and c["converged"] and c["passed"])


def fully_verified(entry: dict) -> bool:
    """Every configuration verified and the nesting certificate holding: the sequence counts."""
    return all(verified(entry, lb) for lb in "01234") and all(c["nesting_holds"] for c in entry["configs"].values())


def best(entry: dict, measure: str = "E_total", tie: float = TIE) -> list[str]:
    """The configurations best on a sequence by ``measure``: the lowest and those within ``tie`` of it."""
    low = min(entry["configs"][lb][measure] for lb in "01234")
    return [lb for lb in "01234" if entry["configs"][lb][measure] <= low + tie * abs(low)]


def counted(archive: dict, drawn: bool = True) -> list[dict]:
    """The sequences the statistics count: fully verified (the drawn ones where ``drawn``, else the named)."""
    return [e for e in archive["sequences"] if fully_verified(e) and e["name"].startswith("random-") == drawn]


def best_counts(archive: dict, measure: str = "E_total", drawn: bool = True) -> dict[str, int]:
    """On how many of the counted sequences each configuration is best by ``measure`` (``objective``
    or ``E_total``; a tie within ``TIE`` counts for each)."""
    counts = dict.fromkeys("01234", 0)
    for e in counted(archive, drawn):
        for lb in best(e, measure):
            counts[lb] += 1
    return counts


def savings(entry: dict) -> dict[str, float | None]:
    """Each muscle configuration's saving of E_total against config 0 [%] (Table IV's), None where
    either result is not verified."""
    if not verified(entry, "0"):
        return dict.fromkeys("1234")
    e0 = entry["configs"]["0"]["E_total"]
    return {lb: 100.0 * (1.0 - entry["configs"][lb]["E_total"] / e0) if verified(entry, lb) else None
            for lb in "1234"}


def cheapest(archive: dict) -> dict | None:
    """The fully verified sequence (drawn or named) whose solves cost least (core-s summed), None if none is."""
    good = counted(archive) + counted(archive, drawn=False)
    return min(good, key=lambda e: sum(c.get("total_s") or 0.0 for c in e["configs"].values())) if good else None


def config_names(labels: Sequence[str]) -> str:
    """``config 2`` or ``configs 1, 2``; ``none`` for no label."""
    return ("config " if len(labels) == 1 else "configs ") + ", ".join(labels) if labels else "none"


def _s(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


@dataclasses.dataclass(frozen=True)
class Verdict:
    """The counts the verdict rests on: ``n`` counted drawn sequences, config 2 best on ``wins`` of
    them (``alone`` without a tie), the configurations best on our reconstruction of the paper's tasks
    (``paper``; None where that sequence is absent or does not count), and the verdict, a key of
    ``report.findings.VERDICTS`` for the claim "the tasks are biased towards config 2"."""

    n: int
    wins: int
    alone: int
    paper: tuple[str, ...] | None
    key: str


def verdict(archive: dict) -> Verdict:
    """Refuted where config 2 is among the best on every counted draw; borne out (``reproduced``)
    where it is best on the paper's tasks but on fewer than half the draws; ``partly`` where it is
    best there and on at least half the draws; ``not tested`` with fewer than ``MIN_COUNTED`` draws,
    without the paper's tasks counted, or where config 2 is not best on them (the remark's premise)."""
    good = counted(archive)
    wins = sum("2" in best(e) for e in good)
    alone = sum(best(e) == ["2"] for e in good)
    paper = next((tuple(best(e)) for e in counted(archive, drawn=False) if e["name"] == "paper"), None)
    if len(good) < MIN_COUNTED or paper is None or "2" not in paper:
        key = "not tested"
    elif wins == len(good):
        key = "refuted"
    else:
        key = "reproduced" if 2 * wins < len(good) else "partly"
    return Verdict(len(good), wins, alone, paper, key)


def _failures(entry: dict) -> str:
    """What keeps a sequence out of the statistics, in words."""
    parts = []
    for lb in "01234":
        c = entry["configs"].get(lb)
        if c is None:
            parts.append(f"config {lb} missing")
        elif not verified(entry, lb):
            why = "not converged" if not c["converged"] else ", ".join(c["failed"]) or "failed"
            parts.append(f"config {lb} {why}")
    if not all(c["nesting_holds"] for c in entry["configs"].values()):
        parts.append("the nesting certificate")
    return "; ".join(parts)


def table(archive: dict) -> list[dict]:
    """One row per sequence: its poses, the best configurations by E_total and by the objective, the
    savings against config 0 [%] and whether it counts (else what failed)."""
    rows = []
    for e in archive["sequences"]:
        ok, save = fully_verified(e), savings(e)
        rows.append({"sequence": e["name"], "tasks": len(e["waypoints"]),
                     "poses (θ1, θ2) [rad]": " ".join(f"({a:.2f}, {b:.2f})" for a, b in e["waypoints"][:-1]),
                     "least E": ", ".join(best(e)) if ok else "",
                     "least obj.": ", ".join(best(e, "objective")) if ok else "",
                     **{f"{lb} saves [%]": save[lb] for lb in "1234"},
                     "counted": "yes" if ok else f"no: {_failures(e)}"})
    return rows


def _verdict_sentence(v: Verdict) -> str:
    """The sentence on the paper's remark, chosen by the verdict's key (every condition tested there)."""
    shared = f" ({v.alone} of them alone, the others shared within {100 * TIE:g} %)" if v.alone < v.wins else ""
    if v.n < MIN_COUNTED:
        return (f"{_s(v.n, 'counted sequence')} {'is' if v.n == 1 else 'are'} too few for a verdict (this page asks "
                f"for {MIN_COUNTED}).")
    if v.paper is None:
        return "Our reconstruction of the paper's tasks does not count here, so the remark is not tested."
    if "2" not in v.paper:
        return (f"On our reconstruction of the paper's tasks config 2 is not best ({config_names(v.paper)}): the "
                "remark's premise does not hold here, so it is not tested.")
    if v.key == "refuted":
        return (f"Config 2 is among the best on every one of them{shared}, as on the paper's tasks: its place does not "
                "come from the paper's choice of tasks, so on these draws the suspected bias is not there.")
    if v.key == "reproduced":
        others = [lb for lb in v.paper if lb != "2"]
        tied = f" (tied with {config_names(others)})" if others else ""
        return (f"Config 2 is among the best on only {v.wins} of the {v.n}{shared}, yet among the best on our "
                f"reconstruction of the paper's tasks{tied}: those tasks favour it more than most draws do, so the "
                "paper's suspicion of a bias is borne out.")
    return (f"Config 2 is among the best on {v.wins} of {v.n}{shared} and on the paper's tasks: other tasks favour it "
            "often, but not always.")


def answer(archive: dict) -> str:
    """The verdict on the paper's remark from the counted drawn sequences, and where the named ones
    fall (or that they did not count)."""
    drawn = [e for e in archive["sequences"] if e["name"].startswith("random-")]
    planned = plan_of(archive).sequences
    good = counted(archive)
    of = f"{len(drawn)}" + (f" (of {planned} planned)" if len(drawn) < planned else "")
    if not good:
        return (f"**Answer.** None of the {of} drawn sequences has every result verified, so this archive gives no "
                "verdict.")
    counts = best_counts(archive)
    text = (f"Of {of} drawn sequences, {len(good)} {'has' if len(good) == 1 else 'have'} all five results verified "
            "and the nesting certificate holding"
            + (f" ({len(drawn) - len(good)} left out: see the table)" if len(good) < len(drawn) else "") + ". ")
    order = sorted((lb for lb in counts if counts[lb]), key=lambda lb: -counts[lb])
    text += (f"Least energy (E_total within {100 * TIE:g} % of the least, a tie counting for each): "
             + ", ".join(f"config {lb} on {counts[lb]}" for lb in order) + ". ")
    if len(order) == 1:
        text += f"Config {order[0]} is best on every one of them. "
    text += _verdict_sentence(verdict(archive))
    for e in archive["sequences"]:
        if e["name"].startswith("random-"):
            continue
        labels = best(e) if fully_verified(e) else None
        title = TITLES.get(e["name"], f"the {e['name']} tasks")
        text += (f" On {title} {config_names(labels)} {'is' if len(labels) == 1 else 'are'} best."
                 if labels else f" {title[0].upper() + title[1:]} did not count ({_failures(e)}).")
    return "**Answer.** " + text


def experiment_line(archive: dict, source: str = "shipped") -> str:
    """What the archive holds and how it was made, in one sentence."""
    plan, runs = plan_of(archive), archive.get("runs") or [{}]
    named = [e["name"] for e in archive["sequences"] if not e["name"].startswith("random-")]
    mesh = f"{plan.segments} segments per task" + (" (from 10)" if plan.segments > 10 else "")
    m = runs[-1].get("machine") or {}
    command = " ".join(runs[-1].get("command") or ["legmodel bias"])
    made = ("run again by this build" if source == "rerun" else
            f"computed by `{command}`" + (f" over {len(runs)} runs, the last" if len(runs) > 1 else "")
            + f" at commit {str(runs[-1].get('git_commit'))[:8]}")
    drawn = sum(e["name"].startswith("random-") for e in archive["sequences"])
    held = f"{drawn} of the {plan.sequences} planned" if drawn < plan.sequences else f"{drawn}"
    return (f"The archive: {held} drawn sequences of {plan.waypoints + 1} tasks (seed {plan.seed})"
            + (f" and the {' and '.join(named)} tasks" if named else "")
            + f", every configuration on {mesh} from {_s(plan.starts, 'start')}, {made}, on a machine of "
            f"{m.get('cores', '?')} cores ({m.get('cpu', '?')}), in {archive.get('wall_s', 0) / 60:.0f} min of wall"
            f"{' in all' if len(runs) > 1 else ''}"
            f"{_where(runs)}." + "".join(_rerun_line(r) for r in archive.get("reruns", [])))


def _where(runs: list[dict]) -> str:
    """Where the runs solved: on a Dask cluster (``--scheduler``) or on local processes."""
    dask = ["--scheduler" in (r.get("command") or []) for r in runs]
    return " on a local Dask cluster" if all(dask) else " on local processes" if not any(dask) else ""


def _rerun_line(r: dict) -> str:
    """A rerun of the whole study from scratch, and whether it gave the archive's objectives."""
    runs = [{"command": c} for c in r.get("commands") or []]
    m = r.get("machine") or {}
    agree = ("every one of its" if r["agree"] == r["results"] else f"{r['agree']} of its") + f" {r['results']} results"
    diff = r.get("largest_rel_diff")
    size = "exactly" if diff == 0 else f"within {100 * r['rtol']:g} %" + (
        f" (at most {100 * diff:.2g} % apart)" if diff is not None else "")
    return (f" Run again from scratch{_where(runs)} at commit {str((r.get('git_commits') or ['?'])[-1])[:8]} "
            f"({m.get('cores', '?')} cores), the study took {r['wall_s'] / 60:.0f} min of wall and gave the "
            f"archive's objectives on {agree}, {size}.")
