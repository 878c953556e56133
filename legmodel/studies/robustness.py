"""How robust is a co-designed design? (Section VI: "a trend that can be used for iterative design")

A design is co-designed for one load on one task sequence. Held fixed, how much does it cost when
the load or the tasks change? For each condition (another load ``m4``, or the alternative
waypoints) two solves on one mesh: the trajectory re-optimised with the reproduction's design held
(stage ``fixed``), then the design freed and co-designed from that optimum (stage ``codesign``).
The held optimum is a feasible point of the co-design problem, so IPOPT, started there, normally
ends at most as high (the book flags a condition where it does not); the gap between the two is
the price of using the design away from what it was made for. Both are local optima: a search at
each condition could find a better held trajectory or a better co-design, so the price is that of
these two solves, not a bound. The solves run on a coarser mesh than the design's own; at the
design's own load the price is then the mesh's offset, which the book shows beside the others.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.actuators import is_sea
from ..model.spec import digest
from ..ocp import ipopt
from ..ocp.layout import Guess
from ..ocp.problem import StageProblem, StageResult
from ..ocp.verify import failures, verified_solve
from ..results import ResultsFolder, cached_json, guess_from_dataset, spec_of, write_json
from .common import TableRow, pair_line, run_study, solve_pairs, study_cost_s
from .protocol import SEARCH, Setting, Study

__all__ = ["CONFIG", "LOADS_KG", "conditions", "jobs", "held_then_free", "solve",
           "study", "RobustnessRow", "penalties", "answer", "stiffness_line",
           "cost_s", "book_conditions", "from_setting", "STUDY"]

#: The configuration whose design is tested (the paper's best) and the loads [kg] of ``leg.m4``.
CONFIG = "2"
LOADS_KG = (5.0, 7.5, 10.0, 12.5, 15.0)


def conditions(loads: tuple[float, ...] = LOADS_KG, alternative: bool = True) -> list[dict]:
    """The conditions as data: a load [kg] on the design's own tasks, and the alternative waypoints."""
    out = [{"name": f"{m:g} kg", "load_kg": m, "tasks": "own", "override": [f"leg.m4={m:g}"]} for m in loads]
    if alternative:
        out.append({"name": "alternative waypoints", "load_kg": None, "tasks": "alternative", "override": []})
    return out


def jobs(base: xr.Dataset, alternative: xr.Dataset | None, segments: int,
         loads: tuple[float, ...] = LOADS_KG) -> list[dict]:
    """One job per condition: its specification and a start on ``segments`` per task (the base's
    motion, or for the alternative waypoints that configuration's own result there), with the
    base's design. Jobs carry data, not paths."""
    starts = {"own": base, "alternative": alternative}
    guesses = {t: guess_from_dataset(ds, segments) for t, ds in starts.items() if ds is not None}  # each read once
    specs = {t: spec_of(ds) for t, ds in starts.items() if ds is not None}
    names = [str(a) for a in base.actuator.values if not is_sea(a)]
    out = []
    for cond in conditions(loads, alternative is not None):
        guess = guesses[cond["tasks"]].copy()
        guess.gamma = guesses["own"].gamma.copy()  # the base's design, held
        out.append({**cond, "spec": specs[cond["tasks"]].override(cond["override"]), "guess": guess,
                    "segments": segments, "names": names})
    return out


def held_then_free(spec, guess: Guess, segments: int) -> tuple[tuple[StageProblem, StageResult], ...]:
    """The design of ``guess`` held while the trajectory is re-optimised (stage ``fixed``), then freed
    and co-designed from that optimum (eq. 46 again a decision): both on ``segments`` per task, warm
    (``ipopt.nearby``) and with eq. (44) between the points. Returns each solve with its problem."""
    from .sweep import cached_problem

    held = cached_problem(spec, "fixed", segments, True, guess.gamma)
    r_held = held.solve(guess, options=ipopt.nearby(spec.settings))
    free = cached_problem(spec, "codesign", segments, True)
    return (held, r_held), (free, free.solve(r_held.solution, options=ipopt.nearby(spec.settings)))


def solve(job: dict) -> dict:
    """One condition: the design held (trajectory re-optimised), then co-designed from there
    (``held_then_free``). Unlike the sweep's points, eq. (44) holds between the collocation points
    too, as on the final mesh, so that the verification on its finer grid is a fair test."""
    out = {key: job[key] for key in ("name", "load_kg", "tasks")}
    held, free = held_then_free(job["spec"], job["guess"], job["segments"])
    out["fixed"], out["codesign"] = (verified_solve(*held, job["names"]).to_dict(),
                                     verified_solve(*free, job["names"]).to_dict())
    return out


