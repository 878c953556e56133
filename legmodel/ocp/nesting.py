"""Which configuration contains which, and the certificate that the reported optima respect it.

A result of configuration A is a feasible point of configuration B whenever B has every
muscle that A's result uses (a muscle at k near k_min carries nothing and is unused): the
SEAs and the shared muscles keep their trajectories, a muscle B has and A lacks enters switched
off (k = k_min, n = n_min) with its pretension following the joints 1 mm above slack, so
that eq. (44) holds with no appreciable force, and A's unused muscles are dropped. Config 0's
result is a point of every configuration. B's optimum can therefore never be worse than A's:
the nesting certificate checks that of the reported objectives.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import numpy as np

from ..model.configurations import Configuration, configuration
from ..model.design import Design
from .layout import Guess

__all__ = ["OFF_K_FACTOR", "ENTRY_SLACK_M", "NESTING_RTOL", "used_muscles", "maps_into", "embed", "fits",
           "certificate", "violations"]

#: A muscle whose stiffness is within this factor of k_min is switched off (unused): at most
#: ~1e-1 N of spring force within its elongation bound of 1 cm (eq. 44).
OFF_K_FACTOR = 10.0
#: Elongation [m] at which a muscle that enters switched off is held: 1 mm above slack. Exactly
#: at slack every row of eq. (44) would be active at once (see ``path.SLACK_HULL_M``).
ENTRY_SLACK_M = 1e-3
#: Relative slack of the certificate: B's objective may exceed A's by this much. The mapped
#: point is A's solution up to the entering muscles' k_min springs, and both objectives are
#: converged to IPOPT's tolerance (measured: config 1 from config 2's result ended 2e-5 above it).
NESTING_RTOL = 5e-4


def used_muscles(config: Configuration, k: Mapping[str, float]) -> set[str]:
    """The muscles of a result that carry force: k above ``OFF_K_FACTOR`` k_min."""
    k_off = OFF_K_FACTOR * config.params.k_min
    return {m for m in config.muscles if k[m] > k_off}


def _same_machine(a: Configuration, b: Configuration, muscles: set[str]) -> bool:
    """The SEAs, motors and bounds agree, and so do the radii of ``muscles``; a muscle whose radii
    ``a`` co-designs (``free_radii``: its result's radii are its own) must have them free in ``b`` too."""
    strip = lambda c: dataclasses.replace(c.params, radii=())  # noqa: E731
    return strip(a) == strip(b) and all(a.params.radius(m) == b.params.radius(m)
                                        and (m not in a.free_radii or m in b.free_radii) for m in muscles)


def maps_into(source: Configuration | int | str, used: set[str], target: Configuration | int | str) -> bool:
    """Whether a result of ``source`` that uses ``used`` is a feasible point of ``target``."""
    a, b = configuration(source), configuration(target)
    return a.label != b.label and used <= set(b.muscles) and _same_machine(a, b, used)


def _spline_ramp(h: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of a C2 piecewise-cubic ramp from 0 (at rest) to 1 (flat) over two segments of
    length h: [a2, a3] on the first (w = a2 t^2 + a3 t^3), [b0..b3] on the second (in t - h)."""
    A = np.zeros((6, 6))  # unknowns a2, a3, b0, b1, b2, b3
    rhs = np.zeros(6)
    A[0, [0, 1, 2]] = [h**2, h**3, -1]  # w continuous at h
    A[1, [0, 1, 3]] = [2 * h, 3 * h**2, -1]  # w'
    A[2, [0, 1, 4]] = [2, 6 * h, -2]  # w''
    A[3, 2:] = [1, h, h**2, h**3]
    rhs[3] = 1  # w(2h) = 1
    A[4, 3:] = [1, 2 * h, 3 * h**2]  # w'(2h) = 0
    A[5, 4:] = [2, 6 * h]  # w''(2h) = 0
    c = np.linalg.solve(A, rhs)
    return c[:2], c[2:]


def _ramp(t: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """w, w', w'' of the ramp at times t >= 0 (1 beyond 2h). A piecewise cubic in time, C2 at the
    knots, satisfies the Hermite-Simpson relations exactly, so the entering muscle's pretension
    adds no collocation defect."""
    (a2, a3), (b0, b1, b2, b3) = _spline_ramp(h)
    w, dw, ddw = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    first, second = t <= h, (t > h) & (t < 2 * h)
    x = t[first]
    w[first], dw[first], ddw[first] = a2 * x**2 + a3 * x**3, 2 * a2 * x + 3 * a3 * x**2, 2 * a2 + 6 * a3 * x
    x = t[second] - h
    w[second] = b0 + b1 * x + b2 * x**2 + b3 * x**3
    dw[second], ddw[second] = b1 + 2 * b2 * x + 3 * b3 * x**2, 2 * b2 + 6 * b3 * x
    return w, dw, ddw


def _entry_elongation(T: np.ndarray, n_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Elongation of an entering muscle and its rates at the collocation points: ``ENTRY_SLACK_M``
    inside, ramped down to slack at both ends, where every state is zero (x(0) = x(T) = 0)."""
    K = (n_points - 1) // 2
    N = K // T.size
    h0, h1 = T[0] / N, T[-1] / N
    knots = np.concatenate([[0.0], np.cumsum(np.repeat(T / N, N))])
    t = np.zeros(n_points)
    t[0::2], t[1::2] = knots, 0.5 * (knots[:-1] + knots[1:])
    w0, d0, dd0 = _ramp(t, h0)
    w1, d1, dd1 = _ramp(knots[-1] - t, h1)
    c = ENTRY_SLACK_M
    return c * w0 * w1, c * (d0 * w1 - w0 * d1), c * (dd0 * w1 - 2 * d0 * d1 + w0 * dd1)


def embed(T: np.ndarray, joints: tuple[np.ndarray, np.ndarray, np.ndarray],
             actuators: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]],
             design: Mapping[str, tuple[float, float]], target: Configuration,
             radii: Mapping[str, Sequence[float]] | None = None) -> Guess:
    """A result as a point of ``target``, on the same collocation points.

    joints: (q, qd, qdd), each (3, points); actuators: name -> (p, pd, pdd, tau_m) at the points;
    design: muscle -> (k, n). Shared actuators keep their values; a muscle ``target`` adds
    enters switched off, its pretension following the joints (eq. 5 with Delta = ``ENTRY_SLACK_M``)
    and its motor torque from eq. (4). ``radii``: the result's radius vectors [m] per muscle, which
    ``target``'s co-designed radii take (``Configuration.free_radii``; by default its own); a shared
    muscle whose radii are not ``target``'s (``fits``) is refused if used, else it enters anew.
    """
    q, qd, qdd = (np.asarray(x, float) for x in joints)
    T = np.asarray(T, float)
    ap = target.params
    delta, delta_d, delta_dd = _entry_elongation(T, q.shape[1])
    rows = {"p": [], "pd": [], "pdd": [], "u": []}
    design_out: dict[str, tuple[float, float]] = {}
    kept_radii = {}
    for a in target.actuators:
        kept = a.name in actuators and _keeps(a.name, radii, design, target)
        if kept:
            p, pd, pdd, u = (np.asarray(x, float) for x in actuators[a.name])
            if a.kind == "MA" and radii and a.name in radii:
                kept_radii[a.name] = radii[a.name]
        else:
            if a.kind == "SEA":
                raise ValueError(f"the result has no {a.name}: it is not a point of configuration {target.label}")
            r = np.asarray(a.r)
            k, n = ap.k_min, ap.n_min
            p, pd, pdd = delta - r @ q, delta_d - r @ qd, delta_dd - r @ qdd  # eq. (5)
            u = (n**2 * a.motor.inertia * pdd + n**2 * ap.d_m * pd + k * delta) / n  # eq. (4)
        for key, val in zip(("p", "pd", "pdd", "u"), (p, pd, pdd, u), strict=True):
            rows[key].append(val)
        if a.kind == "MA":
            design_out[a.name] = design.get(a.name, (ap.k_min, ap.n_min)) if kept else (ap.k_min, ap.n_min)
    gamma = Design.from_muscles(target, design_out, kept_radii).vector() if target.codesigned else None
    s = np.vstack([q, *rows["p"]])
    v = np.vstack([qd, *rows["pd"]])
    acc = np.vstack([qdd, *rows["pdd"]])
    return Guess.from_points(T, s, v, acc, np.vstack(rows["u"]), gamma)


