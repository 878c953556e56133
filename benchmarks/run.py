"""Speed of the chosen transcription against the textbook one, side by side (``make bench``).

Each measurement runs the pipeline of Fig. 5 in a fresh process (so that peak memory is the
solve's own), with the reproduction's mesh continuation (10 -> 25 -> 50 at paper size), from the
same start; one starting design, so that both formulations solve the same sequence of problems.
Reported: medians of several runs of wall time per stage and in total, iterations, status,
peak resident memory, and the ratios textbook / chosen and uncompiled / chosen (the chosen one
with its derivatives in CasADi's virtual machine instead of compiled code). A stage still running at the cap is
reported as such; a run still going at the budget is stopped and counted at the budget (its
time is then a lower bound, printed with ">", and so is the ratio).

    python benchmarks/run.py                 # configs 0 and 2 at 3 x 20 and 10 x 50, 3 runs
    python benchmarks/run.py --quick         # 3 x 20 only
    python benchmarks/run.py --cases paper:50 --repeat 1 --cap 120   # one paper-size run each
    python benchmarks/run.py --cases "" --sweep 2:paper:10:12        # the sweep row alone
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
FORMULATIONS = {"chosen": {"formulation": "separated", "midpoint_control": "mean"},
                "textbook": {"formulation": "compressed", "midpoint_control": "free"}}
FORMULATIONS["uncompiled"] = FORMULATIONS["chosen"]
#: the environment of each variant's process: "uncompiled" evaluates the derivatives in CasADi's
#: virtual machine instead of gcc's code (legmodel/ocp/compiled.py), the same iterates bit for bit
ENVIRONMENT = {"uncompiled": {"LEGMODEL_COMPILED": "off"}}


def one(config: int, tasks: str, segments: int, variant: str, cap_s: float) -> dict:
    """One pipeline run in this process; returns its measurements."""
    from legmodel.model.params import Method, ProblemSettings
    from legmodel.model.spec import RunSpec, Strategy
    from legmodel.model.tasks import load_tasks
    from legmodel.search import run_pipeline

    seq = load_tasks(tasks)
    # the reproduction's mesh continuation (direct below 26 segments), one starting design; the
    # stage cap is IPOPT's own wall-time limit, passed down through the settings
    spec = RunSpec(config, seq, settings=ProblemSettings(segments=segments, T_max=3.0 * seq.n_tasks, max_wall_s=cap_s),
                   method=Method(**FORMULATIONS[variant]), strategy=Strategy(starts=1))
    t0 = time.perf_counter()
    result = run_pipeline(spec, progress=None)
    total = time.perf_counter() - t0
    return {
        "config": config, "tasks": tasks, "segments": segments, "variant": variant, "total_s": total,
        "stages": [{"stage": s.stage, "status": s.status, "iterations": s.iterations, "solve_s": s.wall_s,
                    "build_s": s.build_s, "function_s": s.t_function_s, "objective": s.objective}
                   for s in result.stages],
        "converged": result.converged,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def sweep_row(config: int, tasks: str, segments: int, points: int) -> dict:
    """A weight sweep's points, warm-started from one pipeline result: one build for every point
    (weights as NLP parameters) against a new build per point."""
    import dataclasses

    from legmodel.model.params import ProblemSettings, Weights
    from legmodel.model.spec import RunSpec, Strategy
    from legmodel.ocp import ipopt
    from legmodel.search import run_pipeline
    from legmodel.solve.stages import stage_problem

    spec = RunSpec(config, tasks, settings=ProblemSettings(segments=segments, T_max=30.0), strategy=Strategy(starts=1))
    base = run_pipeline(spec, progress=None)
    stage, sol = base.problem.stage, base.final.solution
    values = [0.25 * 2 ** (i % 5) for i in range(points)]
    out = {"config": config, "tasks": tasks, "segments": segments, "points": points}
    for mode in ("once", "per point"):
        t0, build, solve = time.perf_counter(), 0.0, 0.0
        shared = stage_problem(spec, stage, segments) if mode == "once" else None
        for v in values:
            w = dataclasses.replace(Weights(), w_time=v)
            # every build is billed to the first solve of the problem or of its first variant (r.build_s)
            p = stage_problem(spec.replace(weights=w), stage, segments) if shared is None else shared.with_values(w)
            r = p.solve(sol, options=ipopt.warm(p.settings, mu_max=ipopt.APPROACH_MU_MAX))
            solve += r.wall_s
            build += r.build_s
        out[mode] = {"total_s": time.perf_counter() - t0, "build_s": build, "solve_s": solve}
    return out


def _peak_mb(pid: int) -> float:
    """Peak resident memory of a running process (VmHWM) [MB]."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return float(line.split()[1]) / 1024
    return float("nan")


def measure(config: int, tasks: str, segments: int, variant: str, cap_s: float, budget_s: float) -> dict:
    """One run in a fresh process, stopped at ``budget_s`` (then counted as unconverged at the budget)."""
    cmd = [sys.executable, str(Path(__file__)), "--one", str(config), tasks, str(segments), variant, str(cap_s)]
    env = {**os.environ, **ENVIRONMENT.get(variant, {})}
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) as proc:
        try:
            out, err = proc.communicate(timeout=budget_s)
        except subprocess.TimeoutExpired:
            peak = _peak_mb(proc.pid)
            proc.kill()
            proc.communicate()
            return {"config": config, "tasks": tasks, "segments": segments, "variant": variant,
                    "total_s": budget_s, "stages": [], "converged": False, "timed_out": True, "peak_rss_mb": peak}
    if proc.returncode:
        raise RuntimeError(f"benchmark run {cmd[2:]} failed ({proc.returncode}):\n{err[-2000:]}")
    return {**json.loads(out.strip().splitlines()[-1]), "timed_out": False}


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else float("nan")


