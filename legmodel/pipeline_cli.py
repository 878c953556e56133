"""Solve commands of the command line: ``reproduce``."""

from __future__ import annotations

import argparse
import sys

from .params import ProblemSettings, Weights

__all__ = ["add_commands"]


def _configs(text: str) -> list[str]:
    return [c.strip() for c in text.split(",") if c.strip()]


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import Options, reproduce

    weights = Weights(w_power=args.w_power, w_time=args.w_time, w_delta_sea=args.w_delta_sea,
                      w_delta_ma=args.w_delta_ma, w_zmp=args.w_zmp, eps_power=args.eps_power)
    settings = ProblemSettings(segments=args.segments, T_max=args.t_max, tol=args.tol, max_iter=args.max_iter)
    mesh = tuple(int(m) for m in _configs(args.mesh)) if args.mesh else None
    options = Options(scheme=args.scheme, formulation=args.formulation, model=args.model,
                      midpoint_control=args.midpoint_control, mesh=mesh, zmp=args.zmp, starts=args.starts)
    summary = reproduce(_configs(args.configs), args.tasks, weights, settings, options=options, out=args.out,
                        use_cache=not args.no_cache, jobs=args.jobs)
    failed = [c for c, e in summary.items() if not e["converged"]]
    if failed:
        print(f"NOT CONVERGED: configuration(s) {', '.join(map(str, failed))}; see {args.out}/logs",
              file=sys.stderr)
        return 1
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the solve commands."""
    w, s = Weights(), ProblemSettings()
    p = sub.add_parser("reproduce", help="solve, verify and save configurations (Tables III and IV)")
    p.add_argument("--configs", default="0,1,2,3,4", help="comma-separated numbers or names (default all)")
    p.add_argument("--tasks", default="paper", help="task file (JSON), or 'paper' / 'short'")
    p.add_argument("--segments", type=int, default=s.segments, help="collocation segments per task")
    p.add_argument("--out", default="results", help="output folder")
    p.add_argument("--t-max", type=float, default=s.T_max, help="bound on the total time [s]")
    p.add_argument("--tol", type=float, default=s.tol, help="IPOPT tolerance")
    p.add_argument("--max-iter", type=int, default=s.max_iter, help="IPOPT iteration cap per stage")
    for name in ("w_power", "w_time", "w_delta_sea", "w_delta_ma", "w_zmp", "eps_power"):
        p.add_argument("--" + name.replace("_", "-"), dest=name, type=float, default=getattr(w, name))
    p.add_argument("--scheme", default="hermite-simpson", choices=["hermite-simpson", "trapezoidal"])
    p.add_argument("--formulation", default="separated", choices=["separated", "compressed"])
    p.add_argument("--model", default="paper", choices=["paper", "complete"])
    p.add_argument("--midpoint-control", default="mean", choices=["mean", "mixed", "free"],
                   help="midpoint controls: the knot mean (piecewise-linear inputs), free, or free for SEAs only")
    p.add_argument("--zmp", default="cart-table", choices=["cart-table", "multibody"], help="ZMP formula")
    p.add_argument("--mesh", default=None,
                   help="mesh continuation sizes, e.g. 10,25,50 (default: 10,25,N when N > 25)")
    p.add_argument("--starts", type=int, default=3, help="starting designs tried on the coarse mesh (multi-start)")
    p.add_argument("--no-cache", action="store_true", help="solve even when a matching result exists")
    p.add_argument("--jobs", type=int, default=1, help="configurations solved in parallel processes")
    p.set_defaults(run=_reproduce)

    b = sub.add_parser("book", help="compute what is not cached, execute the notebooks, build the HTML book")
    b.add_argument("--quick", action="store_true", help="small sizes (3 tasks x 10 segments)")
    b.add_argument("--jobs", type=int, default=2)
    b.add_argument("--no-html", action="store_true", help="stop after executing the notebooks")
    b.set_defaults(run=_book)

    n = sub.add_parser("notebook", help="rerun one notebook with other parameters (papermill)")
    n.add_argument("name", help="modelling, trajectory_optimisation, results, explore or reproduction_notes")
    n.add_argument("-p", "--parameter", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                   help="a parameter, its value as Python literal (e.g. -p configs \"[0, 2]\" -p w_time 2.0)")
    n.add_argument("--quick", action="store_true", help="start from the quick defaults")
    n.add_argument("--out", default=None, help="folder for the executed notebook (default book/generated)")
    n.set_defaults(run=_notebook)


def _book(args: argparse.Namespace) -> int:
    from .book import build

    return build(quick=args.quick, jobs=args.jobs, html=not args.no_html)


def _notebook(args: argparse.Namespace) -> int:
    import ast
    from pathlib import Path

    from .book import GENERATED, execute

    params = {}
    for name, value in args.parameter:
        try:
            params[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            params[name] = value  # a plain string, such as a task file
    out = execute(args.name, params, Path(args.out) if args.out else GENERATED, quick=args.quick)
    print(f"executed {args.name} -> {out}")
    return 0
