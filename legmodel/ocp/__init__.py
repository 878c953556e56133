"""The optimal control problem: collocation schemes, variable layout, starts, the cost
(``cost``) and the constraints at one point, the transcriptions, the NLP with compiled
derivatives, one stage's problem, mesh continuation, nesting of configurations, verification,
IPOPT's profiles. Modules read as namespaces (``ipopt.cold``, ``cost.WEIGHTS``) are exported as
modules; ``transcription.transcription`` and ``verify.verify`` keep their module's name to themselves.
"""

from . import compiled, cost, guesses, ipopt
from .collocation import HermiteSimpson, Trapezoidal, convergence_study, integrate, quadratic_inputs, scheme, step
from .cost import WEIGHTS, PathCost, Shares, weight_vector
from .layout import Block, Guess, Layout
from .mesh import resample
from .nesting import (ENTRY_SLACK_M, NESTING_RTOL, OFF_K_FACTOR, certificate, embed, fits, maps_into, used_muscles,
                      violations)
from .nlp import Piece, SeparableNLP
from .path import (LIMIT_HULL_RAD, SLACK_HULL, SLACK_HULL_M, SLACK_SAMPLES, SLACK_SCALE_M, PathFunctions, Scales,
                   limits_between, slack_hull)
from .problem import SolveError, Stage, StageProblem, StageResult, held_bounds, held_gradient, periodic_rows
from .transcription import TRANSCRIPTIONS, Compressed, Gather, Rows, Separated, TranscriptionInput, linear_rows
from .verify import VerifiedSolve, energies, failures, fine_grid, limits_broken, resimulate, simpson, verified_solve

__all__ = [
    "ENTRY_SLACK_M", "NESTING_RTOL", "OFF_K_FACTOR", "SLACK_HULL", "SLACK_HULL_M", "SLACK_SAMPLES", "SLACK_SCALE_M",
    "TRANSCRIPTIONS", "WEIGHTS", "Block", "Compressed", "Gather", "Guess", "HermiteSimpson", "Layout", "PathCost",
    "PathFunctions", "Piece", "Rows", "Scales", "SeparableNLP", "Separated", "Shares", "SolveError", "Stage",
    "StageProblem", "StageResult", "TranscriptionInput", "Trapezoidal", "VerifiedSolve", "certificate", "compiled",
    "convergence_study", "cost", "embed", "energies", "failures", "fine_grid", "fits", "guesses", "held_bounds",
    "held_gradient", "integrate", "ipopt", "linear_rows", "maps_into", "periodic_rows", "quadratic_inputs", "resample",
    "resimulate", "scheme", "simpson", "slack_hull", "step", "used_muscles", "verified_solve", "violations",
    "weight_vector", "LIMIT_HULL_RAD", "limits_between", "limits_broken",
]
