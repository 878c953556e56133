"""IPOPT's settings for each kind of solve, named in one place.

- ``cold``: from a guess far from any solution (stages (a) and (c));
- ``warm``: from a solution of a nearby problem (stage (d), sweep points, starts);
- ``approach``: a mesh refinement's inertia-checked attempt, handing over when it starts to creep;
- ``polish``: the inertia-free curvature test at a small fixed barrier parameter.

Only Solve_Succeeded counts as converged; "acceptable" is used as a hand-over signal only.
"""

from __future__ import annotations

from ..model.params import ProblemSettings

__all__ = ["cold", "warm", "nearby", "approach", "polish",
           "START_ITER", "COLD_ITER", "APPROACH_ITER", "POLISH_ITER", "APPROACH_MU_MAX",
           "CONTINUE_MU", "NEG_CURV_TEST_TOL"]

#: IPOPT's ``neg_curv_test_tol``: positive switches from the inertia check to the curvature test.
NEG_CURV_TEST_TOL = 1e-8
#: Iteration cap of each start of a multi-start (a start that needs more is discarded).
START_ITER = 600
#: Iterations of stage (c)'s cold solve before the refinement loop takes over from where it stopped.
#: Measured: config 0 under eq. (34) read literally crept to the cap of 3000 (101 s), and the loop then
#: converged it; handed over at 1000 it reached the same optimum (objective 1e-9 apart) in half the time.
COLD_ITER = 1000
#: Iterations of each attempt of a refinement: the inertia-checked approach, the polish.
APPROACH_ITER, POLISH_ITER = 300, 100
#: When an approach hands over to the polish: IPOPT's "acceptable" test, used here only as a
#: signal that the approach has started to creep (never as convergence). Attempt j of the
#: approach asks for ``APPROACH_TOL * 0.1**j``, so that a failed polish is followed by a longer approach.
APPROACH_TOL = 1e-4
#: Barrier parameter a continued approach starts with. The warm start's 1e-4 pushed a nearly
#: converged point off the bounds again, and the approach spent its 300 iterations coming back.
CONTINUE_MU = 1e-9
#: Ceiling of the adaptive barrier parameter in an approach (and a sweep point): the warm start's
#: own 1e-4. Without it IPOPT raised mu from 1e-7 back to 1e-2 in mid-approach and lost the point
#: it had reached (config 2, 10 -> 25 segments: 1052 iterations instead of 178).
APPROACH_MU_MAX = 1e-4


def cold(settings: ProblemSettings, max_iter: int | None = None) -> dict:
    """The base of every profile. The objective is scaled by the caller (``StageProblem.solve``),
    not by IPOPT's gradient scaling, which on warm starts shrank the objective by orders of
    magnitude and let "acceptable" stops through. ``max_iter``: a lower cap than the settings'
    (stage (c) hands over to the refinement loop at ``COLD_ITER``)."""
    cap = settings.max_iter if max_iter is None else min(max_iter, settings.max_iter)
    opts = {"tol": settings.tol, "max_iter": cap, "print_level": 0, "sb": "yes",
            "nlp_scaling_method": "none", "mu_strategy": "adaptive", "acceptable_iter": 0}
    if settings.max_wall_s is not None:
        opts["max_wall_time"] = settings.max_wall_s
    return opts


def warm(settings: ProblemSettings, **extra: object) -> dict:
    """From a nearby solution: a small barrier parameter, bounds barely pushed."""
    return {**cold(settings), "mu_init": 1e-4, "bound_push": 1e-6, "bound_frac": 1e-6, **extra}


def nearby(settings: ProblemSettings) -> dict:
    """From a neighbouring solution on the coarse mesh (a sweep point, a landscape cell, a study's
    condition): warm, with the barrier parameter kept small as in the approach."""
    return warm(settings, mu_max=APPROACH_MU_MAX)


def approach(settings: ProblemSettings, attempt: int, max_iter: int) -> dict:
    """Attempt ``attempt`` of a refinement's inertia-checked approach."""
    tol = APPROACH_TOL * 0.1**attempt
    opts = warm(settings, max_iter=max_iter, acceptable_iter=5, acceptable_tol=tol, acceptable_dual_inf_tol=tol,
                acceptable_constr_viol_tol=1e-6, acceptable_compl_inf_tol=1e-6, mu_max=APPROACH_MU_MAX)
    if attempt:  # continues where the last attempt stopped: not pushed off the bounds again
        opts["mu_init"] = CONTINUE_MU
    return opts


def polish(settings: ProblemSettings, max_iter: int = POLISH_ITER) -> dict:
    """The inertia-free curvature test (Chiang and Zavala 2016) instead of IPOPT's inertia check.

    Near a solution (mesh refinement) the check forced a Hessian shift of 0.1-0.4 in every
    iteration and 50-segment stages crept at inf_du ~ 1e-5 for 1500 iterations; with the test the
    same stage converged in 157. Far from one (a cold start, or the design just released) the
    test diverged: measured, see the reproduction notes.
    """
    return warm(settings, max_iter=max_iter, mu_strategy="monotone", mu_init=1e-9,
                neg_curv_test_tol=NEG_CURV_TEST_TOL)
