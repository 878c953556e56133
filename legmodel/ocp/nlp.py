"""A sparse NLP assembled from small pieces, with its derivatives built piece by piece.

Every nonlinear term of the transcribed problem belongs to one instance of a *piece*: an SX
Function ``fn(z, p, d) -> (f, g)`` of the few decision variables ``z`` that one knot or one
segment uses (gathered from the decision vector by an index matrix), the NLP parameters ``p``
and per-instance constants ``d``. The NLP is the sum of the pieces' ``f`` and the stack of their
``g``, plus linear rows ``A x``. Gradient, Jacobian and Hessian of the Lagrangian are the pieces'
own small SX derivatives, mapped over the instances and summed into the global sparsity
pattern by a constant matrix.

Why: CasADi's derivatives of the whole NLP expanded to SX cost 41-73 s per configuration at
10 x 50 (one symbolic sweep per colour over ~5e5 nodes), and the same derivatives of an MX graph
of mapped pieces evaluate ~4x slower than SX. Small SX derivatives mapped keep SX's evaluation
speed and build in about a second (measured: the reproduction notes).
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from .compiled import compile_all

__all__ = ["Piece", "SeparableNLP"]


@dataclasses.dataclass
class Piece:
    """``fn(z, p, d) -> (f, g)`` (SX) over ``index.shape[1]`` instances.

    index: decision-vector indices of z per instance (n_z, count); data: per-instance constants
    (n_d, count); lbg, ubg: bounds of g per instance (n_g, count); groups: (name, rows) of the
    consecutive row groups of g, which the NLP stacks group by group.
    """

    fn: ca.Function
    index: np.ndarray
    data: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    groups: tuple[tuple[str, int], ...] = ()

    @property
    def count(self) -> int:
        return self.index.shape[1]

    @property
    def n_g(self) -> int:
        return self.fn.size1_out(1)


def _summation(rows: np.ndarray, cols: np.ndarray, nrow: int, ncol: int) -> tuple[ca.Sparsity, ca.DM]:
    """Sparsity of the matrix with entries at (rows, cols), and the 0/1 matrix that sums the
    triplets (duplicates added) into its nonzeros (CSC order)."""
    key = cols.astype(np.int64) * nrow + rows.astype(np.int64)
    unique, inverse = np.unique(key, return_inverse=True)
    r, c = (unique % nrow).astype(int), (unique // nrow).astype(int)
    colind = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=ncol))]).astype(int)
    sp = ca.Sparsity(nrow, ncol, colind.tolist(), r.tolist())
    n_trip = key.size
    A = ca.DM(ca.Sparsity.triplet(unique.size, n_trip, inverse.astype(int).tolist(), list(range(n_trip))), 1.0)
    return sp, A


def _nonzeros(expr: ca.SX) -> tuple[ca.SX, np.ndarray, np.ndarray]:
    """Nonzeros of a sparse SX matrix as a dense column, with their rows and columns."""
    sp = expr.sparsity()
    rows, cols = np.array(sp.get_triplet()[0], int), np.array(sp.get_triplet()[1], int)
    return ca.vertcat(*expr.nonzeros()) if sp.nnz() else ca.SX(0, 1), rows, cols


def _derivatives(pc: Piece) -> tuple[list[ca.Function], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A piece's gradient, Jacobian and Hessian of the Lagrangian (nonzeros only) as Functions,
    with the rows and columns of those nonzeros."""
    z, pp, d = (ca.SX.sym(nm, pc.fn.size1_in(i)) for i, nm in enumerate(("z", "p", "d")))
    sigma, lam = ca.SX.sym("sigma"), ca.SX.sym("lam", pc.n_g)
    f_i, g_i = pc.fn(z, pp, d)
    jac_nz, jr, jc = _nonzeros(ca.jacobian(g_i, z))
    hess_nz, hr, hc = _nonzeros(ca.hessian(sigma * f_i + ca.dot(lam, g_i), z)[0])
    name = pc.fn.name()
    functions = [ca.Function(f"grad_{name}", [z, pp, d], [ca.gradient(f_i, z)]),
                 ca.Function(f"jac_{name}", [z, pp, d], [jac_nz]),
                 ca.Function(f"hess_{name}", [z, pp, d, sigma, lam], [hess_nz])]
    return functions, jr, jc, hr, hc


def _row_order(pieces: list[Piece], order: tuple[str, ...], n_linear: int) -> np.ndarray:
    """Rows of g grouped as ``order`` says, each group instance by instance, the linear rows last:
    for each position of the NLP's g, the row of the pieces' natural stacking it takes."""
    rows, row0 = {}, 0
    for pc in pieces:
        offset = 0
        for name, size in pc.groups or ((pc.fn.name(), pc.n_g),):
            inst = np.arange(pc.count)[:, None] * pc.n_g
            rows[name] = (row0 + inst + offset + np.arange(size)[None, :]).ravel()
            offset += size
        row0 += pc.n_g * pc.count
    missing = sorted(set(rows) - set(order)) if order else []
    if missing:
        raise ValueError(f"row groups {', '.join(missing)} have no place in the order {order}")
    parts = [rows[name] for name in order if name in rows] if order else list(rows.values())
    return np.concatenate(parts + [row0 + np.arange(n_linear)]).astype(int)


