"""Speed of the chosen transcription against the textbook one, side by side (``make bench``).

Each measurement runs the pipeline of Fig. 5 in a fresh process (so that peak memory is the
solve's own), with the reproduction's mesh continuation (10 -> 25 -> 50 at paper size), from the
same start; one starting design, so that both formulations solve the same sequence of problems.
Reported: medians of several runs of wall time per stage and in total, iterations, status,
peak resident memory, and the ratio textbook / chosen. A solve still running at the cap is reported as such.

    python benchmarks/run.py                 # configs 0 and 2 at 3 x 20 and 10 x 50, 3 runs
    python benchmarks/run.py --quick         # 3 x 20 only
    python benchmarks/run.py --cases paper:50 --repeat 1 --cap 120   # one paper-size run each
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
FORMULATIONS = {"chosen": {"formulation": "separated", "midpoint_control": "mean"},
                "textbook": {"formulation": "compressed", "midpoint_control": "free"}}


def one(config: int, tasks: str, segments: int, variant: str, cap_s: float) -> dict:
    """One pipeline run in this process; returns its measurements."""
    from legmodel.params import ProblemSettings
    from legmodel.pipeline import run_pipeline
    from legmodel.tasks import load_tasks

    seq = load_tasks(tasks)
    settings = ProblemSettings(segments=segments, T_max=3.0 * seq.n_tasks)
    import legmodel.problem as problem

    original = problem.StageProblem.solve

    def capped(self, guess, *args, **kwargs):
        kwargs.setdefault("options", {})["max_wall_time"] = cap_s
        return original(self, guess, *args, **kwargs)

    problem.StageProblem.solve = capped
    t0 = time.perf_counter()
    from legmodel.reproduce import Options

    mesh = Options().mesh_for(segments)  # the reproduction's mesh continuation (direct below 26 segments)
    result = run_pipeline(config, seq, settings=settings, progress=None, mesh=mesh, **FORMULATIONS[variant])
    total = time.perf_counter() - t0
    return {
        "config": config, "tasks": tasks, "segments": segments, "variant": variant, "total_s": total,
        "stages": [{"stage": s.stage, "status": s.status, "iterations": s.iterations, "solve_s": s.wall_s,
                    "build_s": s.build_s, "function_s": s.t_function_s, "objective": s.objective}
                   for s in result.stages],
        "converged": result.converged,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def measure(config: int, tasks: str, segments: int, variant: str, cap_s: float) -> dict:
    cmd = [sys.executable, str(Path(__file__)), "--one", str(config), tasks, str(segments), variant, str(cap_s)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--one", nargs=5, help=argparse.SUPPRESS)
    parser.add_argument("--quick", action="store_true", help="only 3 tasks x 20 segments")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--cap", type=float, default=300.0, help="wall-time cap per stage [s]")
    parser.add_argument("--configs", default="0,2")
    parser.add_argument("--cases", default="short:20,paper:50", help="task sequence:segments pairs to run")
    parser.add_argument("--out", default=str(HERE / "results.json"))
    args = parser.parse_args()
    if args.one:
        c, tasks, n, variant, cap = args.one
        print(json.dumps(one(int(c), tasks, int(n), variant, float(cap))))
        return 0
    cases = [(t, int(n)) for t, n in (c.split(":") for c in args.cases.split(","))]
    if args.quick:
        cases = [("short", 20)]
    configs = [int(c) for c in args.configs.split(",")]
    rows, raw = [], []
    for tasks, n in cases:
        for c in configs:
            med = {}
            for variant in FORMULATIONS:
                runs = [measure(c, tasks, n, variant, args.cap) for _ in range(args.repeat)]
                raw.extend(runs)
                med[variant] = {
                    "total_s": statistics.median(r["total_s"] for r in runs),
                    "solve_s": statistics.median(sum(s["solve_s"] for s in r["stages"]) for r in runs),
                    "iterations": statistics.median(sum(s["iterations"] for s in r["stages"]) for r in runs),
                    "converged": sum(r["converged"] for r in runs),
                    "peak_rss_mb": max(r["peak_rss_mb"] for r in runs),
                }
            ratio = med["textbook"]["total_s"] / med["chosen"]["total_s"]
            rows.append({"tasks": tasks, "segments": n, "config": c, **{f"{v}_{k}": x for v in med for k, x in
                                                                        med[v].items()}, "ratio": ratio})
            print(f"{tasks:5s} x {n:2d}  config {c}:  chosen {med['chosen']['total_s']:7.1f} s "
                  f"({med['chosen']['iterations']:.0f} it, {med['chosen']['converged']}/{args.repeat} conv, "
                  f"{med['chosen']['peak_rss_mb']:.0f} MB)   textbook {med['textbook']['total_s']:7.1f} s "
                  f"({med['textbook']['iterations']:.0f} it, {med['textbook']['converged']}/{args.repeat} conv, "
                  f"{med['textbook']['peak_rss_mb']:.0f} MB)   ratio {ratio:5.2f}", flush=True)
    Path(args.out).write_text(json.dumps({"rows": rows, "runs": raw}, indent=2))
    print(f"medians of {args.repeat} runs; raw runs in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
