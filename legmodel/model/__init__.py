"""The model: parameters with units (Tables I, II, Section IV-A), the leg, the actuators, the
configurations, the system as CasADi Functions, the task sequences and the run specification.
"""
