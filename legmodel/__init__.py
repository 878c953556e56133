"""legmodel: co-designed compliance for a multi-articular leg (a reproducible paper).

Data flows one way: parameters -> model -> problem -> solve -> result -> tables and figures.
"""

from .runtime import threads as _threads  # noqa: F401  (first: before casadi loads its linear algebra)

# isort: split

from .model.configurations import CONFIGURATIONS, Configuration, ConfigurationError, configuration
from .model.leg import JOINTS, Leg, com, get_leg, gravity_torque, mass_matrix
from .model.params import ActuatorParams, LegParams, MotorParams, ParameterError, ProblemSettings, Weights
from .model.system import ActuatedSystem, RigidSystem, get_system

__version__ = "0.9.3"

__all__ = [
    "CONFIGURATIONS",
    "JOINTS",
    "ActuatedSystem",
    "ActuatorParams",
    "Configuration",
    "ConfigurationError",
    "Leg",
    "LegParams",
    "MotorParams",
    "ParameterError",
    "ProblemSettings",
    "RigidSystem",
    "Weights",
    "com",
    "configuration",
    "get_leg",
    "get_system",
    "gravity_torque",
    "mass_matrix",
]