def study(base: xr.Dataset, alternative: xr.Dataset | None, out: str | Path, segments: int,
          loads: tuple[float, ...] = LOADS_KG, pool: object | None = None,
          progress: Callable[[str], None] | None = print) -> dict:
    """Every condition solved (``solve``) into ``out`` (JSON), cached by the results it starts
    from, the loads and the mesh."""
    from .. import __version__

    if not loads:
        raise ValueError("robustness.study: no loads given; give at least the design's own")
    out = Path(out)
    key = digest({"base": base.attrs.get("cache_key"), "alternative": None if alternative is None
                  else alternative.attrs.get("cache_key"), "loads": list(loads), "segments": segments,
                  "version": __version__, "ipopt": ipopt.nearby(spec_of(base).settings), "slack_between": True,
                  "method": "held, then co-designed from there; both verified"})
    if (cached := cached_json(out, key)) is not None:
        if progress:
            progress(f"robustness: cached {out}")
        return cached
    todo = jobs(base, alternative, segments, loads)
    line = pair_line(lambda row: row["name"], ("fixed", "codesign"), ("held", "co-designed"))
    rows, wall = run_study(solve, todo, pool, progress, f"robustness of config {CONFIG}'s design: {len(todo)} "
                           f"conditions x 2 solves on {segments} segments per task", line)
    names = todo[0]["names"]
    data = {"key": key, "config": CONFIG, "segments": segments, "loads_kg": list(loads),
            "design": {q: {m: float(base[q].sel(actuator=m)) for m in names} for q in ("k", "n")},
            "base_load_kg": float(spec_of(base).leg.m4), "rows": rows, "wall_s": wall}
    write_json(data, out)
    return data


@dataclass(frozen=True)
class RobustnessRow(TableRow):
    """One condition of ``penalties``: its name and load [kg] (None on the alternative waypoints),
    E_total [J] (Table IV's measure, eq. (32)'s positive power integrated) and the objective (eqs.
    23-24) of the held design against the co-designed one, the penalty [%] of holding it in each,
    T_total [s], whether each solve and both passed (converged, every check) and what failed,
    whether the co-design ended above the held design it started from, and the co-designed k [N/m]
    and n [rad/m]."""

    condition: str
    load_kg: float | None
    E_held: float
    E_codesigned: float
    penalty_E_pct: float
    objective_held: float
    objective_codesigned: float
    penalty_objective_pct: float
    T_held: float
    T_codesigned: float
    passed: bool
    held_passed: bool
    codesigned_passed: bool
    failed: tuple[str, ...]
    codesign_higher: bool
    k: dict[str, float]
    n: dict[str, float]



def penalties(data: dict) -> list[RobustnessRow]:
    """Per condition of the study's ``data`` (``study``), its ``RobustnessRow``."""
    table = []
    for row, f, c in solve_pairs(data, ("fixed", "codesign")):
        table.append(RobustnessRow(
            condition=row["name"], load_kg=row["load_kg"], E_held=f.E_total, E_codesigned=c.E_total,
            penalty_E_pct=100 * (f.E_total / c.E_total - 1), objective_held=f.objective,
            objective_codesigned=c.objective, penalty_objective_pct=100 * (f.objective / c.objective - 1),
            T_held=f.T_total, T_codesigned=c.T_total, passed=f.passed and c.passed, held_passed=f.passed,
            codesigned_passed=c.passed, failed=tuple(failures(f, "held") + failures(c, "co-designed")),
            codesign_higher=c.objective > f.objective * (1 + 1e-6), k=c.k, n=c.n))
    return table


def _pct(v: float) -> str:
    return f"{0 if abs(v) < 0.5 else v:+.0f} %"


def _trend(table: list[RobustnessRow]) -> str:
    """Each muscle's co-designed stiffness from the lightest to the heaviest load whose co-design passed."""
    designed = sorted((r for r in table if r.codesigned_passed and r.load_kg is not None), key=lambda r: r.load_kg)
    if len(designed) < 2:
        return ""
    parts = []
    for m in designed[0].k:
        k = [r.k[m] for r in designed]
        rising = all(b > a for a, b in zip(k, k[1:], strict=False))
        parts.append(f"{m}'s from {k[0]:.3g} to {k[-1]:.3g} N/m" + (" (rising with the load)" if rising else ""))
    return (f" From {designed[0].load_kg:g} to {designed[-1].load_kg:g} kg the co-designed stiffness goes "
            + "; ".join(parts) + ".")


