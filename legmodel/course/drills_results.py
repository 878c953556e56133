"""The exercises of the chapters that read a build's results: Table III and IV, the search's
start records, the studies. Each reference reads the result files (``params["results_folder"]``,
the folder the chapter's setup computed) or a study's cached result (``params["study"]``, the
book's accessor the chapter passes in), never the student's variables."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .exercise import Exercise

__all__ = ["RESULTS", "SEARCH"]


def _summary(params: dict) -> dict:
    from ..results import ResultsFolder

    return ResultsFolder(params["results_folder"]).summary()


def _starts(params: dict, config: str) -> list[dict]:
    from ..results import ResultsFolder

    return ResultsFolder(params["results_folder"]).read(config).attrs["starts"]


def _converged(params: dict, config: str) -> list[float]:
    return [r["objective"] for r in _starts(params, config) if r["converged"]]


def _saving(params: dict, c: str) -> float:
    s = _summary(params)
    return 100 * (1 - s[c]["E_total"] / s["0"]["E_total"])


def _of(params: dict, f: Callable[[dict], float]) -> float:
    return float(f(_summary(params)))


RESULTS: tuple[Exercise, ...] = (
    Exercise("results", 3, "compute", "Config 2's saving",
             "By how many per cent does config 2 reduce E_total against config 0 in this build?",
             "saving_2 = ...  # [%]", "saving_2 = 100 * (1 - summary[2]['E_total'] / summary[0]['E_total'])",
             "saving_2", lambda prm: _saving(prm, "2"), rtol=0.002),
    Exercise("results", 4, "read", "The baseline's time",
             "How long does config 0 take for the whole sequence [s] (Table IV)?",
             "t_0 = ...  # [s]", "t_0 = summary[0]['T_total']", "t_0",
             lambda prm: _of(prm, lambda s: s["0"]["T_total"]), rtol=0.002),
    Exercise("results", 5, "compute", "What the muscles use",
             "What share of config 3's E_total do its muscle-like actuators use [%] (E_MA / E_total)?",
             "share_3 = ...  # [%]", "share_3 = 100 * summary[3]['E_MA'] / summary[3]['E_total']", "share_3",
             lambda prm: _of(prm, lambda s: 100 * s["3"]["E_MA"] / s["3"]["E_total"]), rtol=0.01, atol=0.05),
    Exercise("results", 6, "read", "VAS's spring",
             "What stiffness does config 1 give VAS [N/m] (Table III)?",
             "k_vas = ...  # [N/m]", "k_vas = summary[1]['k']['VAS']", "k_vas",
             lambda prm: _of(prm, lambda s: s["1"]["k"]["VAS"]), rtol=0.002),
    Exercise("results", 7, "design", "The paper's headline, recomputed",
             "Write the loop: each of configs 1-4's saving against config 0 (`summary[c]['E_total']`), and "
             "their mean [%]. The paper reports about 80 % on average; how far is this build?",
             "mean_saving = ...  # [%], the mean of configs 1-4's savings",
             "savings = [100 * (1 - summary[c]['E_total'] / summary[0]['E_total']) for c in (1, 2, 3, 4)]\n"
             "mean_saving = float(np.mean(savings))", "mean_saving",
             lambda prm: float(np.mean([_saving(prm, c) for c in "1234"])), rtol=0.002),
    Exercise("results", 8, "compute", "The time the muscles take",
             "How much longer than config 0 does config 2 take for the whole sequence [s]?",
             "dt_2 = ...  # [s]", "dt_2 = summary[2]['T_total'] - summary[0]['T_total']", "dt_2",
             lambda prm: _of(prm, lambda s: s["2"]["T_total"] - s["0"]["T_total"]), rtol=0.01, atol=0.005),
    Exercise("results", 9, "design", "Who spends the energy",
             "Each result records the energy of every actuator (`summary[c]['E_per_actuator']`, J by name). "
             "Write the code that finds config 2's largest spender: which actuator is it, and how many joules?",
             "e_top_2 = ...  # [J], the largest entry",
             "spent = summary[2]['E_per_actuator']\n"
             "e_top_2 = max(spent.values())  # its name: max(spent, key=spent.get)", "e_top_2",
             lambda prm: _of(prm, lambda s: max(s["2"]["E_per_actuator"].values())), rtol=0.002, atol=1e-3),
)

SEARCH: tuple[Exercise, ...] = (
    Exercise("search", 3, "read", "Converged starts",
             "How many of config 4's starts converged on the coarse mesh (Figure 1 and the table under it)?",
             "converged_4 = ...", "converged_4 = int(((table.config == '4') & table.converged).sum())",
             "converged_4", lambda prm: float(len(_converged(prm, "4"))), rtol=0.0, atol=0.5),
    Exercise("search", 4, "compute", "The spread of config 3",
             "How far above config 3's best converged coarse optimum does its worst end [%]? Compute it from the "
             "start records (`table`).",
             "spread_3 = ...  # [%]",
             "ok = table[(table.config == '3') & table.converged].objective\n"
             "spread_3 = 100 * (ok.max() / ok.min() - 1)", "spread_3",
             lambda prm: 100 * (max(_converged(prm, "3")) / min(_converged(prm, "3")) - 1), rtol=0.01, atol=0.01),
    Exercise("search", 5, "design", "How many found the best",
             "Write the filter: how many of config 2's converged starts end within 0.1 % of its best coarse "
             "optimum? A basin that many starts find is easy to reach; one found once is luck.",
             "near_best_2 = ...",
             "ok = table[(table.config == '2') & table.converged].objective\n"
             "near_best_2 = int((ok <= 1.001 * ok.min()).sum())", "near_best_2",
             lambda prm: float(sum(o <= 1.001 * min(_converged(prm, "2")) for o in _converged(prm, "2"))),
             rtol=0.0, atol=0.5),
    Exercise("search", 6, "read", "The breadth of the search",
             "How many starts does config 1's search record in all (converged or not)?",
             "starts_1 = ...", "starts_1 = int((table.config == '1').sum())", "starts_1",
             lambda prm: float(len(_starts(prm, "1"))), rtol=0.0, atol=0.5),
)
