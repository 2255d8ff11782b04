"""The configuration core: states in, the rig's joint angles and rates (Pinocchio q, v) out.

The only home of the state -> (q, v) map and of the stabilizer's levelling solve; every path
(the Pinocchio reference path, the batch path, the single-state hot path) consumes it.
:mod:`.levelling` solves the stabilizer; :mod:`.solver` adds the modes, the lock heading, the
limits and the q/v packing.
"""

from .solver import (
    LIMIT_TOL,
    STABILIZER_SINGULARITY_TOL,
    Configuration,
    ConfigurationSolver,
    configuration_qv,
    configure,
    solver_for,
)

__all__ = [
    "LIMIT_TOL",
    "STABILIZER_SINGULARITY_TOL",
    "Configuration",
    "ConfigurationSolver",
    "configuration_qv",
    "configure",
    "solver_for",
]
