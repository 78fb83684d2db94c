"""The logic of the hardware-side nodes, pure (architecture §3 drivers and trackers, §6 a pure core and
nodes that only translate): parameters and the motion-card key, checked frames, the motion-card,
tension and tracker cores, link quality. No ROS import; :mod:`mcss_drivers.nodes` wraps these classes.
"""
from .frames import (OBJECT_TRACKER_DEVICE_ID, OBSTACLE_TRACKER_DEVICE_ID, DeviceStreamCore, FrameChecker,
                     device_id_of_robot, joint_names)
from .key import MOTION_CARD_KEY_ENV, MOTION_CARD_KEY_FILE, motion_card_key
from .link import LinkMonitor, LinkQuality
from .motion_card import COMMAND_REJECT_REASONS, CommandOutcome, JointStateSample, MotionCardDriverCore
from .params import (COMMON_PARAMS, NODE_PARAMS, NODE_SUMMARIES, DriverConfigError, ParamSpec, check_params,
                     check_robot_index, format_help, load_graph_scenario)
from .tension import AggregateTensions, TensionAggregator, TensionDriverCore, TensionSample
from .trackers import ObjectSample, ObjectTrackerCore, ObstacleTrackerCore, TrackedObstacle, static_obstacle_entries

__all__ = [
    "LinkMonitor", "LinkQuality",
    "MOTION_CARD_KEY_ENV", "MOTION_CARD_KEY_FILE", "motion_card_key",
    "DriverConfigError", "ParamSpec", "COMMON_PARAMS", "NODE_PARAMS", "NODE_SUMMARIES", "format_help",
    "check_params", "load_graph_scenario", "check_robot_index", "device_id_of_robot", "joint_names",
    "OBJECT_TRACKER_DEVICE_ID", "OBSTACLE_TRACKER_DEVICE_ID", "COMMAND_REJECT_REASONS",
    "CommandOutcome", "JointStateSample", "MotionCardDriverCore", "TensionSample", "TensionDriverCore",
    "AggregateTensions", "TensionAggregator", "ObjectSample", "ObjectTrackerCore", "TrackedObstacle",
    "ObstacleTrackerCore", "static_obstacle_entries", "FrameChecker", "DeviceStreamCore",
]
