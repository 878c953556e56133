"""The ``search`` command's archive: every finished solve of the search kept as a unit file, so that
a rerun takes it from there (``UnitStore``), and the index of every start (``archive.json``).

A unit is one job's answer, a ``Coarse`` (a start's stages so far: its coarse optimum, or that
optimum carried to the ranking level), stored as a small netCDF file (h5netcdf, as the result
files): each stage's trajectory (``Guess``: T, S, V, U, UC, gamma, A, mid) as variables, each
stage's ``StageResult`` figures and the start's record as JSON attributes, with the checksums of
``results.integrity``. A unit is found by its key (``unit_key``): the run specification's key with
the number of starts left out (``search_key``; start j is the same start whatever their number,
as ``start_plan`` draws them in order, so a rerun with more starts solves only the new ones) and
the unit's name (``rigid``, ``fixed``, ``start-J``, a seed's source, the level it was carried to).
A unit file that does not read is named in one line, set aside and solved again.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from ..model.configurations import Configuration
from ..model.spec import RunSpec, digest
from ..ocp.layout import Guess
from ..ocp.problem import StageResult
from ..results.dataset import netcdf_bytes
from ..results.integrity import arrays_checksum, checksums, damage_of, discard_quietly, metadata_checksum
from ..results.store import atomic, report, set_aside
from .jobs import FixedJob, MiddleJob, SeedJob, StartJob, rigid_job, search_map
from .ranking import Coarse
from .starts import StartPlan

__all__ = ["UNIT_FORMAT", "UNIT_FIELDS", "GUESS_ARRAYS", "search_key", "archive_key", "unit_key", "write_unit",
           "read_unit", "UnitStore", "DamagedUnit"]

#: The figures of a ``StageResult`` a unit file keeps (its ``solution`` is stored as arrays).
UNIT_FIELDS = ("stage", "status", "success", "iterations", "wall_s", "objective", "infeasibility",
               "dual_infeasibility", "t_function_s", "log_file", "segments", "build_s", "held", "held_gradient")
#: The version of the unit file's layout (a file of another is set aside and solved again).
UNIT_FORMAT = 1
#: The arrays of a ``Guess`` (``mid`` as three: mid_s, mid_v, mid_a).
GUESS_ARRAYS = ("T", "S", "V", "U", "UC", "gamma", "A", "mid_s", "mid_v", "mid_a")


class DamagedUnit(ValueError):
    """A unit file that cannot be trusted (``reason``, a few words)."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path, self.reason = Path(path), reason
        super().__init__(f"damaged unit {self.path} ({reason})")


def search_key(spec: RunSpec) -> str:
    """The run specification's key but for its number of starts (see the module's docstring)."""
    return spec.replace(strategy=dataclasses.replace(spec.strategy, starts=1)).key()


def archive_key(spec: RunSpec) -> str:
    """What an archive's candidates are candidates of: the problem and its mesh, without the
    search's breadth (starts, seed) or the package version. ``reproduce`` refines a configuration
    from the archive where this matches; the refinement re-derives and verifies the optimum with
    the code at hand, so an archive made by an earlier version is a warm start, not a result."""
    return digest({"spec": {**spec.to_dict(), "strategy": {"mesh": list(spec.mesh)}}})


def unit_key(spec: RunSpec, name: str) -> str:
    """The key of the unit ``name`` of a configuration's search."""
    return digest({"search": search_key(spec), "unit": name})


def _arrays(g: Guess) -> dict[str, np.ndarray | None]:
    mid = (None, None, None) if g.mid is None else g.mid
    return dict(zip(GUESS_ARRAYS, (g.T, g.S, g.V, g.U, g.UC, g.gamma, g.A, *mid), strict=True))


def _dataset(unit: Coarse, key: str, name: str) -> xr.Dataset:
    """One variable per array of a ``Guess``, every stage's values one after another (its attribute
    ``shapes``: each stage's shape, null where the stage has none): few HDF5 objects, a small file."""
    from .. import __version__

    data = {}
    arrays = [_arrays(st.solution) for st in unit.stages]
    for a in GUESS_ARRAYS:
        values = [None if g[a] is None else np.asarray(g[a], float) for g in arrays]
        if any(v is not None for v in values):
            flat = np.concatenate([v.ravel() for v in values if v is not None])
            shapes = [None if v is None else list(v.shape) for v in values]
            data[a] = ((f"{a}_values",), flat, {"shapes": json.dumps(shapes)})
    stages = [{f: (list(getattr(st, f)) if f == "held" else getattr(st, f)) for f in UNIT_FIELDS}
              for st in unit.stages]
    record = {"key": key, "name": name, "label": unit.label, "index": unit.index, "E_total": unit.E_total,
              "start": dataclasses.asdict(unit.start)}
    attrs = {"unit_format": UNIT_FORMAT, "unit": json.dumps(record), "stages": json.dumps(stages),
             "package_version": __version__}
    ds = xr.Dataset(data, attrs=attrs)
    return ds.assign_attrs(checksums(ds))


