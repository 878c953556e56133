"""The studies' commands of the command line: ``bias`` (the paper's bias test, ``studies.bias``) and
``fit-tasks`` (the paper's tasks fitted to its tables, ``studies.task_fit``)."""

from __future__ import annotations

import argparse
import sys
from concurrent.futures import Executor
from pathlib import Path
from typing import TYPE_CHECKING

from .commands import comma_list, jobs_of, one_line
from .model.params import ParameterError
from .studies import bias

if TYPE_CHECKING:
    from .studies.task_fit import FitPlan

__all__ = ["add"]


def add(sub: argparse._SubParsersAction) -> None:
    """The studies' commands: ``bias`` and ``fit-tasks``."""
    bp = sub.add_parser("bias", help="the paper's bias test: random task sequences, every configuration co-designed "
                                     "on each, into an archive (DIR/bias.json); resumable")
    plan = _bias_plan()
    bp.add_argument("--sequences", type=int, default=plan.sequences, help="random sequences to draw")
    bp.add_argument("--seed", type=int, default=plan.seed, help="seed of the draw")
    bp.add_argument("--segments", type=int, default=plan.segments, help="collocation segments per task")
    bp.add_argument("--starts", type=int, default=plan.starts, help="starts per configuration")
    bp.add_argument("--named", default=",".join(plan.named),
                    help="packaged task files solved beside the drawn ones ('none': no others)")
    bp.add_argument("--out", default="runs/bias", help="output folder")
    bp.add_argument("--jobs", type=int, default=None, help="local processes (default: the cores)")
    bp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the solves on this Dask scheduler")
    bp.set_defaults(run=_bias)
    _add_fit_tasks(sub)


def _bias_plan() -> bias.Plan:
    """The bias test's default plan (read when the parser is made: the study module is light)."""
    return bias.Plan()


@one_line
def _bias(args: argparse.Namespace) -> int:
    from .model.tasks import packaged
    from .results.preflight import check_out
    from .runtime.parallel import executor
    from .studies import bias_stats

    jobs = jobs_of(args)
    named = () if args.named.strip() == "none" else tuple(comma_list(args.named))
    if unknown := [n for n in named if not packaged(n)]:
        from importlib import resources

        names = sorted(f.name[6:-5] for f in resources.files("legmodel.model").joinpath("data").iterdir()
                       if f.name.startswith("tasks-"))
        raise ParameterError(f"--named {unknown[0]!r}: not a packaged task sequence; choose from "
                             f"{', '.join(names)}, or 'none'")
    try:
        plan = bias.Plan(args.sequences, args.seed, args.segments, args.starts, named=named)
    except ValueError as err:
        raise ParameterError(str(err).replace("bias: ", "--").replace(" = ", " ")) from None
    out = check_out(args.out, "--out", logs=2**24)
    command = ["python", "-m", "legmodel", *sys.argv[1:]]
    with executor(jobs, args.scheduler) as pool:
        archive = bias.run(plan, out, pool, argv=command)
    bad = [e["name"] for e in archive["sequences"] if not bias_stats.fully_verified(e)]
    counts = bias_stats.best_counts(archive)
    print(f"{out / 'bias.json'}: {len(archive['sequences'])} sequences, {len(bad)} not fully verified"
          f"{' (' + ', '.join(bad) + ')' if bad else ''}; best by E_total over the verified drawn ones: "
          + ", ".join(f"config {lb} {n}" for lb, n in counts.items()))
    return 1 if bad else 0


def _add_fit_tasks(sub: argparse._SubParsersAction) -> None:
    """The ``fit-tasks`` command's options (``studies.task_fit.FitPlan``)."""
    fp = sub.add_parser("fit-tasks", help="the paper's tasks recovered from its tables: the task family's depth, "
                                          "ankle lead and w_time fitted to Tables III-IV (DIR/fit.json); resumable")
    fp.add_argument("--train", default="0,1,2,3,4", help="configurations fitted (the others are held out)")
    fp.add_argument("--held-out", action="store_true",
                    help="every held-out test instead: fits leaving out one of configs 1-4, and on {0, 2}, each "
                         "predicting the others at the paper's size (DIR/SPLIT/, DIR/held-out.json)")
    fp.add_argument("--base", default="paper", help="the sequence whose poses the family moves (paper, ankle-led)")
    fp.add_argument("--path-cost", default="sum", help="reading of eq. (24): integral or sum")
    fp.add_argument("--segments", type=int, default=10, help="collocation segments per task of every search")
    fp.add_argument("--starts", type=int, default=1, help="starts per configuration of every search")
    fp.add_argument("--evals", type=int, default=30, help="evaluations (searches of the training set) at most")
    fp.add_argument("--out", default="runs/fit-tasks", help="output folder")
    fp.add_argument("--jobs", type=int, default=None, help="local processes (default: the cores)")
    fp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the solves on this Dask scheduler")
    fp.set_defaults(run=_fit_tasks)


@one_line
def _fit_tasks(args: argparse.Namespace) -> int:
    from .results.preflight import check_out
    from .runtime.parallel import executor
    from .studies import task_fit

    jobs, train = jobs_of(args), comma_list(args.train)
    if not train or not all(c.isdigit() for c in train):
        raise ParameterError(f"--train {args.train!r}: give configurations among 0-4, e.g. 0,1,2")
    try:
        plan = task_fit.FitPlan(tuple(map(int, train)), args.base, args.path_cost, args.segments, args.starts,
                                args.evals)
    except ValueError as err:  # "fit-tasks: path_cost = 'mean': ..." -> "--path-cost 'mean': ..."
        field, rest = str(err).removeprefix("fit-tasks: ").split(" = ", 1)
        raise ParameterError(f"--{field.replace('_', '-')} {rest}") from None
    if args.held_out and args.train != "0,1,2,3,4":
        raise ParameterError("--held-out: each split has its own training set; leave out --train")
    out, argv = check_out(args.out, "--out", logs=2**26), ["python", "-m", "legmodel", *sys.argv[1:]]
    with executor(jobs, args.scheduler) as pool:
        if args.held_out:
            return _held_out(plan, out, pool, argv)
        data = task_fit.fit(plan, out, pool, argv=argv)
    best = data["best"]
    print(f"{out / 'fit.json'}: {len(data['evaluations'])} evaluations; "
          + (f"best loss {best['loss']:.4g}, tasks in {out / 'tasks-fit.json'}" if best else
             "none converged and passed every check: no task file written"))
    return 0 if best else 1


def _held_out(plan: FitPlan, out: Path, pool: Executor | object | None, argv: list[str]) -> int:
    """``fit-tasks --held-out``: every split, a line each; 0 where every prediction is verified."""
    from .studies.task_heldout import held_out

    done = held_out(plan, out, pool, argv=tuple(argv))
    bad = [n for n, d in done.items() if not d["predicted"] or not all(r["verified"] for r in d["predicted"])]
    for name, d in done.items():
        errs = "; ".join(f"config {r['config']}: E_total {r['E_total']['error_pct']:+.0f} %, T_total "
                         f"{r['T_total']['error_pct']:+.0f} %{'' if r['verified'] else ' (NOT VERIFIED)'}"
                         for r in d["predicted"]) or "no fit converged and passed: nothing predicted"
        print(f"{name}: {errs}")
    print(f"{out}/held-out.json: {len(done)} splits, {len(bad)} with a prediction missing or not verified")
    return 1 if bad else 0
