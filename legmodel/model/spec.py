"""One run specification: everything that determines a solve, validated once, hashed once.

A ``RunSpec`` holds the configuration (with its actuator parameters), the tasks, the weights,
the problem settings, the leg parameters, the transcription (``Method``) and the solver strategy.
It is stored whole in every result file and rebuilt from it (``RunSpec.from_dict``), so a result
can rebuild its own problem; its ``key`` is the one cache key of the package.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
from typing import Any

from .configurations import Configuration, configuration
from .params import LegParams, Method, ParameterError, ProblemSettings, Weights
from .tasks import TaskSequence, load_tasks

__all__ = ["Strategy", "RunSpec", "SECTIONS", "parse_overrides", "digest"]


def _whole(value: object) -> bool:
    """A whole number (an int, or a float such as 10.0 that is one); no bool."""
    return (isinstance(value, int | float) and not isinstance(value, bool) and value == value
            and float(value).is_integer())


@dataclasses.dataclass(frozen=True)
class Strategy:
    """How the pipeline of Fig. 5 searches (`legmodel/search/README.md`).

    mesh: mesh-continuation sizes ending at the settings' segments (None: 10 -> 25 -> segments
    above 25 segments, else direct); starts: starts of stage (d) per configuration on the first
    mesh (``search.start_plan``); seed: the generator of the drawn starts (another seed, other starts).
    """

    mesh: tuple[int, ...] | None = None
    starts: int = 6
    seed: int = 0

    def __post_init__(self) -> None:
        if self.mesh is not None:
            mesh = self.mesh if isinstance(self.mesh, list | tuple) else (self.mesh,)
            if not mesh or not all(_whole(m) and m >= 1 for m in mesh):
                raise ParameterError(f"Strategy.mesh = {self.mesh!r}: needs whole sizes >= 1 (segments per task)")
            if any(b <= a for a, b in zip(mesh[:-1], mesh[1:], strict=True)):
                raise ParameterError(f"Strategy.mesh = {self.mesh!r}: the sizes must increase (coarse to fine)")
            object.__setattr__(self, "mesh", tuple(int(m) for m in mesh))
        if not (isinstance(self.starts, int) and not isinstance(self.starts, bool) and self.starts >= 1):
            raise ParameterError(f"Strategy.starts = {self.starts!r}: must be a whole number >= 1")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ParameterError(f"Strategy.seed = {self.seed!r}: must be a whole number >= 0")

    def mesh_for(self, segments: int) -> tuple[int, ...]:
        """The mesh sequence used for ``segments``: by default 10 -> 25 -> segments when above 25."""
        if self.mesh:
            if self.mesh[-1] != segments:
                raise ParameterError(f"the mesh sequence {self.mesh} must end at segments = {segments}")
            return tuple(self.mesh)
        return (10, 25, segments) if segments > 25 else (segments,)


#: The sections of ``--set SECTION.FIELD=VALUE`` and the dataclass each overrides.
SECTIONS = ("actuators", "leg", "weights", "settings", "method", "strategy")


def digest(payload: object) -> str:
    """The package's one hash: 16 hex digits of SHA-256 over sorted JSON."""
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _tuples(cls: type, data: dict) -> dict:
    """JSON lists back to the tuples of a dataclass's tuple fields."""
    out = dict(data)
    for f in dataclasses.fields(cls):
        if f.name in out and isinstance(out[f.name], list):
            out[f.name] = tuple(out[f.name])
    return out


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """Everything that determines one configuration's reproduction (Fig. 5 from stage (a) to the result)."""

    config: Configuration
    tasks: TaskSequence
    weights: Weights = Weights()
    settings: ProblemSettings = ProblemSettings()
    leg: LegParams = LegParams()
    method: Method = Method()
    strategy: Strategy = Strategy()

    def __post_init__(self) -> None:
        object.__setattr__(self, "config", configuration(self.config))
        object.__setattr__(self, "tasks", load_tasks(self.tasks, self.leg, self.settings.theta2_min))
        st = self.settings
        n_moves = len(self.tasks.moves)  # a hold's duration is fixed, outside eq. (42)
        if st.T_max < n_moves * st.T_task_min:
            raise ParameterError(f"infeasible request: T_max = {st.T_max:g} s is too small for {n_moves} "
                                 f"moves of at least {st.T_task_min:g} s each")
        if self.tasks.holds and self.method.formulation != "separated":
            raise ParameterError("a task sequence with holds needs method.formulation = 'separated' (the hold's "
                                 "rest bounds the acceleration variables); choose separated or drop the holds")
        self.strategy.mesh_for(st.segments)

    @property
    def mesh(self) -> tuple[int, ...]:
        return self.strategy.mesh_for(self.settings.segments)

    def to_dict(self) -> dict:
        return {"config": self.config.to_dict(), "tasks": self.tasks.to_dict(),
                "weights": dataclasses.asdict(self.weights), "settings": dataclasses.asdict(self.settings),
                "leg": dataclasses.asdict(self.leg), "method": _method_dict(self.method),
                "strategy": dataclasses.asdict(self.strategy)}

    @classmethod
    def from_dict(cls, data: dict) -> RunSpec:
        """The specification as ``to_dict`` wrote it (a result file's ``spec`` attribute)."""
        return cls(configuration(data["config"]), load_tasks(data["tasks"]),
                   Weights(**data["weights"]), ProblemSettings(**_tuples(ProblemSettings, data["settings"])),
                   LegParams(**_tuples(LegParams, data["leg"])), Method(**data["method"]),
                   Strategy(**_tuples(Strategy, data["strategy"])))

    def key(self) -> str:
        """The cache key: a hash of the whole specification and the package version."""
        from .. import __version__

        return digest({"spec": self.to_dict(), "version": __version__})

    def on_one_mesh(self, segments: int, starts: int | None = None) -> RunSpec:
        """This specification searched on one mesh of ``segments`` per task, from ``starts`` (default:
        its own), the same seed: what the studies on the coarse mesh solve."""
        st = dataclasses.replace(self.settings, segments=segments)
        strategy = Strategy(mesh=(segments,), starts=starts or self.strategy.starts, seed=self.strategy.seed)
        return self.replace(settings=st, strategy=strategy)

    def replace(self, **changes: Any) -> RunSpec:
        return dataclasses.replace(self, **changes)

    def override(self, assignments: dict[str, Any] | list[str]) -> RunSpec:
        """This specification with ``SECTION.FIELD`` values replaced (``parse_overrides`` for text)."""
        items = parse_overrides(assignments) if isinstance(assignments, list) else assignments
        groups: dict[str, dict[str, Any]] = {}
        for dotted, value in items.items():
            section, _, name = dotted.partition(".")
            if section not in SECTIONS or not name:
                raise ParameterError(f"--set {dotted}: name a field as SECTION.FIELD with SECTION one of "
                                     f"{', '.join(SECTIONS)}")
            groups.setdefault(section, {})[name] = value
        spec = self
        for section, values in groups.items():
            if section == "actuators":
                cfg = spec.config
                spec = spec.replace(config=configuration(cfg, _replace(cfg.params, values)))
            else:
                spec = spec.replace(**{section: _replace(getattr(spec, section), values)})
        return spec


