"""Transcriptions: how the per-point model is mapped over the mesh (Section III-C).

Each transcription turns a stage (its layout, per-point functions and collocation scheme) into
``nlp.Piece``s: one per knot (dynamics and path constraints at the knot, its share of the cost
quadrature and of the time cost) and one per segment (collocation defects, the midpoint, eq. (44)
between the points). Linear rows (equal steps within a task, eq. (42), the design chain of
eq. (25)) are the problem's own. The problem never asks which transcription it holds.

- ``Separated``: accelerations (and midpoint states) are variables; the dynamics are implicit
  residuals, eqs. (1) and (4) as force balances (the chosen form: sparse, well scaled).
- ``Compressed``: accelerations from the explicit dynamics, midpoints implied (the textbook form,
  kept for the benchmark).
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .collocation import HermiteSimpson, Trapezoidal
from .cost import Shares, fixed_design, named, weights_in
from .layout import Layout
from .nlp import Piece
from .path import LIMIT_HULL_RAD, SLACK_HULL, SLACK_HULL_M, SLACK_SCALE_M, PathFunctions, limits_between

__all__ = ["Separated", "Compressed", "TRANSCRIPTIONS", "TranscriptionInput", "transcription", "Gather", "Rows",
           "linear_rows"]


@dataclasses.dataclass
class Rows:
    """A named group of constraint rows of one piece, with its bounds (scalars or per row)."""

    name: str
    expr: ca.SX
    lo: float | np.ndarray
    hi: float | np.ndarray


def _piece(name: str, gat: Gather, z: ca.SX, p: ca.SX, d: ca.SX, data: np.ndarray, f: ca.SX,
           rows: list[Rows]) -> Piece:
    """The piece ``name`` of one instance's cost share ``f`` and its row groups ``rows``."""
    fn = ca.Function(name, [z, p, d], [f, ca.vertcat(*(r.expr for r in rows))])
    sizes = [r.expr.shape[0] for r in rows]
    lo = np.concatenate([np.broadcast_to(r.lo, (n,)) for r, n in zip(rows, sizes, strict=True)] + [np.zeros(0)])
    hi = np.concatenate([np.broadcast_to(r.hi, (n,)) for r, n in zip(rows, sizes, strict=True)] + [np.zeros(0)])
    count = gat.count
    return Piece(fn, gat.index(), data, lo[:, None].repeat(count, axis=1), hi[:, None].repeat(count, axis=1),
                 tuple((r.name, n) for r, n in zip(rows, sizes, strict=True)))


class Gather:
    """The variables one piece instance uses: named parts of the layout, column by column."""

    def __init__(self, layout: Layout, count: int) -> None:
        self.layout, self.count, self.parts = layout, count, []

    def add(self, key: str, block: str, cols: np.ndarray, rows: list[int] | None = None) -> None:
        b = self.layout[block]
        rows = list(range(b.shape[0])) if rows is None else list(rows)
        self.parts.append((key, b, np.asarray(cols, int), rows))

    def index(self) -> np.ndarray:
        return np.vstack([b.columns(cols)[rows, :] for _, b, cols, rows in self.parts if rows])

    def symbols(self) -> tuple[ca.SX, dict[str, ca.SX]]:
        """z and the physical value of each part (decision value times the block's scale)."""
        zs, views = [], {}
        for key, b, _, rows in self.parts:
            z = ca.SX.sym(key, len(rows))
            zs.append(z)
            views[key] = z * ca.DM(b.scale[rows, 0]) if rows else ca.SX(0, 1)
        return ca.vertcat(*zs), views


