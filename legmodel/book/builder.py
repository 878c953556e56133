"""Building the book: offline assets, cached solves, papermill execution, Jupyter Book.

``python -m legmodel book [--quick]`` does all of it; ``python -m legmodel notebook NAME -p k v``
reruns one notebook with other parameters.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

from ..runtime.lifeline import owned_by_run
from ..runtime.progress import account, clock, phase, ticker
from .assets import source_archive, vendor
from .notebooks import GENERATED, NOTEBOOKS, execute
from .params import ROOT, defaults
from .scheduler import compute, planned_jobs

__all__ = ["build", "findings"]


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
    last = _last_build(times)
    plan = planned_jobs(params)
    print(f"book: {'quick' if quick else 'full'} build in three parts: the solves (about "
          f"{sum(plan.values()) - plan['notebooks']} jobs, fewer where results are cached), {len(NOTEBOOKS)} "
          "notebooks, the HTML"
          + (f"; the last build that solved everything took {clock(last['total_s'])} "
             f"(solves {clock(last['solves_s'])})" if last else ""))
    with account(plan, (last or {}).get("steps")) as acc:
        folder = compute(params, jobs, with_variants=True)
        solves_s = time.perf_counter() - t0
        findings(folder, params)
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
        status = subprocess.call(cmd, cwd=ROOT, preexec_fn=owned_by_run)  # ends with the build
        steps = acc.record()
    total = time.perf_counter() - t0
    print(f"book: built in {clock(total)} (jupyter-book exit {status})")
    if status == 0 and any(steps[s]["jobs"] for s in steps if s not in ("notebooks", "html")):
        write_json({"total_s": total, "solves_s": solves_s, "quick": quick, "steps": steps}, times)
    return status


def findings(folder: Path, params: dict, note: Path = GENERATED / "findings.md") -> str:
    """The first page's findings box (``report.findings``) from the build's results, written to
    ``note`` (included by the intro) where it changed. Returns the text."""
    from ..report.findings import claims, findings_markdown
    from ..results import ResultsFolder
    from ..search.basins import starts_table
    from ..studies import bias

    results = ResultsFolder(folder)
    labels = [str(c) for c in params["configs"]]
    summary = {c: results.summary()[c] for c in labels}
    starts = starts_table({c: results.read(int(c)).attrs["starts"] for c in labels})
    text = findings_markdown(claims(summary, starts, params["quick"], bias.shipped()), summary, params["quick"])
    note.parent.mkdir(parents=True, exist_ok=True)
    if not note.exists() or note.read_text() != text:
        note.write_text(text)
    return text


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


def _last_build(path: Path) -> dict | None:
    """The times of the last full build, which only pace the progress lines: a damaged file counts as
    none (said in one line; the build writes it anew)."""
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as err:
        print(f"book: {path} is damaged ({type(err).__name__}); the progress lines go unpaced", file=sys.stderr)
        return None
    if (isinstance(data, dict) and all(isinstance(data.get(k), int | float) for k in ("total_s", "solves_s"))
            and isinstance(data.get("steps", {}), dict)):
        return data
    print(f"book: {path} is not a build's times; the progress lines go unpaced", file=sys.stderr)
    return None
