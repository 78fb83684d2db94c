"""Error codes shared by the pure core, the command line and the ROS interfaces.

The numbers mirror `mcss_msgs/msg/ErrorCode.msg` one to one (a test keeps them in step); the core
never imports the message package.
"""
from __future__ import annotations

from enum import IntEnum


class ErrorCode(IntEnum):
    """nav2-style numeric error codes with names."""

    NONE = 0
    UNKNOWN = 1
    INVALID_GOAL = 2
    OUTSIDE_WORKSPACE = 3
    START_OCCUPIED = 4
    GOAL_OCCUPIED = 5
    NO_VALID_PATH = 6
    TENSION_INFEASIBLE = 7
    UNREACHABLE = 8
    UNKNOWN_PLANNER = 9
    BUSY = 10
    TIMEOUT = 11
    COLLISION = 12
    HARDWARE_FAULT = 13
    CANCELED = 14


class McssError(Exception):
    """An error with a code and a readable message (never shown as a traceback to users)."""

    def __init__(self, code: ErrorCode, message: str):
        super().__init__(f"{code.name}: {message}")
        self.code = ErrorCode(code)
        self.message = message
