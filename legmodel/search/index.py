"""The ``search`` command's index, ``archive.json``: every start of every configuration per level,
the rank agreement between the levels (Kendall's tau), the candidates kept to ship
(``candidates/``), and the run's provenance (runs, machine, commit, command); beside the units of
``archive``.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..model.design import Design
from ..results.store import run_entry, write_json
from .archive import UnitStore, archive_key, search_key, unit_key, write_unit
from .ranking import Coarse, start_records
from .starts import StartPlan

__all__ = ["kendall_tau", "candidate_files", "final_unit", "archive_index"]


def kendall_tau(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Kendall's tau (b) between two rankings of the same starts: 1 when they agree, -1 when
    reversed; None with fewer than two starts or no order to compare."""
    if len(a) < 2:
        return None
    from scipy.stats import kendalltau

    tau = kendalltau(a, b).statistic
    return None if not np.isfinite(tau) else float(tau)


def candidate_files(store: UnitStore, slots: Sequence, chosen: dict[int, list[Coarse]], folder: Path,
                    finals: dict[int, Coarse] | None = None) -> dict:
    """The candidates written to ``folder/candidates/config-LABEL/``, the part of the archive to ship
    (``units/`` is the rerun's, and stays whole): each candidate on the ranking level with its last
    stage only (what a refinement starts from; the stages before are in the index's records) and,
    from ``finals``, the search's refined result as ``final.nc``; those of earlier runs removed. By
    label, the paths relative to ``folder``."""
    out = {}
    for i, sl in enumerate(slots):
        where = folder / "candidates" / f"config-{sl.label}"
        where.mkdir(parents=True, exist_ok=True)
        keep = []
        for c in chosen.get(i, []):
            if c not in store.names:  # the first mesh's own optimum (the level is the first mesh)
                continue
            key, name = store.names[c]
            keep.append(write_unit(dataclasses.replace(c, stages=c.stages[-1:]), key, name, where / f"{name}.nc"))
        final = (finals or {}).get(i)
        if final is not None:
            keep.append(write_unit(final, unit_key(sl.spec, "final"), "final", where / "final.nc"))
        for old in where.glob("*.nc"):
            if old not in keep:
                old.unlink()
        out[sl.label] = [str(p.relative_to(folder)) for p in keep]
    return out


def final_unit(ds, starts: Sequence[Coarse]) -> Coarse | None:
    """A refined result (its Dataset) as a unit: its final stage, trajectory included, under the
    start it came from; None when it did not converge."""
    from ..ocp.problem import StageResult
    from ..results import guess_from_dataset

    if not bool(ds.attrs.get("converged")):
        return None
    stages = ds.attrs["stages"]
    st = (json.loads(stages) if isinstance(stages, str) else stages)[-1]
    index = int(ds.attrs.get("candidate", -1))
    start = next((c for c in starts if c.index == index), None)
    num = lambda key, default=float("nan"): default if st.get(key) is None else float(st[key])  # noqa: E731  JSON null
    r = StageResult(st["stage"], st["status"], bool(st["converged"]), int(st["iterations"]), num("wall_s"),
                    num("objective"), num("inf_pr"), num("inf_du"), guess_from_dataset(ds),
                    segments=int(st["segments"]), build_s=num("build_s", 0.0), held=tuple(st.get("held") or ()),
                    held_gradient=num("held_gradient"))
    seeded = ds.attrs.get("seeded_from")  # the certificate's repair: solved from another configuration's result
    plan = start.start if start else StartPlan("seed", source=str(seeded)) if seeded else StartPlan("paper")
    return Coarse(str(ds.attrs["configuration"]), index, plan, [r], start.E_total if start else None)


def _level(c: Coarse, i: int = -1) -> dict:
    r = c.stages[i]
    return {"objective": r.objective, "status": r.status, "converged": r.success, "iterations": r.iterations,
            "wall_s": r.wall_s + r.build_s}


def _on_level(c: Coarse, below: Coarse, muscles) -> tuple[dict, float]:
    """A start's figures on the mesh ``c`` reached (its motion and design too) and the wall time
    of the stages beyond ``below``."""
    k, n = Design.from_vector(muscles, c.last.solution.gamma).lists()
    T = np.asarray(c.last.solution.T, float)
    return ({**_level(c), "T_task": T.tolist(), "T_total": float(T.sum()), "k": k, "n": n},
            sum(st.wall_s + st.build_s for st in c.stages[len(below.stages):]))


