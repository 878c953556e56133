"""Building the book: offline assets, cached solves, papermill execution, Jupyter Book.

``python -m legmodel book [--quick]`` does all of it; ``python -m legmodel notebook NAME -p k v``
reruns one notebook with other parameters.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from ..runtime.progress import account, clock, phase, phase_over, ticker

__all__ = ["ROOT", "NOTEBOOKS", "defaults", "results_dir", "vendor", "execute", "build", "compute", "sweep_mesh",
           "variants", "VARIANT_CONFIGS", "specs", "check_parameters", "STANDALONE", "sensitivity", "calibration",
           "prediction", "designed", "pretension", "pretension_dir", "robustness", "robustness_path",
           "robustness_conditions", "holds", "holds_path", "radii", "radii_path", "map_size", "inputs_key",
           "landscapes", "landscape_size", "planned_jobs"]

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOKS = ("pendulum", "modelling", "trajectory_optimisation", "results", "search", "fidelity", "beyond", "explore",
             "reproduction_notes")
#: Notebooks that stand alone: no run of the leg, only their own parameters (and ``quick``).
STANDALONE = {"pendulum": {"amplitude": 0.3, "swing_time": 0.5, "pendulum_segments": 30}}
GENERATED = ROOT / "book" / "generated"
VENDOR = ROOT / "book" / "_vendor"


def defaults(quick: bool = False) -> dict:
    """Notebook parameters of the book build (``quick``: small sizes for tests).

    ``overrides`` sets any parameter of the run specification, ``{"actuators.sea_k": 800}``
    (``spec.RunSpec.override``).
    """
    if quick:
        return {"configs": [0, 1, 2, 3, 4], "tasks": "short", "segments": 10, "t_max": 9.0, "w_time": 1.0,
                "w_zmp": 1.0, "w_delta_ma": 1.0, "results": str(ROOT / "cache" / "quick"), "quick": True,
                "overrides": {}}
    return {"configs": [0, 1, 2, 3, 4], "tasks": "paper", "segments": 50, "t_max": 30.0, "w_time": 1.0,
            "w_zmp": 1.0, "w_delta_ma": 1.0, "results": str(ROOT / "cache" / "paper"), "quick": False,
            "overrides": {}}


#: Parameters of some notebooks only, with their defaults.
EXTRA = {"explore": {"sweep_segments": None, "live": False}, "search": {"landscape_size": None},
         "fidelity": {"map_size": None}}


def specs(params: dict, configs: list | None = None, tasks: str | None = None, **changes: object) -> list:
    """The run specifications of a parameter set (``changes``: ``leg=...``, ``method=...``)."""
    from ..model.params import ProblemSettings, Weights
    from ..search.driver import specs_for

    weights = Weights(**{k: params[k] for k in ("w_time", "w_zmp", "w_delta_ma")})
    settings = ProblemSettings(segments=params["segments"], T_max=params["t_max"])
    return specs_for(params["configs"] if configs is None else configs, tasks or params["tasks"], weights, settings,
                     overrides=params.get("overrides") or None, **changes)


def results_dir(params: dict) -> Path:
    """The folder for one parameter set (a hash of its specification without the configuration):
    runs with other weights never overwrite the book's."""
    from ..model.spec import digest

    spec = specs(params, configs=[0])[0].to_dict()
    spec.pop("config")
    tag = digest(spec)[:8]
    return Path(params["results"]) / f"{Path(str(params['tasks'])).stem}-{params['segments']}-{tag}"


