"""Tables III and IV from computed results, side by side with the paper's values."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..model.configurations import configuration
from ..model.paper import TABLE_III, TABLE_IV
from ..model.params import ActuatorParams
from ..ocp.verify import check_names
from ..studies.sensitivity import reading_label

__all__ = ["table_iii", "table_iv", "design_flag", "design_flags", "reductions", "stage_table", "verification_table",
           "diagnostics_table", "diagnostics_summary", "stage_notes", "muscle_table", "sensitivity",
           "sensitivity_table", "CHECKS", "DIAGNOSTICS", "gap", "readings"]

_UNITS = {"E_SEA": "J", "E_MA": "J", "E_total": "J", "P_mean_SEA": "W", "P_mean_MA": "W", "P_mean_total": "W",
          "T_total": "s"}


def _diff(ours: float | None, paper: float | None) -> float | None:
    if ours is None or paper in (None, 0):
        return None
    return 100.0 * (ours - paper) / paper


def design_flag(ap: ActuatorParams, k: float, n: float) -> str:
    """What a reader should notice about a co-designed k [N/m] and n [rad/m] within the bounds of
    ``ap``: a muscle switched off (k within ``nesting.OFF_K_FACTOR`` of k_min) or a value at its
    bound of eq. (46)."""
    from ..ocp.nesting import OFF_K_FACTOR

    if k <= OFF_K_FACTOR * ap.k_min:
        return "switched off"
    flags = [name for name, hit in (("k at k_max", k >= 0.999 * ap.k_max), ("n at n_max", n >= 0.999 * ap.n_max),
                                    ("n at n_min", n <= 1.001 * ap.n_min)) if hit]
    return ", ".join(flags)


def design_flags(ds) -> dict[str, str]:
    """``design_flag`` of every muscle of a result file, against its own configuration's bounds
    (eq. 46); "" for a design inside them."""
    from ..results import spec_of

    ap = spec_of(ds).config.params
    return {str(m): design_flag(ap, float(ds.k.sel(actuator=m)), float(ds.n.sel(actuator=m)))
            for m in spec_of(ds).config.muscles}


def table_iii(summary: dict[int, dict], paper: bool = True) -> pd.DataFrame:
    """Co-designed k [N/m] and n [rad/m] per configuration and muscle, flagged where switched off
    or at a bound, ours beside the paper's (``paper`` False: ours only, for builds not at the
    paper's sizes). The paper's n left blank is read as n_max."""
    rows = []
    for c in sorted(summary):
        if c not in TABLE_III:
            continue
        ap = configuration(c).params  # Table III's configurations are the paper's own
        for m in configuration(c).muscles:
            k_p, n_p = TABLE_III[c][m]
            n_p = ap.n_max if n_p is None else n_p
            k, n = summary[c]["k"].get(m), summary[c]["n"].get(m)
            row = {"config": c, "muscle": m, "k [N/m]": k, "n [rad/m]": n,
                   "design": "" if k is None else design_flag(ap, k, n)}
            if paper:
                row.update({"k paper [N/m]": k_p, "k diff [%]": _diff(k, k_p), "n paper [rad/m]": n_p,
                            "n diff [%]": _diff(n, n_p)})
            rows.append(row)
    columns = ["config", "muscle", "k [N/m]", "n [rad/m]", "design"]  # also with no muscle shown (config 0 alone)
    return pd.DataFrame(rows, columns=None if rows else columns).set_index(["config", "muscle"])


def table_iv(summary: dict[int, dict], paper: bool = True) -> pd.DataFrame:
    """Energies, mean powers and total time, one block of rows per configuration: ours, the
    paper's and the difference (``paper`` False: ours only, one row per configuration)."""
    rows = []
    for c in sorted(summary):
        ours = {f"{k} [{_UNITS[k]}]": (None if c == 0 and k in ("E_MA", "P_mean_MA") else summary[c].get(k))
                for k in TABLE_IV}
        rows.append({"config": c, "": "ours", **ours})
        if paper:
            theirs = {f"{k} [{_UNITS[k]}]": TABLE_IV[k].get(c) for k in TABLE_IV}
            rows.append({"config": c, "": "paper", **theirs})
            rows.append({"config": c, "": "diff [%]", **{q: _diff(ours[q], theirs[q]) for q in ours}})
    table = pd.DataFrame(rows).set_index(["config", ""])
    return table if paper else table.droplevel(1)


