"""A results folder as one object: callers ask it for a configuration's file; ``summary.json`` is
derived data that it alone writes, under a lock, and rebuilds from the result files when it is
missing, damaged or behind them. A damaged result file is reported, set aside and treated as
missing; each such repair says so in one line on stderr.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
from collections.abc import Iterator
from pathlib import Path

import xarray as xr

from .dataset import read_result, summary_entry, write_dataset
from .integrity import DamagedResult
from .store import report, set_aside, write_json

__all__ = ["ResultsFolder"]


def _certify(data: dict) -> None:
    """Each entry's nesting pairs (as the contained configuration): those of the same problem."""
    from ..ocp.nesting import certificate

    by_problem: dict[str, dict] = {}
    for label, e in data.items():
        e["nesting"] = []
        if e.get("config") is not None:
            by_problem.setdefault(e.get("problem_key"), {})[label] = e
    for entries in by_problem.values():
        for pair in certificate(entries):
            data[pair["to"]]["nesting"].append(pair)

#: The fields of a summary entry that its readers use: an entry without one is damage.
ENTRY_FIELDS = ("configuration", "objective", "config", "problem_key", "converged", "status", "stages", "T_total",
                "E_total", "k", "n", "verification", "file", "nesting")


def _flaw(data: object, labels: list[str] | None) -> str | None:
    """What is wrong with a summary's JSON, if anything, in a few words; ``labels``: the result
    files it must name (None: any)."""
    if not isinstance(data, dict):
        return "is JSON but not an object"
    for label, e in data.items():
        if not isinstance(e, dict):
            return f"has an entry {label} that is not an object"
        if missing := [f for f in ENTRY_FIELDS if f not in e]:
            return f"has an entry {label} without {missing[0]}" + (f" (and {len(missing) - 1} more fields)"
                                                                   if len(missing) > 1 else "")
    if labels is None:
        return None
    if lacking := [label for label in labels if label not in data]:
        return f"lacks configuration {', '.join(lacking)}"
    if extra := sorted(set(data) - set(labels)):
        return f"names configuration {', '.join(extra)}, which has no result file"
    return None

class ResultsFolder:
    """A folder of result files (``config-LABEL.nc``), its logs and its derived ``summary.json``."""

    SUMMARY = "summary.json"

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def __repr__(self) -> str:
        return f"ResultsFolder({str(self.path)!r})"

    def file(self, config: object) -> Path:
        """The result file of a configuration (a number, name, label or ``Configuration``)."""
        from ..model.configurations import ConfigurationError, configuration

        try:
            label = configuration(config).label  # "single-bi" and 2 name the same file
        except (ConfigurationError, TypeError):
            label = str(config)  # a configuration of your own, by its label
        return self.path / f"config-{label}.nc"

    @property
    def logs(self) -> Path:
        return self.path / "logs"

    def exists(self, config: object) -> bool:
        return self.file(config).exists()

    def checked(self, config: object) -> xr.Dataset | None:
        """The configuration's result (``read_result``), or None when there is none or it is damaged:
        a damaged file is reported in one line and set aside as ``NAME.damaged-TIMESTAMP``."""
        path = self.file(config)
        try:
            inode = path.stat().st_ino
            return read_result(path)
        except FileNotFoundError:
            return None
        except DamagedResult as e:
            self._set_aside(e, inode)
            return None

    def _set_aside(self, damage: DamagedResult, inode: int | None = None) -> None:
        new = set_aside(damage.path, inode)
        if new is not None:
            label = damage.path.name[len("config-"):-len(".nc")]
            report(f"{damage}: set aside as {new.name}; it counts as missing (a run of configuration {label} "
                   f"solves it again)")

    def read(self, config: object) -> xr.Dataset:
        """The configuration's result; FileNotFoundError when there is none (or it was damaged)."""
        ds = self.checked(config)
        if ds is None:
            raise FileNotFoundError(f"no result for configuration {config} in {self.path} ({self.file(config).name})")
        return ds

    def write(self, ds: xr.Dataset) -> Path:
        """Atomically; an unconverged result never replaces a converged one (``write_dataset``)."""
        return write_dataset(ds, self.file(ds.attrs["configuration"]))

    def labels(self) -> list[str]:
        """Configurations with a result file here."""
        names = (p.name[len("config-"):-len(".nc")] for p in self.path.glob("config-*.nc"))
        return sorted((n for n in names if not n.endswith(".unconverged")), key=lambda n: (not n.isdigit(), n.zfill(4)))

    @contextlib.contextmanager
    def _locked(self) -> Iterator[None]:
        self.path.mkdir(parents=True, exist_ok=True)
        with open(self.path / ".summary.lock", "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # two runs into one folder never lose an entry
            try:
                yield
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def _entry(self, config: object) -> dict | None:
        """The summary entry of a configuration's file; None when it has none or it is damaged."""
        ds = self.checked(config)
        if ds is None:
            return None
        try:
            return {**summary_entry(ds), "file": self.file(config).name}
        except (KeyError, IndexError, TypeError, ValueError) as e:  # a field of the wrong shape
            self._set_aside(DamagedResult(self.file(config), f"no summary entry: {type(e).__name__} {e}"))
            return None

    def _rebuilt(self) -> dict:
        data = {label: e for label in self.labels() if (e := self._entry(label)) is not None}
        _certify(data)
        return data

    def _stored(self, complete: bool) -> dict | None:
        """summary.json as it is when sound (and, if ``complete``, naming every result file and
        no other); else None, said in one line unless the file is simply not there."""
        path = self.path / self.SUMMARY
        try:
            data = json.loads(path.read_text())
            flaw = _flaw(data, self.labels() if complete else None)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as e:  # not text, not JSON
            flaw = f"is not JSON ({type(e).__name__})"
        if flaw is None:
            return data
        report(f"{path} {flaw}: rebuilt from the result files")
        return None

    def summary(self) -> dict:
        """Every configuration's summary entry, keyed by label; rebuilt from the files when the
        summary is missing, damaged or disagrees with them."""
        data = self._stored(complete=True)
        if data is not None:
            return data
        with self._locked():
            data = self._rebuilt()
            write_json(data, self.path / self.SUMMARY)
        return data

    def update_summary(self, configs: list) -> dict:
        """Refresh the entries of ``configs`` from their files (the one writer of ``summary.json``)."""
        with self._locked():
            data = self._stored(complete=False)
            data = self._rebuilt() if data is None else data
            for c in configs:
                label = self.file(c).name[len("config-"):-len(".nc")]
                entry = self._entry(c)
                if entry is None:
                    data.pop(label, None)
                else:
                    data[label] = entry
            _certify(data)
            write_json(data, self.path / self.SUMMARY)
        return data

    def certificate(self) -> list[dict]:
        """The nesting certificate of the folder's results (``nesting.certificate``)."""
        return [p for e in self.summary().values() for p in e.get("nesting", [])]
