"""Graded exercises with self-checks, and the student notebooks that carry them.

An exercise is data: its chapter, its level (read a number, compute one, design: change a parameter
or write code), the question, the cell the student fills (a blank), the reference solution that
fills it, and the variable the self-check compares with the value the package computes itself
(``reference``, from the chapter's parameters, never from the student's cell). The chapter shows
the questions with their answers folded; ``book.student.student_notebook`` writes the chapter's setup
and, per exercise, the question, the blank and a check that says how far off the student's value is.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Literal

import numpy as np

__all__ = ["Level", "Exercise", "EXERCISES", "exercises_of", "check", "section", "LEVELS"]

Level = Literal["read", "compute", "design"]
#: The levels in the reader's words: what a student does at each.
LEVELS = {"read": "read it off the page", "compute": "compute it", "design": "change a parameter or write code"}


@dataclasses.dataclass(frozen=True)
class Exercise:
    """One exercise: ``chapter`` (a notebook's name), ``number`` within it, ``level``, ``title`` and
    ``question`` (Markdown), the student's ``blank`` cell and the ``solution`` that fills it, the
    variable ``name`` the check reads, ``reference`` (the chapter's parameters -> the value) and the
    relative tolerance ``rtol`` of the check (``atol`` for values near zero)."""

    chapter: str
    number: int
    level: Level
    title: str
    question: str
    blank: str
    solution: str
    name: str
    reference: Callable[[dict], float]
    rtol: float = 0.01
    atol: float = 0.0


def _pendulum(params: dict):
    from .pendulum import Pendulum

    return Pendulum(A=params.get("amplitude", 0.3), T=params.get("swing_time", 0.5),
                    N=params.get("pendulum_segments", 30))


def _k_star(params: dict) -> float:
    from .pendulum import resonant_k

    return resonant_k(_pendulum(params))


def _k_opt(params: dict) -> float:
    from .pendulum import solve

    return solve(_pendulum(params))["k"]


def _half_period(params: dict) -> float:
    from .pendulum import free_swing

    return free_swing(_pendulum(params))["half_period"]


def _cost_no_spring(params: dict) -> float:
    from .pendulum import solve

    return solve(_pendulum(params), k_fixed=0.0)["cost"]


def _slow_k(params: dict) -> float:
    from .pendulum import Pendulum, solve

    p = _pendulum(params)
    return solve(Pendulum(A=p.A, T=2 * p.T, N=p.N), k0=25.0)["k"]


def _order(params: dict) -> float:
    from .pendulum import Pendulum, solve

    p = _pendulum(params)
    c = {n: solve(Pendulum(A=p.A, T=p.T, N=n), k_fixed=5.0)["cost"] for n in (10, 20, 160)}
    return float(np.log2(abs(c[10] - c[160]) / abs(c[20] - c[160])))


def _peak_torque(params: dict) -> float:
    from .pendulum import solve

    return float(np.max(np.abs(solve(_pendulum(params), k_fixed=0.0)["u"])))


def _heavier_k(params: dict) -> float:
    from .pendulum import Pendulum, solve

    p = _pendulum(params)
    return solve(Pendulum(m=2.0, A=p.A, T=p.T, N=p.N))["k"]


def _knee_hold(params: dict, m4: float | None = None) -> float:
    from ..model.leg import gravity_torque
    from ..model.params import LegParams

    leg = LegParams() if m4 is None else LegParams(m4=m4)
    return float(-gravity_torque(np.array([-0.3, 0.7, -0.6]), leg)[1])


def _muscles(params: dict) -> float:
    from ..model.configurations import configuration

    return float(len(configuration(3).muscles))


def _summary(params: dict) -> dict:
    """The chapter's results (``params["results_folder"]``, the folder its setup computed)."""
    from ..results import ResultsFolder

    return ResultsFolder(params["results_folder"]).summary()


def _starts(params: dict, config: str) -> list[dict]:
    from ..results import ResultsFolder

    return ResultsFolder(params["results_folder"]).read(config).attrs["starts"]


def _order_hs(params: dict) -> float:
    from ..ocp.collocation import convergence_study

    return float(convergence_study()["orders"]["hermite-simpson"])


def _segments(params: dict) -> float:
    from ..model.tasks import load_tasks

    return float(load_tasks(params["tasks"]).n_tasks * params["segments"])


def _spread(params: dict, config: str) -> float:
    obj = [r["objective"] for r in _starts(params, config) if r["converged"]]
    return 100 * (max(obj) / min(obj) - 1)


EXERCISES: tuple[Exercise, ...] = (
    Exercise("pendulum", 1, "read", "The free swing",
             "Step 2 lets the pendulum go at +A with the motor off. How long does it take to reach the far side "
             "[s]?", "half_period = ...  # [s], read from the sentence under Figure 2",
             "half_period = free_swing(p)['half_period']", "half_period", _half_period, rtol=0.005),
    Exercise("pendulum", 2, "compute", "Resonance by hand",
             "Compute $k^* = m l^2 (\\pi/T)^2 - m g l$ for the chapter's pendulum (m = 1 kg, l = 0.5 m, "
             "g = 9.81 m/s², T as set in the parameters) before you look at the optimiser's answer.",
             "k_star = ...  # [N m/rad]", "k_star = p.m * p.l**2 * (np.pi / p.T) ** 2 - p.m * p.g * p.l",
             "k_star", _k_star, rtol=1e-6),
    Exercise("pendulum", 3, "read", "The co-designed spring",
             "What stiffness does the optimiser choose [N m/rad]? (Step 4.)",
             "k_opt = ...  # [N m/rad]", "k_opt = solve(p)['k']", "k_opt", _k_opt, rtol=0.002),
    Exercise("pendulum", 4, "read", "The price of no spring",
             "What does the swing cost without a spring, in N² m² s? (Step 3.)",
             "cost_none = ...  # [N^2 m^2 s]", "cost_none = solve(p, k_fixed=0.0)['cost']", "cost_none",
             _cost_no_spring, rtol=0.01),
    Exercise("pendulum", 5, "compute", "The largest torque",
             "Without a spring, what is the largest motor torque of the optimal swing [N m]? Use the "
             "solution's `u` (the torque at the knots).",
             "u_peak = ...  # [N m]", "u_peak = float(np.max(np.abs(solve(p, k_fixed=0.0)['u'])))", "u_peak",
             _peak_torque, rtol=0.005),
    Exercise("pendulum", 6, "design", "Order of accuracy",
             "Hold k at 5 N m/rad and solve with N = 10, 20 and 160 segments (`Pendulum(A=..., T=..., N=n)`). "
             "Taking N = 160 as exact, by what power of two does the cost's error shrink from N = 10 to 20? "
             "That is the scheme's order.",
             "order = ...  # write the solves and compute log2(error_10 / error_20)",
             "c = {n: solve(Pendulum(A=p.A, T=p.T, N=n), k_fixed=5.0)['cost'] for n in (10, 20, 160)}\n"
             "order = float(np.log2(abs(c[10] - c[160]) / abs(c[20] - c[160])))", "order", _order, rtol=0.05),
    Exercise("pendulum", 7, "design", "A slower swing",
             "Double the swing time and solve from k0 = 25 N m/rad (`solve(Pendulum(A=p.A, T=2 * p.T), k0=25)`). "
             "Which stiffness do you find, and how many free swings does it make in the time (compare "
             "`resonant_k(..., swings=3)`)?",
             "k_slow = ...  # [N m/rad]", "k_slow = solve(Pendulum(A=p.A, T=2 * p.T, N=p.N), k0=25.0)['k']",
             "k_slow", _slow_k, rtol=0.01),
    Exercise("pendulum", 8, "design", "A heavier mass",
             "Make the mass 2 kg (`Pendulum(m=2.0, ...)`, the rest as the chapter's) and co-design again. "
             "Predict first: should k* double? Then solve.",
             "k_heavy = ...  # [N m/rad]", "k_heavy = solve(Pendulum(m=2.0, A=p.A, T=p.T, N=p.N))['k']",
             "k_heavy", _heavier_k, rtol=0.005),
    Exercise("modelling", 3, "compute", "The knee's share",
             "At the pose θ = (-0.3, 0.7, -0.6) rad, what torque must the knee supply to hold the leg still "
             "[N m]? The model's gravity vector gives it: `-lm.gravity_torque(q)`.",
             "tau_knee = ...  # [N m]", "tau_knee = float(-lm.gravity_torque(np.array([-0.3, 0.7, -0.6]))[1])",
             "tau_knee", _knee_hold, rtol=1e-6),
    Exercise("modelling", 4, "design", "Half the load",
             "The same pose with a 5 kg load instead of 10 kg (`lm.LegParams(m4=5.0)`): the knee's torque "
             "[N m]? Predict first: does it halve?",
             "tau_knee_light = ...  # [N m]",
             "tau_knee_light = float(-lm.gravity_torque(np.array([-0.3, 0.7, -0.6]), lm.LegParams(m4=5.0))[1])",
             "tau_knee_light", lambda prm: _knee_hold(prm, 5.0), rtol=1e-6),
    Exercise("modelling", 5, "read", "Counting muscles",
             "How many muscle-like actuators does config 3 add to the three SEAs?",
             "n_muscles = ...", "n_muscles = len(lm.configuration(3).muscles)", "n_muscles", _muscles, rtol=0.0,
             atol=0.5),
    Exercise("trajectory_optimisation", 3, "read", "The measured order",
             "What order does the convergence study measure for Hermite-Simpson?",
             "order_hs = ...", "from legmodel.ocp.collocation import convergence_study\n\n"
             "order_hs = convergence_study()['orders']['hermite-simpson']", "order_hs", _order_hs, rtol=0.01),
    Exercise("trajectory_optimisation", 4, "compute", "The size of the mesh",
             "How many collocation segments does this page's problem have in all (tasks times segments per task)?",
             "n_segments = ...", "from legmodel.model.tasks import load_tasks\n\n"
             "n_segments = load_tasks(tasks).n_tasks * segments", "n_segments", _segments, rtol=0.0, atol=0.5),
    Exercise("results", 3, "compute", "Config 2's saving",
             "By how many per cent does config 2 reduce E_total against config 0 in this build?",
             "saving_2 = ...  # [%]", "saving_2 = 100 * (1 - summary[2]['E_total'] / summary[0]['E_total'])",
             "saving_2", lambda prm: 100 * (1 - _summary(prm)["2"]["E_total"] / _summary(prm)["0"]["E_total"]),
             rtol=0.002),
    Exercise("results", 4, "read", "The baseline's time",
             "How long does config 0 take for the whole sequence [s] (Table IV)?",
             "t_0 = ...  # [s]", "t_0 = summary[0]['T_total']", "t_0", lambda prm: _summary(prm)["0"]["T_total"],
             rtol=0.002),
    Exercise("results", 5, "compute", "What the muscles use",
             "What share of config 3's E_total do its muscle-like actuators use [%] (E_MA / E_total)?",
             "share_3 = ...  # [%]", "share_3 = 100 * summary[3]['E_MA'] / summary[3]['E_total']", "share_3",
             lambda prm: 100 * _summary(prm)["3"]["E_MA"] / _summary(prm)["3"]["E_total"], rtol=0.01, atol=0.05),
    Exercise("results", 6, "read", "VAS's spring",
             "What stiffness does config 1 give VAS [N/m] (Table III)?",
             "k_vas = ...  # [N/m]", "k_vas = summary[1]['k']['VAS']", "k_vas",
             lambda prm: _summary(prm)["1"]["k"]["VAS"], rtol=0.002),
    Exercise("search", 3, "read", "Converged starts",
             "How many of config 4's starts converged on the coarse mesh (Figure 1 and the table under it)?",
             "converged_4 = ...", "converged_4 = int(((table.config == '4') & table.converged).sum())",
             "converged_4", lambda prm: float(sum(r["converged"] for r in _starts(prm, "4"))), rtol=0.0, atol=0.5),
    Exercise("search", 4, "compute", "The spread of config 3",
             "How far above config 3's best converged coarse optimum does its worst end [%]? Compute it from the "
             "start records (`table`).",
             "spread_3 = ...  # [%]",
             "ok = table[(table.config == '3') & table.converged].objective\n"
             "spread_3 = 100 * (ok.max() / ok.min() - 1)", "spread_3", lambda prm: _spread(prm, "3"), rtol=0.01,
             atol=0.01),
)


def exercises_of(chapter: str) -> list[Exercise]:
    """The chapter's exercises in order; ``ValueError`` naming the chapters that have some."""
    found = [e for e in EXERCISES if e.chapter == chapter]
    if not found:
        have = sorted({e.chapter for e in EXERCISES})
        raise ValueError(f"chapter {chapter!r} has no graded exercises; choose one of {', '.join(have)}")
    return found


def _find(chapter: str, number: int) -> Exercise:
    for e in exercises_of(chapter):
        if e.number == number:
            return e
    raise ValueError(f"{chapter} has no exercise {number}")


def check(chapter: str, number: int, value: object, params: dict) -> bool:
    """The self-check of a student notebook: the student's ``value`` against the package's own,
    computed from ``params``; prints how far off it is and returns whether it is within tolerance."""
    ex = _find(chapter, number)
    if value is Ellipsis or value is None:
        print(f"Exercise {number}: fill in {ex.name} first.")
        return False
    ref = float(ex.reference(params))
    try:
        got = float(value)
    except (TypeError, ValueError):
        print(f"Exercise {number}: {ex.name} should be a number, not {type(value).__name__}.")
        return False
    ok = bool(np.isclose(got, ref, rtol=ex.rtol, atol=ex.atol))
    off = abs(got - ref) / abs(ref) if ref else abs(got - ref)
    print(f"Exercise {number}: " + (f"✓ {got:.6g}, within {100 * ex.rtol:g} % of the computed {ref:.6g}." if ok
                                    else f"✗ {got:.6g} is {100 * off:.3g} % off the computed value; try again."))
    return ok


def _value(e: Exercise, params: dict) -> str:
    """The reference value as the page shows it; where this page's selection lacks what it needs
    (a configuration not shown), said so instead."""
    try:
        return f"{float(e.reference(params)):.6g}"
    except (KeyError, FileNotFoundError):
        return "(not computed on this page: it needs a configuration this page does not show)"


def section(chapter: str, params: dict) -> tuple[str, str]:
    """The chapter's graded exercises for its page: the questions (Markdown, each with its level) and
    the answers (HTML, folded behind one summary line), computed from ``params``."""
    from html import escape

    exs = exercises_of(chapter)
    questions = "\n".join(f"{e.number}. **{e.title}** *({e.level}: {LEVELS[e.level]})*. {e.question}" for e in exs)
    answers = "".join(f"<li>{escape(e.name)} = {_value(e, params)}, from "
                      f"<code>{escape(e.solution.splitlines()[-1])}</code></li>" for e in exs)
    return questions, (f'<details class="answers"><summary><b>Answers (click to show)</b></summary>'
                       f'<ol start="{exs[0].number}">{answers}</ol></details>')
