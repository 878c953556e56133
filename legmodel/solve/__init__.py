"""Solving one configuration: the stages of Fig. 5, the refinement and its release, mesh continuation.
"""

from .stages import (DEFAULT_K, RELEASE_ITER, Log, actuator_guess, continue_mesh, estimated_design, fixed_stage,
                     limits_step, refine, release, retimed, rigid_guess, scale_from, stage_problem, switched_off)

__all__ = ["DEFAULT_K", "RELEASE_ITER", "Log", "actuator_guess", "continue_mesh", "estimated_design", "fixed_stage",
           "limits_step", "refine", "release", "retimed", "rigid_guess", "scale_from", "stage_problem", "switched_off"]