@dataclasses.dataclass(frozen=True)
class TranscriptionInput:
    """What a transcription needs of one stage's problem (``problem.StageProblem`` builds it).

    layout: the decision variables; path: the per-point Functions; scheme: the collocation scheme;
    N: segments per task; K: segments in all; n_p: size of the NLP's parameters (``cost.n_parameters``);
    n_u: inputs per point; codesign: the design is a decision (``log_gamma``), else an NLP parameter;
    free_midpoint_rows: inputs whose midpoint value is a variable (``StageProblem.free_midpoint_rows``);
    slack_between: eq. (44) between the points too; summed: the path cost summed over the points
    (``Method.path_cost``); q_bounds: joint limits of eq. (43) on the trajectory [rad];
    limits_between: eq. (43) between the points too (``path.limits_between``).
    """

    layout: Layout
    path: PathFunctions
    scheme: HermiteSimpson | Trapezoidal
    N: int
    K: int
    n_p: int
    n_u: int
    codesign: bool
    free_midpoint_rows: tuple[int, ...]
    slack_between: bool
    summed: bool
    q_bounds: tuple[np.ndarray, np.ndarray]
    limits_between: bool = False


class _Transcription:
    """What both transcriptions share: the design per instance, the knot piece's cost shares."""

    name = ""
    implicit = False
    order: tuple[str, ...] = ()  # row groups in the order the NLP stacks them

    def __init__(self, inp: TranscriptionInput) -> None:
        self.inp = inp

    def _gamma(self, v: dict, p: ca.SX) -> ca.SX:
        if self.inp.codesign:
            return 10 ** v["log_gamma"]
        return fixed_design(p)  # the fixed stage's design is an NLP parameter (empty if none)

    def _knot_gather(self) -> Gather:
        inp, K = self.inp, self.inp.K
        k = np.arange(K + 1)
        gat = Gather(inp.layout, K + 1)
        gat.add("h_prev", "h", np.maximum(k - 1, 0))
        gat.add("h_next", "h", np.minimum(k, K - 1))
        for name in ("S", "V", "A", "W") if self.implicit else ("S", "V", "W"):
            gat.add(name, name, k)
        if inp.codesign:
            gat.add("log_gamma", "log_gamma", k)
        return gat

    @property
    def shares(self) -> Shares:
        """Each point's share of the cost's integrals (``cost.Shares``)."""
        inp = self.inp
        return Shares(inp.N, inp.K, inp.scheme.knot_weight, inp.scheme.mid_weight, inp.summed)

    def _knot_piece(self) -> Piece:
        inp = self.inp
        gat = self._knot_gather()
        z, v = gat.symbols()
        p, d = ca.SX.sym("p", inp.n_p), ca.SX.sym("d", 3)
        g, wt = self._gamma(v, p), weights_in(p)
        c_lo, c_hi = inp.path.bounds()
        if self.implicit:
            res, L, c = inp.path.implicit(v["S"], v["V"], v["A"], v["W"], g, wt)
            rows = [Rows("R", res, 0.0, 0.0)]  # eqs. (1), (4) at the knot, implicit
        else:
            _, L, c = inp.path.explicit(v["S"], v["V"], v["W"], g, wt)
            rows = []
        rows.append(Rows("C", c, c_lo, c_hi))  # eqs. (44), (45) at the knot
        shares = self.shares
        f = shares.knot(L, named(wt), d, v["h_prev"], v["h_next"])  # eqs. (23)-(25), (39), (40)
        return _piece("knot", gat, z, p, d, shares.knot_data(), f, rows)

    def _segment_symbols(self) -> tuple:
        """A segment's gather, its variables (z, by name v), the NLP parameters p, the design g and
        the weights: what both transcriptions' segment pieces start from."""
        gat = self._segment_gather()
        z, v = gat.symbols()
        p = ca.SX.sym("p", self.inp.n_p)
        return gat, z, v, p, self._gamma(v, p), weights_in(p)

    def _segment_gather(self) -> Gather:
        inp, K = self.inp, self.inp.K
        k = np.arange(K)
        gat = Gather(inp.layout, K)
        gat.add("h", "h", k)
        names = ("S", "V", "A") if self.implicit else ("S", "V")
        for name in names:
            gat.add(name + "0", name, k)
        for name in names:
            gat.add(name + "1", name, k + 1)
        gat.add("W0", "W", k)
        gat.add("W1", "W", k + 1)
        if "WC" in inp.layout:
            gat.add("WC", "WC", k)
        if self.implicit and inp.scheme.has_midpoint:
            for name in ("SC", "VC", "AC"):
                gat.add(name, name, k)
        if inp.codesign:
            gat.add("log_gamma", "log_gamma", k)  # segment k uses the knot's copy k
        return gat

    def _midpoint_input(self, v: dict) -> ca.SX:
        """Midpoint efforts: free rows from WC, the others the mean of the knots (piecewise linear)."""
        mean = 0.5 * (v["W0"] + v["W1"])
        free = {r: i for i, r in enumerate(self.inp.free_midpoint_rows)}
        return ca.vertcat(*[v["WC"][free[r]] if r in free else mean[r] for r in range(self.inp.n_u)])

    def _slack_rows(self, v: dict, g: ca.SX, a0, a1, ac, split: bool) -> list[Rows]:
        """Eq. (44) between the points (``path.SLACK_HULL``): one group, or one per hull row (``split``)."""
        inp = self.inp
        fn = inp.path.slack_between(inp.scheme) if inp.slack_between else None
        if fn is None:
            return []
        rows = fn(v["h"], v["S0"], v["V0"], a0, v["S1"], v["V1"], a1, ac, g)
        lo = -SLACK_HULL_M / SLACK_SCALE_M
        if not split:
            return [Rows("slack", rows, lo, np.inf)]
        n = rows.shape[0] // len(SLACK_HULL)
        return [Rows(f"slack{j}", rows[j * n:(j + 1) * n], lo, np.inf) for j in range(len(SLACK_HULL))]

    def _limit_rows(self, v: dict, a0, a1, ac) -> list[Rows]:
        """Eq. (43) between the points (``path.limits_between``), where asked for."""
        inp = self.inp
        fn = limits_between(inp.scheme, v["S0"].shape[0], *inp.q_bounds) if inp.limits_between else None
        if fn is None:
            return []
        return [Rows("qlim", fn(v["h"], v["S0"], v["V0"], a0, v["S1"], v["V1"], a1, ac), -LIMIT_HULL_RAD, np.inf)]

    def pieces(self) -> list[Piece]:
        return [self._knot_piece(), self._segment_piece()]

    def _segment_piece(self) -> Piece:
        raise NotImplementedError