def reductions(summary: dict[int, dict], paper: bool = True) -> pd.DataFrame:
    """Change of E_SEA, E_total, P_mean_SEA and P_mean_total against config 0 [%], one row per
    configuration and source (ours, the paper's; ``paper`` False: ours only)."""
    if 0 not in summary:
        raise ValueError("reductions need configuration 0 as the baseline")
    keys = ("E_SEA", "E_total", "P_mean_SEA", "P_mean_total")
    rows = []
    for c in sorted(summary):
        if c == 0:
            continue
        rows.append({"config": c, "": "ours", **{f"{k} [%]": _diff(summary[c][k], summary[0][k]) for k in keys}})
        if paper:
            rows.append({"config": c, "": "paper",
                         **{f"{k} [%]": _diff(TABLE_IV[k][c], TABLE_IV[k][0]) for k in keys}})
    columns = ["config", "", *(f"{k} [%]" for k in keys)]  # also with config 0 alone: no rows
    table = pd.DataFrame(rows, columns=None if rows else columns).set_index(["config", ""])
    return table if paper else table.droplevel(1)


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def stage_table(results: dict) -> str:
    """Every solver stage of every result (Fig. 5 pipeline), as a Markdown table."""
    rows = []
    for c, ds in sorted(results.items()):
        for st in ds.attrs["stages"]:
            held = st.get("held") or []
            grad = st.get("held_gradient")
            free = f"; free: dual inf. {grad:.1e}" if held and grad is not None and np.isfinite(grad) else ""
            name = st["stage"] + (f" ({', '.join(held)} held{free})" if held else "")
            du = st.get("inf_du")
            rows.append([str(c), name, str(st["segments"]), st["status"], str(st["iterations"]),
                         "-" if du is None else f"{du:.0e}", f"{st['wall_s']:.1f}", f"{st['build_s']:.1f}"])
    return _markdown(["config", "stage", "segments", "status", "iterations", "dual inf.", "solve [s]", "build [s]"],
                     rows)


def stage_notes(results: dict) -> str:
    """What ``stage_table`` shows for these results, each sentence said only where it applies: which
    results were rebuilt from an archive (one stage), searched here (the whole pipeline) or repaired
    by the nesting certificate, and what *held* and *free: dual inf.* mean where a stage holds a muscle."""
    from ..search.basins import rebuilt

    def configs(cs: list) -> str:
        return ("config " if len(cs) == 1 else "configs ") + ", ".join(map(str, cs))

    stages = {c: ds.attrs["stages"] for c, ds in sorted(results.items())}
    repaired = {c: ds.attrs.get("seeded_from") for c, ds in sorted(results.items())
                if ds.attrs.get("seeded_from") not in (None, "")}
    again = [c for c, ds in sorted(results.items()) if rebuilt(ds.attrs) and c not in repaired]
    searched = [c for c in stages if c not in again and c not in repaired]
    out = ["The table lists the solver stages of each reported result, in the order they ran; *dual inf.* is the "
           "first-order optimality error of the stage as solved."]
    if searched:
        meshes = {s.get("segments") for c in searched for s in stages[c]}
        refined = len(meshes - {None}) > 1  # a one-mesh build (the quick one) refines nothing
        out.append(f"For {configs(searched)}, searched in this build: stages (a)-(c) and the co-design on the coarse "
                   + ("mesh, then the co-design refined on the finer meshes"
                      + ("; the baseline, config 0, has no design, so its stage (c) is refined instead"
                         if 0 in searched or "0" in searched else "") if refined else
                      "mesh, the only one of this build: nothing is refined") + ".")
    if again:
        out.append(f"{configs(again).capitalize()} {'was' if len(again) == 1 else 'were'} rebuilt from the search's "
                   "archive: its stages solve the archive's final result again on the final mesh with this code; "
                   "the stages that found it ran once, in the search behind the archive (the chapter on the "
                   "global search).")
    for c, source in repaired.items():
        out.append(f"Config {c} was solved on the final mesh from config {source}'s result, by the repair of the "
                   "nesting certificate (the chapter on the global search).")
    held = sorted({m for st in stages.values() for s in st for m in (s.get("held") or [])})
    if held:
        free = any(s.get("held") and s.get("held_gradient") is not None and np.isfinite(s["held_gradient"])
                   for st in stages.values() for s in st)
        out.append(f"*held* in the stage column (here: {', '.join(held)}): a muscle the optimiser had switched "
                   "off kept that design during the stage"
                   + ("; *free: dual inf.* is the optimality error with that design set free again: at IPOPT's "
                      "tolerance (1e-6) or below, the held result is an optimum of the whole problem, and above it a "
                      "release stage follows" if free else "") + ".")
    return " ".join(out)