def fits(name: str, r: Sequence[float], target: Configuration) -> bool:
    """Whether radii ``r`` [m] are muscle ``name``'s in ``target``: its own, or ones it co-designs
    (``free_radii``: the same signs, magnitudes within the bounds)."""
    ap, r = target.params, np.asarray(r, float)
    own = np.asarray(ap.radius(name))
    if np.allclose(r, own, rtol=0, atol=1e-12):
        return True
    return (name in target.free_radii and np.array_equal(np.sign(r), np.sign(own))
            and all(ap.radius_min - 1e-12 <= abs(v) <= ap.radius_max + 1e-12 for v in r if v))


def _keeps(name: str, radii: Mapping[str, Sequence[float]] | None, design: Mapping[str, tuple[float, float]],
           target: Configuration) -> bool:
    """Whether a shared actuator keeps its trajectory: an SEA always, a muscle when its radii fit
    ``target``'s; an unused one (switched off) whose radii do not enters anew, a used one is refused."""
    if name not in target.muscles or radii is None or name not in radii or fits(name, radii[name], target):
        return True
    if design.get(name, (0.0, 0.0))[0] > OFF_K_FACTOR * target.params.k_min:
        raise ValueError(f"{name}'s pulley radii differ between the result and configuration {target.label}: "
                         "it is not a point of it")
    return False


def certificate(entries: Mapping[str, Mapping], rtol: float = NESTING_RTOL) -> list[dict]:
    """Every pair (A, B) where A's result is a point of B, with whether B's objective <= A's.

    ``entries``: label -> summary entry (``objective``, ``k`` per muscle, ``config``: the
    configuration as data). Returns one record per pair: from, to, both objectives, holds.
    """
    out = []
    configs = {label: configuration(e["config"]) for label, e in entries.items()}
    for a, ea in entries.items():
        used = used_muscles(configs[a], ea.get("k") or {})
        for b, eb in entries.items():
            if not maps_into(configs[a], used, configs[b]):
                continue
            fa, fb = float(ea["objective"]), float(eb["objective"])
            out.append({"from": a, "to": b, "objective_from": fa, "objective_to": fb,
                        "used": sorted(used), "holds": bool(fb <= fa + rtol * abs(fa))})
    return out


def violations(entries: Mapping[str, Mapping], rtol: float = NESTING_RTOL) -> list[dict]:
    """The pairs of ``certificate`` that fail."""
    return [p for p in certificate(entries, rtol) if not p["holds"]]