class Separated(_Transcription):
    """Accelerations and midpoint states as variables: implicit dynamics at every point."""

    name = "separated"
    implicit = True
    #: the rows in the order of the whole-NLP build before 0.5.0 (same KKT structure, so the same
    #: pivoting in MUMPS: with rows in piece order the multi-start fell into other basins)
    order = ("R", "SCdef", "VCdef", "Rc", "ds", "dv", "C", "Cc", "slack0", "slack1", "slack2", "qlim")

    def _segment_piece(self) -> Piece:
        inp, method, sc_ = self.inp, self.inp.scheme, self.inp.path.scales
        gat, z, v, p, g, wt = self._segment_symbols()
        knots = (v["h"], v["S0"], v["V0"], v["A0"], v["S1"], v["V1"], v["A1"])
        rows, f, ac = [], ca.SX(0), v["A0"]  # trapezoidal: no midpoint acceleration
        if method.has_midpoint:
            sc, vc = method.midpoint_state(*knots)
            res, Lc, cc = inp.path.implicit(v["SC"], v["VC"], v["AC"], self._midpoint_input(v), g, wt)
            rows += [Rows("SCdef", (v["SC"] - sc) / sc_.s, 0.0, 0.0),  # the interpolant's midpoint
                     Rows("VCdef", (v["VC"] - vc) / sc_.v, 0.0, 0.0),
                     Rows("Rc", res, 0.0, 0.0)]  # eqs. (1), (4) at the midpoint
            f, ac = self.shares.midpoint(Lc, v["h"]), v["AC"]
        ds, dv = method.defects(*knots, ac if method.has_midpoint else None)
        rows += [Rows("ds", ds / sc_.s, 0.0, 0.0), Rows("dv", dv / sc_.v, 0.0, 0.0)]  # eq. (20), collocated
        if method.has_midpoint:
            rows.append(Rows("Cc", cc, *inp.path.bounds()))  # eqs. (44), (45) at the midpoint
        rows += self._slack_rows(v, g, v["A0"], v["A1"], ac, split=True)
        rows += self._limit_rows(v, v["A0"], v["A1"], ac)
        return _piece("segment", gat, z, p, ca.SX.sym("d", 0), np.zeros((0, inp.K)), f, rows)