#: The checks with a tolerance: key in the verification record, what it is in words.
CHECKS = {
    "joint_limits_rad": "joint limits on the fine grid, eq. (43) [rad]",
    "zmp_m": "ZMP inside the base of support on the fine grid [m]",
    "delta_ma_m": "muscle slack, eq. (44), on the fine grid [m]",
    "T_total_s": "total time bound, eq. (42) [s]",
    "T_task_s": "shortest task duration, eq. (41) [s]",
    "waypoints_rad": "waypoints reached at the task ends [rad]",
    "boundary": "start and end at rest, upright",
}

_AP = ActuatorParams()  # the default muscle motor, for the diagnostics' explanations

#: The diagnostics: no tolerance, and why not.
DIAGNOSTICS = {
    "dynamics between points (scaled)": (
        lambda v: v["constraints"]["dynamics_fine_grid_scaled"],
        "the equations of motion between the collocation points, relative to their size; collocation "
        "enforces them only at the points, so this measures the mesh's accuracy, not a violation"),
    "segment re-simulation, max joint error [rad]": (
        lambda v: v["resimulation"]["segment_max_q_error_rad"],
        "each segment integrated by CVODES from its collocated start with the collocated inputs; "
        "the error grows with the segment length, so it measures the mesh, not the optimum"),
    "open loop within 1 deg, shortest task [s]": (
        lambda v: min(v["resimulation"]["open_loop_within_1deg_s"]),
        "how long a whole task integrated open-loop stays within one degree; a standing leg is "
        "unstable, so any small error grows and no tolerance would be meaningful"),
    "energy balance on the fine grid (relative)": (
        lambda v: v["energy_balance"]["fine_grid_relative_residual"],
        "the same balance integrated on the fine grid of the interpolant, whose dynamics hold only "
        "at the points: it shows how much of the balance the interpolant carries between them; on a "
        "coarse mesh with muscles the gap is their motors' friction d n² ṗ² between the points (n up "
        f"to {_AP.n_max:.2g} rad/m and a rotor time constant I_m/d_m = {1e3 * _AP.ma_motor.inertia / _AP.d_m:.2g} "
        "ms that the interpolant cannot follow), not energy missing from the solution"),
}


def verification_table(summary: dict[int, dict]) -> str:
    """One row per check with its tolerance and a pass or fail mark per configuration (Markdown)."""
    cs = sorted(summary)
    ver = {c: summary[c]["verification"] for c in cs}

    def cell(value: float, tol: float) -> str:  # no line break inside a mark or a number; a failure may wrap
        mark = "✓\u00a0" if value <= tol else "✗\u00a0**fail** "
        return mark + f"{value:.2g}".replace("-", "\u2011")

    tols = ver[cs[0]]["tolerances"]
    rows = [[CHECKS.get(name, name), f"{tol:g}"] + [cell(ver[c]["constraints"][name], tol) for c in cs]
            for name, tol in tols.items()]
    if all("energy_balance" in ver[c] for c in cs):
        tol = ver[cs[0]]["energy_balance"]["tolerance"]
        rows.append(["energy balance: motor work - friction = change of energy (relative)", f"{tol:g}"]
                    + [cell(ver[c]["energy_balance"]["relative_residual"], tol) for c in cs])
    rows.append(["**all checks**", ""] + ["✓ passed" if ver[c]["passed"] else "✗ **failed**" for c in cs])
    return _markdown(["check", "tolerance"] + [f"config {c}" for c in cs], rows)


def diagnostics_table(summary: dict[int, dict]) -> str:
    """The verification's diagnostics, each with what it measures and why it has no tolerance (Markdown)."""
    cs = sorted(summary)
    ver = {c: summary[c]["verification"] for c in cs}
    rows = []
    for label, (get, why) in DIAGNOSTICS.items():
        rows.append([label] + [_shown(get, ver[c]) for c in cs] + [why])
    return _markdown(["diagnostic"] + [f"config {c}" for c in cs] + ["what it measures, and why no tolerance"], rows)


