"""The decision vector as named, scaled blocks, and a trajectory in physical units.

No index arithmetic in the problem code: the transcription asks the layout for the
decision-vector indices of a block's columns (to gather the variables one knot or segment uses).
"""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["Guess", "Layout", "Block"]


@dataclasses.dataclass
class Guess:
    """A trajectory on the collocation grid, in physical units.

    T: task durations [s] (n_tasks,); S, V: coordinates and rates at the knots (n_s, K + 1);
    U: inputs at the knots (n_u, K + 1), joint torques [N m] for the rigid stage, motor torques
    tau_m [N m] otherwise; UC: inputs at the segment midpoints (n_u, K); gamma: design
    (k..., n..., then any co-designed radii) of the co-designed actuators, physical units, or None.
    """

    T: np.ndarray
    S: np.ndarray
    V: np.ndarray
    U: np.ndarray
    UC: np.ndarray
    gamma: np.ndarray | None = None
    #: optional accelerations at the knots and midpoint (s, v, a); ``StageProblem.points`` (and
    #: so packing, refinement, results and verification) takes them as they are instead of
    #: recomputing them from the dynamics, which for the stiff actuator coordinates turns small
    #: interpolation errors into huge accelerations
    A: np.ndarray | None = None
    mid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    def from_points(cls, T: np.ndarray, s: np.ndarray, v: np.ndarray, a: np.ndarray, u: np.ndarray,
                    gamma: np.ndarray | None) -> Guess:
        """A guess from values at every collocation point in time order (knots even, midpoints odd),
        the layout of ``StageProblem.points`` and of the result files; physical units as above."""
        s, v, a, u = (np.array(x, float) for x in (s, v, a, u))
        mid = (s[:, 1::2], v[:, 1::2], a[:, 1::2])
        return cls(np.array(T, float), s[:, 0::2], v[:, 0::2], u[:, 0::2], u[:, 1::2],
                   None if gamma is None else np.array(gamma, float), a[:, 0::2], mid)

    def copy(self) -> Guess:
        c = lambda x: None if x is None else np.array(x, float)  # noqa: E731
        mid = None if self.mid is None else tuple(c(m) for m in self.mid)
        return Guess(c(self.T), c(self.S), c(self.V), c(self.U), c(self.UC), c(self.gamma), c(self.A), mid)


class Block:
    """One named matrix of decision variables: physical value = scale * decision value."""

    def __init__(self, name: str, shape: tuple[int, int], offset: int, scale: float | np.ndarray,
                 lb: float | np.ndarray, ub: float | np.ndarray) -> None:
        self.name, self.shape, self.offset = name, shape, offset
        self.scale = np.broadcast_to(np.asarray(scale, float).reshape(-1, 1) if np.ndim(scale) else scale, shape)
        self.lb = np.broadcast_to(lb, shape).astype(float).copy()
        self.ub = np.broadcast_to(ub, shape).astype(float).copy()

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    def columns(self, cols: np.ndarray | slice | None = None) -> np.ndarray:
        """Decision-vector indices of the block's columns: (rows, len(cols)), column-major storage."""
        idx = self.offset + np.arange(self.size).reshape(self.shape, order="F")
        return idx if cols is None else idx[:, cols]


class Layout:
    """Named, scaled blocks of the decision vector."""

    def __init__(self) -> None:
        self.blocks: dict[str, Block] = {}
        self.size = 0

    def add(self, name: str, shape: tuple[int, int], scale: float | np.ndarray = 1.0,
            lb: float | np.ndarray = -np.inf, ub: float | np.ndarray = np.inf) -> Block:
        block = Block(name, shape, self.size, scale, lb, ub)
        self.blocks[name] = block
        self.size += block.size
        return block

    def __contains__(self, name: str) -> bool:
        return name in self.blocks

    def __getitem__(self, name: str) -> Block:
        return self.blocks[name]

    def _flatten(self, values: dict[str, np.ndarray], attr: str | None) -> np.ndarray:
        out = np.zeros(self.size)
        for name, b in self.blocks.items():
            val = getattr(b, attr) if attr else np.broadcast_to(values[name], b.shape)
            out[b.offset:b.offset + b.size] = np.asarray(val / b.scale).ravel(order="F")
        return out

    def pack(self, values: dict[str, np.ndarray]) -> np.ndarray:
        return self._flatten(values, None)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._flatten({}, "lb"), self._flatten({}, "ub")

    def unpack(self, x: np.ndarray) -> dict[str, np.ndarray]:
        x = np.asarray(x).ravel()
        return {name: x[b.offset:b.offset + b.size].reshape(b.shape, order="F") * b.scale
                for name, b in self.blocks.items()}
