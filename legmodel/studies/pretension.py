"""Starting with pretension (Section V-C): a question the paper left open, computed.

The paper starts every motion with slack muscles, so no energy is stored at the start, and its
Fig. 7 shows the muscle-like actuators peaking in power there while they build tension from zero.
Its attempt to start with pretension "produced no valid results". Here the muscles' motor positions
are free at both ends of the motion but equal (``Method.pretension = "periodic"``); the leg is
upright and at rest at both ends, as before. Every configuration with muscles is solved this way on
its own mesh, starting from its result without pretension. That result is a feasible point of the
periodic problem, so the periodic problem's optimum is at most as high; IPOPT, a local method, is
expected (not guaranteed) to end there or lower, and the book flags it when it does not. The
difference is what pretension is worth per cycle of a repeated motion: building the pretension
once, before the first cycle, is not counted.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.spec import RunSpec
from ..results import ResultsFolder, elongation, muscles, spec_of, summary_entry
from ..search import JobContext, RepairJob
from .protocol import SEARCH, Setting, Study

__all__ = ["OVERRIDE", "periodic_spec", "jobs", "study", "startup", "pairs", "PretensionSolve", "PretensionRow", "rows",
           "muscle_power", "FOLDER", "from_setting", "STUDY"]

#: the one change against the reproduction's specification
OVERRIDE = ("method.pretension=periodic",)
#: The folder of the results with periodic pretension, beside the reproduction's.
FOLDER = "pretension-periodic"


def periodic_spec(spec: RunSpec) -> RunSpec:
    return spec.override(list(OVERRIDE))


def jobs(base: ResultsFolder, out: ResultsFolder, configs: list[str]) -> list[RepairJob]:
    """One job per configuration with muscles whose periodic result is not in ``out`` yet (decided
    from the files' attributes; a result is loaded only for a job)."""
    todo = []
    for c in configs:
        ds = base.checked(c)  # None: missing, or damaged (said, set aside)
        if ds is None:
            continue
        spec = periodic_spec(spec_of(ds))
        if not spec.config.codesigned:
            continue
        kept = out.checked(c)  # a failed solve is kept too, not tried again on every build
        if (kept is not None and kept.attrs.get("cache_key") == spec.key()
                and kept.attrs.get("pretension_from") == ds.attrs["cache_key"]):
            continue
        todo.append(RepairJob(JobContext(spec, str(out.logs)), ds, f"{spec.config.label} without pretension",
                              summary_entry(ds)["objective"], []))
    return todo


def study(base: ResultsFolder, out: str | Path, configs: list[str], pool: object | None = None,
          progress: Callable[[str], None] | None = print) -> ResultsFolder:
    """Every configuration with muscles solved with periodic pretension into ``out`` (cached by its
    specification and the result it started from); a solve that fails is written too, marked as not
    converged, and not tried again until one of them changes. Each solve is ``search.repair_job``:
    the result without pretension as the start, its switched-off muscles held first, then released."""
    from ..runtime.parallel import run_map
    from ..runtime.progress import ticker
    from ..search import repair_job

    folder = ResultsFolder(out)
    todo = jobs(base, folder, configs)
    by_label = {job.spec.config.label: job for job in todo}
    say = progress or (lambda _: None)
    tick = ticker(len(todo))

    def done(ds) -> None:  # each result written and reported as it arrives
        if ds is None:
            return
        e = summary_entry(ds)
        job = by_label[str(e["configuration"])]
        ds.attrs["pretension_from"] = job.source.attrs["cache_key"]
        folder.write(ds)
        say(f"  {tick()}pretension: config {e['configuration']}: objective {e['objective']:.6g} (without: "
            f"{job.objective_from:.6g}), {ds.attrs['status']}")

    for job, ds in zip(todo, run_map(repair_job, todo, pool, done), strict=True):
        if ds is None:
            say(f"  {tick()}pretension: config {job.spec.config.label}: the solve failed; no result")
    return folder


def startup(ds: xr.Dataset) -> dict[str, float]:
    """The muscles at the start: their spring force at t = 0 [N] (k times eq. (5)'s stretch), the
    energy their springs store then [J], and the peak of their summed electrical power (eq. 32) in
    the first task and in the rest of the motion [W]."""
    names = muscles(ds)
    k = ds.k.sel(actuator=names).values
    delta0 = elongation(ds, names)[0]
    _, power = muscle_power(ds)
    first = ds.time.values <= float(ds.T_task.values[0]) + 1e-12
    out = {f"F0_{m}_N": float(f) for m, f in zip(names, k * delta0, strict=True)}
    out["E0_J"] = float(0.5 * np.sum(k * delta0**2))  # stored in the springs
    out.update(P_peak_first_task_W=float(power[first].max()),
               P_peak_rest_W=float(power[~first].max()) if (~first).any() else float("nan"))  # nan: one task
    return out


def pairs(zero: ResultsFolder, periodic: ResultsFolder, configs: list[str]) -> dict[str, tuple]:
    """Per configuration with muscles: its result without pretension and with it (None: missing),
    each loaded once."""
    out = {}
    for c in configs:
        if (ds := zero.checked(c)) is not None and muscles(ds):
            out[c] = (ds, periodic.checked(c))
    return out


@dataclass(frozen=True)
class PretensionSolve:
    """One result of a ``PretensionRow``: its objective (eqs. 23-24), Table IV's energies [J] and
    T_total [s] (None where the file has none), whether it converged and passed its verification,
    and the muscles at the start (``startup``): each one's spring force at t = 0 [N], the energy
    their springs store then [J] and the peak of their summed power in the first task and later [W]."""

    objective: float
    E_total: float | None
    E_MA: float | None
    E_SEA: float | None
    T_total: float | None
    converged: bool
    passed: bool
    F0_N: dict[str, float]
    E0_J: float
    P_peak_first_task_W: float
    P_peak_rest_W: float

    @classmethod
    def of(cls, ds: xr.Dataset) -> PretensionSolve:
        """The record of one result file."""
        e, start = summary_entry(ds), startup(ds)
        return cls(**{k: e.get(k) for k in ("objective", "E_total", "E_MA", "E_SEA", "T_total", "converged")},
                   passed=bool(e["verification"].get("passed")),
                   F0_N={k[3:-2]: v for k, v in start.items() if k.startswith("F0_")}, E0_J=start["E0_J"],
                   P_peak_first_task_W=start["P_peak_first_task_W"], P_peak_rest_W=start["P_peak_rest_W"])

    def to_dict(self) -> dict:
        """The record as a plain dict, ``startup``'s keys flat (``F0_<muscle>_N``)."""
        return {"objective": self.objective, "E_total": self.E_total, "E_MA": self.E_MA, "E_SEA": self.E_SEA,
                "T_total": self.T_total, "converged": self.converged, "passed": self.passed,
                **{f"F0_{m}_N": f for m, f in self.F0_N.items()}, "E0_J": self.E0_J,
                "P_peak_first_task_W": self.P_peak_first_task_W, "P_peak_rest_W": self.P_peak_rest_W}


@dataclass(frozen=True)
class PretensionRow:
    """One configuration of ``rows``: its result without pretension (``zero``) and with periodic
    pretension (``periodic``, None where missing)."""

    config: str
    zero: PretensionSolve
    periodic: PretensionSolve | None

    def to_dict(self) -> dict:
        """The row as a plain dict, each result as its ``to_dict``."""
        return {"config": self.config, "zero": self.zero.to_dict(),
                "periodic": None if self.periodic is None else self.periodic.to_dict()}


def rows(results: dict[str, tuple]) -> list[PretensionRow]:
    """Per configuration of ``pairs``: Table IV's energies, the objective and the start, without
    and with pretension."""
    return [PretensionRow(c, PretensionSolve.of(z), None if p is None else PretensionSolve.of(p))
            for c, (z, p) in results.items()]


def muscle_power(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Time [s] and the muscles' summed electrical power [W] (eq. 32; Fig. 7's MA panel, summed)."""
    return ds.time.values, ds.power.sel(actuator=muscles(ds)).sum("actuator").values


def from_setting(setting: Setting, pool: object | None, progress: Callable[[str], None] | None,
                 inputs: dict) -> ResultsFolder:
    """Every shown configuration of the book with muscles solved with periodic pretension (``study``)."""
    return study(ResultsFolder(setting.folder), Path(setting.folder) / FOLDER, [str(c) for c in setting.configs],
                 pool, progress)


STUDY = Study("pretension", "every configuration with muscles started with periodic pretension", from_setting,
              plan=lambda setting: sum(1 for s in setting.specs if s.config.codesigned), after=(SEARCH,),
              notebook="beyond")
