"""The five actuator configurations of Section II-C (Fig. 3)."""

from __future__ import annotations

import dataclasses

from .actuators import Actuator, muscle, sea
from .params import ActuatorParams

__all__ = ["Configuration", "ConfigurationError", "configuration", "CONFIGURATIONS"]


class ConfigurationError(ValueError):
    """An unknown configuration number or name."""


@dataclasses.dataclass(frozen=True)
class Configuration:
    """Three SEAs (one per joint) plus the muscle-like actuators named in ``muscles``."""

    number: int
    name: str
    title: str
    muscles: tuple[str, ...]
    params: ActuatorParams = ActuatorParams()

    @property
    def actuators(self) -> tuple[Actuator, ...]:
        """SEA1-3, then the muscles in the configuration's order."""
        return tuple(sea(j, self.params) for j in range(3)) + tuple(
            muscle(m, self.params) for m in self.muscles
        )

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.actuators)

    @property
    def codesigned(self) -> bool:
        return bool(self.muscles)

    def __str__(self) -> str:
        lines = [f"Configuration {self.number} ({self.name}): {self.title}"]
        for a in self.actuators:
            radii = ", ".join(f"{v:+.3f}" for v in a.r)
            fixed = f"k = {a.k:g}, n = {a.n:g}" if not a.codesigned else "k, n co-designed"
            lines.append(f"  {a.name:5s} {a.kind:3s} r = [{radii}]  {fixed:22s} {a.role}")
        return "\n".join(lines)


_TABLE = (
    (0, "sea-only", "SEA only (baseline)", ()),
    (1, "mono", "mono-compliance", ("SOL", "VAS")),
    (2, "single-bi", "single biarticulation", ("VAS", "GAS")),
    (3, "double-bi", "double biarticulation", ("GAS", "RF", "GMAX")),
    (4, "triple-bi", "triple biarticulation", ("GAS", "RF", "HAM")),
)
CONFIGURATIONS: tuple[Configuration, ...] = tuple(Configuration(*row) for row in _TABLE)


def configuration(key: int | str, params: ActuatorParams | None = None) -> Configuration:
    """Configuration by number (0-4) or name (``"single-bi"``)."""
    for c in CONFIGURATIONS:
        if key == c.number or (isinstance(key, str) and key in (c.name, str(c.number))):
            return c if params is None else dataclasses.replace(c, params=params)
    valid = ", ".join(f"{c.number} ({c.name})" for c in CONFIGURATIONS)
    raise ConfigurationError(f"unknown configuration {key!r}; valid configurations are {valid}")
