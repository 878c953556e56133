"""The design vector gamma of eq. (46) by name, and its one reader.

gamma = [k_1..k_m, n_1..n_m, rho_1..rho_f]: the stiffness k [N/m] and transmission n [rad/m] of the
m co-designed muscles in the configuration's order, then the magnitudes rho [m] of its f co-designed
pulley radii (``Configuration.radius_slots``, signs kept; f = 0 in the paper). Everything else asks
``Design`` for its values by muscle, so the layout is written down once, here.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # configurations.py imports this module
    from .configurations import Configuration

__all__ = ["Design"]


@dataclasses.dataclass(frozen=True)
class Design:
    """The co-design values of a configuration, by muscle (eq. 46).

    muscles: the co-designed muscles, in the configuration's order; k: each one's stiffness [N/m];
    n: its transmission [rad/m]; radii: the magnitudes [m] of the co-designed pulley radii
    (``Configuration.radius_slots``). Entries are numbers, or CasADi expressions when read off a
    symbolic gamma (the model's Functions use the same reader). No muscles: the baseline's design.
    """

    muscles: tuple[str, ...] = ()
    k: tuple[Any, ...] = ()
    n: tuple[Any, ...] = ()
    radii: tuple[Any, ...] = ()

    @classmethod
    def from_vector(cls, muscles: Sequence[str], gamma: Any) -> Design:
        """The design of ``muscles`` in ``gamma`` (numbers or CasADi); gamma None or empty: no design.
        A radius tail is read as far as gamma goes (a configuration's k and n read past another's tail)."""
        if gamma is None:
            return cls()
        size = gamma.shape[0] if hasattr(gamma, "shape") else len(gamma)
        if size == 0:
            return cls()
        m = len(muscles)
        return cls(tuple(muscles), tuple(gamma[i] for i in range(m)), tuple(gamma[m + i] for i in range(m)),
                   tuple(gamma[2 * m + t] for t in range(size - 2 * m)))

    @classmethod
    def of(cls, config: Configuration, gamma: Any) -> Design:
        """The design of ``config``'s muscles in ``gamma``."""
        return cls.from_vector(config.muscles, gamma)

    @classmethod
    def from_muscles(cls, config: Configuration, design: Mapping[str, tuple[float, float]],
                     radii: Mapping[str, Sequence[float]] | None = None) -> Design:
        """From muscle -> (k [N/m], n [rad/m]) of every muscle of ``config``, the radii from radius vectors
        ``radii`` (``tail``; by default the configuration's own)."""
        names = config.muscles
        return cls(names, tuple(design[m][0] for m in names), tuple(design[m][1] for m in names),
                   cls.tail(config, radii))

    @staticmethod
    def tail(config: Configuration, radii: Mapping[str, Sequence[float]] | None = None) -> tuple[float, ...]:
        """gamma's tail: the magnitudes [m] of ``config``'s co-designed radii, from radius vectors per muscle
        (eq. 5's r; by default the configuration's own, Table II's unless given otherwise)."""
        given = radii or {}
        return tuple(abs(float(given.get(m, config.params.radius(m))[j]))
                     for m, j in ((config.muscles[i - 3], j) for i, j in config.radius_slots))

    @staticmethod
    def size(config: Configuration) -> int:
        """The length of ``config``'s gamma: k and n of each muscle, then the co-designed radii."""
        return 2 * len(config.muscles) + len(config.radius_slots)

    @staticmethod
    def positions(muscles: Sequence[str], name: str) -> tuple[int, int]:
        """Where muscle ``name``'s k and n sit in gamma (rows of any array laid out as gamma)."""
        i = list(muscles).index(name)
        return i, len(muscles) + i

    def vector(self) -> np.ndarray:
        """gamma itself, as numbers."""
        return np.array(list(self.k) + list(self.n) + list(self.radii), dtype=float)

    def by_muscle(self) -> dict[str, tuple[float, float]]:
        """Each muscle's (k [N/m], n [rad/m]); empty for the baseline."""
        return {name: (float(k), float(n)) for name, k, n in zip(self.muscles, self.k, self.n, strict=True)}

    def lists(self) -> tuple[list[float], list[float]]:
        """k [N/m] and n [rad/m] of the muscles in order, as lists of numbers (the start records)."""
        return [float(k) for k in self.k], [float(n) for n in self.n]

    def with_muscle(self, name: str, k: float, n: float) -> Design:
        """This design with muscle ``name`` at (k [N/m], n [rad/m])."""
        i = self.muscles.index(name)
        ks, ns = list(self.k), list(self.n)
        ks[i], ns[i] = k, n
        return dataclasses.replace(self, k=tuple(ks), n=tuple(ns))

    def radius_vectors(self, config: Configuration) -> dict[str, list]:
        """Each muscle's radius vector r of eq. (5) [m] over (ankle, knee, hip): ``config``'s own, with the
        co-designed magnitudes of ``radii`` and their own signs (numbers or CasADi)."""
        out = {m: list(config.params.radius(m)) for m in config.muscles}
        for t, (i, j) in enumerate(config.radius_slots):
            m = config.muscles[i - 3]
            out[m][j] = (1.0 if out[m][j] > 0 else -1.0) * self.radii[t]
        return out
