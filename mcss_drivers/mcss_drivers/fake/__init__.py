"""The hardware emulator of the MCSS rig (architecture §3 ``fake_rig``, §6): the emulated devices, their
fault switches, the plant behind them (quasi-static, spec §1.2/§2.4), the rig that steps and routes them,
and the ``fake_rig`` process that serves them on loopback UDP (:mod:`mcss_drivers.fake.process`).
"""
from .faults import OBSTACLE_CLOCKS, FakeRigOptions, FaultSwitches
from .motion_card import FakeMotionCard
from .object_tracker import FakeObjectTracker
from .obstacle_tracker import FakeObstacleTracker
from .plant import CableTensions, Plant, PlantState, RigState
from .quasi_static import HangingPoint, QuasiStaticPlant, hanging_point
from .rig import DeviceKind, DeviceRef, FakeRig, OutgoingFrame, initial_joints_for
from .tension_daq import FakeTensionDaq

__all__ = [
    "FaultSwitches", "FakeRigOptions", "HangingPoint", "hanging_point", "CableTensions", "FakeMotionCard",
    "FakeTensionDaq", "FakeObjectTracker", "FakeObstacleTracker", "DeviceKind", "DeviceRef",
    "OutgoingFrame", "RigState", "FakeRig", "initial_joints_for", "OBSTACLE_CLOCKS",
    "Plant", "PlantState", "QuasiStaticPlant",
]