class Compressed(_Transcription):
    """Accelerations from the explicit dynamics, midpoints implied by the knots."""

    name = "compressed"
    implicit = False
    order = ("ds", "dv", "slack", "C", "Cc", "Qc", "qlim")

    def _segment_piece(self) -> Piece:
        inp, method, sc_ = self.inp, self.inp.scheme, self.inp.path.scales
        gat, z, v, p, g, wt = self._segment_symbols()
        a0 = inp.path.explicit(v["S0"], v["V0"], v["W0"], g, wt)[0]
        a1 = inp.path.explicit(v["S1"], v["V1"], v["W1"], g, wt)[0]
        knots = (v["h"], v["S0"], v["V0"], a0, v["S1"], v["V1"], a1)
        rows, f, ac = [], ca.SX(0), a0
        if method.has_midpoint:
            sc, vc = method.midpoint_state(*knots)
            ac, Lc, cc = inp.path.explicit(sc, vc, self._midpoint_input(v), g, wt)
            f = self.shares.midpoint(Lc, v["h"])
        ds, dv = method.defects(*knots, ac if method.has_midpoint else None)
        rows += [Rows("ds", ds / sc_.s, 0.0, 0.0), Rows("dv", dv / sc_.v, 0.0, 0.0)]  # eq. (20), collocated
        rows += self._slack_rows(v, g, a0, a1, ac, split=False)
        if method.has_midpoint:  # eqs. (44), (45) and (43) at the midpoint
            rows += [Rows("Cc", cc, *inp.path.bounds()), Rows("Qc", sc[:3], *inp.q_bounds)]
        rows += self._limit_rows(v, a0, a1, ac)
        return _piece("segment", gat, z, p, ca.SX.sym("d", 0), np.zeros((0, inp.K)), f, rows)


TRANSCRIPTIONS = {"separated": Separated, "compressed": Compressed}


def transcription(name: str) -> type[_Transcription]:
    try:
        return TRANSCRIPTIONS[name]
    except KeyError:
        raise ValueError(f"unknown formulation {name!r}; choose {' or '.join(TRANSCRIPTIONS)}") from None


def linear_rows(lay: Layout, N: int, moves: list[int], T_max: float,
                periodic: list[int] | tuple[int, ...] = ()) -> tuple[ca.DM, np.ndarray, np.ndarray]:
    """Equal steps within a task, eq. (42) on the total of the tasks ``moves`` (every one but the
    holds, whose durations are fixed), the design chain of eq. (25), and the rows ``periodic`` of S
    equal at both ends (eqs. 26 and 30 with x_init = x_final free)."""
    K = lay["h"].shape[1]
    h = lay["h"]
    rows, cols, vals, lo, hi = [], [], [], [], []

    def row(entries: list[tuple[int, float]], lb: float, ub: float) -> None:
        r = len(lo)
        for c, v in entries:
            rows.append(r)
            cols.append(int(c))
            vals.append(v)
        lo.append(lb)
        hi.append(ub)

    hc = h.columns()[0]
    # in a hold these rows join fixed steps (lb = ub), rows without a free variable; leaving them out
    # moved IPOPT's path (config 3 with its squats held: 3000 iterations instead of 260), so they stay
    for k in (k for k in range(K - 1) if (k + 1) % N):
        row([(hc[k], h.scale[0, k]), (hc[k + 1], -h.scale[0, k + 1])], 0.0, 0.0)
    row([(hc[i * N], N * h.scale[0, i * N]) for i in moves], 0.0, T_max)
    if "log_gamma" in lay:
        g = lay["log_gamma"].columns()
        for k in range(K):
            for j in range(g.shape[0]):
                row([(g[j, k + 1], 1.0), (g[j, k], -1.0)], 0.0, 0.0)
    s, sc = lay["S"].columns(), lay["S"].scale
    for j in periodic:
        row([(s[j, 0], sc[j, 0]), (s[j, -1], -sc[j, -1])], 0.0, 0.0)
    return ca.DM.triplet(rows, cols, vals, len(lo), lay.size), np.array(lo), np.array(hi)
