"""Result files: one xarray Dataset per configuration and a summary. The only module that writes.

A dataset holds every collocation point (knots and midpoints, in time order) of the final
stage, the design, the verification figures, the whole run specification and the provenance.
Writes are atomic (a temporary file renamed into place) and a failed solve never replaces a
converged result. A results folder (``ResultsFolder``) is one object: callers ask it for a
configuration's file; ``summary.json`` is derived data that it alone writes, under a lock, and
rebuilds from the result files when it is missing or unreadable.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import xarray as xr

from .leg import JOINTS
from .pipeline import PipelineResult
from .spec import digest
from .system import ActuatedSystem

__all__ = ["to_dataset", "write_dataset", "read_result", "result_attrs", "summary_entry", "write_json", "cached_json",
           "git_commit", "guess_from_dataset", "ResultsFolder", "spec_of", "muscles", "elongation"]


def git_commit() -> str:
    """The checkout's commit, or "unknown" outside a git work tree."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _jsonable(obj: object) -> object:
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def to_dataset(result: PipelineResult, verification: dict, spec) -> xr.Dataset:
    """The final stage of a pipeline as a Dataset (names as in the reproduce command's docs)."""
    from . import __version__

    problem, sol = result.problem, result.final.solution
    sys_ = problem.system
    if not isinstance(sys_, ActuatedSystem):
        raise ValueError("a result holds an actuated stage")
    pts = problem.points(sol)
    n = pts["t"].size
    gamma = np.zeros(0) if sol.gamma is None else sol.gamma
    names = [a.name for a in sys_.actuators]
    k, nn = sys_.full_design(gamma)
    tau = np.array(sys_.torques.map(n)(pts["s"], gamma)).reshape(3, n, len(names))  # columns: point-major
    power = np.array(sys_.power.map(n)(pts["s"], pts["v"], pts["u"], gamma))
    x_zmp = np.array(problem.path.zmp.map(n)(pts["s"], pts["v"], pts["a"], gamma)).ravel()
    com = np.array(sys_.leg.com.map(n)(pts["s"][:3]))
    stages = [{"stage": s.stage, "segments": s.segments, "build_s": s.build_s, "status": s.status,
               "converged": s.success, "iterations": s.iterations,
               "wall_s": s.wall_s, "objective": s.objective, "inf_pr": s.infeasibility,
               "inf_du": s.dual_infeasibility, "held": list(s.held), "held_gradient": s.held_gradient}
              for s in result.stages]
    ds = xr.Dataset(
        {
            "q": (("time", "joint"), pts["s"][:3].T, {"units": "rad", "long_name": "joint angle"}),
            "qd": (("time", "joint"), pts["v"][:3].T, {"units": "rad/s", "long_name": "joint rate"}),
            "p": (("time", "actuator"), pts["s"][3:].T, {"units": "rad (SEA) or m (MA)", "long_name": "pretension"}),
            "pd": (("time", "actuator"), pts["v"][3:].T, {"units": "rad/s (SEA) or m/s (MA)"}),
            "qdd": (("time", "joint"), pts["a"][:3].T, {"units": "rad/s^2", "long_name": "joint acceleration"}),
            "pdd": (("time", "actuator"), pts["a"][3:].T, {"units": "rad/s^2 (SEA) or m/s^2 (MA)"}),
            "u": (("time", "actuator"), pts["u"].T, {"units": "N m", "long_name": "motor torque"}),
            "power": (("time", "actuator"), power.T, {"units": "W", "long_name": "electrical power, eq. (32)"}),
            "tau": (("time", "actuator", "joint"), np.transpose(tau, (1, 2, 0)),
                    {"units": "N m", "long_name": "joint torque of each actuator, eq. (12)"}),
            "x_zmp": ("time", x_zmp, {"units": "m", "long_name": "zero-moment point"}),
            "x_com": ("time", com[0], {"units": "m", "long_name": "centre of mass x"}),
            "y_com": ("time", com[1], {"units": "m", "long_name": "centre of mass y"}),
            "task": ("time", pts["task"].astype(np.int32)),
            "knot": ("time", pts["knot"].astype(np.int8)),
            "k": ("actuator", k, {"units": "N m/rad (SEA) or N/m (MA)"}),
            "n": ("actuator", nn, {"units": "- (SEA) or rad/m (MA)"}),
            "r": (("actuator", "joint"), np.array(sys_.radius(gamma)), {"units": "m (MA), - (SEA)"}),
            "T_task": ("task_index", sol.T, {"units": "s"}),
        },
        coords={"time": ("time", pts["t"], {"units": "s"}), "joint": list(JOINTS), "actuator": names,
                "task_index": np.arange(sol.T.size)},
    )
    status = result.final.status
    whole = spec.to_dict()
    ds.attrs.update({
        "configuration": result.config,
        "configuration_name": problem.config.name,
        "converged": int(result.converged),
        "status": status,
        "stages": json.dumps(_jsonable(stages)),
        "verification": json.dumps(_jsonable(verification)),
        "spec": json.dumps(_jsonable(whole)),
        "cache_key": spec.key(),
        # the parts readers most often want, also on their own
        "weights": json.dumps(_jsonable(whole["weights"])),
        "settings": json.dumps(_jsonable(whole["settings"])),
        "tasks": json.dumps(_jsonable(whole["tasks"])),
        "starts": json.dumps(_jsonable(result.starts)),
        "wall_s": result.wall_s,
        "package_version": __version__,
        "git_commit": git_commit(),
    })
    return ds


