"""The starts of one configuration's search on the first mesh: kinds, designs and retimings.

Start 0 is the pipeline of Fig. 5 as the paper runs it; the others vary the starting design of
stage (d) and retime the motion of stage (c) task by task, drawn from a generator seeded by the
strategy and the configuration, so that a search can be rerun with its starts drawn differently.
A seed is a start from another configuration's coarse optimum (``jobs.seed_job``).
"""

from __future__ import annotations

import dataclasses
import zlib
from collections.abc import Sequence
from typing import Literal

import numpy as np

from ..model.configurations import Configuration, configuration
from ..model.design import Design
from ..model.spec import RunSpec
from ..solve.stages import estimated_design

__all__ = ["START_FACTORS", "RETIME_RANGE", "DESIGN_RANGE", "BASELINE_STARTS", "StartKind", "StartPlan", "PAPER_START",
           "starting_designs", "start_plan", "gamma_of", "fit_time"]

#: Factors on (k, n) of every muscle for the first starting designs, Table III first.
START_FACTORS = ((1.0, 1.0), (0.25, 1.0), (4.0, 1.0), (1.0, 0.25), (1.0, 4.0), (0.25, 0.25), (4.0, 4.0),
                 (0.25, 4.0), (4.0, 0.25))
#: Range of the per-task time factors of a retimed start (log-uniform).
RETIME_RANGE = (0.6, 1.7)
#: Range of the factors on each k and n of a drawn starting design (log-uniform).
DESIGN_RANGE = (0.25, 4.0)
#: Starts of the baseline (no design: only the motion is searched).
BASELINE_STARTS = 3

#: paper: Table III's design on the motion of stage (c); design: another starting design;
#: motion: a retimed motion (and a drawn design); seed: another configuration's coarse optimum;
#: archive: a candidate of a ``search`` archive, on the level it was ranked on (``rebuild``).
StartKind = Literal["paper", "design", "motion", "seed", "archive"]


@dataclasses.dataclass(frozen=True)
class StartPlan:
    """One start of stage (d) (of stage (c) for the baseline): its kind, its starting design
    (muscle -> (k [N/m], n [rad/m]); empty for the baseline and for seeds), its per-task time factors
    (no unit; None: the motion as found) and, for a seed, the configuration it comes from (for an
    archive's candidate, which archive and start)."""

    kind: StartKind
    design0: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)
    retime: list[float] | None = None
    source: str | None = None

    @property
    def name(self) -> str:
        """The kind as a result file's start records and the progress lines say it."""
        if self.kind == "archive":
            return f"archive {self.source}"
        return f"from config {self.source}" if self.kind == "seed" else self.kind


#: The paper's own start: Table III's design on the motion of stage (c).
PAPER_START = StartPlan("paper")


def starting_designs(config: Configuration | int | str, count: int) -> list[dict[str, tuple[float, float]]]:
    """``count`` starting designs around the estimate of stage (b), clipped to the bounds (eq. 46)."""
    ap = configuration(config).params
    base = estimated_design(config)
    return [_clipped(base, ap, fk, fn) for fk, fn in START_FACTORS[:count]]


def _clipped(base: dict, ap, fk: float | dict, fn: float | dict) -> dict[str, tuple[float, float]]:
    get = lambda f, m: f[m] if isinstance(f, dict) else f  # noqa: E731
    return {m: (float(np.clip(k * get(fk, m), ap.k_min, ap.k_max)), float(np.clip(n * get(fn, m), ap.n_min, ap.n_max)))
            for m, (k, n) in base.items()}


def _log_uniform(rng: np.random.Generator, lo_hi: tuple[float, float], size: int) -> np.ndarray:
    return np.exp(rng.uniform(np.log(lo_hi[0]), np.log(lo_hi[1]), size))


def start_plan(spec: RunSpec) -> list[StartPlan]:
    """The starts of one configuration: kind, starting design and per-task time factors.

    Start 0 is the pipeline of Fig. 5 as the paper runs it (Table III's design on the motion of
    stage (c)); starts 1-2 vary the design only (as ``START_FACTORS``); the rest retime the motion
    task by task and draw the design, from a generator seeded by ``strategy.seed`` and the
    configuration. The baseline has no design: its starts are retimed rigid motions for stage (c).
    """
    cfg, count = spec.config, spec.strategy.starts
    rng = np.random.default_rng([spec.strategy.seed, zlib.crc32(cfg.label.encode())])
    nt = spec.tasks.n_tasks
    if not cfg.codesigned:
        plan = [PAPER_START]
        plan += [StartPlan("motion", {}, _log_uniform(rng, RETIME_RANGE, nt).tolist())
                 for _ in range(min(count, BASELINE_STARTS) - 1)]
        return plan
    ap, base = cfg.params, estimated_design(cfg)
    plan = [StartPlan("paper" if i == 0 else "design", d) for i, d in enumerate(starting_designs(cfg, min(count, 3)))]
    for _ in range(count - len(plan)):
        fk = dict(zip(cfg.muscles, _log_uniform(rng, DESIGN_RANGE, len(cfg.muscles)), strict=True))
        fn = dict(zip(cfg.muscles, _log_uniform(rng, DESIGN_RANGE, len(cfg.muscles)), strict=True))
        plan.append(StartPlan("motion", _clipped(base, ap, fk, fn), _log_uniform(rng, RETIME_RANGE, nt).tolist()))
    return plan


def gamma_of(config: Configuration, design: dict) -> np.ndarray | None:
    """The design vector (k..., n..., radii as given) of a muscle -> (k, n) mapping, None for the baseline."""
    return Design.from_muscles(config, design).vector() if config.codesigned else None


def fit_time(spec: RunSpec, T: np.ndarray, factors: Sequence[float]) -> np.ndarray:
    """Time factors shrunk where needed so that the retimed durations ``T`` [s] respect eqs.
    (41)-(42); a hold's duration is fixed, so its factor is 1."""
    f = np.asarray(factors, float)
    st, moves = spec.settings, spec.tasks.moves
    total = float(T[moves] @ f[moves])
    if total > 0.95 * st.T_max:
        f = f * 0.95 * st.T_max / total
    f = np.maximum(f, 1.05 * st.T_task_min / np.maximum(T, 1e-9))
    if spec.tasks.holds:
        f[[i for i in range(f.size) if spec.tasks.hold(i)]] = 1.0
    return f
