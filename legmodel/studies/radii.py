"""Pulley radii as design variables (Section VI: optimising the mass distribution "would allow
optimizing of pulley radii"), computed.

Each configuration with muscles is solved on one mesh twice: with Table II's radii, from its
reproduction result (its design held first, then co-designed from there, as the robustness study
does), and with every muscle's nonzero radii co-designed beside k and n
(``Configuration.free_radii``; each radius keeps its sign, its magnitude within
``ActuatorParams.radius_min``-``radius_max``), from that optimum. The first optimum is a feasible
point of the second problem, so the second's global optimum is at most as high.

What the radii can add is limited by a symmetry of the model: scaling one muscle's radii by a
factor a, its stiffness by 1/a^2, its transmission by 1/a and its pretension p by a leaves its
joint torques (eq. 12), its motor torque and angle (eq. 4) and its electrical power (eq. 32)
unchanged: the same machine. Only two things see the scale: the bounds on k and n (eq. 46) and the elongation-rate
term of the cost (eq. 35, a^2 times larger). So a radius changes the machine in two ways only: the
ratio of a biarticular muscle's two radii, and room for a k or n at its bound; and it changes the
cost in a third, the rate term, which pulls every radius down without changing the machine (the
change in E_total is therefore the measure of what the machine gained). ``stiffness`` and
``gearing`` give the invariants (k r_i r_j and n r_i on the joints spanned) with which the table
compares machines.

The solve with free radii is started twice, and the lower converged optimum kept: from the optimum
with Table II's radii as it is, and from the same machine moved along the symmetry until each
muscle's k and n are as far from their bounds as the radii's bounds allow (``equivalent_start``).
Measured on the quick book's config 2, whose GAS sits at k_max: from the first start IPOPT switched
GAS off and ended 0.26 % above Table II's optimum; from the second it kept GAS and ended 0.35 % below.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr

from ..model.configurations import Configuration
from ..model.design import Design
from ..model.leg import JOINTS
from ..model.spec import RunSpec, digest
from ..ocp import ipopt
from ..ocp.layout import Guess
from ..ocp.nesting import OFF_K_FACTOR
from ..ocp.verify import VerifiedSolve, failures, verified_solve
from ..results import ResultsFolder, cached_json, guess_from_dataset, spec_of, write_json
from . import common
from .common import PairRow, converged, run_study, solve_pairs, study_cost_s
from .protocol import SEARCH, Setting, Study

__all__ = ["free_spec", "stiffness", "gearing", "equivalent_start", "jobs", "solve", "study", "Bound", "RadiiMuscle",
           "RadiiRow", "table", "answer", "cost_s", "from_setting", "STUDY"]


def free_spec(spec: RunSpec) -> RunSpec:
    """``spec`` with every muscle's nonzero radii co-designed, starting from its own (Table II's)."""
    return spec.replace(config=dataclasses.replace(spec.config, free_radii=spec.config.muscles))


def stiffness(k: float, r: list[float]) -> dict[str, float]:
    """What a muscle of stiffness k [N/m] and radii r [m] does to the joints it spans (eq. 12 with
    eq. 5): k r_i^2 on each [N m / rad] (and k r_i r_j between two, the coupling), invariant under the
    radius scaling above."""
    idx = [j for j, v in enumerate(r) if v]
    out = {JOINTS[j]: k * r[j] ** 2 for j in idx}
    if len(idx) == 2:
        out["coupling"] = k * r[idx[0]] * r[idx[1]]
    return out


def gearing(n: float, r: list[float]) -> dict[str, float]:
    """Motor angle per joint angle, n |r_i| [rad/rad], on each joint a muscle of transmission n [rad/m]
    and radii r [m] spans (eq. 4 with eq. 5): the other invariant of the radius scaling. With
    ``stiffness`` it fixes the machine (its reflected inertia n^2 r_i^2 I_m too)."""
    return {JOINTS[j]: n * abs(v) for j, v in enumerate(r) if v}


def equivalent_start(config: Configuration, guess: Guess) -> Guess:
    """``guess`` (a solution with ``config``'s radii as given) as a point of the problem with free
    radii, each muscle scaled along the symmetry of the module's docstring (r -> a r, k -> k / a^2,
    n -> n / a, its pretension -> a p) by the a within the radii's bounds that puts log k and
    log n farthest from their bounds (eq. 46): the same machine, away from the bounds."""
    out = guess.copy()
    ap, m, slots = config.params, len(config.muscles), config.radius_slots
    given = Design.of(config, guess.gamma)  # its k and n; the radii as given (``Design.tail``)
    k, n, radii = list(given.k), list(given.n), np.array(Design.tail(config), float)
    for i in range(m):
        mine = np.array([t for t, (act, _) in enumerate(slots) if act == 3 + i], int)
        if not mine.size:
            continue
        rho = radii[mine]
        la = np.linspace(np.log10(ap.radius_min / rho.min()), np.log10(ap.radius_max / rho.max()), 401)
        lk, ln = np.log10(k[i]) - 2 * la, np.log10(n[i]) - la
        room = np.minimum.reduce([lk - np.log10(ap.k_min), np.log10(ap.k_max) - lk,
                                  ln - np.log10(ap.n_min), np.log10(ap.n_max) - ln])
        a = 10 ** la[int(np.argmax(room))]
        k[i], n[i], radii[mine] = k[i] / a**2, n[i] / a, rho * a
        row = 3 + 3 + i  # s = [q (3), p of each actuator, the three SEAs first]
        for arr in (out.S, out.V, out.A, *(out.mid or ())):
            if arr is not None:
                arr[row] *= a
    out.gamma = Design(config.muscles, tuple(k), tuple(n), tuple(radii)).vector()
    return out


def jobs(results: list[xr.Dataset], segments: int) -> list[dict]:
    """One job per configuration with muscles: its specification with and without free radii and
    the start (its reproduction result on ``segments`` per task). Data, not paths."""
    out = []
    for ds in results:
        spec = spec_of(ds)
        if not spec.config.codesigned:
            continue
        out.append({"config": str(ds.attrs["configuration"]), "spec": spec, "free_spec": free_spec(spec),
                    "start": guess_from_dataset(ds, segments), "segments": segments,
                    "names": list(spec.config.muscles)})
    return out


def solve(job: dict) -> dict:
    """One configuration with Table II's radii (``robustness.held_then_free``) and with its radii
    co-designed from that optimum, as it is and as ``equivalent_start`` (the lower converged end
    kept, both recorded), each verified, eq. (44) between the points too."""
    from .robustness import held_then_free
    from .sweep import cached_problem

    spec, free, seg, names = job["spec"], job["free_spec"], job["segments"], job["names"]
    (_, start), (p_table, r_table) = held_then_free(spec, job["start"], seg)
    as_given = r_table.solution.copy()
    as_given.gamma = Design.from_muscles(free.config, Design.of(spec.config, as_given.gamma).by_muscle()).vector()
    problem = cached_problem(free, "codesign", seg, True)
    ends = [problem.solve(g, options=ipopt.nearby(free.settings))
            for g in (as_given, equivalent_start(free.config, r_table.solution))]
    best = min(ends, key=lambda r: (not r.success, r.objective))
    starts = [{"start": name, "status": r.status, "objective": r.objective, "iterations": r.iterations,
               "wall_s": r.wall_s, "build_s": r.build_s}
              for name, r in zip(("Table II's radii", "the same machine, away from the bounds"), ends, strict=True)]
    other_s = sum(r.wall_s + r.build_s for r in ends if r is not best)
    return {"config": job["config"], "start_status": start.status, "starts": starts,
            "without": dataclasses.replace(verified_solve(p_table, r_table, names),
                                           start_s=start.wall_s + start.build_s,
                                           radii=spec.config.radii_at(r_table.solution.gamma)).to_dict(),
            "with": dataclasses.replace(verified_solve(problem, best, names), start_s=other_s,
                                        radii=free.config.radii_at(best.solution.gamma)).to_dict()}


def study(results: list[xr.Dataset], out: str | Path, segments: int, pool: object | None = None,
          progress: Callable[[str], None] | None = print) -> dict:
    """Every configuration of ``results`` with muscles solved with Table II's radii and with its
    radii co-designed (``solve``) into ``out`` (JSON), cached by the results it starts from and the mesh."""
    from .. import __version__

    todo = jobs(results, segments)
    if not todo:
        raise ValueError("radii.study: no configuration with muscles among the results given")
    first = todo[0]["free_spec"].config.params
    out = Path(out)
    key = digest({"results": [ds.attrs.get("cache_key") for ds in results], "segments": segments,
                  "version": __version__, "ipopt": ipopt.nearby(todo[0]["spec"].settings), "slack_between": True,
                  "bounds": [first.radius_min, first.radius_max],
                  "method": "Table II: held, then co-designed; free radii: from that optimum and its equivalent "
                            "away from the bounds, the lower kept"})
    if (cached := cached_json(out, key)) is not None:
        if progress:
            progress(f"radii: cached {out}")
        return cached
    line = common.pair_line(lambda row: f"config {row['config']}", ("without", "with"),
                     ("with Table II's radii", "co-designed"))
    rows, wall = run_study(solve, todo, pool, progress, f"pulley radii: {len(todo)} configurations, with Table II's "
                           f"and co-designed, on {segments} segments per task", line)
    bounds = {job["config"]: {key: getattr(job["spec"].config.params, key)
                              for key in ("radius_min", "radius_max", "k_min", "k_max", "n_min", "n_max")}
              for job in todo}
    data = {"key": key, "segments": segments, "bounds": bounds, "rows": rows, "wall_s": wall}
    write_json(data, out)
    return data


def _off(k: float, r: list[float], r0: list[float], k_min: float) -> bool:
    """Switched off (``nesting.OFF_K_FACTOR``), judged by k r^2 against the given radii's, so that the
    same machine with other radii is judged alike."""
    scale = max(abs(v) for v in r) / max(abs(v) for v in r0)
    return k * scale**2 <= OFF_K_FACTOR * k_min


#: Which bound of eq. (46) a design value sits at.
Bound = Literal["min", "max"]


def _at_bound(value: float, lo: float, hi: float) -> Bound | None:
    return "min" if value <= lo * common.AT_BOUND else "max" if value * common.AT_BOUND >= hi else None


@dataclass(frozen=True)
class RadiiMuscle:
    """One muscle of a ``RadiiRow``, with Table II's radii (the fields ending in 0) and co-designed:
    its radii r [m], k [N/m], n [rad/m], its joint stiffnesses (``stiffness``) and gearings
    (``gearing``), which bound the co-designed radii (one per nonzero radius), k and n sit at, and
    whether it is switched off (``_off``)."""

    r0: list[float]
    r: list[float]
    k0: float
    k: float
    n0: float
    n: float
    stiffness0: dict[str, float]
    stiffness: dict[str, float]
    gearing0: dict[str, float]
    gearing: dict[str, float]
    r_bound: tuple[Bound | None, ...]
    k_bound: Bound | None
    n_bound: Bound | None
    off: bool
    off0: bool

    def to_dict(self) -> dict:
        """The muscle as a plain dict, field for field (``r_bound`` a list)."""
        return {**dataclasses.asdict(self), "r_bound": list(self.r_bound)}


@dataclass(frozen=True)
class RadiiRow(PairRow):
    """One configuration of ``table``: E_total [J] and the objective with Table II's radii (without)
    and co-designed (with), the saving [J, %], T_total [s], whether each solve and both passed and
    what failed, its muscles (``RadiiMuscle``), whether the co-design ended higher than its start,
    and the status of the held solve that started it."""

    saved_J: float
    saved_pct: float
    objective_without: float
    objective_with: float
    muscles: dict[str, RadiiMuscle]
    higher: bool

    def to_dict(self) -> dict:
        """The row as a plain dict, field for field (its muscles as dicts, ``failed`` a list)."""
        return {**{f.name: getattr(self, f.name) for f in dataclasses.fields(self)}, "failed": list(self.failed),
                "muscles": {m: mu.to_dict() for m, mu in self.muscles.items()}}


def _muscle(a: VerifiedSolve, b: VerifiedSolve, m: str, bd: dict) -> RadiiMuscle:
    """Muscle ``m`` with Table II's radii (``a``) and co-designed (``b``), against the bounds ``bd``."""
    r0, r = a.radii[m], b.radii[m]
    return RadiiMuscle(
        r0=r0, r=r, k0=a.k[m], k=b.k[m], n0=a.n[m], n=b.n[m], stiffness0=stiffness(a.k[m], r0),
        stiffness=stiffness(b.k[m], r), gearing0=gearing(a.n[m], r0), gearing=gearing(b.n[m], r),
        r_bound=tuple(_at_bound(abs(v), bd["radius_min"], bd["radius_max"]) for v in r if v),
        k_bound=_at_bound(b.k[m], bd["k_min"], bd["k_max"]), n_bound=_at_bound(b.n[m], bd["n_min"], bd["n_max"]),
        off=_off(b.k[m], r, r0, bd["k_min"]), off0=_off(a.k[m], r0, r0, bd["k_min"]))


