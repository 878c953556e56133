"""The exercises of the chapters that need no result file: the pendulum, the model of the leg and
its actuators, and the transcription. Each reference solves or evaluates what it asks itself, in
well under a second (the brute-force spring search: about 3 s)."""

from __future__ import annotations

import numpy as np

from .exercise import Exercise

__all__ = ["PENDULUM", "MODELLING", "TRAJOPT"]

POSE = (-0.3, 0.7, -0.6)  # the modelling chapter's pose [rad]


def _pendulum(params: dict, **changes: float):
    from .pendulum import Pendulum

    return Pendulum(**{"A": params.get("amplitude", 0.3), "T": params.get("swing_time", 0.5),
                       "N": params.get("pendulum_segments", 30), **changes})


def _solve(params: dict, k_fixed: float | None = None, k0: float | None = None, **changes: float) -> dict:
    from .pendulum import solve

    return solve(_pendulum(params, **changes), k_fixed=k_fixed, k0=k0)


def _k_star(params: dict) -> float:
    from .pendulum import resonant_k

    return resonant_k(_pendulum(params))


def _half_period(params: dict) -> float:
    from .pendulum import free_swing

    return free_swing(_pendulum(params))["half_period"]


def _order(params: dict) -> float:
    c = {n: _solve(params, k_fixed=5.0, N=n)["cost"] for n in (10, 20, 160)}
    return float(np.log2(abs(c[10] - c[160]) / abs(c[20] - c[160])))


def _brute_force(params: dict) -> float:
    ks = np.arange(0.0, 41.0, 1.0)
    return float(ks[int(np.argmin([_solve(params, k_fixed=float(k))["cost"] for k in ks]))])


def _slow_k(params: dict) -> float:
    return _solve(params, k0=25.0, T=2 * _pendulum(params).T)["k"]


def _gravity(q: tuple, joint: int, **leg: float) -> float:
    from ..model.leg import gravity_torque
    from ..model.params import LegParams

    return float(-gravity_torque(np.array(q), LegParams(**leg))[joint])


def _com_x(q: tuple) -> float:
    from ..model.leg import com

    return float(com(np.array(q))[0])


def _gas_torque(joint: int, knee_radius: float | None = None) -> float:
    from ..model.actuators import actuator_torque, muscle

    r = list(muscle("GAS").r)
    if knee_radius is not None:
        r[1] = -knee_radius
    return float(actuator_torque(r, 2.5e4, 0.01)[joint])


def _sea_power(params: dict) -> float:
    from ..model.actuators import electrical_power
    from ..model.params import ActuatorParams

    return float(electrical_power(0.2, 4.0, 25.0, ActuatorParams().sea_motor))


def _loss_equals_work(params: dict) -> float:
    from ..model.params import ActuatorParams

    return 25.0 * 4.0 / ActuatorParams().sea_motor.loss_coefficient


def _orders(duration: float = 2.0) -> dict:
    from ..ocp.collocation import convergence_study

    return convergence_study(duration=duration)["orders"]


def _segments(params: dict) -> float:
    from ..model.tasks import load_tasks

    return float(load_tasks(params["tasks"]).n_tasks * params["segments"])


def _muscles(params: dict) -> float:
    from ..model.configurations import configuration

    return float(len(configuration(3).muscles))


