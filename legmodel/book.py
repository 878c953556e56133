"""Building the book: offline assets, cached solves, papermill execution, Jupyter Book.

``python -m legmodel book [--quick]`` does all of it; ``python -m legmodel notebook NAME -p k v``
reruns one notebook with other parameters.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

__all__ = ["ROOT", "NOTEBOOKS", "defaults", "results_dir", "vendor", "execute", "build", "compute", "sweep_mesh",
           "variants", "VARIANT_CONFIGS"]

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ("modelling", "trajectory_optimisation", "results", "explore", "reproduction_notes")
GENERATED = ROOT / "book" / "generated"
VENDOR = ROOT / "book" / "_vendor"


def defaults(quick: bool = False) -> dict:
    """Notebook parameters of the book build (``quick``: small sizes for tests)."""
    if quick:
        return {"configs": [0, 1, 2, 3, 4], "tasks": "short", "segments": 10, "t_max": 9.0, "w_time": 1.0,
                "w_zmp": 1.0, "w_delta_ma": 1.0, "results": str(ROOT / "cache" / "quick"), "quick": True}
    return {"configs": [0, 1, 2, 3, 4], "tasks": "paper", "segments": 50, "t_max": 30.0, "w_time": 1.0,
            "w_zmp": 1.0, "w_delta_ma": 1.0, "results": str(ROOT / "cache" / "paper"), "quick": False}


def results_dir(base: str | Path, tasks: str, segments: int, t_max: float, **weights: float) -> Path:
    """The folder for one parameter set: runs with other weights never overwrite the book's."""
    from .params import Weights

    w = dataclasses.asdict(Weights(**weights))
    tag = hashlib.sha256(json.dumps([tasks, segments, t_max, w], sort_keys=True).encode()).hexdigest()[:8]
    return Path(base) / f"{Path(str(tasks)).stem}-{segments}-{tag}"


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
    """The reproduction-notes variants as ``reproduce`` keyword arguments, the reference first."""
    from .params import LegParams
    from .reproduce import Options

    tasks = params["tasks"]
    return {
        "as published here": {"tasks": tasks, "out": out},
        "J4 = 0.25 kg m^2": {"tasks": tasks, "leg": LegParams(J4=0.25), "out": out / "variant-J4"},
        "multibody ZMP": {"tasks": tasks, "options": Options(zmp="multibody"), "out": out / "variant-zmp"},
        "alternative waypoints": {"tasks": "alt" if tasks == "paper" else "short-alt", "out": out / "variant-tasks"},
    }


def compute(params: dict, jobs: int = 2, progress: Callable[[str], None] | None = print,
            with_variants: bool = False) -> Path:
    """Solve what is not cached for a parameter set: the reproduction, the slider sweep and, with
    ``with_variants``, the reproduction-notes variants.

    Everything runs on one pool of ``jobs`` processes: the variants are queued behind the
    reproduction and the sweep behind them, so no core idles while one long solve finishes.
    """
    from concurrent.futures import ProcessPoolExecutor

    from .params import ProblemSettings, Weights
    from .reproduce import submit, summarise
    from .sweep import run_sweep

    w = {k: params[k] for k in ("w_time", "w_zmp", "w_delta_ma")}
    weights = Weights(**w)
    out = results_dir(params["results"], params["tasks"], params["segments"], params["t_max"], **w)
    settings = ProblemSettings(segments=params["segments"], T_max=params["t_max"])
    checked = [c for c in VARIANT_CONFIGS if c in params["configs"]]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        main = submit(pool, params["configs"], params["tasks"], weights, settings, out=out,
                      progress=progress is not None)
        queued = [(v["out"], submit(pool, checked, v["tasks"], weights, settings, v.get("leg"), v.get("options"),
                                    v["out"], progress is not None))
                  for v in (list(variants(params, out).values())[1:] if with_variants else [])]
        summarise(out, params["configs"], main)
        run_sweep(out, params["configs"], progress=progress, segments=sweep_mesh(params), pool=pool)
        for where, futures in queued:
            summarise(where, checked, futures)
    return out


def sweep_mesh(params: dict) -> int:
    """Segments per task of the slider sweep: ``sweep_segments`` if given, else 10 at paper size."""
    from .sweep import sweep_segments

    return params.get("sweep_segments") or sweep_segments(params["segments"])


def execute(name: str, params: dict | None = None, out_dir: Path = GENERATED, quick: bool = False) -> Path:
    """Run one notebook with papermill; parameters override the book's defaults."""
    import papermill

    if name not in NOTEBOOKS:
        raise ValueError(f"unknown notebook {name!r}; choose from {', '.join(NOTEBOOKS)}")
    merged = {**defaults(quick), **(params or {})}
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"{name}.ipynb"
    papermill.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out), parameters=merged,
                               kernel_name="python3", cwd=str(ROOT / "notebooks"), progress_bar=False)
    _fold_parameters(out)
    return out


def _fold_parameters(path: Path) -> None:
    """Show the parameter cells (default and injected) folded, behind a toggle."""
    import nbformat

    nb = nbformat.read(path, as_version=4)
    for cell in nb.cells:
        tags = cell.metadata.setdefault("tags", [])
        if ("parameters" in tags or "injected-parameters" in tags) and "hide-cell" not in tags:
            tags.append("hide-cell")
    nbformat.write(nb, path)


def build(quick: bool = False, jobs: int = 2, html: bool = True) -> int:
    """The whole book: assets, solves (cached), notebooks, HTML. Returns the exit status."""
    t0 = time.perf_counter()
    vendor()
    params = defaults(quick)
    compute(params, jobs, with_variants=True)
    print(f"book: solves ready after {time.perf_counter() - t0:.0f} s")
    for name in NOTEBOOKS:
        t = time.perf_counter()
        execute(name, quick=quick)
        print(f"book: executed {name} in {time.perf_counter() - t:.0f} s")
    if not html:
        return 0
    shutil.rmtree(ROOT / "_build" / "html", ignore_errors=True)  # no stale pages from earlier builds
    cmd = [sys.executable, "-m", "jupyter_book", "build", str(ROOT), "--all", "-W", "-n", "--keep-going"]
    jb = shutil.which("jupyter-book", path=str(Path(sys.executable).parent))
    if jb:
        cmd = [jb, "build", str(ROOT), "--all", "-W", "-n", "--keep-going"]
    status = subprocess.call(cmd, cwd=ROOT)
    print(f"book: built in {time.perf_counter() - t0:.0f} s (jupyter-book exit {status})")
    return status