def table(data: dict) -> list[RadiiRow]:
    """Per configuration of the study's ``data`` (``study``), its ``RadiiRow``."""
    out = []
    for row, a, b in solve_pairs(data):
        bd = data["bounds"][row["config"]]
        out.append(RadiiRow(
            config=row["config"], E_without=a.E_total, E_with=b.E_total, saved_J=a.E_total - b.E_total,
            saved_pct=100 * (1 - b.E_total / a.E_total), objective_without=a.objective, objective_with=b.objective,
            T_without=a.T_total, T_with=b.T_total, passed=a.passed and b.passed, without_passed=a.passed,
            with_passed=b.passed, failed=tuple(failures(a, "Table II") + failures(b, "free radii")),
            muscles={m: _muscle(a, b, m, bd) for m in a.k},
            higher=b.converged and b.objective > a.objective * (1 + 1e-6), start_status=row.get("start_status")))
    return out


def _ratio(r: list[float]) -> float | None:
    """|r_first / r_second| of a biarticular muscle, None for a monoarticular one."""
    nz = [abs(v) for v in r if v]
    return nz[0] / nz[1] if len(nz) == 2 else None


def _least(rows: list[RadiiRow], which: str) -> str:
    """The configuration(s) with the least E_total of solve ``which``, ties within 0.1 % named together."""
    low = min(getattr(r, f"E_{which}") for r in rows)
    tied = [r for r in rows if getattr(r, f"E_{which}") <= low * (1 + 1e-3)]
    names = " and ".join(r.config for r in tied)
    flag = "" if all(getattr(r, f"{which}_passed") for r in tied) else ", indicative"
    if len(tied) == 1:
        return f"config {names}'s ({low:.3g} J{flag})"
    return f"configs {names}'s ({low:.3g} J{flag}, within 0.1 % of each other)"


