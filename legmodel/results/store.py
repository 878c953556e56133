"""The results layer's file primitives: atomic writes (and the temporary files a killed writer
leaves), JSON with provenance, cached study files, damaged files set aside."""

from __future__ import annotations

import json
import os
import re
import secrets
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

__all__ = ["STALE_AFTER_S", "git_commit", "machine", "run_entry", "jsonable", "atomic", "cached_json", "write_json",
           "remove_stale_temps", "report", "set_aside"]


def git_commit() -> str:
    """The checkout's commit, or "unknown" outside a git work tree."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine() -> dict:
    """What a run ran on: the processor, its cores and the Python (for an archive's provenance)."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu)
    except OSError:
        pass
    return {"cpu": cpu, "cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
            "python": platform.python_version(), "system": platform.system()}


def run_entry(wall_s: float, argv: list[str], commit: str | None = None) -> dict:
    """One run of an archive's provenance (the search's and the bias test's ``runs``): its wall time
    [s], command, the commit it ran (``commit``, else the checkout's now), when it wrote, the machine."""
    return {"wall_s": wall_s, "command": list(argv), "git_commit": commit or git_commit(),
            "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "machine": machine()}


def jsonable(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj

def report(line: str) -> None:
    """One line on stderr: how the results layer says it repaired something (never silently)."""
    print(line, file=sys.stderr, flush=True)

def _host() -> str:
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname()) or "host"

def atomic(path: Path, write) -> None:
    """``write(tmp)`` then ``tmp`` renamed to ``path``: readers see the old file or the new one.

    The temporary file is named for its writer (``.NAME.HOST_PID_TOKEN.tmp``) so that a later run
    can tell one a killed run left behind (``remove_stale_temps``) from one still being written, and
    is created as any new file is (mode 0666 less the umask), not 0600 as ``mkstemp`` would.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        tmp = path.parent / f".{path.name}.{_host()}_{os.getpid()}_{secrets.token_hex(4)}.tmp"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            break
        except FileExistsError:
            continue
    try:
        write(str(tmp))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)

#: A temporary file untouched this long [s] is a dead writer's, whoever wrote it (a write takes < 1 s).
STALE_AFTER_S = 600.0
_TEMP = re.compile(r"\.(?P<host>[A-Za-z0-9-]+)_(?P<pid>\d+)_[0-9a-f]+\.tmp$")

def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's process
    return True

def remove_stale_temps(folder: str | Path) -> list[Path]:
    """Remove the temporary files (``.*.tmp``) that runs killed during a write left in ``folder``:
    those whose writer (a process of this host) has ended, and any untouched for ``STALE_AFTER_S``.
    A live writer's file is kept, so two runs into one folder never remove each other's. One line
    per file removed; returns them."""
    removed = []
    for tmp in sorted(Path(folder).glob(".*.tmp")):
        try:
            age = time.time() - tmp.stat().st_mtime
        except OSError:
            continue
        m = _TEMP.search(tmp.name)
        # and a minute old: a container sharing this host's name but not its processes may be writing it
        dead = m is not None and m["host"] == _host() and not _alive(int(m["pid"])) and age > 60
        if not (dead or age > STALE_AFTER_S):
            continue
        try:
            tmp.unlink()
        except OSError:
            continue
        why = f"its writer, process {m['pid']}, has ended" if dead else f"untouched for {age / 60:.0f} min"
        report(f"removed a temporary file left by an interrupted write: {tmp} ({why})")
        removed.append(tmp)
    return removed

def set_aside(path: Path, inode: int | None = None, why: str = "damaged") -> Path | None:
    """Rename a damaged file to ``NAME.damaged-TIMESTAMP`` beside it (``why``: another word, e.g. a
    file of another plan ``replaced``; kept, never deleted); None when it is gone already or was
    replaced since it was read (``inode`` then differs)."""
    stamp = time.strftime("%Y%m%dT%H%M%S")
    new, n = path.with_name(f"{path.name}.{why}-{stamp}"), 1
    while new.exists():
        new, n = path.with_name(f"{path.name}.{why}-{stamp}-{n}"), n + 1
    try:
        if inode is not None and os.stat(path).st_ino != inode:
            return None
        os.rename(path, new)
    except FileNotFoundError:
        return None
    return new

def cached_json(path: str | Path, key: str) -> dict | None:
    """A study's JSON file if it was computed for ``key``; None if it is missing, damaged (said in
    one line) or for other inputs (the study then runs again and overwrites it, atomically)."""
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as e:
        report(f"damaged study file {path} ({type(e).__name__}): computed again")
        return None
    if not isinstance(data, dict):
        report(f"damaged study file {path} (JSON but not an object): computed again")
        return None
    return data if data.get("key") == key else None

def write_json(obj: object, path: str | Path) -> None:
    """Atomic JSON write; a file that already holds this text is left alone (its modification time
    tells the book's notebook cache whether its inputs changed)."""
    text = json.dumps(jsonable(obj), indent=2)
    path = Path(path)
    try:
        if path.read_text() == text:
            return
    except (OSError, UnicodeDecodeError):
        pass
    atomic(path, lambda tmp: Path(tmp).write_text(text))
