"""The teaching layer: problems small enough to read whole (the pendulum whose spring is co-designed)
and the graded exercises with their self-checks."""

from .exercises import EXERCISES, LEVELS, Exercise, check, exercises_of, section
from .pendulum import Pendulum, animation, draw, dynamics, free_swing, resonant_k, solve

__all__ = ["Pendulum", "resonant_k", "solve", "dynamics", "free_swing", "draw", "animation", "Exercise", "EXERCISES",
           "LEVELS", "check", "exercises_of", "section"]
