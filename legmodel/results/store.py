"""The results layer's file primitives: atomic writes, JSON with provenance, cached study files."""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["git_commit", "jsonable", "atomic", "cached_json", "write_json"]


def git_commit() -> str:
    """The checkout's commit, or "unknown" outside a git work tree."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"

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

def atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)

def cached_json(path: str | Path, key: str) -> dict | None:
    """A study's JSON file if it was computed for ``key``; None if it is missing, unreadable or
    for other inputs (the study then runs again and overwrites it, atomically)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and data.get("key") == key else None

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
