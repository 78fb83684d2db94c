"""Rig and scenario configuration (spec §1.1–§1.3, §3.1, §3.4, §10.2–§10.7): frozen dataclasses, strict
YAML/JSON loaders whose errors name the file and field, and the shipped rigs and scenarios (mcss_core/data).
Pure module: numpy + PyYAML only, no ROS imports."""
from .documents import EXTENSIONS
from .fields import ConfigError
from .obstacles import DynamicObstacle
from .rig import CableConfig, JointLimits, ObjectConfig, RigConfig, RobotConfig, load_rig, rig_from_dict, rig_to_dict
from .scenario import (Scenario, Workspace, dump_scenario_text, load_scenario, save_scenario, scenario_from_dict,
                       scenario_to_dict)
from .shapes import shape_to_dict
from .shipped import data_dir, list_rigs, list_scenarios, shipped_rig_path, shipped_scenario_path

__all__ = [
    "ConfigError",
    "RobotConfig",
    "CableConfig",
    "ObjectConfig",
    "RigConfig",
    "JointLimits",
    "Workspace",
    "DynamicObstacle",
    "Scenario",
    "EXTENSIONS",
    "data_dir",
    "list_rigs",
    "list_scenarios",
    "shipped_rig_path",
    "shipped_scenario_path",
    "load_rig",
    "rig_from_dict",
    "rig_to_dict",
    "load_scenario",
    "scenario_from_dict",
    "scenario_to_dict",
    "dump_scenario_text",
    "save_scenario",
    "shape_to_dict",
]