#: fields of ``Method`` added after result files existed: stored only away from their defaults
LATER_METHOD_FIELDS = ("path_cost", "pretension")


def _method_dict(method: Method) -> dict:
    """The method's fields; ``path_cost`` (new in 0.7.1) and ``pretension`` (after 0.8.0) only away from
    their defaults, so that the files and cache keys written before them stand."""
    out = dataclasses.asdict(method)
    for field in dataclasses.fields(method):
        if field.name in LATER_METHOD_FIELDS and out[field.name] == field.default:
            del out[field.name]
    return out


def _replace(obj: Any, values: dict[str, Any]) -> Any:
    names = [f.name for f in dataclasses.fields(obj)]
    unknown = sorted(set(values) - set(names))
    if unknown:
        raise ParameterError(f"{type(obj).__name__}: unknown field(s) {', '.join(unknown)}; "
                             f"valid fields are {', '.join(names)}")
    try:
        return dataclasses.replace(obj, **_tuples(type(obj), values))
    except TypeError as err:
        raise ParameterError(f"{type(obj).__name__}: {err}") from None


def parse_overrides(texts: list[str]) -> dict[str, Any]:
    """``["actuators.sea_k=800", "leg.m4=12"]`` -> {"actuators.sea_k": 800, "leg.m4": 12}; values as
    Python literals (a bare word stays a string)."""
    out = {}
    for text in texts:
        name, sep, value = text.partition("=")
        if not sep or not name.strip():
            raise ParameterError(f"--set {text!r}: write SECTION.FIELD=VALUE, e.g. actuators.sea_k=800")
        try:
            out[name.strip()] = ast.literal_eval(value.strip())
        except (ValueError, SyntaxError):
            out[name.strip()] = value.strip()
    return out