def write_unit(unit: Coarse, key: str, name: str, path: str | Path) -> Path:
    """Write a unit file atomically (``results.store.atomic``), compressed, with its checksums."""
    ds = _dataset(unit, key, name)
    enc = {v: {"zlib": True, "complevel": 4, "fletcher32": True} for v in ds.data_vars}
    data = netcdf_bytes(ds, enc)  # under a Dask client too
    path = Path(path)
    atomic(path, lambda tmp: Path(tmp).write_bytes(data))
    return path


def _guesses(ds: xr.Dataset, count: int) -> list[Guess]:
    """Each stage's ``Guess``, cut from the variables ``_dataset`` wrote."""
    per: list[dict] = [{} for _ in range(count)]
    for a in GUESS_ARRAYS:
        if a not in ds:
            continue
        flat, at = ds[a].values, 0
        for i, shape in enumerate(json.loads(ds[a].attrs["shapes"])):
            if shape is not None:
                size = int(np.prod(shape))
                per[i][a] = flat[at:at + size].reshape(shape).copy()
                at += size
    out = []
    for g in per:
        if any(a not in g for a in ("T", "S", "V", "U", "UC")):
            raise KeyError("a stage's trajectory")
        mid = tuple(g.get(a) for a in ("mid_s", "mid_v", "mid_a"))
        out.append(Guess(*(g.get(a) for a in GUESS_ARRAYS[:7]), None if mid[0] is None else mid))
    return out


def read_unit(path: str | Path) -> tuple[Coarse, str]:
    """A unit file's start (``Coarse``, every stage with its trajectory) and its key; ``DamagedUnit``
    when it cannot be opened or fails a checksum; FileNotFoundError when it is not there."""
    path = Path(path)
    try:
        with xr.open_dataset(path, engine="h5netcdf") as ds:
            ds = ds.load()
    except FileNotFoundError:
        raise
    except Exception as e:  # damage reaches h5py as OSError, KeyError, RuntimeError ...
        reason = damage_of(e)
        discard_quietly(e)
        raise DamagedUnit(path, reason) from None
    if ds.attrs.get("checksum_metadata") != metadata_checksum(ds):
        raise DamagedUnit(path, "checksum of its metadata failed")
    if ds.attrs.get("checksum_arrays") != arrays_checksum(ds):
        raise DamagedUnit(path, "checksum of its arrays failed")
    if ds.attrs.get("unit_format") != UNIT_FORMAT:
        raise DamagedUnit(path, f"unit format {ds.attrs.get('unit_format')}, not {UNIT_FORMAT}")
    try:
        record, stages = json.loads(ds.attrs["unit"]), json.loads(ds.attrs["stages"])
        results = [StageResult(solution=g, **{**s, "held": tuple(s["held"])})
                   for g, s in zip(_guesses(ds, len(stages)), stages, strict=True)]
        plan = record["start"]
        start = StartPlan(**{**plan, "design0": {m: tuple(kn) for m, kn in plan["design0"].items()}})
    except (KeyError, TypeError, ValueError) as e:
        raise DamagedUnit(path, f"lacks a field: {type(e).__name__} {e}") from None
    return Coarse(record["label"], int(record["index"]), start, results, record["E_total"]), record["key"]


