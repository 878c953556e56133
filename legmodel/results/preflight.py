"""An output folder checked before a run writes to it: it can be created and written, it is no file
and not under /proc or /sys, it has room for the run's files and the file-size limit lets them be
written; else one line naming the folder, before any solve (which a failed final write would waste).
"""

from __future__ import annotations

import os
import resource
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path

__all__ = ["check_out", "result_bytes", "LOG_BYTES", "FolderError"]

#: Room [bytes] for one configuration's solver logs: some twenty solves of up to ~100 kB each.
LOG_BYTES = 2 * 2**20
#: A result file's size [bytes] per stored time point and column (joint or actuator; measured ~60 B at
#: 61 points, taken twice) and beside the arrays (attributes, HDF5 structure and the checksums' chunk
#: index; measured ~85 kB).
_POINT_BYTES, _BASE_BYTES = 128, 160 * 2**10


class FolderError(ValueError):
    """An output folder the run cannot write into (``cli.main`` prints it as one line)."""


def result_bytes(specs: Sequence) -> list[int]:
    """A generous estimate of each specification's result file [bytes]: twice the measured size of
    the arrays (the time points of the tasks' collocation, eq. 19, by joints and actuators) plus the
    attributes."""
    out = []
    for s in specs:
        points = 2 * s.settings.segments * s.tasks.n_tasks + 1  # knots and Hermite-Simpson midpoints
        columns = 3 + len(s.config.names)
        out.append(_BASE_BYTES + points * columns * _POINT_BYTES)
    return out


def _mb(n: float) -> str:
    return f"{n / 2**20:.3g} MB"


def _writable(path: Path, option: str) -> None:
    """The folder exists (created if need be) and takes a file (a probe written and removed)."""
    if path.exists() and not path.is_dir():
        raise FolderError(f"{option} {path}: is a file, not a folder; name a folder (created if missing)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise FolderError(f"{option} {path}: cannot create the folder ({err.strerror or err})") from None
    try:
        fd, probe = tempfile.mkstemp(prefix=".probe-", suffix=".tmp", dir=path)
        try:
            os.write(fd, b"probe")
        finally:
            os.close(fd)
            os.unlink(probe)
    except OSError as err:
        raise FolderError(f"{option} {path}: cannot write in it ({err.strerror or err})") from None


def check_out(folder: str | Path, option: str, files: Sequence[int] = (), logs: int = 0) -> Path:
    """Refuse (``FolderError``, one line naming ``option`` and the folder) an output folder the run
    cannot write: see the module's docstring. ``files``: the estimated size [bytes] of each file the
    run writes (``result_bytes``), each needing room twice (written beside the old one, then
    renamed); ``logs``: room for its logs [bytes]."""
    path = Path(folder).absolute()
    if path.parts[1:2] in (("proc",), ("sys",)):
        raise FolderError(f"{option} {path}: /{path.parts[1]} is the kernel's, not a place for files; name "
                          "another folder")
    _writable(path, option)
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if files and limit != resource.RLIM_INFINITY and limit < max(files):
        raise FolderError(f"{option} {path}: the file-size limit (ulimit -f) is {limit // 1024} kB, below a "
                          f"result file's ~{max(files) // 1024} kB; raise it (ulimit -f unlimited)")
    need = 2 * sum(files) + logs
    free = shutil.disk_usage(path).free
    if need > free:
        raise FolderError(f"{option} {path}: {_mb(free)} free, the run needs about {_mb(need)} for its "
                          f"{len(files)} result file(s) and logs; free some room or name another folder")
    return path