PENDULUM: tuple[Exercise, ...] = (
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
             "k_opt = ...  # [N m/rad]", "k_opt = solve(p)['k']", "k_opt", lambda prm: _solve(prm)["k"], rtol=0.002),
    Exercise("pendulum", 4, "read", "The price of no spring",
             "What does the swing cost without a spring, in N² m² s? (Step 3.)",
             "cost_none = ...  # [N^2 m^2 s]", "cost_none = solve(p, k_fixed=0.0)['cost']", "cost_none",
             lambda prm: _solve(prm, k_fixed=0.0)["cost"], rtol=0.01),
    Exercise("pendulum", 5, "compute", "The largest torque",
             "Without a spring, what is the largest motor torque of the optimal swing [N m]? Use the "
             "solution's `u` (the torque at the knots).",
             "u_peak = ...  # [N m]", "u_peak = float(np.max(np.abs(solve(p, k_fixed=0.0)['u'])))", "u_peak",
             lambda prm: float(np.max(np.abs(_solve(prm, k_fixed=0.0)["u"]))), rtol=0.005),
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
             "k_heavy", lambda prm: _solve(prm, m=2.0)["k"], rtol=0.005),
    Exercise("pendulum", 9, "design", "Co-design by brute force",
             "Forget the optimiser's k for a moment: write a loop that solves the swing with the spring held "
             "at every whole k from 0 to 40 N m/rad (`solve(p, k_fixed=k)`) and keeps the cheapest. Does "
             "it land next to the co-designed k of step 4? How many solves did it take, against one?",
             "k_grid = ...  # [N m/rad], the cheapest of k = 0, 1, ..., 40",
             "ks = np.arange(0.0, 41.0, 1.0)\n"
             "k_grid = float(ks[np.argmin([solve(p, k_fixed=float(k))['cost'] for k in ks])])", "k_grid",
             _brute_force, rtol=0.0, atol=0.5),
    Exercise("pendulum", 10, "design", "A longer rod",
             "Make the rod 1 m long (`Pendulum(l=1.0, A=p.A, T=p.T, N=p.N)`) and co-design. Predict first "
             "from the formula of exercise 2: does k* grow with l, l² or l³?",
             "k_long = ...  # [N m/rad]", "k_long = solve(Pendulum(l=1.0, A=p.A, T=p.T, N=p.N))['k']", "k_long",
             lambda prm: _solve(prm, l=1.0)["k"], rtol=0.005),
    Exercise("pendulum", 11, "design", "A wider swing",
             "Double the amplitude (`Pendulum(A=2 * p.A, T=p.T, N=p.N)`) and co-design. The formula of "
             "exercise 2 does not depend on A: why does the optimiser's k move anyway? (sin θ < θ.)",
             "k_wide = ...  # [N m/rad]", "k_wide = solve(Pendulum(A=2 * p.A, T=p.T, N=p.N))['k']", "k_wide",
             lambda prm: _solve(prm, A=2 * _pendulum(prm).A)["k"], rtol=0.005),
    Exercise("pendulum", 12, "compute", "What the spring stores",
             "At the turning points the co-designed spring holds all the swing's energy. How much is it, "
             "k_opt A²/2 [J]?",
             "e_spring = ...  # [J]", "e_spring = 0.5 * solve(p)['k'] * p.A**2", "e_spring",
             lambda prm: 0.5 * _solve(prm)["k"] * _pendulum(prm).A ** 2, rtol=0.002),
)

MODELLING: tuple[Exercise, ...] = (
    Exercise("modelling", 3, "compute", "The knee's share",
             "At the pose θ = (-0.3, 0.7, -0.6) rad, what torque must the knee supply to hold the leg still "
             "[N m]? The model's gravity vector gives it: `-lm.gravity_torque(q)`.",
             "tau_knee = ...  # [N m]", "tau_knee = float(-lm.gravity_torque(np.array([-0.3, 0.7, -0.6]))[1])",
             "tau_knee", lambda prm: _gravity(POSE, 1), rtol=1e-6),
    Exercise("modelling", 4, "design", "Half the load",
             "The same pose with a 5 kg load instead of 10 kg (`lm.LegParams(m4=5.0)`): the knee's torque "
             "[N m]? Predict first: does it halve?",
             "tau_knee_light = ...  # [N m]",
             "tau_knee_light = float(-lm.gravity_torque(np.array([-0.3, 0.7, -0.6]), lm.LegParams(m4=5.0))[1])",
             "tau_knee_light", lambda prm: _gravity(POSE, 1, m4=5.0), rtol=1e-6),
    Exercise("modelling", 5, "read", "Counting muscles",
             "How many muscle-like actuators does config 3 add to the three SEAs?",
             "n_muscles = ...", "n_muscles = len(lm.configuration(3).muscles)", "n_muscles", _muscles, rtol=0.0,
             atol=0.5),
    Exercise("modelling", 6, "compute", "Where the weight is",
             "How far in front of the ankle is the leg's centre of mass at the same pose [m]? `lm.com(q)` "
             "gives (x, y). Standing still, the ZMP is right under it: is it on the foot (heel at -0.1 m, "
             "toe at 0.4 m)?",
             "x_com = ...  # [m]", "x_com = float(lm.com(np.array([-0.3, 0.7, -0.6]))[0])", "x_com",
             lambda prm: _com_x(POSE), rtol=1e-6),
    Exercise("modelling", 7, "design", "Lean forward",
             "Change the ankle angle of the pose from -0.3 to -0.6 rad (angles are counter-clockwise positive, "
             "so the shank leans further forward) and compute the centre of mass's x again (the check reads it). "
             "Then say how far it is from the toe (0.4 m), and which way accelerating the load forward would move "
             "the ZMP.",
             "x_com_lean = ...  # [m]", "x_com_lean = float(lm.com(np.array([-0.6, 0.7, -0.6]))[0])",
             "x_com_lean", lambda prm: _com_x((-0.6, 0.7, -0.6)), rtol=1e-6),
    Exercise("modelling", 8, "compute", "GAS's pull",
             "GAS has Table II's radii r = (-0.075, -0.035, 0) m. Stretched by 1 cm at k = 2.5e4 N/m, what "
             "torque does it put on the ankle [N m], eq. (11): τ = -r k Δ? "
             "(`from legmodel.model.actuators import actuator_torque, muscle`.)",
             "tau_ankle_gas = ...  # [N m]",
             "from legmodel.model.actuators import actuator_torque, muscle\n\n"
             "tau_ankle_gas = float(actuator_torque(muscle('GAS').r, 2.5e4, 0.01)[0])", "tau_ankle_gas",
             lambda prm: _gas_torque(0), rtol=1e-6),
    Exercise("modelling", 9, "design", "A muscle of your own",
             "Give GAS a knee radius of 5 cm instead of 3.5 cm (keep the ankle's) and compute the knee torque "
             "of the same 1 cm stretch. A biarticular spring splits one force between two joints in the ratio "
             "of its radii: check it.",
             "tau_knee_gas = ...  # [N m]",
             "from legmodel.model.actuators import actuator_torque\n\n"
             "tau_knee_gas = float(actuator_torque([-0.075, -0.05, 0.0], 2.5e4, 0.01)[1])", "tau_knee_gas",
             lambda prm: _gas_torque(1, knee_radius=0.05), rtol=1e-6),
)