def answer(table: list[RobustnessRow], base_load_kg: float) -> str:
    """The section's answer in one paragraph, from ``penalties``: the price of holding the design
    at each good load and on the alternative waypoints, the others named as indicative, and how
    the co-designed stiffness moves with the load (from every co-design that passed)."""
    good = [r for r in table if r.passed and not r.codesign_higher]
    loads = sorted((r for r in good if r.load_kg is not None), key=lambda r: r.load_kg)
    alt = [r for r in good if r.load_kg is None]
    shaky = [r for r in table if r not in good]
    text = ""
    if loads:
        worst = max(loads, key=lambda r: r.penalty_objective_pct)
        text += (f"Holding config {CONFIG}'s design costs, in E_total against a design co-designed for the load, "
                 + ", ".join(f"{r.load_kg:g} kg {_pct(r.penalty_E_pct)}" for r in loads)
                 + f"; the largest price in the objective is {_pct(worst.penalty_objective_pct)} at "
                 f"{worst.load_kg:g} kg.")
        own = [r for r in loads if abs(r.load_kg - base_load_kg) < 1e-9]
        if own:
            text += (f" At the design's own {base_load_kg:g} kg the objective's price is "
                     f"{own[0].penalty_objective_pct:.2g} %: the offset of the coarser mesh.")
    if alt:
        text += (f" On the alternative waypoints the price is {alt[0].penalty_E_pct:+.1f} % in energy "
                 f"({alt[0].penalty_objective_pct:+.1f} % in the objective).")
    if any(r.penalty_E_pct <= -0.5 for r in good):  # as printed: below -0.5 % shows as negative
        text += (" A negative price in energy is energy the co-design gives up for time or the objective's other "
                 "terms.")
    if shaky:
        text += (" Indicative only, as the box says: " + ", ".join(
            f"{r.condition} {_pct(r.penalty_E_pct)}" for r in shaky) + ".")
    text += _trend(table)
    return "**Answer.** " + (text.strip() or "No condition of this study has a good pair of solves in this build.")


def stiffness_line(table: list[RobustnessRow], muscle: str) -> tuple[float, float] | None:
    """A line k = slope (m4 + m_rest) through ``muscle``'s co-designed stiffness over the load
    (every co-design that passed): (slope [N/m per kg], m_rest [kg]), or None with fewer than
    three such loads or a slope that does not rise."""
    rows = [r for r in table if r.codesigned_passed and r.load_kg is not None and muscle in r.k]
    if len(rows) < 3:
        return None
    slope, intercept = np.polyfit([r.load_kg for r in rows], [r.k[muscle] for r in rows], 1)
    return (float(slope), float(intercept / slope)) if slope > 0 else None


def cost_s(data: dict) -> float:
    """The study's solver time [core-s]: IPOPT and the builds, summed over every solve."""
    return study_cost_s(data["rows"], ("fixed", "codesign"))


def book_conditions(setting: Setting) -> list[dict]:
    """The conditions in the book (none without ``CONFIG``; the alternative waypoints only with the
    reproduction-notes variants, whose result there the study starts from)."""
    return conditions(alternative=setting.with_variants) if int(CONFIG) in setting.configs else []


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict | None:
    """Config 2's design held for other loads and on the alternative waypoints (where the variants
    have a result there), against one co-designed for each, on the studies' mesh; None without config 2."""
    from ..search.driver import cached

    if int(CONFIG) not in setting.configs:
        return None
    case = setting.variants["alternative waypoints"]
    alt, spec = ResultsFolder(case["out"]), next(s for s in case["specs"] if s.config.label == CONFIG)
    return study(ResultsFolder(setting.folder).read(CONFIG), alt.read(CONFIG) if cached(alt, spec) else None,
                 setting.folder / "robustness.json", setting.mesh, pool=pool, progress=progress)


STUDY = Study("robustness", "a design held for other loads and waypoints", from_setting,
              plan=lambda setting: len(book_conditions(setting)), after=(SEARCH,), cost=cost_s, notebook="beyond")