class SeparableNLP:
    """f(x, p) = p[0] * sum of the pieces' f; g(x, p) = the pieces' rows (grouped by ``order``) and A x.

    ``functions()`` gives CasADi's NLP dictionary and the ``grad_f``, ``jac_g``, ``hess_lag``
    options for ``nlpsol``; the scale p[0] multiplies the objective so that its derivatives
    serve every objective scale.
    """

    def __init__(self, n_x: int, n_p: int, pieces: list[Piece], linear: ca.DM, lb_lin: np.ndarray,
                 ub_lin: np.ndarray, order: tuple[str, ...] = ()) -> None:
        self.n_x, self.n_p, self.pieces, self.linear = n_x, n_p, pieces, linear
        self.perm = _row_order(pieces, order, lb_lin.size)  # position in g -> natural row
        self.inv = np.argsort(self.perm)  # natural row -> position in g
        self.lbg = np.concatenate([pc.lbg.ravel(order="F") for pc in pieces] + [lb_lin])[self.perm]
        self.ubg = np.concatenate([pc.ubg.ravel(order="F") for pc in pieces] + [ub_lin])[self.perm]
        self.n_g = self.lbg.size
        self.x, self.p = ca.MX.sym("x", n_x), ca.MX.sym("p", n_p)
        self.lam_f, self.lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.n_g)
        self._build()

    def _build(self) -> None:
        x, p = self.x, self.p
        f_terms, g_terms = [], []
        grad_rows, grad_parts = [], []
        jac_rows, jac_cols, jac_parts = [], [], []
        hess_rows, hess_cols, hess_parts = [], [], []
        derived = [_derivatives(pc) for pc in self.pieces]
        # the derivatives compiled (one gcc each, in parallel); f and g stay in the virtual machine, where
        # CasADi can still differentiate them (nlpsol asks for their gradient at set-up)
        functions = iter(compile_all([f for d in derived for f in d[0]]))
        row0 = 0
        for pc, (_, jr, jc, hr, hc) in zip(self.pieces, derived, strict=True):
            n_z, count, n_g = pc.index.shape[0], pc.count, pc.n_g
            grad_fn, jac_fn, hess_fn = (next(functions) for _ in range(3))
            Z = ca.reshape(x[pc.index.ravel(order="F").tolist()], n_z, count)
            D = ca.DM(pc.data)
            F, G = pc.fn.map(count)(Z, p, D)
            f_terms.append(ca.sum2(F))
            g_terms.append(ca.vec(G))
            LAM = ca.reshape(self.lam_g[self.inv[row0:row0 + n_g * count].tolist()], n_g, count)
            dG = grad_fn.map(count)(Z, p, D)
            dJ = jac_fn.map(count)(Z, p, D)
            dH = hess_fn.map(count)(Z, p, D, self.lam_f * p[0], LAM)
            # where each instance's entries go in the global matrices
            inst = np.arange(count)
            grad_rows.append(pc.index.ravel(order="F"))
            grad_parts.append(ca.vec(dG))
            jac_rows.append((row0 + inst[None, :] * n_g + jr[:, None]).ravel(order="F"))
            jac_cols.append(pc.index[jc, :].ravel(order="F"))
            jac_parts.append(ca.vec(dJ))
            hr_g, hc_g = pc.index[hr, :].ravel(order="F"), pc.index[hc, :].ravel(order="F")
            upper = hr_g <= hc_g  # the upper triangle of the symmetric sum
            hess_rows.append(hr_g[upper])
            hess_cols.append(hc_g[upper])
            hess_parts.append(ca.vec(dH)[np.nonzero(upper)[0].tolist()])
            row0 += n_g * count
        lin = self.linear
        lr, lc = (np.array(v, int) for v in lin.sparsity().get_triplet())
        self.f = p[0] * sum(f_terms[1:], f_terms[0])
        self.g = ca.vertcat(*g_terms, ca.mtimes(lin, x))[self.perm.tolist()]
        # gradient of f: the pieces' gradients summed into x
        sp, A = _summation(np.concatenate(grad_rows), np.zeros(sum(r.size for r in grad_rows), int), self.n_x, 1)
        grad = ca.densify(ca.MX(sp, ca.mtimes(A, ca.vertcat(*grad_parts)))) * p[0]
        # Jacobian of g: piece entries, then the constant linear rows
        rows = self.inv[np.concatenate(jac_rows + [lr + row0])]
        cols = np.concatenate(jac_cols + [lc])
        sp, A = _summation(rows, cols, self.n_g, self.n_x)
        jac = ca.MX(sp, ca.mtimes(A, ca.vertcat(*jac_parts, ca.DM(lin.nonzeros()))))
        sp, A = _summation(np.concatenate(hess_rows), np.concatenate(hess_cols), self.n_x, self.n_x)
        hess = ca.MX(sp, ca.mtimes(A, ca.vertcat(*hess_parts)))
        self.grad_f = ca.Function("nlp_grad_f", [x, p], [self.f, grad], ["x", "p"], ["f", "grad_f_x"])
        self.jac_g = ca.Function("nlp_jac_g", [x, p], [self.g, jac], ["x", "p"], ["g", "jac_g_x"])
        self.hess_lag = ca.Function("nlp_hess_l", [x, p, self.lam_f, self.lam_g], [hess],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        self.objective = ca.Function("f", [x, p], [self.f])

    def problem(self) -> dict:
        """CasADi's NLP dictionary."""
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}

    def derivative_options(self) -> dict:
        return {"grad_f": self.grad_f, "jac_g": self.jac_g, "hess_lag": self.hess_lag}
