"""The book's notebooks: which there are, their parameters checked before any work, their
execution with papermill, kept where their inputs are unchanged, and their parameters folded."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path

from .params import ROOT, defaults, results_dir, specs
from .registry import REGISTRY

__all__ = ["NOTEBOOKS", "STANDALONE", "EXTRA", "GENERATED", "KERNEL_STARTS", "absolute_paths", "chapter_parameters",
           "check_parameters", "execute", "inputs_key"]

GENERATED = ROOT / "book" / "generated"
#: Tries at starting a notebook's kernel. jupyter_client picks free TCP ports before the kernel binds
#: them, so two kernels started at once (the build runs two notebooks side by side) can draw the
#: same port; the loser dies before it replies (measured once in a paper-size build here).
KERNEL_STARTS = 3
_DIED = "Kernel died before replying to kernel_info"


def _chapters(toc: Path = ROOT / "_toc.yml") -> tuple[str, ...]:
    """The executed chapters in the book's order: the ``book/generated/NAME`` files of ``_toc.yml``
    (so that a new chapter is one line there); none outside a clone."""
    try:
        text = toc.read_text()
    except OSError:
        return ()
    return tuple(re.findall(r"^\s*-?\s*file:\s*book/generated/([\w-]+)\s*$", text, flags=re.MULTILINE))


NOTEBOOKS = _chapters()
#: Notebooks that stand alone: no run of the leg, only their own parameters (and ``quick``).
STANDALONE = {"pendulum": {"amplitude": 0.3, "swing_time": 0.5, "pendulum_segments": 30}}
#: Parameters of some notebooks only, with their defaults, besides those of the studies they show.
EXTRA = {"explore": {"sweep_segments": None, "live": False}}
#: The types each parameter accepts.
KINDS = {"configs": list, "tasks": str, "segments": int, "t_max": (int, float), "w_time": (int, float),
         "w_zmp": (int, float), "w_delta_ma": (int, float), "results": str, "quick": bool, "overrides": dict,
         "sweep_segments": (int, type(None)), "amplitude": (int, float), "swing_time": (int, float),
         "pendulum_segments": int, "live": bool}


def _is_path(text: object) -> bool:
    """A file named as a path (``my.json``, ``dir/tasks``), not a packaged sequence's name (``"short"``,
    which ``load_tasks`` reads first)."""
    from ..model.tasks import packaged

    return (isinstance(text, str) and bool(text) and not packaged(text)
            and (text.endswith(".json") or "/" in text or Path(text).is_file()))


def absolute_paths(params: dict, base: Path | None = None) -> dict:
    """``params`` with every path (the ``results`` folder, a task file, configuration files) made
    absolute from ``base`` (default: the working directory): a notebook runs in ``notebooks/``,
    where a relative path would name another file, and write into the clone."""
    base = Path.cwd() if base is None else Path(base)
    out = dict(params)
    if isinstance(out.get("results"), str):
        out["results"] = str(base / Path(out["results"]).expanduser())
    if _is_path(out.get("tasks")):
        out["tasks"] = str(base / Path(out["tasks"]).expanduser())
    if isinstance(out.get("configs"), list):
        out["configs"] = [str(base / Path(c).expanduser()) if isinstance(c, str) and c.endswith(".json") else c
                          for c in out["configs"]]
    return out


def chapter_parameters(name: str, quick: bool = False) -> dict:
    """A notebook's parameters with their defaults: the book's, its own (``EXTRA``) and those of
    the registered studies it shows (``Study.parameters``)."""
    if name in STANDALONE:
        return {"quick": quick, **STANDALONE[name]}
    own = {k: default for s in REGISTRY if s.notebook == name for k, (default, _) in s.parameters.items()}
    return {**defaults(quick), **EXTRA.get(name, {}), **own}


def check_parameters(name: str, params: dict, quick: bool = False) -> dict:
    """The notebook's parameters merged over the defaults, refused before any work (one line naming
    the culprit and the valid choices) when a name is unknown, a type is wrong or a value is invalid."""
    from ..model.params import ParameterError

    if name not in NOTEBOOKS:
        raise ParameterError(f"unknown notebook {name!r}; choose from {', '.join(NOTEBOOKS)}")
    base = chapter_parameters(name, quick)
    unknown = sorted(set(params) - set(base))
    if unknown:
        raise ParameterError(f"notebook {name}: unknown parameter(s) {', '.join(unknown)}; "
                             f"valid parameters are {', '.join(base)}")
    kinds = {**KINDS, **{k: kind for s in REGISTRY for k, (_, kind) in s.parameters.items()}}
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

    Relative paths among the parameters are read from the working directory (``absolute_paths``).
    ``reuse``: keep an executed notebook whose inputs (``inputs_key``) are those of this run, so
    that a rebuild with nothing changed executes nothing.
    """
    import papermill

    merged = check_parameters(name, absolute_paths(params or {}), quick)
    out_dir.mkdir(parents=True, exist_ok=True)
    out = out_dir / f"{name}.ipynb"
    key = inputs_key(name, merged)
    if reuse and _stored_key(out) == key:
        return out
    for attempt in range(1, KERNEL_STARTS + 1):
        try:
            papermill.execute_notebook(str(ROOT / "notebooks" / f"{name}.ipynb"), str(out), parameters=merged,
                                       kernel_name="python3", cwd=str(ROOT / "notebooks"), progress_bar=False)
            break
        except RuntimeError as err:
            if _DIED not in str(err) or attempt == KERNEL_STARTS:
                raise
            print(f"book: {name}: its kernel died while starting (try {attempt} of {KERNEL_STARTS}: a port "
                  "taken by another kernel starting at the same time); starting it again")
            time.sleep(attempt)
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
    except (OSError, ValueError, AttributeError):  # damaged, or JSON of another shape: executed again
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
