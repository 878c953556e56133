"""Reading the package's small JSON inputs (task and configuration files) with errors that name the file."""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["read_json"]


def read_json(path: str | Path, what: str, error: type[Exception]) -> object:
    """The parsed content of ``path``; ``error`` (one line, naming the file) if missing or not JSON."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{what} file {path} does not exist")
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise error(f"{what} file {path}: not valid JSON ({err})") from None
