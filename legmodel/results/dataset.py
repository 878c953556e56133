"""A result file: one xarray Dataset per configuration, holding every collocation point (knots and
midpoints, in time order) of the final stage, the design, the verification figures, the whole run
specification and the provenance. Writes are atomic (a temporary file renamed into place) and a
failed solve never replaces a converged result.
"""

from __future__ import annotations

import dataclasses
import errno
import json
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.actuators import is_sea
from ..model.design import Design
from ..model.leg import JOINTS
from ..model.spec import digest
from ..model.system import ActuatedSystem
from ..ocp.problem import StageProblem, StageResult
from .integrity import CHECKSUMS, DamagedResult, checked, checksums, damage_of, discard_quietly, encoding
from .store import atomic, git_commit, jsonable

__all__ = ["PipelineResult", "netcdf_bytes", "to_dataset", "write_dataset", "read_result", "result_attrs",
           "summary_entry", "guess_from_dataset", "spec_of", "muscles", "elongation"]


@dataclasses.dataclass
class PipelineResult:
    """Every stage of one configuration's pipeline, the last one being the answer."""

    config: str
    stages: list[StageResult]
    problem: StageProblem
    gamma0: np.ndarray | None
    wall_s: float
    starts: list[dict] = dataclasses.field(default_factory=list)

    @property
    def final(self) -> StageResult:
        return self.stages[-1]

    @property
    def converged(self) -> bool:
        return all(s.success for s in self.stages)


def to_dataset(result: PipelineResult, verification: dict, spec) -> xr.Dataset:
    """The final stage of a pipeline as a Dataset (names as in the reproduce command's docs)."""
    from .. import __version__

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
        "stages": json.dumps(jsonable(stages)),
        "verification": json.dumps(jsonable(verification)),
        "spec": json.dumps(jsonable(whole)),
        "cache_key": spec.key(),
        # the parts readers most often want, also on their own
        "weights": json.dumps(jsonable(whole["weights"])),
        "settings": json.dumps(jsonable(whole["settings"])),
        "tasks": json.dumps(jsonable(whole["tasks"])),
        "starts": json.dumps(jsonable(result.starts)),
        "wall_s": result.wall_s,
        "package_version": __version__,
        "git_commit": git_commit(),
    })
    return ds

def write_dataset(ds: xr.Dataset, path: str | Path) -> Path:
    """Write atomically, with its checksums (``integrity``); an unconverged result never replaces a
    converged one.

    Returns the path actually written: ``config-N.nc``, or ``config-N.unconverged.nc`` when the
    new result did not converge and a converged one is already in place.
    """
    path = Path(path)
    if not ds.attrs.get("converged") and path.exists():
        try:
            good = bool(result_attrs(path).get("converged"))
        except (OSError, DamagedResult):
            good = False
        if good:
            path = path.with_suffix(".unconverged.nc")
    ds = ds.assign_attrs(checksums(ds))

    data = netcdf_bytes(ds)

    def write(tmp: str) -> None:
        Path(tmp).write_bytes(data)
        read_result(tmp)  # one that does not read back as written never takes the place (DamagedResult)

    atomic(path, write)
    return path

#: errors of the system, not of the file: HDF5's lock held elsewhere, no file handles or memory left
TRANSIENT = frozenset({errno.EAGAIN, errno.EWOULDBLOCK, errno.EMFILE, errno.ENFILE, errno.ENOMEM, errno.EINTR})


def netcdf_bytes(ds: xr.Dataset, enc: dict | None = None) -> bytes:
    """The file's bytes (``enc``: the variables' netCDF encoding, by default ``encoding(ds)``), made
    in memory: a full disk is then the OSError of a plain write, not a crash inside HDF5. Under a Dask
    client xarray would guard the write with a cluster-wide lock named for its target, which an
    in-memory buffer cannot name; this process's lock is the right one."""
    enc = encoding(ds) if enc is None else enc
    try:
        import dask
    except ImportError:
        return bytes(ds.to_netcdf(engine="h5netcdf", encoding=enc))
    with dask.config.set(scheduler="synchronous"):
        return bytes(ds.to_netcdf(engine="h5netcdf", encoding=enc))


def _opened(path: Path, load: bool) -> tuple[xr.Dataset, dict]:
    """The file's Dataset (its arrays read, so checked, when ``load``) and its JSON attributes decoded."""
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load() if load else ds
            return ds, checked(ds, path, load)
    except (FileNotFoundError, PermissionError, DamagedResult, MemoryError):  # not damage, or said already
        raise
    except OSError as e:
        if e.errno in TRANSIENT:  # a good file locked by another reader, too many open files: not damage
            raise
        reason = damage_of(e)
        discard_quietly(e)
        raise DamagedResult(path, reason) from None
    except Exception as e:  # damage reaches h5py as OSError, KeyError, RuntimeError, TypeError ...
        reason = damage_of(e)
        discard_quietly(e)
        raise DamagedResult(path, reason) from None

def read_result(path: str | Path) -> xr.Dataset:
    """A result file, loaded into memory and checked, with its JSON attributes decoded under
    ``.attrs``; ``DamagedResult`` when it cannot be opened, fails a checksum or lacks a field."""
    ds, decoded = _opened(Path(path), load=True)
    ds.attrs.update(decoded)
    for key in CHECKSUMS:  # true of the file, not of what a reader may make of the Dataset
        ds.attrs.pop(key, None)
    return ds

def result_attrs(path: str | Path) -> dict:
    """A result file's attributes as stored (JSON ones still text), without loading its arrays:
    its metadata is checked (``DamagedResult``), its arrays are not (``read_result`` checks them)."""
    ds, _ = _opened(Path(path), load=False)
    return dict(ds.attrs)

def spec_of(ds: xr.Dataset):
    """The run specification a result file was computed from."""
    from ..model.spec import RunSpec

    if "spec" not in ds.attrs:
        raise ValueError("this result file has no run specification (written before legmodel 0.5.0): rerun reproduce")
    return RunSpec.from_dict(ds.attrs["spec"])

def muscles(ds: xr.Dataset) -> list[str]:
    """The muscle-like actuators of a result (every actuator that is not an SEA)."""
    return [str(a) for a in ds.actuator.values if not is_sea(a)]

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
        # "search", or the archive it was rebuilt from ("archive:<digest>"), and from which of its starts
        "optimum_source": str(ds.attrs.get("optimum_source", "search")),
        "optimum_origin": ds.attrs.get("optimum_origin"),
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
    from ..ocp.problem import Guess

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
        tail = Design.tail(spec_of(ds).config, {m: ds.r.sel(actuator=m).values for m in ma}) if free else ()
        gamma = Design(tuple(ma), tuple(ds.k.sel(actuator=ma).values), tuple(ds.n.sel(actuator=ma).values),
                       tail).vector()
    both = lambda a, b: np.vstack([ds[a].values.T, ds[b].values.T])  # noqa: E731  (joints, then actuators)
    # the solution's own accelerations and midpoints: re-deriving them spoils the start (see points)
    return Guess.from_points(ds.T_task.values, both("q", "p"), both("qd", "pd"), both("qdd", "pdd"),
                             ds.u.values.T, gamma)