def _records(sl, carried: list[Coarse], refined: dict[int, dict], candidates: set[int],
             finals: list[Coarse] = ()) -> list[dict]:
    """Every start's record: ``ranking.start_records`` (kind, starting design, the first mesh's
    objective, status, E_total, T_total, durations, k, n, wall time) and per level its figures (the
    ranking level, the final mesh), the final mesh's marked ``chosen`` for the start written."""
    at, end = {c.index: c for c in carried}, {c.index: c for c in finals}
    muscles = sl.spec.config.muscles
    out = []
    for s, rec in zip(sl.starts, start_records(sl.starts, {}, -1, muscles), strict=True):
        rec.pop("chosen")
        rec.update(source=s.start.source, levels={str(sl.spec.mesh[0]): _level(s)}, candidate=s.index in candidates)
        below = s
        for c in (at.get(s.index), end.get(s.index)):
            if c is not None and c is not below and c.last.segments != below.last.segments:
                rec["levels"][str(c.last.segments)], wall = _on_level(c, below, muscles)
                rec["wall_s"] += wall
                below = c
        f = refined.get(s.index)
        if f is not None and "refined_objective" in f:
            rec["levels"].setdefault(str(sl.spec.mesh[-1]), {}).update(
                objective=f["refined_objective"], converged=f["refined_converged"], chosen=f["chosen"])
        out.append(rec)
    return out


def archive_index(slots: Sequence, carried: dict[int, list[Coarse]], chosen: dict[int, list[Coarse]],
                  files: dict[str, list[str]], level: int, summary: dict, keys: dict[str, str], wall_s: float,
                  argv: list[str], finals: dict[int, list[Coarse]] | None = None) -> dict:
    """``archive.json``, written beside ``units/`` and ``candidates/``: the run (its specification's
    key, the package version, commit, command, seed, starts, level, wall time) and per configuration
    every start's record, the rank agreement between the first mesh and the level and between the
    level and the final mesh (Kendall's tau over the starts carried on that converged on both:
    ``finals``, each slot's optima carried to the final mesh) and the candidates' files."""
    from .. import __version__

    folder = slots[0].group.folder
    configs = {}
    for i, sl in enumerate(slots):
        mine = carried.get(i, [])
        ds = folder.checked(sl.spec.config)
        refined = {} if ds is None else {r["index"]: r for r in ds.attrs["starts"]}
        cands = {c.index for c in chosen.get(i, [])}
        both = [(s, c) for s in sl.starts for c in mine if c.index == s.index and c.last.success and s.last.success]
        ok = [c for c in mine if c.last.success]
        ends = (finals or {}).get(i, [])
        pairs = [(c, f) for c in mine for f in ends if f.index == c.index and c.last.success and f.last.success
                 and f.last.segments != c.last.segments]
        configs[sl.label] = {
            "key": sl.spec.key(), "search_key": search_key(sl.spec), "archive_key": archive_key(sl.spec),
            "refined_key": keys[sl.label], "spec": sl.spec.to_dict(),
            "mesh": list(sl.spec.mesh), "starts": len(sl.starts), "carried": len(mine),
            "kendall_tau": None if level == sl.spec.mesh[0] else kendall_tau([s.last.objective for s, _ in both],
                                                                             [c.last.objective for _, c in both]),
            "carried_final": len(ends), "kendall_tau_final": kendall_tau([c.last.objective for c, _ in pairs],
                                                                         [f.last.objective for _, f in pairs]),
            "best_level": min((c.last.objective for c in ok), default=float("nan")),
            "final": summary.get(sl.label, {}).get("objective", float("nan")),
            "converged": bool(summary.get(sl.label, {}).get("converged")),
            "result": folder.file(sl.spec.config).name, "candidates": files.get(sl.label, []),
            "records": _records(sl, mine, refined, cands, ends)}
    spec = slots[0].spec
    runs = [*_runs(folder.path / "archive" / "archive.json", spec.strategy.seed, level), run_entry(wall_s, argv)]
    written = runs[-1]["written"]
    index = {"package_version": __version__, "git_commit": runs[-1]["git_commit"], "command": argv,
             "seed": spec.strategy.seed, "starts": spec.strategy.starts, "level": level,
             "wall_s": sum(r["wall_s"] for r in runs), "runs": runs, "machine": runs[-1]["machine"],
             "core_s": sum(r["wall_s"] for e in configs.values() for r in e["records"]),
             "written": written, "units": "units", "configurations": configs}
    write_json(index, folder.path / "archive" / "archive.json")
    return index


def _runs(path: Path, seed: int, level: int) -> list[dict]:
    """The runs of this search (same seed and level) an earlier ``archive.json`` records: a resumed
    search adds up its wall time; an index written before the runs were listed counts as one run."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(old, dict) or old.get("seed") != seed or old.get("level") != level:
        return []
    if isinstance(old.get("runs"), list):
        return [r for r in old["runs"] if isinstance(r, dict) and isinstance(r.get("wall_s"), int | float)]
    if isinstance(old.get("wall_s"), int | float):
        return [{k: old.get(k) for k in ("wall_s", "command", "git_commit", "written")}]
    return []
