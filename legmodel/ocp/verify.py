"""Checks of a solved trajectory that do not trust the optimiser.

- re-simulation with CVODES of every segment, and of every task open-loop;
- every constraint on a grid eight times finer than the collocation;
- energy bookkeeping on the complete (energy-conserving) model;
- the energies of Table IV with the exact positive part of the power (eq. 31 unsmoothed).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from ..model.design import Design
from ..model.system import ActuatedSystem, get_system
from .collocation import quadratic_inputs
from .problem import Guess, StageProblem, StageResult

__all__ = ["fine_grid", "energies", "verify", "resimulate", "simpson", "VerifiedSolve", "verified_solve",
           "limits_broken", "failures", "CHECK_NAMES", "check_names"]

SUB = 8  # fine-grid intervals per segment

#: What each constraint check on the fine grid may miss by. Between collocation points the
#: interpolant is not constrained (but for the muscle slack, held within ``SLACK_HULL_M`` of it
#: on refined meshes), so these are looser than IPOPT's tolerance at the points.
TOLERANCES = {"joint_limits_rad": 1e-3, "zmp_m": 1e-3, "delta_ma_m": 1e-4, "T_total_s": 1e-6, "T_task_s": 1e-6,
              "waypoints_rad": 1e-6, "boundary": 1e-6}
#: Each check in a reader's words, short enough for a table's cell.
CHECK_NAMES = {"joint_limits_rad": "joint limits", "zmp_m": "ZMP in the foot", "delta_ma_m": "muscle slack",
               "T_total_s": "total time", "T_task_s": "task time", "waypoints_rad": "waypoints",
               "boundary": "start and end", "energy_balance": "energy balance"}


def check_names(keys) -> str:
    """The failed checks ``keys`` (a verification record's ``failed_checks``) in words, comma-separated."""
    return ", ".join(CHECK_NAMES.get(k, k) for k in keys)


#: A hold [rad]: its interpolant is at rest by construction (bounds at the knots, the defects between),
#: so what is checked is the model's: each of the hold's segments integrated from its knot under the
#: optimal inputs (``resimulate``) must stay within this of the held pose, as the fine grid's joint
#: limits must. Checked only where there are holds.
HOLD_TOLERANCE = 1e-3


def fine_grid(problem: StageProblem, sol: Guess, sub: int = SUB) -> dict[str, np.ndarray]:
    """The collocation interpolant sampled ``sub`` times per segment (knots included)."""
    sys_, K = problem.system, problem.K
    gamma = np.zeros(0) if sol.gamma is None else sol.gamma
    pts = problem.points(sol)
    a, t_knot, h = pts["a"], problem.time_grid(sol.T), pts["h"]
    A0, AC, A1 = a[:, 0:-1:2], a[:, 1::2], a[:, 2::2]
    S0, S1, V0, V1 = sol.S[:, :-1], sol.S[:, 1:], sol.V[:, :-1], sol.V[:, 1:]
    t_all, s_all, v_all, a_all, u_all = [], [], [], [], []
    for j in range(sub):
        sigma = j / sub
        s, v, acc = problem.method.dense(h, S0, V0, A0, S1, V1, A1, AC, sigma)
        t_all.append(t_knot[:-1] + sigma * h)
        s_all.append(s)
        v_all.append(v)
        a_all.append(acc)
        u_all.append(quadratic_inputs(sol.U[:, :-1], sol.UC, sol.U[:, 1:], sigma))
    order = lambda xs: np.stack(xs, axis=-1).reshape(xs[0].shape[:-1] + (K * sub,))  # noqa: E731
    t = np.concatenate([np.stack(t_all, axis=-1).ravel(), t_knot[-1:]])
    s = np.concatenate([order(s_all), sol.S[:, -1:]], axis=1)
    v = np.concatenate([order(v_all), sol.V[:, -1:]], axis=1)
    acc = np.concatenate([order(a_all), a[:, -1:]], axis=1)
    u = np.concatenate([order(u_all), sol.U[:, -1:]], axis=1)
    n = t.size
    f = np.array(sys_.acceleration.map(n)(s, v, u, gamma))
    return {"t": t, "s": s, "v": v, "a": acc, "u": u, "a_dynamics": f, "gamma": gamma}


def simpson(t: np.ndarray, y: np.ndarray) -> float:
    """Composite Simpson on pairs of equal sub-intervals (the fine grid is uniform per segment)."""
    t0, tm, t1 = t[0:-1:2], t[1::2], t[2::2]
    y0, ym, y1 = y[..., 0:-1:2], y[..., 1::2], y[..., 2::2]
    del tm
    return float(np.sum((t1 - t0) / 6 * (y0 + 4 * ym + y1)))


def energies(problem: StageProblem, sol: Guess, grid: dict | None = None) -> dict[str, float]:
    """E_SEA, E_MA, E_total [J] and the mean powers [W] of Table IV, exact positive part (eqs. 31-32);
    with holds also E_holds [J], the part of E_total spent while holding."""
    sys_ = problem.system
    if not isinstance(sys_, ActuatedSystem):
        raise ValueError("energies need an actuated stage")
    grid = grid or fine_grid(problem, sol)
    n = grid["t"].size
    P = np.array(sys_.power.map(n)(grid["s"], grid["v"], grid["u"], grid["gamma"]))
    P_plus = np.maximum(P, 0.0)
    kinds = np.array([a.kind for a in sys_.actuators])
    per = np.array([simpson(grid["t"], P_plus[i]) for i in range(P.shape[0])])
    T_total = float(np.sum(sol.T))
    e_sea, e_ma = float(per[kinds == "SEA"].sum()), float(per[kinds == "MA"].sum())
    out = {"E_SEA": e_sea, "E_MA": e_ma, "E_total": e_sea + e_ma, "T_total": T_total}
    for key in ("SEA", "MA", "total"):
        out[f"P_mean_{key}"] = out[f"E_{key}"] / T_total
    out["E_per_actuator"] = {a.name: float(e) for a, e in zip(sys_.actuators, per, strict=True)}
    if problem.tasks.holds:  # the part spent while holding
        total, N = P_plus.sum(axis=0), problem.N
        held = (i for i in range(problem.tasks.n_tasks) if problem.tasks.hold(i))
        spans = [slice(i * N * SUB, (i + 1) * N * SUB + 1) for i in held]
        out["E_holds"] = float(sum(simpson(grid["t"][sp], total[sp]) for sp in spans))
    return out


def _limits_broken(problem: StageProblem, q: np.ndarray) -> float:
    """How far the joint angles ``q`` (3 x n) [rad] go past eq. (43)'s limits at most."""
    lp, st = problem.leg_params, problem.settings
    q_lo = np.array([lp.q_min[0], min(lp.q_min[1], st.theta2_min), lp.q_min[2]])[:, None]
    return float(np.max(np.maximum(q_lo - q, 0) + np.maximum(q - np.array(lp.q_max)[:, None], 0)))


def limits_broken(problem: StageProblem, sol: Guess) -> float:
    """Eq. (43)'s check alone on the fine grid [rad] (``verify``'s joint_limits_rad): cheap enough to
    decide whether a solution needs the limits held between the points."""
    return _limits_broken(problem, fine_grid(problem, sol)["s"][:3])


def _constraint_violations(problem: StageProblem, sol: Guess, grid: dict) -> dict[str, float]:
    sys_, st = problem.system, problem.settings
    s, v, acc = grid["s"], grid["v"], grid["a"]
    viol = {"joint_limits_rad": _limits_broken(problem, s[:3])}
    n = grid["t"].size
    zmp = np.array(problem.path.zmp.map(n)(s, v, acc, grid["gamma"])).ravel()
    lo, hi = st.zmp_bounds_rigid if problem.stage == "rigid" else st.zmp_bounds
    viol["zmp_m"] = float(np.max(np.maximum(lo - zmp, 0) + np.maximum(zmp - hi, 0)))
    if isinstance(sys_, ActuatedSystem):
        delta = np.array(sys_.elongation.map(n)(s, grid["gamma"]))
        ma = [i for i, a in enumerate(sys_.actuators) if a.kind == "MA"]
        viol["delta_ma_m"] = float(np.max(np.maximum(-delta[ma], 0), initial=0.0))
    moves = problem.tasks.moves  # eqs. (41)-(42) bound the moves; a hold's duration is fixed
    viol["T_total_s"] = float(max(np.sum(sol.T[moves]) - st.T_max, 0.0))
    viol["T_task_s"] = float(max(np.max(st.T_task_min - sol.T[moves]), 0.0))
    way = problem.tasks.as_array()
    at = sol.S[:2, ::problem.N]
    viol["waypoints_rad"] = float(np.max(np.abs(at - way.T)))
    ends = np.abs(sol.S[:, [0, -1]])
    ends[problem.periodic_rows] = np.abs(sol.S[problem.periodic_rows, 0] - sol.S[problem.periodic_rows, -1])[:, None]
    viol["boundary"] = float(max(ends.max(), np.abs(sol.V[:, [0, -1]]).max()))  # periodic rows: equal ends
    # dynamics between collocation points: interpolated acceleration against eq. (1)/(4)
    scale = problem.path.scales.a[:, None]
    viol["dynamics_fine_grid_scaled"] = float(np.max(np.abs(grid["a"] - grid["a_dynamics"]) / scale))
    return viol


def _hold_violation(problem: StageProblem, sol: Guess, grid: dict, drift: float) -> float:
    """How far the holds are from rest: on the fine grid, the largest joint motion from the hold's
    start [rad], its rate [rad/s] times 1 s and the duration's error [s]; and the model's own
    ``drift`` [rad] (``resimulate``). A drift that is not a number fails."""
    if np.isnan(drift):
        return float("inf")
    N, worst = problem.N, drift
    for i in range(problem.tasks.n_tasks):
        if not problem.tasks.hold(i):
            continue
        span = slice(i * N * SUB, (i + 1) * N * SUB + 1)
        q, qd = grid["s"][:3, span], grid["v"][:3, span]
        worst = max(worst, float(np.abs(q - q[:, :1]).max()), float(np.abs(qd).max()),
                    abs(float(sol.T[i]) - problem.tasks.hold(i)))
    return worst


def segment_flow(sys_: ActuatedSystem, sub: int = SUB, rtol: float = 1e-9, atol: float = 1e-10) -> ca.Function:
    """One segment's motion under its quadratic inputs, eq. (20) integrated by CVODES (BDF; the MA
    motor modes are stiff): (x0 = [s, v], p = [h [s], u0, uc, u1 [N m], gamma]) -> states [s, v]
    (rad, m; rad/s, m/s) at sigma = 1/sub, ..., 1 of the segment.

    The same acceleration function as the optimiser, but an independent integrator with its own
    error control; mapped over all segments in one call (scipy's per-segment loop spent ~30 s
    in Python at 10 x 50).
    """
    n_s, n_u, n_g = sys_.n_s, sys_.n_u, sys_.n_gamma
    x, sigma, h = ca.SX.sym("x", 2 * n_s), ca.SX.sym("sigma"), ca.SX.sym("h")
    u0, uc, u1, g = ca.SX.sym("u0", n_u), ca.SX.sym("uc", n_u), ca.SX.sym("u1", n_u), ca.SX.sym("g", n_g)
    a = sys_.acceleration(x[:n_s], x[n_s:], quadratic_inputs(u0, uc, u1, sigma), g)
    dae = {"x": x, "t": sigma, "p": ca.vertcat(h, u0, uc, u1, g), "ode": h * ca.vertcat(x[n_s:], a)}
    grid = [j / sub for j in range(1, sub + 1)]
    return ca.integrator("segment_flow", "cvodes", dae, 0.0, grid, {"reltol": rtol, "abstol": atol})


def resimulate(problem: StageProblem, sol: Guess, model: str | None = None,
               drift_deg: float = 1.0, grid: dict | None = None) -> dict[str, object]:
    """Integrate each segment from its collocated start under the optimal inputs.

    Returns the largest end-of-segment state errors (joint angle [rad], all coordinates scaled)
    and, per task, how long an open-loop simulation from the task's first knot stays within
    ``drift_deg`` degrees of the collocated joint angles (checked at the fine grid's times).
    """
    sys_ = problem.system if model is None else get_system(
        None if problem.stage == "rigid" else problem.config, problem.leg_params, model)
    K, N = problem.K, problem.N
    gamma = np.zeros(0) if sol.gamma is None else sol.gamma
    t_knot = problem.time_grid(sol.T)
    h = np.diff(t_knot)
    flow = segment_flow(sys_)
    params = np.vstack([h[None, :], sol.U[:, :-1], sol.UC, sol.U[:, 1:], np.repeat(gamma[:, None], K, axis=1)])
    x0 = np.vstack([sol.S[:, :-1], sol.V[:, :-1]])
    ends = np.array(flow.map(K)(x0=x0, p=params)["xf"])[:, SUB - 1::SUB]  # each segment's end state
    ref = np.vstack([sol.S[:, 1:], sol.V[:, 1:]])
    scale = np.concatenate([problem.path.scales.s, problem.path.scales.v])[:, None]
    q_seg = np.abs(ends[:3] - ref[:3]).max(axis=0)  # per segment [rad]
    q_err = float(np.max(q_seg))
    s_err = float(np.max(np.abs(ends - ref) / scale))
    grid = grid or fine_grid(problem, sol)
    stay = []
    for i in range(problem.tasks.n_tasks):  # open loop: segment after segment from the task's first knot
        x = np.concatenate([sol.S[:, i * N], sol.V[:, i * N]])
        t_out, q_out = [], []
        for k in range(i * N, (i + 1) * N):
            xs = np.array(flow(x0=x, p=params[:, k])["xf"])
            t_out.append(t_knot[k] + h[k] * np.arange(1, SUB + 1) / SUB)
            q_out.append(xs[:3])
            x = xs[:, -1]
        t_sim, q_sim = np.concatenate(t_out), np.hstack(q_out)
        q_ref = grid["s"][:3, i * N * SUB + 1:(i + 1) * N * SUB + 1]  # the fine grid at the same times
        bad = np.nonzero(np.abs(q_sim - q_ref).max(axis=0) > np.deg2rad(drift_deg))[0]
        stay.append(float((t_sim[bad[0]] if bad.size else t_knot[(i + 1) * N]) - t_knot[i * N]))
    out = {"segment_max_q_error_rad": q_err, "segment_max_state_error_scaled": s_err,
           "open_loop_within_1deg_s": stay, "model": sys_.model}
    if problem.tasks.holds:  # how far each hold's segments drift from rest under the model
        held = [k for k in range(K) if problem.tasks.hold(k // N)]
        out["hold_drift_rad"] = float(q_seg[held].max())
    return out


def _balance_terms(sys_: ActuatedSystem, s, v, u, g) -> tuple[np.ndarray, ...]:
    n = s.shape[1]
    shaft = np.array(sys_.shaft_power.map(n)(s, v, u, g)).sum(axis=0)
    friction = np.array(sys_.friction_power.map(n)(v, g)).ravel()
    total = sum(np.array(x).ravel() for x in sys_.energy.map(n)(s, v, g))
    if sys_.model == "paper":
        source = np.einsum("ij,ij->j", v[:3], np.array(sys_.leg.coriolis.map(n)(s[:3], v[:3])))
    else:
        source = np.zeros(n)
    return shaft, friction, source, total


def energy_balance(problem: StageProblem, sol: Guess, grid: dict | None = None) -> dict[str, float]:
    """Motor work - friction = change of kinetic, potential and spring energy (complete model).

    Power terms are integrated twice: with the scheme's own quadrature over the collocation
    points, where the dynamics hold exactly (the check), and on the fine grid of the
    interpolant (a diagnostic of how well the interpolant between points obeys the dynamics).
    The trajectory satisfies the chosen leg model; for the paper model (no Coriolis terms) the
    balance closes only after adding the power qd . C(q, qd) qd that the paper model does not
    conserve, which is reported as ``paper_model_source_J``.
    """
    sys_ = problem.system
    if not isinstance(sys_, ActuatedSystem):
        raise ValueError("the energy balance needs an actuated stage")
    g = np.zeros(0) if sol.gamma is None else sol.gamma
    pts = problem.points(sol)
    shaft, friction, source, total = _balance_terms(sys_, pts["s"], pts["v"], pts["u"], g)
    h = pts["h"]

    def quad(y: np.ndarray) -> float:
        return float(np.sum(problem.method.quadrature(h, y[0:-1:2], y[2::2], y[1::2])))

    w_motor, w_fric, w_src = quad(shaft), quad(friction), quad(source)
    d_e = float(total[-1] - total[0])
    residual = w_motor - w_fric + w_src - d_e
    scale = max(quad(np.abs(shaft)), 1e-9)
    out = {"motor_work_J": w_motor, "friction_J": w_fric, "paper_model_source_J": w_src, "delta_energy_J": d_e,
           "residual_J": residual, "relative_residual": abs(residual) / scale, "tolerance": 1e-2}
    grid = grid or fine_grid(problem, sol)
    shaft, friction, source, total = _balance_terms(sys_, grid["s"], grid["v"], grid["u"], grid["gamma"])
    fine = simpson(grid["t"], shaft) - simpson(grid["t"], friction) + simpson(grid["t"], source) - d_e
    out["fine_grid_residual_J"] = fine
    out["fine_grid_relative_residual"] = abs(fine) / max(simpson(grid["t"], np.abs(shaft)), 1e-9)
    return out


def verify(problem: StageProblem, sol: Guess) -> dict[str, object]:
    """All checks of a solution, as plain numbers for the result file."""
    grid = fine_grid(problem, sol)
    viol = _constraint_violations(problem, sol, grid)
    out: dict[str, object] = {"constraints": viol, "tolerances": TOLERANCES}
    out["resimulation"] = res = resimulate(problem, sol, grid=grid)
    if problem.tasks.holds:
        viol["hold"] = _hold_violation(problem, sol, grid, res["hold_drift_rad"])
        out["tolerances"] = {**TOLERANCES, "hold": HOLD_TOLERANCE}
    tolerances = out["tolerances"]
    failed = [k for k, tol in tolerances.items() if viol.get(k, 0.0) > tol]
    if isinstance(problem.system, ActuatedSystem):
        out["energy_balance"] = eb = energy_balance(problem, sol, grid)
        out["energies"] = energies(problem, sol, grid)
        if eb["relative_residual"] > eb["tolerance"]:
            failed.append("energy_balance")
    out["failed_checks"] = failed
    out["passed"] = not failed
    return out


#: The fields of a ``VerifiedSolve`` that only some solves carry: in its record only where set.
_OPTIONAL = ("E_holds", "start_s", "radii")


@dataclass(frozen=True)
class VerifiedSolve:
    """One solve, verified, as a study stores it: its status, the checks it failed and by how much
    (``violations``: each failed check's size, in the check's unit), its objective (eqs. 23-24), its
    energies of Table IV [J], T_total [s], its cost [s] and the design of its muscles (k [N/m],
    n [rad/m]). The optional fields are what some solves carry: E_holds [J] (with holds), start_s
    [core-s] (the solves that started it) and radii [m] (per muscle, where a study frees them).

    ``to_dict`` is the record of the study files, key for key; ``from_dict`` reads one back."""

    status: str
    converged: bool
    passed: bool
    failed_checks: tuple[str, ...]
    violations: dict[str, float | None]
    objective: float
    E_total: float
    E_SEA: float
    E_MA: float
    T_total: float
    iterations: int
    wall_s: float
    build_s: float
    k: dict[str, float]
    n: dict[str, float]
    E_holds: float | None = None
    start_s: float | None = None
    radii: dict[str, list[float]] | None = None

    def to_dict(self) -> dict:
        """The study file's record: every field in order, the optional ones only where set."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["failed_checks"] = list(self.failed_checks)
        return {key: v for key, v in out.items() if v is not None or key not in _OPTIONAL}

    @classmethod
    def from_dict(cls, d: Mapping) -> VerifiedSolve:
        """A record of ``to_dict`` (a study file's) back; a key it does not know is refused."""
        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"VerifiedSolve.from_dict: unknown keys {sorted(unknown)}")
        return cls(**{**d, "failed_checks": tuple(d["failed_checks"])})


def verified_solve(problem: StageProblem, r: StageResult, names: list[str]) -> VerifiedSolve:
    """One solve ``r`` of ``problem``, verified (``verify``), with the design of the muscles ``names``."""
    ver = verify(problem, r.solution)
    e, failed = ver["energies"], ver["failed_checks"]
    design = Design.of(problem.config, r.solution.gamma).by_muscle()
    return VerifiedSolve(
        status=r.status, converged=r.success, passed=r.success and not failed, failed_checks=tuple(failed),
        violations={c: ver["energy_balance"]["relative_residual"] if c == "energy_balance"
                    else ver["constraints"].get(c) for c in failed}, objective=r.objective,
        E_total=e["E_total"], E_SEA=e["E_SEA"], E_MA=e["E_MA"], T_total=e["T_total"],
        iterations=r.iterations, wall_s=r.wall_s, build_s=r.build_s,
        k={name: design[name][0] for name in names}, n={name: design[name][1] for name in names},
        E_holds=e.get("E_holds"))


def failures(rec: VerifiedSolve, which: str) -> list[str]:
    """What is wrong with one verified solve, in words: not converged, and each failed check with
    its size (``which`` names the solve)."""
    out = [] if rec.converged else [f"{which} not converged ({rec.status})"]
    for check in rec.failed_checks:
        size = rec.violations.get(check)
        out.append(f"{which} {check}" + ("" if size is None else f" {size:.2g}"))
    return out