def _atomic(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically; an unconverged result never replaces a converged one.

    Returns the path actually written: ``config-N.nc``, or ``config-N.unconverged.nc`` when the
    new result did not converge and a converged one is already in place.
    """
    path = Path(path)
    if not ds.attrs.get("converged") and path.exists():
        try:
            with xr.open_dataset(path, engine="h5netcdf") as old:
                good = bool(old.attrs.get("converged"))
        except (OSError, ValueError):
            good = False
        if good:
            path = path.with_suffix(".unconverged.nc")
    _atomic(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
    return path


def read_result(path: str | Path) -> xr.Dataset:
    """A result file, loaded into memory, with its JSON attributes decoded under ``.attrs``."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = ds.load()
    for key in ("stages", "verification", "weights", "settings", "tasks", "starts", "spec"):
        if isinstance(ds.attrs.get(key), str):
            ds.attrs[key] = json.loads(ds.attrs[key])
    return ds


def result_attrs(path: str | Path) -> dict:
    """A result file's attributes as stored (JSON ones still text), without loading its arrays:
    enough to decide whether a cached result can stand."""
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return dict(ds.attrs)


def spec_of(ds: xr.Dataset):
    """The run specification a result file was computed from."""
    from .spec import RunSpec

    if "spec" not in ds.attrs:
        raise ValueError("this result file has no run specification (written before legmodel 0.5.0): rerun reproduce")
    return RunSpec.from_dict(ds.attrs["spec"])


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
    text = json.dumps(_jsonable(obj), indent=2)
    path = Path(path)
    try:
        if path.read_text() == text:
            return
    except (OSError, UnicodeDecodeError):
        pass
    _atomic(path, lambda tmp: Path(tmp).write_text(text))


def muscles(ds: xr.Dataset) -> list[str]:
    """The muscle-like actuators of a result (every actuator that is not an SEA)."""
    return [str(a) for a in ds.actuator.values if not str(a).startswith("SEA")]


def elongation(ds: xr.Dataset, names: list[str]) -> np.ndarray:
    """Each named muscle's spring stretch Delta = p + r . q [m] over a result (eq. 5), shape (time, muscle)."""
    return ds.p.sel(actuator=names).values + ds.q.values @ ds.r.sel(actuator=names).values.T


def summary_entry(ds: xr.Dataset) -> dict:
    """The per-configuration record of summary.json."""
    ver = ds.attrs["verification"]
    ver = ver if isinstance(ver, dict) else json.loads(ver)
    stages = ds.attrs["stages"] if isinstance(ds.attrs["stages"], list) else json.loads(ds.attrs["stages"])
    e = ver.get("energies", {})
    ma = muscles(ds)
    spec = ds.attrs.get("spec", {})
    spec = spec if isinstance(spec, dict) else json.loads(spec)
    return {
        "configuration": str(ds.attrs["configuration"]),
        "objective": float(stages[-1]["objective"]),
        "config": spec.get("config"),
        # what the certificate compares across configurations: the same problem but for the muscles
        "problem_key": digest({k: v for k, v in spec.items() if k != "config"}),
        "seeded_from": ds.attrs.get("seeded_from"),
        "name": str(ds.attrs.get("configuration_name", "")),
        "converged": bool(ds.attrs["converged"]),
        "status": ds.attrs["status"],
        "iterations": int(sum(s["iterations"] for s in stages)),
        "wall_s": float(sum(s["wall_s"] for s in stages)),
        "build_s": float(sum(s.get("build_s", 0.0) for s in stages)),
        "verify_s": float(ds.attrs.get("verify_s", float("nan"))),
        "total_s": float(ds.attrs.get("total_s", float("nan"))),
        "stages": stages,
        "T_total": e.get("T_total"),
        **{key: e.get(key) for key in ("E_SEA", "E_MA", "E_total", "P_mean_SEA", "P_mean_MA", "P_mean_total")},
        "E_per_actuator": e.get("E_per_actuator"),
        "k": {str(a): float(ds.k.sel(actuator=a)) for a in ma},
        "n": {str(a): float(ds.n.sel(actuator=a)) for a in ma},
        "verification": {key: val for key, val in ver.items() if key != "energies"},
    }


def guess_from_dataset(ds: xr.Dataset, segments: int | None = None):
    """The solution stored in a result file, as a warm start for another solve.

    ``segments`` (a divisor of the stored segments per task) takes every r-th segment: the
    coarse knots and midpoints are points of the stored grid, so nothing is interpolated.
    """
    from .problem import Guess

    N = int(ds.attrs["settings"]["segments"])
    if segments is not None and segments != N:
        if segments <= 0 or N % segments:
            raise ValueError(f"segments = {segments} must divide the stored {N} segments per task")
        r = N // segments
        K = (ds.time.size - 1) // 2  # stored segments in all
        idx = np.empty(2 * (K // r) + 1, dtype=int)
        idx[0::2] = 2 * r * np.arange(K // r + 1)  # coarse knots
        idx[1::2] = r * (2 * np.arange(K // r) + 1)  # coarse midpoints: fine knots when r is even
        ds = ds.isel(time=idx)
    if "qdd" not in ds:
        raise ValueError("this result file has no accelerations (written before legmodel 0.2.0): rerun reproduce")
    ma = muscles(ds)
    gamma = None
    if ma:
        free = (ds.attrs.get("spec") or {}).get("config", {}).get("free_radii")
        tail = spec_of(ds).config.radius_tail({m: ds.r.sel(actuator=m).values for m in ma}) if free else []
        gamma = np.concatenate([ds.k.sel(actuator=ma).values, ds.n.sel(actuator=ma).values, tail])
    both = lambda a, b: np.vstack([ds[a].values.T, ds[b].values.T])  # noqa: E731  (joints, then actuators)
    # the solution's own accelerations and midpoints: re-deriving them spoils the start (see points)
    return Guess.from_points(ds.T_task.values, both("q", "p"), both("qd", "pd"), both("qdd", "pdd"),
                             ds.u.values.T, gamma)


def _certify(data: dict) -> None:
    """Each entry's nesting pairs (as the contained configuration): those of the same problem."""
    from .nesting import certificate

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
        from .configurations import ConfigurationError, configuration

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