def vendor(dest: Path = VENDOR) -> Path:
    """Copy MathJax, require.js, the widgets HTML manager (npm) and plotly.js (pip) into ``dest``."""
    import plotly

    nm = ROOT / "node_modules"
    if not (nm / "mathjax").exists():
        raise FileNotFoundError("node_modules is missing: run `npm ci` (make book does)")
    dest.mkdir(parents=True, exist_ok=True)
    copies = {
        nm / "mathjax" / "es5": dest / "mathjax",
        nm / "@jupyter-widgets" / "html-manager" / "dist": dest / "html-manager",
    }
    for src, dst in copies.items():
        if not dst.exists():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("*.map"))
    shutil.copy2(nm / "requirejs" / "require.js", dest / "require.js")
    shutil.copy2(Path(plotly.__file__).parent / "package_data" / "plotly.min.js", dest / "plotly.min.js")
    shutil.copy2(ROOT / "book" / "favicon.png", dest / "favicon.ico")  # pages without a link (the redirect) ask for it
    # the html manager asks require.js for its own modules: point them at the local copy; and it
    # typesets labels with the MathJax 2 API (MathJax.Hub.Queue), which MathJax 3 lacks: map it
    (dest / "require-config.js").write_text(
        "window.require && require.config({paths: {'@jupyter-widgets/html-manager/dist/libembed-amd':"
        " document.currentScript.src.replace(/require-config\\.js.*$/, 'html-manager/libembed-amd')}});\n"
        "document.addEventListener('DOMContentLoaded', function () {\n"
        "  var mj = window.MathJax;\n"
        "  if (mj && !mj.Hub) mj.Hub = {Queue: function () {\n"
        "    for (var i = 0; i < arguments.length; i++) {\n"
        "      var job = arguments[i];\n"
        "      if (Array.isArray(job) && job[0] === 'Typeset' && window.MathJax.typesetPromise)\n"
        "        window.MathJax.typesetPromise(job[2] ? [job[2]] : undefined);\n"
        "    }\n"
        "  }};\n"
        "});\n"
    )
    return dest


#: Configurations of the reproduction-notes variants.
VARIANT_CONFIGS = (0, 2)


def variants(params: dict, out: Path) -> dict[str, dict]:
    """The reproduction-notes variants: their specifications and folders, the reference first."""
    from ..model.params import LegParams, Method

    checked = [c for c in VARIANT_CONFIGS if c in params["configs"]]
    tasks = params["tasks"]
    alt = "alt" if tasks == "paper" else "short-alt"
    return {
        "this book's choices": {"specs": specs(params, checked), "out": out},
        "J4 = 0.25 kg m^2": {"specs": specs(params, checked, leg=LegParams(J4=0.25)), "out": out / "variant-J4"},
        "multibody ZMP": {"specs": specs(params, checked, method=Method(zmp="multibody")), "out": out / "variant-zmp"},
        "alternative waypoints": {"specs": specs(params, checked, tasks=alt), "out": out / "variant-tasks"},
    }


def compute(params: dict, jobs: int | None = None, progress: Callable[[str], None] | None = print,
            with_variants: bool = False) -> Path:
    """Solve what is not cached for a parameter set: the reproduction, the start with pretension, the
    slider sweep, the landscapes, the holds, the free radii and, with ``with_variants``, the reproduction-notes
    variants; the fidelity chapter's sensitivity map, fits and prediction; and the robustness of config 2's design.

    Everything runs on one pool of ``jobs`` processes (default: the cores). The two chains of steps
    run side by side, each in its own thread feeding the pool (only the second's last step waits
    for the first's search): a core that one chain's stragglers leave idle takes the other's next
    job. Measured before the reproduction's last three steps ran side by side: 93 % of both cores
    busy over a paper-size build; giving the fidelity chain's jobs priority then finished it early and
    left the reproduction's stragglers alone, 1-2 min later in all.
    """
    from concurrent.futures import ThreadPoolExecutor

    from ..runtime.parallel import default_jobs
    from ..runtime.pool import process_pool

    jobs = jobs or default_jobs()
    searched = _Searched()  # the robustness study starts from the search's results
    with process_pool(jobs) as pool, ThreadPoolExecutor(max_workers=2) as chains:
        runs = [chains.submit(_reproduction_steps, params, pool, jobs, progress, with_variants, searched),
                chains.submit(_fidelity_steps, params, pool, progress, searched)]
        for run in runs:
            run.result()
    return results_dir(params)


