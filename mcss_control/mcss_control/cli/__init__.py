"""The `mcss` command line (architecture §5): one module per command group (scenario, demo, plan, replay,
bench, graph = bringup/goal/echo/record, dqn = train-dqn), the process management behind `mcss bringup`, and
ros_tools, the only module here that speaks ROS (imported by the commands that need it, when they run).
"""
from .app import COMMAND_MODULES, build_parser, main

__all__ = ["COMMAND_MODULES", "build_parser", "main"]
