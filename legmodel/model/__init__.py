"""The model: parameters with units (Tables I, II, Section IV-A), the leg, the actuators, the
configurations, the design vector by name, the system as CasADi Functions, the task sequences and
the run specification. Imports nothing above it. ``simulate`` (scipy's integrator) is imported on
demand, as ``legmodel.model.simulate``.
"""

from .actuators import (MUSCLES, SEA_COLOUR, Actuator, actuator_acceleration, actuator_force_residual, actuator_torque,
                        copper_loss, electrical_power, elongation, is_sea, mechanical_power, muscle, sea)
from .configurations import CONFIGURATIONS, RADIUS_RANGE, Configuration, ConfigurationError, configuration, distinct
from .design import Design
from .jsonfile import read_json
from .leg import JOINTS, Leg, com, get_leg, gravity_torque, mass_matrix
from .paper import GAS_POWER_SHARE, TABLE_III, TABLE_IV
from .params import (MA_MOTOR, METHOD_CHOICES, SEA_MOTOR, ActuatorParams, Formulation, LegParams, Method,
                     MidpointControl, Model, MotorParams, ParameterError, PathCostForm, Pretension, ProblemSettings,
                     Scheme, Weights, ZmpForm, finite_numbers, is_number, positive)
from .spec import SECTIONS, RunSpec, Strategy, digest, parse_overrides
from .system import ActuatedSystem, RigidSystem, get_system
from .tasks import TaskError, TaskSequence, holding_hip_angle, load_tasks, packaged, short_tasks, validate

__all__ = [
    "CONFIGURATIONS", "RADIUS_RANGE", "GAS_POWER_SHARE", "JOINTS", "MA_MOTOR", "METHOD_CHOICES", "MUSCLES",
    "SEA_COLOUR", "SEA_MOTOR", "SECTIONS", "TABLE_III", "TABLE_IV", "ActuatedSystem", "Actuator", "ActuatorParams",
    "Configuration", "ConfigurationError", "Design", "Formulation", "Leg", "LegParams", "Method", "MidpointControl",
    "Model", "MotorParams", "ParameterError", "PathCostForm", "Pretension", "ProblemSettings", "RigidSystem",
    "RunSpec", "Scheme", "Strategy", "TaskError", "TaskSequence", "Weights", "ZmpForm", "actuator_acceleration",
    "actuator_force_residual", "actuator_torque", "com", "configuration", "copper_loss", "digest", "distinct",
    "electrical_power", "elongation", "finite_numbers", "get_leg", "get_system", "gravity_torque",
    "holding_hip_angle", "is_number", "is_sea", "load_tasks", "mass_matrix", "mechanical_power", "muscle", "packaged",
    "parse_overrides", "positive", "read_json", "sea", "short_tasks", "validate",
]