def _cell(variant: str, m: dict, repeat: int) -> str:
    it = "-" if m["at_budget"] else f"{m['iterations']:.0f} it"  # stopped runs report no iterations
    return (f"{variant} {'>' if m['at_budget'] else ' '}{m['total_s']:6.1f} s (build {m['build_s']:.1f} s, solve "
            f"{m['solve_s']:.1f} s, {it}, {m['converged']}/{repeat} conv, {m['peak_rss_mb']:.0f} MB)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--one", nargs=5, help=argparse.SUPPRESS)
    parser.add_argument("--quick", action="store_true", help="only 3 tasks x 20 segments")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cap", type=float, default=300.0, help="wall-time cap per stage [s]")
    parser.add_argument("--budget", type=float, default=600.0, help="wall-time budget per run [s]")
    parser.add_argument("--configs", default="0,2")
    parser.add_argument("--variants", default=",".join(FORMULATIONS), help="which of chosen, textbook, uncompiled")
    parser.add_argument("--cases", default="short:20,paper:50", help="task sequence:segments pairs to run")
    parser.add_argument("--out", default=str(HERE / "results.json"))
    parser.add_argument("--sweep", default="2:paper:10:12",
                        help="config:tasks:segments:points of the sweep row ('' skips)")
    args = parser.parse_args()
    if args.one:
        c, tasks, n, variant, cap = args.one
        print(json.dumps(one(int(c), tasks, int(n), variant, float(cap))))
        return 0
    cases = [(t, int(n)) for t, n in (c.split(":") for c in args.cases.split(",") if c)]
    if args.quick:
        cases = [("short", 20)]
    configs = [int(c) for c in args.configs.split(",")]
    variants = [v for v in args.variants.split(",") if v]
    unknown = sorted(set(variants) - set(FORMULATIONS)) or ([] if "chosen" in variants else ["(chosen is needed)"])
    if unknown:
        parser.error(f"--variants: {', '.join(unknown)}; choose from {', '.join(FORMULATIONS)}")
    rows, raw = [], []
    for tasks, n in cases:
        for c in configs:
            med = {}
            for variant in variants:
                runs = [measure(c, tasks, n, variant, args.cap, args.budget) for _ in range(args.repeat)]
                raw.extend(runs)
                total = statistics.median(r["total_s"] for r in runs)
                done = [r for r in runs if not r["timed_out"]]
                med[variant] = {
                    "total_s": total,
                    "at_budget": total >= args.budget,  # then only a lower bound
                    # solver time and iterations of the runs that finished (none: nan)
                    "solve_s": _median([sum(s["solve_s"] for s in r["stages"]) for r in done]),
                    "build_s": _median([sum(s["build_s"] for s in r["stages"]) for r in done]),
                    "iterations": _median([sum(s["iterations"] for s in r["stages"]) for r in done]),
                    "converged": sum(r["converged"] for r in runs),
                    "peak_rss_mb": max(r["peak_rss_mb"] for r in runs),
                }
            nan = {"total_s": float("nan"), "at_budget": False}
            ratio = med.get("textbook", nan)["total_s"] / med["chosen"]["total_s"]  # nan: not run (None in the file)
            bound = med.get("textbook", nan)["at_budget"] and not med["chosen"]["at_budget"]
            vm_ratio = med.get("uncompiled", nan)["total_s"] / med["chosen"]["total_s"]
            rows.append({"tasks": tasks, "segments": n, "config": c, **{f"{v}_{k}": x for v in med for k, x in
                                                                        med[v].items()},
                         "ratio": ratio, "ratio_is_lower_bound": bound, "uncompiled_ratio": vm_ratio})
            print(f"{tasks:5s} x {n:2d}  config {c}:  " + "   ".join(_cell(v, med[v], args.repeat) for v in med)
                  + f"   textbook/chosen {'>' if bound else ' '}{ratio:5.2f}   uncompiled/chosen {vm_ratio:5.2f}",
                  flush=True)
    sweep = None
    if args.sweep:
        c, tasks, n, k = args.sweep.split(":")
        sweep = sweep_row(int(c), tasks, int(n), int(k))
        once, per = sweep["once"], sweep["per point"]
        print(f"sweep {tasks} x {n} config {c}, {k} points: build once {once['total_s']:.1f} s (build "
              f"{once['build_s']:.1f} s, solve {once['solve_s']:.1f} s); build per point {per['total_s']:.1f} s "
              f"(build {per['build_s']:.1f} s, solve {per['solve_s']:.1f} s)", flush=True)
    out = Path(args.out)
    tmp = out.with_suffix(".tmp")
    rows = [{k: None if isinstance(v, float) and v != v else v for k, v in r.items()} for r in rows]  # JSON has no NaN
    tmp.write_text(json.dumps({"rows": rows, "runs": raw, "sweep": sweep}, indent=2))
    tmp.replace(out)  # atomic: an interrupted bench leaves the previous results
    print(f"medians of {args.repeat} runs; raw runs in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
