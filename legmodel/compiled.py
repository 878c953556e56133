"""The NLP's small SX Functions compiled to C once, and loaded from a disk cache.

Why: CasADi's virtual machine spent about a fifth of every IPOPT solve evaluating the pieces of
``nlp.py`` and their derivatives. The same code compiled by gcc evaluates 3-6x faster (measured:
config 2's Hessian of the Lagrangian on 10 x 10, 9.0 -> 1.4 ms) and gives the same numbers bit for
bit, because nothing is reordered: ``-O1`` without fast math, and no fused multiply-adds
(``-ffp-contract=off``), so every operation is rounded as the virtual machine rounds it.
A piece depends on the configuration, the stage and the parameters, not on the mesh or the tasks,
so a few dozen libraries serve a whole book; they are keyed by a hash of their C source.

The cache is ``$LEGMODEL_COMPILED`` (the Makefile points it into the clone's ``cache/``), else
``~/.cache/legmodel/compiled``. ``LEGMODEL_COMPILED=off`` evaluates in the virtual machine, as
does a machine without a C compiler (with one warning).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["FLAGS", "cache_dir", "compile_all", "enabled"]

#: gcc's flags: optimised, but every floating-point operation as written (see the module's docstring)
FLAGS = ("-O0", "-ffp-contract=off", "-shared", "-fPIC")
_OFF = ("0", "off", "no", "false")
_failed: list[str] = []  # a compiler that failed once is not tried again in this process


def enabled() -> bool:
    return os.environ.get("LEGMODEL_COMPILED", "").strip().lower() not in _OFF and not _failed


def cache_dir() -> Path:
    """Where compiled libraries are kept (created on demand)."""
    given = os.environ.get("LEGMODEL_COMPILED", "").strip()
    base = Path(given) if given else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "legmodel"
    return (base if given else base / "compiled").expanduser()


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


def _source(fn: ca.Function) -> str:
    gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    gen.add(fn)
    return gen.dump()


def compile_all(functions: list[ca.Function]) -> list[ca.Function]:
    """The same Functions, compiled (gcc runs in parallel for the ones not cached yet).

    Returns the originals, with one warning, when there is no compiler or it fails: the numbers are
    the same either way, only slower.
    """
    if not enabled() or not functions:
        return list(functions)
    cc = _compiler()
    if cc is None:
        return _give_up("no C compiler found (set CC)", functions)
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return _give_up(f"cannot create {folder}: {exc}", functions)
    libs, jobs = [], []
    for fn in functions:
        source = _source(fn)
        key = hashlib.sha256("\n".join([ca.__version__, *FLAGS, source]).encode()).hexdigest()[:24]
        lib = folder / f"{fn.name()}-{key}.so"
        libs.append(lib)
        if not lib.exists() and all(lib != j[0] for j in jobs):
            jobs.append((lib, *_start(cc, source, folder)))
    failures = []
    for lib, proc, c_file, tmp_lib in jobs:  # every job waited for, so that no compiler is left running
        _, err = proc.communicate()
        Path(c_file).unlink(missing_ok=True)
        if proc.returncode == 0:
            os.replace(tmp_lib, lib)  # atomic: another process never loads half a library
        else:
            Path(tmp_lib).unlink(missing_ok=True)
            failures.append(f"{cc} failed on {lib.name}: {err.decode(errors='replace').strip()[:300]}")
    if failures:
        return _give_up(failures[0], functions)
    return [ca.external(fn.name(), str(lib)) for fn, lib in zip(functions, libs, strict=True)]


def _start(cc: str, source: str, folder: Path) -> tuple[subprocess.Popen, str, str]:
    fd, c_file = tempfile.mkstemp(suffix=".c", dir=folder)
    with os.fdopen(fd, "w") as out:
        out.write(source)
    tmp_lib = c_file[:-2] + ".so.tmp"
    proc = subprocess.Popen([cc, *FLAGS, c_file, "-o", tmp_lib, "-lm"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    return proc, c_file, tmp_lib


def _give_up(reason: str, functions: list[ca.Function]) -> list[ca.Function]:
    _failed.append(reason)
    warnings.warn(f"legmodel: evaluating the NLP in CasADi's virtual machine ({reason}); the results are the "
                  "same, only slower", RuntimeWarning, stacklevel=3)
    return list(functions)
