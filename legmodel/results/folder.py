"""A results folder as one object: callers ask it for a configuration's file; ``summary.json`` is
derived data that it alone writes, under a lock, and rebuilds from the result files when it is
missing or unreadable.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
from collections.abc import Iterator
from pathlib import Path

import xarray as xr

from .dataset import read_result, summary_entry, write_dataset
from .store import write_json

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

    def read(self, config: object) -> xr.Dataset:
        path = self.file(config)
        if not path.exists():
            raise FileNotFoundError(f"no result for configuration {config} in {self.path} ({path.name})")
        return read_result(path)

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

    def _rebuilt(self) -> dict:
        data = {label: {**summary_entry(self.read(label)), "file": self.file(label).name} for label in self.labels()}
        _certify(data)
        return data

    def summary(self) -> dict:
        """Every configuration's summary entry, keyed by label; rebuilt from the files when the
        summary is missing, unreadable or lags behind them."""
        path = self.path / self.SUMMARY
        try:
            data = json.loads(path.read_text())
            if set(self.labels()) <= set(data):
                return data
        except (OSError, ValueError):
            pass
        with self._locked():
            data = self._rebuilt()
            write_json(data, path)
        return data

    def update_summary(self, configs: list) -> dict:
        """Refresh the entries of ``configs`` from their files (the one writer of ``summary.json``)."""
        path = self.path / self.SUMMARY
        with self._locked():
            try:
                data = json.loads(path.read_text())
            except (OSError, ValueError):
                data = self._rebuilt()
            for c in configs:
                if self.exists(c):
                    label = self.file(c).name[len("config-"):-len(".nc")]
                    data[label] = {**summary_entry(self.read(c)), "file": self.file(c).name}
            _certify(data)
            write_json(data, path)
        return data

    def certificate(self) -> list[dict]:
        """The nesting certificate of the folder's results (``nesting.certificate``)."""
        return [p for e in self.summary().values() for p in e.get("nesting", [])]
