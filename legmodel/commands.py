"""Solve commands of the command line: ``reproduce``, ``search``, ``landscape``, ``book``, ``notebook``,
``exercises`` (the studies' ``bias`` and ``fit-tasks``: ``study_commands``)."""

from __future__ import annotations

import argparse
import contextlib
import functools
import signal
import sys
from collections.abc import Callable

from .model.params import METHOD_CHOICES, ParameterError, ProblemSettings, Weights
from .model.spec import Strategy

__all__ = ["add_commands", "one_line", "jobs_of", "comma_list"]


def comma_list(text: str) -> list[str]:
    return [c.strip() for c in text.split(",") if c.strip()]


def one_line(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    """A command whose failed file operation (a full disk, a file-size limit) is one line naming the
    file (``cli.main`` prints a ValueError as ``error: ...``, exit 2), not a traceback. A write beyond
    the file-size limit (``ulimit -f``) fails as such an error (EFBIG) instead of killing the process
    (SIGXFSZ ignored, also by the workers it starts)."""
    @functools.wraps(run)
    def wrapped(args: argparse.Namespace) -> int:
        with contextlib.suppress(ValueError):  # only the main thread may set it
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        try:
            return run(args)
        except OSError as err:
            where = f"{err.filename}: " if getattr(err, "filename", None) else ""
            raise ValueError(f"{where}{err.strerror or err}") from None
    return wrapped


def jobs_of(args: argparse.Namespace) -> int | None:
    if args.jobs is not None and args.jobs < 1:
        raise ParameterError(f"--jobs {args.jobs}: must be a whole number >= 1 (processes; leave it out for one "
                             "per core)")
    return args.jobs


def _strategy(args: argparse.Namespace) -> Strategy:
    """--mesh, --starts and --seed, refused naming the option."""
    try:
        mesh = tuple(int(m) for m in comma_list(args.mesh)) if args.mesh is not None else None
    except ValueError:
        raise ParameterError(f"--mesh {args.mesh!r}: write increasing segment counts ending at --segments, "
                             "e.g. --mesh 10,25,50") from None
    try:
        Strategy(mesh=mesh).mesh_for(args.segments)
    except ParameterError as err:
        raise ParameterError(f"--mesh {args.mesh} --segments {args.segments}: {err}") from None
    return Strategy(mesh=mesh, starts=args.starts, seed=args.seed)


def _specs(args: argparse.Namespace) -> list:
    """The run specifications of ``reproduce``'s and ``search``'s options, every value checked, and
    the output folder (before any solve)."""
    from .model.configurations import distinct
    from .model.params import Method
    from .results.preflight import LOG_BYTES, check_out, result_bytes
    from .search.driver import specs_for

    weights = Weights(w_power=args.w_power, w_time=args.w_time, w_delta_sea=args.w_delta_sea,
                      w_delta_ma=args.w_delta_ma, w_zmp=args.w_zmp, eps_power=args.eps_power)
    settings = ProblemSettings(segments=args.segments, T_max=args.t_max, tol=args.tol, max_iter=args.max_iter)
    method = Method(**{name: getattr(args, name) for name in METHOD_CHOICES})
    configs, notes = distinct(comma_list(args.configs))
    for note in notes:
        print(f"note: --configs {args.configs}: {note}", file=sys.stderr)
    specs = specs_for(configs, args.tasks, weights, settings, method=method, strategy=_strategy(args),
                      overrides=args.set)
    check_out(args.out, "--out", result_bytes(specs), LOG_BYTES * len(specs))
    if specs[0].tasks.reading:  # it replaces the weights and method given above; only --set beats it
        print(f"tasks {specs[0].tasks.name}: its reading applies: "
              + ", ".join(f"{k}={v}" for k, v in specs[0].tasks.reading) + " (change it with --set)", file=sys.stderr)
    return specs


@one_line
def _reproduce(args: argparse.Namespace) -> int:
    from .search.driver import reproduce

    jobs = jobs_of(args)
    specs = _specs(args)
    archives = _archives(args)
    summary = reproduce(specs, out=args.out, use_cache=not args.no_cache, jobs=jobs, scheduler=args.scheduler,
                        archives=archives)
    return _verdict(specs, summary, args.out)


def _archives(args: argparse.Namespace) -> list[str] | None:
    """--fresh (no archive) or --archive DIR (these; checked before any solve); None: the shipped ones."""
    from .search.rebuild import archive_folders

    if args.fresh:
        if args.archive:
            raise ParameterError("--fresh and --archive: choose one (--fresh reads no archive)")
        print("--fresh: no archive read; every configuration searched", file=sys.stderr)
        return []
    for d in args.archive:
        if not archive_folders([d]):
            raise ParameterError(f"--archive {d}: no archive.json there, in {d}/archive or one folder down "
                                 "(give a folder `legmodel search --out` wrote)")
    return args.archive or None


def _verdict(specs: list, summary: dict, out: str) -> int:
    """The exit status of a run that wrote ``summary``: 1, with a line each, where a configuration has
    no result, did not converge or fails the nesting certificate."""
    status = 0
    missing = [s.config.label for s in specs if s.config.label not in summary]
    if missing:  # a result set aside as damaged as the summary was made
        print(f"NO RESULT: configuration(s) {', '.join(missing)} (see the lines above); rerun to solve them",
              file=sys.stderr)
        status = 1
    failed = [c for c, e in summary.items() if not e["converged"]]
    if failed:
        print(f"NOT CONVERGED: configuration(s) {', '.join(map(str, failed))}; see {out}/logs", file=sys.stderr)
        status = 1
    broken = [p for e in summary.values() for p in e.get("nesting", []) if not p["holds"]]
    for p in broken:
        print(f"NESTING CERTIFICATE FAILED: config {p['to']} ends at objective {p['objective_to']:.6g}, above "
              f"config {p['from']}'s {p['objective_from']:.6g}, whose result is a point of config {p['to']}",
              file=sys.stderr)
    return 1 if broken else status


@one_line
def _search(args: argparse.Namespace) -> int:
    from .search.deep import DEFAULT_STARTS, deep_search, ranking_level

    jobs = jobs_of(args)
    args.starts = DEFAULT_STARTS if args.starts is None else args.starts
    specs = _specs(args)
    for s in specs:
        ranking_level(s, args.level)  # refused before any solve
    command = ["python", "-m", "legmodel", *sys.argv[1:]]  # as typed, not __main__.py's path
    summary = deep_search(specs, args.out, level=args.level, jobs=jobs, scheduler=args.scheduler, argv=command)
    return _verdict(specs, summary, args.out)


def _solve_options(p: argparse.ArgumentParser) -> None:
    """The options ``reproduce`` and ``search`` share: what to solve, how, and where to."""
    w, s = Weights(), ProblemSettings()
    p.add_argument("--configs", default="0,1,2,3,4",
                   help="comma-separated numbers, names or configuration files (JSON); default all five")
    p.add_argument("--tasks", default="paper",
                   help="task file (JSON), or 'paper' / 'short' / 'alt' / 'calibrated' (the fidelity chapter's fit: "
                        "it brings its reading, method.path_cost and weights.w_time, which --set can override)")
    p.add_argument("--segments", type=int, default=s.segments, help="collocation segments per task")
    p.add_argument("--out", default="results", help="output folder")
    p.add_argument("--t-max", type=float, default=s.T_max, help="bound on the total time [s]")
    p.add_argument("--tol", type=float, default=s.tol, help="IPOPT tolerance")
    p.add_argument("--max-iter", type=int, default=s.max_iter, help="IPOPT iteration cap per stage")
    for name in ("w_power", "w_time", "w_delta_sea", "w_delta_ma", "w_zmp", "eps_power"):
        p.add_argument("--" + name.replace("_", "-"), dest=name, type=float, default=getattr(w, name))
    for name, choices in METHOD_CHOICES.items():
        p.add_argument("--" + name.replace("_", "-"), dest=name, default=choices[0], choices=choices)
    p.add_argument("--mesh", default=None,
                   help="mesh continuation sizes, e.g. 10,25,50 (default: 10,25,N when N > 25)")
    p.add_argument("--starts", type=int, default=Strategy().starts,
                   help="starts of the co-design stage per configuration on the coarse mesh (global search)")
    p.add_argument("--seed", type=int, default=Strategy().seed, help="seed of the drawn starts")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the search's solves on this Dask scheduler instead of local processes")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="override any parameter, e.g. --set actuators.sea_k=800 --set leg.m4=12 "
                        "(sections: actuators, leg, weights, settings, method, strategy)")
    p.add_argument("--jobs", type=int, default=None, help="configurations solved in parallel (default: the cores)")


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the solve commands."""
    p = sub.add_parser("reproduce", help="solve, verify and save configurations (Tables III and IV)")
    _solve_options(p)
    p.add_argument("--no-cache", action="store_true", help="solve even when a matching result exists")
    p.add_argument("--fresh", action="store_true",
                   help="search every configuration; read no archive (default: configurations the shipped archive "
                        "covers are refined from its candidates)")
    p.add_argument("--archive", action="append", default=[], metavar="DIR",
                   help="rebuild from this archive (a folder `legmodel search --out` wrote) instead of the shipped "
                        "ones; may be given more than once")
    p.set_defaults(run=_reproduce)

    q = sub.add_parser("search", help="the global search, deeply and resumably, into an archive (DIR/archive/)")
    _solve_options(q)
    q.add_argument("--level", type=int, default=None,
                   help="mesh size every converged coarse optimum is carried to and ranked on (default: the one "
                        "before the last of --mesh, e.g. 25 of 10,25,50)")
    q.set_defaults(run=_search, starts=None)  # None: deep.DEFAULT_STARTS

    from . import study_commands

    study_commands.add(sub)  # bias, fit-tasks

    lp = sub.add_parser("landscape", help="a muscle's design landscape around a result (held-design solves)")
    lp.add_argument("--results", required=True, help="results folder of a reproduction")
    lp.add_argument("--config", default="2", help="configuration (number or name)")
    lp.add_argument("--muscle", default="GAS", help="the muscle whose (k, n) is held on the grid")
    lp.add_argument("--size", type=int, default=8, help="grid points per axis")
    lp.add_argument("--segments", type=int, default=10, help="segments per task of the held solves")
    lp.add_argument("--jobs", type=int, default=None, help="local processes (default: the cores)")
    lp.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the rows on this Dask scheduler")
    lp.set_defaults(run=_landscape)

    b = sub.add_parser("book", help="compute what is not cached, execute the notebooks, build the HTML book")
    b.add_argument("--quick", action="store_true", help="small sizes (3 tasks x 10 segments)")
    b.add_argument("--jobs", type=int, default=None, help="parallel solves (default: the cores)")
    b.add_argument("--no-html", action="store_true", help="stop after executing the notebooks")
    b.set_defaults(run=_book)

    n = sub.add_parser("notebook", help="rerun one notebook with other parameters (papermill)",
                       formatter_class=_NotebookHelp)
    n.add_argument("name", help="the notebook (listed by --help)")
    n.add_argument("-p", "--parameter", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"),
                   help="a parameter, its value as Python literal (e.g. -p configs \"[0, 2]\" -p w_time 2.0)")
    n.add_argument("--quick", action="store_true", help="start from the quick defaults")
    n.add_argument("--out", default=None, help="folder for the executed notebook (default book/generated); paths "
                                               "are read from the working directory, as in -p results DIR")
    n.set_defaults(run=_notebook)

    e = sub.add_parser("exercises", help="write a chapter's student notebook: its graded exercises, blanks to fill "
                                         "and self-checks, no answers")
    e.add_argument("chapter", help="the chapter (e.g. pendulum)")
    e.add_argument("--out", default=".", help="folder for CHAPTER-exercises.ipynb (default: here)")
    e.add_argument("--quick", action="store_true", help="on the quick build's results (make book QUICK=1)")
    e.set_defaults(run=_exercises)


@one_line
def _exercises(args: argparse.Namespace) -> int:
    from .book.student import student_notebook

    path = student_notebook(args.chapter, args.out, quick=args.quick)
    print(f"exercises: wrote {path}; open it in Jupyter, fill in each blank and run its check")
    return 0


@one_line
def _landscape(args: argparse.Namespace) -> int:
    from .results import ResultsFolder
    from .results.preflight import check_out
    from .runtime.parallel import executor
    from .studies.landscape import landscape

    jobs = jobs_of(args)
    for option, value, least in (("--size", args.size, 2), ("--segments", args.segments, 1)):
        if value < least:
            raise ParameterError(f"{option} {value}: must be a whole number >= {least}")
    folder = ResultsFolder(args.results)
    ds = folder.read(args.config)
    check_out(folder.path, "--results", logs=2**20)  # one small JSON file
    out = folder.path / f"landscape-{ds.attrs['configuration']}-{args.muscle}.json"
    with executor(jobs, args.scheduler) as pool:
        data = landscape(ds, args.muscle, out, args.size, args.segments, pool)
    bad = sum(not p["converged"] for p in data["points"])
    print(f"{out}: {len(data['points'])} points, {bad} not converged, {data['wall_s']:.0f} s")
    return 1 if bad else 0


@one_line
def _book(args: argparse.Namespace) -> int:
    from .book import build

    return build(quick=args.quick, jobs=jobs_of(args), html=not args.no_html)


class _NotebookHelp(argparse.HelpFormatter):
    """Lists the book's notebooks (``book.NOTEBOOKS``, read from ``_toc.yml``) only when the help is
    shown: importing the book costs every other command a second."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.dest == "name":
            from .book import NOTEBOOKS

            return "one of " + ", ".join(NOTEBOOKS)
        return super()._get_help_string(action)


@one_line
def _notebook(args: argparse.Namespace) -> int:
    import ast

    from .book import GENERATED, absolute_paths, check_parameters, execute, results_dir
    from .results.preflight import check_out

    params = {}
    for name, value in args.parameter:
        try:
            params[name] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            params[name] = value  # a plain string, such as a task file
    params = absolute_paths(params)  # as the user wrote them, from here (the notebook runs in notebooks/)
    merged = check_parameters(args.name, params, quick=args.quick)
    out = check_out(args.out or GENERATED, "--out", logs=2**20)
    if "results" in merged:  # the notebook solves what its folder lacks
        check_out(results_dir(merged), "-p results", logs=2**20)
    done = execute(args.name, params, out, quick=args.quick)
    print(f"executed {args.name} -> {done}")
    return 0