def diagnostics_summary(summary: dict[int, dict]) -> str:
    """What a reader may take from these trajectories, in plain words, from the checks' verdicts and
    the diagnostics' sizes (each clause only where its number says it)."""
    cs = sorted(summary)
    ver = {c: summary[c]["verification"] for c in cs}
    passed = [c for c in cs if ver[c].get("passed")]
    out = []
    if passed:
        out.append(f"What holds: for config{'s' * (len(passed) != 1)} {', '.join(map(str, passed))} every "
                   "constraint holds on the fine grid and the energy balance closes at the collocation points, so "
                   "their energies, times and designs are those of a feasible optimum of the discretised problem.")
    failed = [c for c in cs if c not in passed]
    if failed:
        out.append(f"Config{'s' * (len(failed) != 1)} {', '.join(map(str, failed))} failed a check (the table above): "
                   "treat their numbers as unverified.")
    loop = [min(ver[c]["resimulation"]["open_loop_within_1deg_s"]) for c in cs
            if ver[c].get("resimulation", {}).get("open_loop_within_1deg_s")]
    if loop:
        out.append(f"What does not: the motion is a plan, not a controller; replayed open loop, the inputs keep a "
                   f"task within one degree for {min(loop):.2g} s at the shortest, because a standing leg is "
                   "unstable, so a real leg would need feedback to follow it.")
    fine = [ver[c]["energy_balance"]["fine_grid_relative_residual"] for c in cs
            if "fine_grid_relative_residual" in ver[c].get("energy_balance", {})]
    if fine and max(fine) > 0.1:
        out.append(f"Between the points the interpolant is only approximate: on the fine grid the energy balance is "
                   f"off by up to {100 * max(fine):.2g} % of the energy turned over, so read power traces between the "
                   "points as the mesh's resolution, not as physics.")
    return " ".join(out)


def _shown(get, record: dict) -> str:
    """A diagnostic's value, or "-" where the record has none (the baseline has no muscles)."""
    try:
        return f"{get(record):.2g}"
    except KeyError:
        return "-"


def muscle_table() -> str:
    """The six muscle-like actuators: radii, what a pull does, where they are used."""
    from ..model.actuators import MUSCLES, muscle
    from ..model.configurations import CONFIGURATIONS

    rows = []
    for m in MUSCLES:
        a = muscle(m)
        used = ", ".join(str(c.number) for c in CONFIGURATIONS if m in c.muscles)
        rows.append([m, MUSCLES[m]["long"], str(a.r), a.role, used])
    return _markdown(["muscle", "name", "r = (ankle, knee, hip) [m]", "what a pull does", "configurations"], rows)


def sensitivity(runs: dict[str, dict], config: int) -> dict[str, float]:
    """Change of ``config``'s E_total [%] in each variant against the first one (the reference)."""
    e0 = runs[next(iter(runs))][config]["E_total"]
    return {name: 100 * (r[config]["E_total"] - e0) / e0 for name, r in runs.items()}


def sensitivity_table(runs: dict[str, dict], configs: list[int]) -> str:
    """E_total of each variant against the first one (the reference), as Markdown."""
    change = {c: sensitivity(runs, c) for c in configs}
    rows = []
    for name in runs:
        cells = [f"{runs[name][c]['E_total']:.4g} ({change[c][name]:+.1f} %)" for c in configs]
        ok = all(runs[name][c]["converged"] for c in configs)
        rows.append([name, *cells, "yes" if ok else "**no**"])
    return _markdown(["variant", *[f"E_total config {c} [J]" for c in configs], "converged"], rows)


def gap(summary: dict[int, dict]) -> pd.DataFrame:
    """E_total, T_total and E_MA per configuration: ours, the paper's (Table IV) and their ratio."""
    rows = []
    for c in sorted(summary):
        row = {"config": c}
        for k in ("E_total", "T_total", "E_MA"):
            ours, theirs = summary[c].get(k), TABLE_IV[k].get(c)
            if c == 0 and k == "E_MA":
                ours = None
            row.update({f"{k} ours [{_UNITS[k]}]": ours, f"{k} paper [{_UNITS[k]}]": theirs,
                        f"{k} paper / ours": None if ours in (None, 0) or theirs is None else theirs / ours})
        rows.append(row)
    return pd.DataFrame(rows).set_index("config")


def readings(data: dict) -> pd.DataFrame:
    """The sensitivity map's single readings (``sensitivity.sensitivity_map``): E_total and T_total of
    ours and of each alternative against ours, and whether its search converged and verified."""
    ours = next(p for p in data["points"] if not p["changes"])
    labels = {u["name"]: u["label"] for u in data["unknowns"]}
    rows = []
    for p in sorted(data["points"], key=lambda p: bool(p["changes"])):  # ours first
        (name, value), = p["changes"].items() if p["changes"] else (("ours", None),)
        rows.append({"unknown": labels.get(name, "ours"),
                     "reading": reading_label(data["unknowns"], name, value) if p["changes"] else "this book's choices",
                     "E_total [J]": p["E_total"], "T_total [s]": p["T_total"],
                     "E / ours": p["E_total"] / ours["E_total"], "T / ours": p["T_total"] / ours["T_total"],
                     "converged": "✓" if p["converged"] else "✗",
                     "verified": "✓" if p["verified"] else "✗ " + check_names(p["failed_checks"])})
    return pd.DataFrame(rows).set_index(["unknown", "reading"])
