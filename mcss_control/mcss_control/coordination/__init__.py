"""Force–position coordination of the robot ends (spec §8, §2.2–§2.5, §10.5): the offline §8.4 robot-end
optimisation of an executed payload trajectory, the one-point configuration and the mission's goal checks.
The online per-setpoint pieces of the coordinator node live in .online, .step_guard and .interpolation.
"""
from .configuration import solve_configuration
from .goals import check_goal_fields, check_move_goal
from .offline import coordinate
from .params import ALGORITHMS, CoordinationParams
from .results import ConfigurationResult, CoordinationResult, Table3Metrics, table3_metrics
from .sampling import nominal_placement, offset_basis, resample_object_trajectory

__all__ = [
    "ALGORITHMS",
    "CoordinationParams",
    "CoordinationResult",
    "ConfigurationResult",
    "Table3Metrics",
    "coordinate",
    "solve_configuration",
    "check_goal_fields",
    "check_move_goal",
    "table3_metrics",
    "resample_object_trajectory",
    "nominal_placement",
    "offset_basis",
]