def answer(rows: list[RadiiRow]) -> str:
    """The section's answer in one paragraph, from ``table``: how E_total and the objective move with
    the radii free in each configuration whose solves converged, which radii of a muscle that carries
    force ran to a bound, and how the ratio of each such biarticular muscle's radii moved; unconverged
    rows are named."""
    done = converged(rows)
    if not done:
        return common.NO_PAIR

    def pct(new: float, old: float) -> str:
        return f"{100 * (new / old - 1):+.1f} %"

    text = ("With the radii co-designed, E_total changes by "
            + ", ".join(f"{pct(r.E_with, r.E_without)} in config {r.config}{common.mark(r)}" for r in done)
            + " against Table II's radii, and the objective by "
            + ", ".join(f"{pct(r.objective_with, r.objective_without)}" for r in done) + ".")
    if any(r.E_with > r.E_without for r in done):
        text += " A rise in E_total is energy given up for time or for the cost's other terms."
    if len(done) > 1:
        text += (f" On this mesh and from these starts the least E_total is {_least(done, 'without')} with Table II's "
                 f"radii and {_least(done, 'with')} with the radii free.")
    used = [(r.config, m, mu) for r in done for m, mu in r.muscles.items() if not mu.off]
    bound = [f"{m} (config {c})" for c, m, mu in used if any(mu.r_bound)]
    if bound:
        text += f" Radii that ran to a bound, of muscles that carry force (not switched off): {', '.join(bound)}."
    bi = [(c, m, _ratio(mu.r0), _ratio(mu.r)) for c, m, mu in used if _ratio(mu.r0) is not None]
    if bi:
        text += (" The ratio of a biarticular muscle's two radii (the first joint's over the second's), which k and "
                 "n cannot change, moved " + ", ".join(f"{m} (config {c}) {a:.2f} → {b:.2f}"
                                                                          for c, m, a, b in bi) + ".")
    off = [f"{m} (config {r.config})" for r in done for m, mu in r.muscles.items() if mu.off and not mu.off0]
    if off:
        text += f" Switched off with the radii free: {', '.join(off)}."
    return "**Answer.** " + text + common.left_out(rows, done)


def cost_s(data: dict) -> float:
    """The solver time [core-s] of both solves of every row, their builds and starts included."""
    return study_cost_s(data["rows"])


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> dict | None:
    """Every shown configuration with muscles with Table II's radii and with its radii co-designed, on the
    studies' mesh; None when no shown configuration has muscles."""
    from ..model.configurations import configuration

    folder = ResultsFolder(setting.folder)
    shown = [folder.read(c) for c in setting.configs if configuration(c).codesigned]
    return study(shown, folder.path / "radii.json", setting.mesh, pool=pool, progress=progress) if shown else None


STUDY = Study("radii", "every configuration with muscles with Table II's radii and with free ones", from_setting,
              plan=lambda setting: sum(1 for s in setting.specs if s.config.codesigned), after=(SEARCH,), cost=cost_s,
              notebook="beyond")