class _Searched(threading.Event):
    """Set when the reproduction's search is over; ``ok`` when it also succeeded."""

    ok = False


def _reproduction_steps(params: dict, pool: object, jobs: int, progress: Callable[[str], None] | None,
                        with_variants: bool, searched: _Searched) -> None:
    """The search (with the variants); then, side by side, the start with pretension, the slider
    sweep, the design landscapes, the holds and the free radii, which need only the search's results.
    ``searched`` is set when the search is over (or has failed)."""
    from concurrent.futures import ThreadPoolExecutor

    from ..search.driver import reproduce_groups
    from ..studies.sweep import run_sweep

    say = progress or (lambda _: None)
    try:
        groups = _groups(params, with_variants)
        main = groups[0].specs
        say(f"book: solves, reproduction 1/2: the search ({len(main)} configurations"
            + (f", and {len(groups) - 1} variants of the reproduction notes)" if len(groups) > 1 else ")"))
        phase("search")
        reproduce_groups(groups, pool, progress)
        searched.ok = True
    finally:  # the other chain waits for it, also when the search failed
        searched.set()
    phase_over()
    say("book: solves, reproduction 2/2: the start with pretension, the slider sweep, the design landscapes, "
        "the holds and the free radii, side by side")
    steps = {"pretension": lambda: pretension(params, pool, progress),  # first: its longest solve takes minutes
             "sweep": lambda: run_sweep(results_dir(params), [s.config.label for s in main], progress=progress,
                                        segments=sweep_mesh(params), pool=pool, workers=jobs),
             "landscapes": lambda: landscapes(params, pool, progress),
             "holds": lambda: holds(params, pool, progress),
             "radii": lambda: radii(params, pool, progress)}
    with ThreadPoolExecutor(len(steps)) as side:  # one pool queue: a core one step leaves idle takes another's job
        for run in [side.submit(_step, name, fn) for name, fn in steps.items()]:
            run.result()


def _step(name: str, fn: Callable[[], object]) -> object:
    """One step in its own thread, counted in the build's account under ``name``."""
    phase(name)
    try:
        return fn()
    finally:
        phase_over()


def _fidelity_steps(params: dict, pool: object, progress: Callable[[str], None] | None,
                    searched: _Searched) -> None:
    """The sensitivity of the baseline, its fits to the paper's, and the prediction from them; then,
    once the search is over, the robustness of config 2's design. This chain ends minutes before the
    other (measured: 17 of 28 min), so its last study shares the pool with the other's last steps."""
    say = progress or (lambda _: None)
    say("book: solves, fidelity 1/4: the sensitivity of the baseline to the paper's unknowns")
    phase("sensitivity")
    sens = sensitivity(params, pool, progress)
    say("book: solves, fidelity 2/4: the baseline fitted to the paper's")
    phase("calibration")
    cal = calibration(params, progress, sens, pool)
    say("book: solves, fidelity 3/4: configs 1-4 predicted from the fit")
    phase("prediction")
    prediction(params, pool, progress, cal)
    say("book: solves, fidelity 4/4: the configurations on tasks designed to stretch GAS")
    phase("mechanism")
    designed(params, pool, progress)
    phase_over()
    searched.wait()
    if not searched.ok:  # the other chain raises; nothing to start from
        return
    say("book: solves, beyond the paper: a design held for other loads and waypoints")
    phase("robustness")
    robustness(params, pool, progress)
    phase_over()