class UnitStore:
    """The units of one search under ``folder`` (``DIR/archive/units``): ``map`` and ``rigid`` run
    what it does not hold and save each answer as it comes (the ``driver.Units`` of ``coarse_step``
    and ``seed_step``); ``found`` and ``solved`` count the units taken and solved."""

    def __init__(self, folder: str | Path, say: Callable[[str], None]) -> None:
        self.folder, self.say = Path(folder), say
        self.found = self.solved = 0
        self.names: dict[Coarse, tuple[str, str]] = {}  # every unit at hand -> (key, file name)

    def path(self, label: str, name: str) -> Path:
        return self.folder / f"config-{label}" / f"{name}.nc"

    def load(self, label: str, name: str, key: str) -> Coarse | None:
        """The unit saved under ``name`` with ``key``; None when missing, for another key or damaged
        (said in one line and set aside as ``NAME.damaged-TIMESTAMP``)."""
        path = self.path(label, name)
        try:
            unit, stored = read_unit(path)
        except FileNotFoundError:
            return None
        except DamagedUnit as e:
            new = set_aside(path)
            report(f"{e}: set aside as {new.name if new else '(gone)'}; solved again")
            return None
        if stored != key:
            return None
        self.names[unit] = (key, name)
        return unit

    def save(self, unit: Coarse, label: str, name: str, key: str) -> None:
        write_unit(unit, key, name, self.path(label, name))
        self.names[unit] = (key, name)

    def rigid(self, spec: RunSpec, log_dir: str | None = None) -> StageResult:
        """Stage (a) (``jobs.rigid_job``), shared by the configurations that differ in muscles only."""
        key = search_key(spec.replace(config=Configuration("rigid", (), spec.config.params)))
        name = f"rigid-{key}"
        got = self.load("shared", name, key)
        if got is not None:
            self.found += 1
            return got.last
        r = rigid_job(spec, log_dir)
        self.solved += 1
        self.save(Coarse("rigid", -1, StartPlan("paper"), [r]), "shared", name, key)
        return r

    def unit_of(self, job: object) -> tuple[str, str]:
        """A job's unit: (name, key)."""
        spec = job.spec
        if isinstance(job, FixedJob):
            name = "fixed" if spec.config.codesigned else f"start-{job.index:03d}"
        elif isinstance(job, StartJob):
            name = f"start-{job.index:03d}"
        elif isinstance(job, SeedJob):
            source = digest({"spec": search_key(job.source_spec), "objective": repr(job.source.objective),
                             "gamma": None if job.source.solution.gamma is None
                             else np.asarray(job.source.solution.gamma, float).tolist()})
            name = f"seed-from-{job.source_label}-{source[:8]}"
        elif isinstance(job, MiddleJob):
            key, below = self.names[job.candidate]
            what = {"from": key, "upto": job.upto, "max_iter": job.max_iter}
            if job.candidate.last.held:  # carried on holding them (before 0.9.3's fix, freed: another path)
                what["held"] = list(job.candidate.last.held)
            return f"{below}-L{job.upto}", digest(what)
        else:
            raise TypeError(f"no unit for a {type(job).__name__}")
        return name, unit_key(spec, name)

    def _renumbered(self, unit: Coarse, index: int) -> Coarse:
        out = dataclasses.replace(unit, index=index)
        self.names[out] = self.names[unit]
        return out

    def map(self, fn: Callable, jobs: Sequence, pool: object | None, done: Callable | None = None) -> list:
        """``search_map`` of ``jobs``, those whose units are saved taken from their files (``done`` sees
        them first), the others saved as each finishes; one line says how many were found."""
        units = [self.unit_of(j) for j in jobs]
        got = [self.load(j.spec.config.label, name, key) for j, (name, key) in zip(jobs, units, strict=True)]
        got = [g if g is None or g.index == _index(j)[1] else self._renumbered(g, _index(j)[1])
               for j, g in zip(jobs, got, strict=True)]  # a seed's index is its place among the starts
        left = [i for i, g in enumerate(got) if g is None]
        self.found += len(jobs) - len(left)
        if jobs:
            self.say(f"archive: {len(jobs) - len(left)} of {len(jobs)} found in {self.folder}, {len(left)} to solve")
        for g in got:
            if g is not None and done is not None:
                done(g)
        if left:
            where = {_index(jobs[i]): i for i in left}

            def finished(r: Coarse) -> None:  # answers come as they finish, in any order
                i = where[(r.label, r.index)]
                got[i] = r
                self.save(r, r.label, *units[i])
                self.solved += 1
                if done is not None:
                    done(r)

            search_map(fn, [jobs[i] for i in left], pool, finished)
        return got


def _index(job: object) -> tuple[str, int]:
    """The (label, start index) of a job's answer: one answer per pair in each map of the search."""
    c = getattr(job, "candidate", None)
    return job.spec.config.label, int(c.index if c is not None else job.index)