TRAJOPT: tuple[Exercise, ...] = (
    Exercise("trajectory_optimisation", 3, "read", "The measured order",
             "What order does the convergence study measure for Hermite-Simpson?",
             "order_hs = ...", "from legmodel.ocp.collocation import convergence_study\n\n"
             "order_hs = convergence_study()['orders']['hermite-simpson']", "order_hs",
             lambda prm: _orders()["hermite-simpson"], rtol=0.01),
    Exercise("trajectory_optimisation", 4, "compute", "The size of the mesh",
             "How many collocation segments does this page's problem have in all (tasks times segments per task)?",
             "n_segments = ...", "from legmodel.model.tasks import load_tasks\n\n"
             "n_segments = load_tasks(tasks).n_tasks * segments", "n_segments", _segments, rtol=0.0, atol=0.5),
    Exercise("trajectory_optimisation", 5, "read", "The simpler scheme",
             "And the trapezoidal scheme's order, from the same study?",
             "order_trap = ...", "from legmodel.ocp.collocation import convergence_study\n\n"
             "order_trap = convergence_study()['orders']['trapezoidal']", "order_trap",
             lambda prm: _orders()["trapezoidal"], rtol=0.01),
    Exercise("trajectory_optimisation", 6, "design", "A longer horizon",
             "Run the convergence study over 4 s instead of 2 s (`convergence_study(duration=4.0)`). Does "
             "Hermite-Simpson's order change? An order is a property of the scheme, not of the problem.",
             "order_long = ...", "from legmodel.ocp.collocation import convergence_study\n\n"
             "order_long = convergence_study(duration=4.0)['orders']['hermite-simpson']", "order_long",
             lambda prm: _orders(4.0)["hermite-simpson"], rtol=0.01),
    Exercise("trajectory_optimisation", 7, "compute", "The cost's integrand",
             "An SEA's motor gives 0.2 N m while its spring end turns at 4 rad/s through the gearbox of n = 25. "
             "What electrical power does it draw [W], eq. (32): work τ n ṗ plus copper loss (R/k_t²) τ²? "
             "(`from legmodel.model.actuators import electrical_power`; the motor is "
             "`lm.ActuatorParams().sea_motor`.)",
             "p_el = ...  # [W]",
             "from legmodel.model.actuators import electrical_power\n\n"
             "p_el = float(electrical_power(0.2, 4.0, 25.0, lm.ActuatorParams().sea_motor))", "p_el",
             _sea_power, rtol=1e-6),
    Exercise("trajectory_optimisation", 8, "compute", "When heat costs as much as work",
             "At the same speed, at what motor torque does the copper loss equal the mechanical power [N m]? "
             "Above it, a slower gearbox would waste less: the reason n is co-designed for the muscles.",
             "tau_equal = ...  # [N m]", "tau_equal = 25.0 * 4.0 / lm.ActuatorParams().sea_motor.loss_coefficient",
             "tau_equal", _loss_equals_work, rtol=1e-6),
)
