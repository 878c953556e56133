"""The teaching layer: problems small enough to read whole (the pendulum whose spring is co-designed)."""

from .pendulum import Pendulum, resonant_k, solve

__all__ = ["Pendulum", "resonant_k", "solve"]
