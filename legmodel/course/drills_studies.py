"""The exercises of the chapters that show the studies: the fidelity study, the questions beyond
the paper, the weights' explorer and the reproduction notes. Each reference reads the study's
cached result through the book's accessors, which the chapter passes in (``params["book"]``: the
course layer sits below the book and does not import it), or the result files beside it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .exercise import Exercise

__all__ = ["FIDELITY", "BEYOND", "EXPLORE", "NOTES", "INJECTED"]

#: What a chapter adds to its parameters for its exercises: its results folder and the book's accessors.
INJECTED = ("results_folder", "book")


def _study(params: dict, name: str) -> object:
    """The study ``name`` of the chapter's parameters, as the chapter's setup computed it (cached)."""
    own = {k: v for k, v in params.items() if k not in INJECTED}
    result = params["book"].study(name, own)
    if result is None:
        raise KeyError(f"the study {name!r} has nothing for this page's selection")
    return result


def _depth(params: dict) -> float:
    return float(_study(params, "calibration")["sum"]["best"]["changes"]["depth"])


def _strongest_e(params: dict) -> float:
    from ..studies.sensitivity import good

    points = _study(params, "sensitivity")["points"]
    ours = next(p for p in points if not p["changes"])
    alts = [p["E_total"] / ours["E_total"] for p in points if p["changes"] and good(p)]
    return float(max(alts, key=lambda r: abs(math.log(r))))


def _gas_stretch(params: dict) -> float:
    from ..model.tasks import load_tasks
    from ..studies.mechanism import stretch_rows

    return float(max(r["GAS [cm]"] for r in stretch_rows(load_tasks("paper"), ("GAS",))))


def _config2_alone(params: dict) -> float:
    from ..studies.bias_stats import best, counted

    return float(sum(best(e) == ["2"] for e in counted(_study(params, "bias")["archive"])))


def _drawn_gas_stretch(params: dict) -> float:
    from ..studies.bias import draw_tasks
    from ..studies.mechanism import stretch_rows

    return float(max(r["GAS [cm]"] for r in stretch_rows(draw_tasks(7, 0), ("GAS",))))


def _pretension_saving(params: dict) -> float:
    from ..results import ResultsFolder
    from ..studies.pretension import pairs, rows

    r = rows(pairs(ResultsFolder(params["results_folder"]), _study(params, "pretension"), ["2"]))[0]
    return 100 * (1 - r.periodic.E_total / r.zero.E_total)


def _holds_worst(params: dict) -> float:
    from ..studies.holds import table

    return float(max(r.cost_pct for r in table(_study(params, "holds"))))


def _vas_slope(params: dict) -> float:
    from ..studies.robustness import penalties

    pts = [(r.load_kg, r.k["VAS"]) for r in penalties(_study(params, "robustness")) if r.load_kg is not None]
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def _w_time_half(params: dict) -> float:
    data = _study(params, "sweep")
    base = data["base_weights"]["w_time"]
    at = {p["value"]: p["E_total"] for p in data["points"] if p["weight"] == "w_time" and p["config"] == "0"}
    return 100 * (at[0.5 * base] / at[base] - 1)


def _weights_largest(params: dict) -> float:
    from ..studies.sweep import largest_change

    data = _study(params, "sweep")
    return 100 * max(largest_change(data, w)[1] for w in ("w_time", "w_zmp", "w_delta_ma"))


def _variant_largest(params: dict) -> float:
    from ..results import ResultsFolder

    out = Path(params["results_folder"])
    own = {k: v for k, v in params.items() if k not in INJECTED}
    ours = ResultsFolder(out).summary()["2"]["E_total"]
    moved = [100 * (ResultsFolder(v["out"]).summary()["2"]["E_total"] / ours - 1)
             for v in params["book"].variants(own, out).values() if Path(v["out"]) != out]
    return float(max(moved, key=abs))


FIDELITY: tuple[Exercise, ...] = (
    Exercise("fidelity", 5, "read", "The fitted depth",
             "By what factor does the fit under the summed cost scale our squats' depth at its best evaluation "
             "(`cal['sum']['best']`, the one nearest the paper's point; the table lists every evaluation)?",
             "depth_fit = ...", "depth_fit = cal['sum']['best']['changes']['depth']", "depth_fit", _depth,
             rtol=1e-4),
    Exercise("fidelity", 6, "design", "The strongest unknown, by code",
             "Write the loop over the tornado's searches (`sens['points']`; ours is the one whose `changes` is "
             "empty; keep those with `sensitivity.good(p)`): which single change moves E_total furthest from "
             "ours in log terms, and what is its E_total / ours there?",
             "e_ratio_max = ...  # E_total / ours of the strongest single change",
             "import numpy as np\n\n"
             "ours = next(p for p in sens['points'] if not p['changes'])\n"
             "ratios = [p['E_total'] / ours['E_total'] for p in sens['points'] if p['changes'] and "
             "sensitivity.good(p)]\n"
             "e_ratio_max = max(ratios, key=lambda r: abs(np.log(r)))", "e_ratio_max", _strongest_e, rtol=1e-4),
    Exercise("fidelity", 7, "read", "GAS's largest stretch",
             "What is the largest stretch of GAS over our reconstruction's waypoints, from Table II's radii "
             "alone [cm] (the table of stretches)? Compare it with the paper's GAS doing most of the work.",
             "gas_cm = ...  # [cm]",
             "from legmodel.model.tasks import load_tasks\n\n"
             "gas_cm = max(r['GAS [cm]'] for r in mechanism.stretch_rows(load_tasks('paper'), ('GAS',)))",
             "gas_cm", _gas_stretch, rtol=1e-4, atol=1e-4),
)

BEYOND: tuple[Exercise, ...] = (
    Exercise("beyond", 5, "compute", "What pretension saves",
             "By how many per cent does periodic pretension lower config 2's E_total (the table of the first "
             "study: `r.zero` without, `r.periodic` with)?",
             "saving_pre_2 = ...  # [%]",
             "r = next(r for r in rows if r.config == '2')\n"
             "saving_pre_2 = 100 * (1 - r.periodic.E_total / r.zero.E_total)", "saving_pre_2",
             _pretension_saving, rtol=0.005, atol=0.01),
    Exercise("beyond", 6, "design", "Who pays most for holding still",
             "Write the code over the holds study's table (`holds.table(hold_study)`, rows with `cost_pct`): "
             "what is the largest price of the holds, in per cent of E_total?",
             "worst_hold_pct = ...  # [%]", "worst_hold_pct = max(r.cost_pct for r in holds.table(hold_study))",
             "worst_hold_pct", _holds_worst, rtol=0.005, atol=0.01),
    Exercise("beyond", 7, "design", "The load line, fitted",
             "Fit a straight line to the co-designed VAS stiffness over the load (`robustness.penalties(robust)`: "
             "the rows whose `load_kg` is not None, their `k['VAS']`; `np.polyfit(x, y, 1)`). Its slope "
             "[N/m per kg]? With k = b (m4 + m_rest), what m_rest does the intercept give?",
             "vas_slope = ...  # [N/m per kg]",
             "pts = [(r.load_kg, r.k['VAS']) for r in robustness.penalties(robust) if r.load_kg is not None]\n"
             "x, y = np.array(pts).T\n"
             "vas_slope = float(np.polyfit(x, y, 1)[0])", "vas_slope", _vas_slope, rtol=0.005),
    Exercise("beyond", 8, "compute", "Config 2 alone",
             "The bias test counts a tie within 1 % as a win for each configuration. On how many of the counted "
             "drawn sequences is config 2 best alone, with no other configuration within 1 %? The archive is "
             "`bias_study['archive']`; `bias_stats.counted(archive)` gives the counted sequences and "
             "`bias_stats.best(e)` the best of one.",
             "alone_2 = ...  # sequences",
             "alone_2 = sum(bias_stats.best(e) == ['2'] for e in bias_stats.counted(bias_study['archive']))", "alone_2",
             _config2_alone, rtol=0.0, atol=0.5),
    Exercise("beyond", 9, "design", "A sequence of your own",
             "Draw sequence 0 of seed 7 the way the bias test draws its sequences (`bias.draw_tasks(7, 0)`) and "
             "compute the largest stretch of GAS over its poses [cm] (`mechanism.stretch_rows(tasks, ('GAS',))`, "
             "each row's `'GAS [cm]'`). Would config 2's GAS carry energy on it? Try other seeds.",
             "gas_cm = ...  # [cm]",
             "from legmodel.studies import bias, mechanism\n"
             "tasks = bias.draw_tasks(7, 0)\n"
             "gas_cm = max(r['GAS [cm]'] for r in mechanism.stretch_rows(tasks, ('GAS',)))", "gas_cm",
             _drawn_gas_stretch, rtol=0.005, atol=0.01),
)

EXPLORE: tuple[Exercise, ...] = (
    Exercise("explore", 3, "compute", "The price of speed",
             "Halve w_time: by how many per cent does config 0's E_total change (the sweep's points, "
             "`sweep['points']`, or the slider)?",
             "de_half = ...  # [%]",
             "at = {p['value']: p['E_total'] for p in sweep['points'] if p['weight'] == 'w_time' and "
             "p['config'] == '0'}\n"
             "base = sweep['base_weights']['w_time']\n"
             "de_half = 100 * (at[0.5 * base] / at[base] - 1)", "de_half", _w_time_half, rtol=0.005, atol=0.01),
    Exercise("explore", 4, "design", "Which weight matters, by code",
             "Use `largest_change(sweep, w)` (the configuration and the fraction it moves E_total) for each "
             "of the three weights: what is the largest change of all [%]? (Print the three to see whose it is.)",
             "largest_pct = ...  # [%]",
             "largest_pct = 100 * max(largest_change(sweep, w)[1] for w in ('w_time', 'w_zmp', 'w_delta_ma'))",
             "largest_pct", _weights_largest, rtol=0.005, atol=0.01),
)

NOTES: tuple[Exercise, ...] = (
    Exercise("reproduction_notes", 3, "compute", "Which choice matters",
             "Of the three variants solved here (J4, the multibody ZMP, the alternative waypoints), which moves "
             "config 2's E_total most, and by how many per cent (signed)? Their results are in "
             "`cases[name]['out']`, read with `ResultsFolder(...).summary()['2']`.",
             "dv_max = ...  # [%], signed",
             "from legmodel.results import ResultsFolder\n\n"
             "ours = ResultsFolder(out).summary()['2']['E_total']\n"
             "moved = [100 * (ResultsFolder(v['out']).summary()['2']['E_total'] / ours - 1)\n"
             "         for name, v in cases.items() if v['out'] != out]\n"
             "dv_max = max(moved, key=abs)", "dv_max", _variant_largest, rtol=0.005, atol=0.01),
)