def planned_jobs(params: dict, with_variants: bool = True) -> dict[str, int]:
    """An estimate of the whole build's jobs per step, before it starts (cached results not
    counted; a cached sweep or landscape is found out when its step begins)."""
    from ..search.driver import planned_jobs as search_jobs
    from ..studies.prediction import PREDICT_STARTS
    from ..studies.sensitivity import planned_points
    from ..studies.sweep import FACTORS, SWEPT

    groups = _groups(params, with_variants)
    main = groups[0].specs
    rebase = sweep_mesh(params) != params["segments"]  # the base re-solved on the sweep's mesh
    shown = int(LANDSCAPES[0]) in params["configs"]
    return {"search": search_jobs(groups), "sweep": len(main) * (len(SWEPT) * (len(FACTORS) - 1) + rebase),
            "pretension": sum(1 for s in main if s.config.codesigned),
            "robustness": len(robustness_conditions(params, with_variants)), "holds": len(main),
            "radii": sum(1 for s in main if s.config.codesigned),
            "landscapes": len(LANDSCAPES[1]) * (landscape_size(params) + 1) * shown,
            "sensitivity": planned_points(map_size(params)), "calibration": calibration_jobs(params),
            "prediction": 0 if params.get("quick") else len(main) * (PREDICT_STARTS + 1),
            "mechanism": 2 * 3,  # configs 0 and 2: stage (c), one start, its refinement
            "notebooks": len(NOTEBOOKS)}


def _groups(params: dict, with_variants: bool) -> list:
    """The reproduction's group first, then (``with_variants``) the reproduction-notes variants'."""
    from ..search.driver import Group

    out = results_dir(params)
    extra = list(variants(params, out).values())[1:] if with_variants else []
    return [Group(specs(params), out)] + [Group(v["specs"], v["out"]) for v in extra]


def landscape_size(params: dict) -> int:
    """Grid points per axis of the landscapes: ``landscape_size`` if given, else the module's
    ``GRID`` (8), or 4 in the quick book."""
    from ..studies.landscape import GRID

    return params.get("landscape_size") or (4 if params.get("quick") else GRID)


#: The landscapes of the search chapter: configuration and its muscles.
LANDSCAPES = ("2", ("GAS", "VAS"))


