"""The NLP's small SX Functions compiled to C once, and loaded from a disk cache.

Why: CasADi's virtual machine spent about a fifth of every IPOPT solve evaluating the pieces of
``nlp.py`` and their derivatives. Compiled by gcc, the same code evaluates about 4x faster
(measured on config 4's segment Hessian, mapped over 1000 instances: 70 us per instance in the
virtual machine, 18 us at ``-O0``, 14 us at ``-O1``, which costs three times as long to compile).
It gives the same numbers bit for bit, because nothing is reordered: no optimisation and no fused
multiply-adds (``-ffp-contract=off``), so every operation is rounded as the virtual machine rounds
it. A piece depends on the configuration, the stage and the parameters, not on the mesh or the
tasks, so a few hundred libraries serve a whole book. They are keyed by a hash of their C source,
the flags, the compiler and the machine.

The cache is ``$LEGMODEL_COMPILED`` (the Makefile points it into the clone's ``cache/``), else
``~/.cache/legmodel/compiled``. ``LEGMODEL_COMPILED=off`` evaluates in the virtual machine, as
does a machine without a working C compiler (with one warning).
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

__all__ = ["FLAGS", "WARNING", "cache_dir", "compile_all", "enabled", "reset"]

#: gcc's flags: every floating-point operation as written (see the module's docstring)
FLAGS = ("-O0", "-ffp-contract=off", "-shared", "-fPIC")
#: how the fallback's warning begins (the tests filter on it)
WARNING = "legmodel: evaluating the NLP in CasADi's virtual machine"
_OFF = ("0", "off", "no", "false")
_failed: list[str] = []  # a compiler that failed once is not tried again in this process


def enabled() -> bool:
    """Whether Functions are compiled: not switched off, and no failure in this process yet."""
    return os.environ.get("LEGMODEL_COMPILED", "").strip().lower() not in _OFF and not _failed


def reset() -> None:
    """Forget an earlier failure in this process (try the compiler again)."""
    _failed.clear()


def cache_dir() -> Path:
    """Where compiled libraries are kept (created on demand)."""
    given = os.environ.get("LEGMODEL_COMPILED", "").strip()
    if given:
        return Path(given).expanduser().resolve()  # papermill changes the working folder
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "legmodel" / "compiled"


def _compiler() -> str | None:
    return shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")


@functools.lru_cache
def _identity(cc: str) -> str:
    """The compiler's version line and the machine: both belong to the cache key."""
    try:
        line = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        line = cc
    return f"{line} {platform.machine()}"


def _source(fn: ca.Function) -> str:
    gen = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
    gen.add(fn)
    return gen.dump()


def compile_all(functions: list[ca.Function]) -> list[ca.Function]:
    """The same Functions, compiled (gcc runs in parallel, on at most the cores there are, for the
    ones not cached yet).

    Returns the originals, with one warning, when there is no compiler or it fails: the numbers are
    the same either way, only slower.
    """
    if not enabled() or not functions:
        return list(functions)
    cc = _compiler()
    if cc is None:
        return _give_up("no C compiler found (set CC)", functions)
    try:
        folder = cache_dir()
        folder.mkdir(parents=True, exist_ok=True)
        libs, sources = [], {}
        for fn in functions:
            source = _source(fn)
            key = hashlib.sha256("\n".join([ca.__version__, _identity(cc), *FLAGS, source]).encode()).hexdigest()
            lib = folder / f"{fn.name()}-{key[:24]}.so"
            libs.append(lib)
            if not lib.exists():
                sources[lib] = source
        failure = _build(cc, sources, folder)
        if failure:
            return _give_up(failure, functions)
        return [_load(fn, lib, cc, folder) for fn, lib in zip(functions, libs, strict=True)]
    except (OSError, RuntimeError) as exc:  # an unwritable cache, a library that does not load twice
        return _give_up(str(exc).splitlines()[0][:300], functions)


def _build(cc: str, sources: dict[Path, str], folder: Path) -> str | None:
    """Compile ``sources`` (library -> C source) into the cache; the first failure, or None. Every
    compiler started is waited for and its temporary files removed, whatever happens."""
    pending, running, failures = list(sources.items()), [], []
    width = max(1, os.cpu_count() or 1)
    try:
        while pending or running:
            while pending and len(running) < width:
                lib, source = pending.pop(0)
                running.append((lib, *_start(cc, source, folder)))
            lib, proc, c_file, tmp_lib = running[0]
            _, err = proc.communicate()
            running.pop(0)
            Path(c_file).unlink(missing_ok=True)
            if proc.returncode == 0:
                os.replace(tmp_lib, lib)  # atomic: another process never loads half a library
            else:
                Path(tmp_lib).unlink(missing_ok=True)
                failures.append(f"{cc} failed on {lib.name}: {err.decode(errors='replace').strip()[:300]}")
    finally:
        for _, proc, c_file, tmp_lib in running:  # left only by an interruption or an error
            proc.kill()
            proc.wait()
            Path(c_file).unlink(missing_ok=True)
            Path(tmp_lib).unlink(missing_ok=True)
    return failures[0] if failures else None


def _start(cc: str, source: str, folder: Path) -> tuple[subprocess.Popen, str, str]:
    fd, c_file = tempfile.mkstemp(prefix="legmodel-", suffix=".c", dir=folder)
    with os.fdopen(fd, "w") as out:
        out.write(source)
    tmp_lib = c_file[:-2] + ".so.tmp"
    try:
        proc = subprocess.Popen([cc, *FLAGS, c_file, "-o", tmp_lib, "-lm"], stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE)
    except OSError:
        Path(c_file).unlink(missing_ok=True)
        raise
    return proc, c_file, tmp_lib


def _load(fn: ca.Function, lib: Path, cc: str, folder: Path) -> ca.Function:
    """The library as a Function; one that does not load (truncated, or built elsewhere) is built again once."""
    try:
        return ca.external(fn.name(), str(lib))
    except RuntimeError:
        lib.unlink(missing_ok=True)
        failure = _build(cc, {lib: _source(fn)}, folder)
        if failure:
            raise RuntimeError(failure) from None
        return ca.external(fn.name(), str(lib))


def _give_up(reason: str, functions: list[ca.Function]) -> list[ca.Function]:
    _failed.append(reason)
    warnings.warn(f"{WARNING} ({reason}); the results are the same, only slower", RuntimeWarning, stacklevel=3)
    return list(functions)