def landscapes(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict:
    """Config 2's design landscapes (``landscape.landscape``), cached beside its result; grid
    ``landscape_size`` (default 8, 4 in the quick book)."""
    from ..results import ResultsFolder
    from ..studies.landscape import landscape

    config, muscles = LANDSCAPES
    if int(config) not in params["configs"]:
        return {}
    out = results_dir(params)
    size = landscape_size(params)
    ds = ResultsFolder(out).read(config)
    return {m: landscape(ds, m, out / f"landscape-{config}-{m}.json", size=size, pool=pool, progress=progress)
            for m in muscles}


def pretension_dir(params: dict) -> Path:
    """Where the results with periodic pretension are kept: beside the reproduction's."""
    return results_dir(params) / "pretension-periodic"


def pretension(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print):
    """Every shown configuration with muscles solved with periodic pretension (``pretension.study``)."""
    from ..results import ResultsFolder
    from ..studies.pretension import study

    return study(ResultsFolder(results_dir(params)), pretension_dir(params), [str(c) for c in params["configs"]],
                 pool, progress)


def robustness_path(params: dict) -> Path:
    """Where the robustness study is kept: beside the reproduction's results."""
    return results_dir(params) / "robustness.json"


def robustness_conditions(params: dict, with_variants: bool = True) -> list[dict]:
    """The robustness study's conditions in this book (none without its configuration; the
    alternative waypoints only with the reproduction-notes variants, whose result there it starts from)."""
    from ..studies.robustness import CONFIG, conditions

    return conditions(alternative=with_variants) if int(CONFIG) in params["configs"] else []


def robustness(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict | None:
    """Config 2's design held for other loads and on the alternative waypoints, against one
    co-designed for each (``robustness.study``), on the sweep's mesh; None without config 2."""
    from ..results import ResultsFolder
    from ..search.driver import cached
    from ..studies.robustness import CONFIG, study

    if not robustness_conditions(params):
        return None
    out = results_dir(params)
    case = variants(params, out)["alternative waypoints"]
    alt, spec = ResultsFolder(case["out"]), next(s for s in case["specs"] if s.config.label == CONFIG)
    return study(ResultsFolder(out).read(CONFIG), alt.read(CONFIG) if cached(alt, spec) else None,
                 robustness_path(params), sweep_mesh(params), pool=pool, progress=progress)


def holds_path(params: dict) -> Path:
    """Where the study of hold tasks is kept: beside the reproduction's results."""
    return results_dir(params) / "holds.json"


def holds(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict:
    """Every shown configuration on the book's tasks with holds and without (``holds.study``), on
    the sweep's mesh."""
    from ..results import ResultsFolder
    from ..studies.holds import study

    folder = ResultsFolder(results_dir(params))
    return study([folder.read(c) for c in params["configs"]], holds_path(params), sweep_mesh(params), pool=pool,
                 progress=progress)


def radii_path(params: dict) -> Path:
    """Where the study of co-designed pulley radii is kept: beside the reproduction's results."""
    return results_dir(params) / "radii.json"


def radii(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict | None:
    """Every shown configuration with muscles with Table II's radii and with its radii co-designed
    (``radii.study``), on the sweep's mesh; None when no shown configuration has muscles."""
    from ..model.configurations import configuration
    from ..results import ResultsFolder
    from ..studies.radii import study

    folder = ResultsFolder(results_dir(params))
    shown = [folder.read(c) for c in params["configs"] if configuration(c).codesigned]
    return study(shown, radii_path(params), sweep_mesh(params), pool=pool, progress=progress) if shown else None


def map_size(params: dict) -> int:
    """Points per axis of the sensitivity map: ``map_size`` if given, else ``sensitivity.MAP_SIZE`` (3)."""
    from ..studies.sensitivity import MAP_SIZE

    return params.get("map_size") or MAP_SIZE


def sensitivity(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict:
    """Config 0's sensitivity to the paper's unknowns (``sensitivity.sensitivity_map``) on the
    sweep's mesh, cached beside the results."""
    from ..studies.sensitivity import sensitivity_map

    base = specs(params, configs=[0])[0]
    return sensitivity_map(base, results_dir(params) / "sensitivity.json", segments=sweep_mesh(params),
                           size=map_size(params), pool=pool, progress=progress)


def calibration(params: dict, progress: Callable[[str], None] | None = print, sens: dict | None = None,
                pool: object | None = None) -> dict | None:
    """Config 0 fitted to the paper's (``calibration.calibrate``) under each of
    ``calibration.READINGS`` (reading -> fit), from the sensitivity map ``sens`` (read from its cache
    if not given), cached beside the results; None when the map is not over the fitted pair or
    config 0 is not shown."""
    from ..studies.calibration import FIT, READINGS, calibrate

    if 0 not in params["configs"]:
        return None
    sens = sens if sens is not None else sensitivity(params, progress=None)
    if list(sens["pair"]) != list(FIT):
        if progress:
            progress(f"calibration: the map is over {sens['pair']}, not {list(FIT)}: no fit")
        return None
    base = specs(params, configs=[0])[0]
    return {name: calibrate(base, sens, results_dir(params) / f"calibration-{name}.json", segments=sweep_mesh(params),
                            progress=progress, max_evals=calibration_steps(params, name), reading=name, pool=pool)
            for name in READINGS}


def prediction(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print,
               cal: dict | None = None) -> dict[int, dict] | None:
    """Every shown configuration searched on the summed-cost fit's problem (``prediction.predict``),
    cached beside the results: summary entries by configuration, or None when that fit misses its
    target (or there is no fit)."""
    from ..studies.prediction import folder_for, meets_target, predict

    cal = cal if cal is not None else calibration(params, progress=None)
    fit = (cal or {}).get("sum")
    if not meets_target(fit):
        if progress and fit is not None:
            progress("prediction: the fit misses its target, so nothing is predicted")
        return None
    return predict(specs(params), fit, folder_for(results_dir(params), fit), sweep_mesh(params), pool, progress)


def designed(params: dict, pool: object | None = None, progress: Callable[[str], None] | None = print) -> dict:
    """Configs 0 and 2 searched on ``mechanism.DESIGNED``, the tasks that stretch GAS, on the sweep's
    mesh, cached beside the results: entries by configuration."""
    from ..search.driver import Group, search_once
    from ..studies.mechanism import DESIGNED, designed_specs

    group = Group(designed_specs(specs(params), sweep_mesh(params), bool(params.get("quick"))),
                  results_dir(params) / f"tasks-{DESIGNED}")
    return {int(label): e for label, e in search_once(group, pool, progress).items()}


def calibration_jobs(params: dict) -> int:
    """The fits' searches at most: each reading's start and steps, and the probes of the readings
    the map does not cover."""
    from ..studies.calibration import PROBES, READINGS

    probes = PROBES * sum(1 for r in READINGS.values() if r)
    return sum(calibration_steps(params, name) + 1 for name in READINGS) + probes


def calibration_steps(params: dict, reading: str = "sum") -> int:
    """Searches of a fit after its first: ``calibration.MAX_EVALS`` (8) for the summed cost; one
    round for ours, whose limits the map already shows (the fit only confirms them beyond its grid);
    1 in the quick book, whose short tasks cannot be compared with the paper's numbers anyway."""
    from ..studies.calibration import MAX_EVALS

    return 1 if params.get("quick") or reading == "integral" else MAX_EVALS


def sweep_mesh(params: dict) -> int:
    """Segments per task of the slider sweep: ``sweep_segments`` if given, else 10 at paper size."""
    from ..studies.sweep import sweep_segments

    return params.get("sweep_segments") or sweep_segments(params["segments"])


def check_parameters(name: str, params: dict, quick: bool = False) -> dict:
    """The notebook's parameters merged over the defaults, refused before any work (one line naming
    the culprit and the valid choices) when a name is unknown, a type is wrong or a value is invalid."""
    from ..model.params import ParameterError

    if name not in NOTEBOOKS:
        raise ParameterError(f"unknown notebook {name!r}; choose from {', '.join(NOTEBOOKS)}")
    base = {"quick": quick, **STANDALONE[name]} if name in STANDALONE else {**defaults(quick), **EXTRA.get(name, {})}
    unknown = sorted(set(params) - set(base))
    if unknown:
        raise ParameterError(f"notebook {name}: unknown parameter(s) {', '.join(unknown)}; "
                             f"valid parameters are {', '.join(base)}")
    kinds = {"configs": list, "tasks": str, "segments": int, "t_max": (int, float), "w_time": (int, float),
             "w_zmp": (int, float), "w_delta_ma": (int, float), "results": str, "quick": bool, "overrides": dict,
             "sweep_segments": (int, type(None)), "landscape_size": (int, type(None)),
             "map_size": (int, type(None)), "amplitude": (int, float),
             "swing_time": (int, float), "pendulum_segments": int, "live": bool}
    for key, value in params.items():
        kind = kinds.get(key)
        if kind is not None and (not isinstance(value, kind) or (kind is int and isinstance(value, bool))):
            want = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
            raise ParameterError(f"notebook {name}: parameter {key} = {value!r} must be {want}")
    merged = {**base, **params}
    if name in STANDALONE:
        from ..course.pendulum import Pendulum

        Pendulum(A=merged["amplitude"], T=merged["swing_time"], N=merged["pendulum_segments"])
        return merged
    specs(merged)  # every value of the run specification checked (configurations, tasks, weights, overrides)
    return merged


def execute(name: str, params: dict | None = None, out_dir: Path = GENERATED, quick: bool = False,
            reuse: bool = False) -> Path:
    """Run one notebook with papermill; parameters override the book's defaults (checked first).

    ``reuse``: keep an executed notebook whose inputs (``inputs_key``) are those of this run, so
    that a rebuild with nothing changed executes nothing.
    """
    import papermill

    merged = check_parameters(name, params or {}, quick)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"{name}.ipynb"
    key = inputs_key(name, merged)
    if reuse and _stored_key(out) == key:
        return out
    papermill.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out), parameters=merged,
                               kernel_name="python3", cwd=str(ROOT / "notebooks"), progress_bar=False)
    _fold_parameters(out, key)
    return out


def inputs_key(name: str, params: dict) -> str:
    """What an executed notebook depends on: its source, its parameters, the contents of the
    package's files and of the pinned environment, and the state (names, sizes, modification
    times) of the results folder it reads, its solver logs left out."""
    import hashlib

    from ..model.spec import digest

    files = [p for p in (ROOT / "legmodel").rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    files += [p for p in (ROOT / "environment.txt", ROOT / "pyproject.toml") if p.exists()]
    package = sorted((str(p.relative_to(ROOT)), hashlib.sha256(p.read_bytes()).hexdigest()) for p in files)
    folder = []
    if name not in STANDALONE:
        out = results_dir(params)
        folder = sorted((str(p.relative_to(out)), p.stat().st_size, p.stat().st_mtime_ns)
                        for p in out.rglob("*") if p.is_file() and "logs" not in p.relative_to(out).parts
                        and not p.name.startswith(".")) if out.exists() else []
    source = (ROOT / "notebooks" / f"{name}.ipynb").read_text()
    return digest({"source": source, "params": params, "package": package, "results": folder})


def _stored_key(path: Path) -> str | None:
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text()).get("metadata", {}).get("legmodel", {}).get("inputs")
    except (OSError, ValueError):
        return None


def _fold_parameters(path: Path, key: str | None = None) -> None:
    """The notebook's default parameters folded behind a toggle; papermill's injected cell removed
    (it holds paths of the build machine): each page shows its parameters as a table instead
    (``page.header``)."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        tags = cell.metadata.setdefault("tags", [])
        tag = "remove-cell" if "injected-parameters" in tags else "hide-cell" if "parameters" in tags else None
        if tag and tag not in tags:
            tags.append(tag)
        if "injected-parameters" in tags:  # the downloadable notebook names no path of the build machine
            cell.source = _relative(cell.source)
    pm = nb.metadata.get("papermill", {})
    for field in ("input_path", "output_path"):
        if field in pm:
            path_ = Path(pm[field])
            pm[field] = str(path_.relative_to(ROOT)) if path_.is_relative_to(ROOT) else pm[field]
    pm["parameters"] = {k: _relative(v) if isinstance(v, str) else v for k, v in pm.get("parameters", {}).items()}
    if key is not None:
        nb.metadata["legmodel"] = {"inputs": key}
    nbformat.write(nb, path)


def _relative(text: str) -> str:
    """Paths of this clone as the notebooks (run in ``notebooks/``) see them."""
    return text.replace(str(ROOT / "notebooks"), ".").replace(str(ROOT), "..")


def build(quick: bool = False, jobs: int | None = None, html: bool = True) -> int:
    """The whole book: assets, solves (cached), notebooks, HTML. Returns the exit status.

    Every finished job's line says how far the whole build is (``progress.account``): jobs done of
    planned, elapsed and an estimate of what remains, paced by the last full build where there is one.
    """
    from ..results import write_json

    t0 = time.perf_counter()
    vendor()
    source_archive()
    params = defaults(quick)
    times = Path(params["results"]) / "build-times.json"
    last = json.loads(times.read_text()) if times.exists() else None
    plan = planned_jobs(params)
    print(f"book: {'quick' if quick else 'full'} build in three parts: the solves (about "
          f"{sum(plan.values()) - plan['notebooks']} jobs, fewer where results are cached), {len(NOTEBOOKS)} "
          "notebooks, the HTML"
          + (f"; the last build that solved everything took {clock(last['total_s'])} "
             f"(solves {clock(last['solves_s'])})" if last else ""))
    with account(plan, (last or {}).get("steps")) as acc:
        compute(params, jobs, with_variants=True)
        solves_s = time.perf_counter() - t0
        print(f"book: solves ready after {clock(solves_s)}")
        phase("notebooks")
        _notebooks(quick, jobs)
        if not html:
            return 0
        phase("html")
        shutil.rmtree(ROOT / "_build" / "html", ignore_errors=True)  # no stale pages from earlier builds
        cmd = [sys.executable, "-m", "jupyter_book", "build", str(ROOT), "--all", "-W", "-n", "--keep-going"]
        jb = shutil.which("jupyter-book", path=str(Path(sys.executable).parent))
        if jb:
            cmd = [jb, "build", str(ROOT), "--all", "-W", "-n", "--keep-going"]
        print(f"book: the HTML (jupyter-book; ~{clock(acc.left())} to go)")
        status = subprocess.call(cmd, cwd=ROOT)
        steps = acc.record()
    total = time.perf_counter() - t0
    print(f"book: built in {clock(total)} (jupyter-book exit {status})")
    if status == 0 and any(steps[s]["jobs"] for s in steps if s not in ("notebooks", "html")):
        write_json({"total_s": total, "solves_s": solves_s, "quick": quick, "steps": steps}, times)
    return status


def _notebooks(quick: bool, jobs: int | None) -> None:
    """Every notebook executed (or kept, ``execute``), two at a time, each in its own process
    (papermill changes the working directory of the process it runs in): their solves are cached
    by now, and each kernel spends most of its time drawing."""
    from concurrent.futures import as_completed

    from ..runtime.parallel import default_jobs
    from ..runtime.pool import process_pool

    tick = ticker(len(NOTEBOOKS))
    with process_pool(min(2, jobs or default_jobs())) as pool:
        for done in as_completed([pool.submit(_notebook_job, name, quick) for name in NOTEBOOKS]):
            print(f"book: {tick()}{done.result()}")


def _notebook_job(name: str, quick: bool) -> str:
    t = time.perf_counter()
    out = GENERATED / f"{name}.ipynb"
    stamp = out.stat().st_mtime_ns if out.exists() else None
    execute(name, quick=quick, reuse=True)
    kept = stamp == out.stat().st_mtime_ns
    return f"{name}: inputs unchanged, kept" if kept else f"executed {name} in {time.perf_counter() - t:.0f} s"


def source_archive(dest: Path = VENDOR, note: Path = GENERATED / "source.md") -> Path | None:
    """The repository as the book's build saw it (``git archive`` of HEAD), linked from the intro
    so that a reader of the offline book has the code that computed it; None outside a git clone.

    ``note`` (included by the intro) names the commit and, where the clone's ``origin`` is a web
    address, links the repository; a clone of a local folder has no public address to link.
    """
    out = dest / "legmodel-source.tar.gz"
    dest.mkdir(parents=True, exist_ok=True)
    note.parent.mkdir(parents=True, exist_ok=True)
    try:
        subprocess.run(["git", "archive", "--format=tar.gz", "--prefix=legmodel/", "-o", str(out), "HEAD"],
                       cwd=ROOT, check=True, capture_output=True)
        commit = _git("log", "-1", "--format=%h (%cs)")
    except (OSError, subprocess.CalledProcessError):
        print("book: not a git clone, so the book offers no source archive")
        note.write_text("This book was built outside a git clone, so it carries no source archive.\n")
        return None
    origin = _git("remote", "get-url", "origin", check=False)
    web = origin if origin.startswith(("https://", "http://")) else None
    note.write_text(f"This build is of commit `{commit}`"
                    + (f" of the repository <{web.removesuffix('.git')}>" if web else
                       " (its clone has no public web address to link; the archive below is the code)")
                    + ".\n")
    return out


def _git(*args: str, check: bool = True) -> str:
    done = subprocess.run(["git", *args], cwd=ROOT, check=check, capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else ""
