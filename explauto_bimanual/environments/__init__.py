"""Environments: the pymunk worlds (physics), sensing, robots and their Explauto adapters.

Layers, each importing only the ones before it:

* :mod:`.physics` -- ``TorsoWorld``, ``PusherWorld``: pymunk bodies, joints, damping, snapshots;
* :mod:`.sensing` -- SIPs, velocities, haptics, events (no pymunk);
* :mod:`.robots` -- ``BimanualTorso``, ``MobilePusher``: world + sensor + the original's controllers;
* :mod:`.torso_env` -- the Explauto ``Environment`` subclasses registered as
  ``'bimanual_torso'`` and ``'mobile_pusher'``;
* :mod:`.checks` -- ``check_environment``;
* :mod:`.drawing` -- matplotlib rendering and animations (imported only when drawing);
* :mod:`.viewer` -- a live pygame window (extra ``viewer``; imported only when viewing).
"""

from .physics import BODIES, OBJECTS, ArmSpec, ObjectSpec, PusherWorld, TorsoWorld, WorldState, human_arm, make_object
from .robots import BimanualTorso, ControlConfig, GotoResult, MobilePusher, RobotState
from .sensing import EVENT_KINDS, Event, Observation, SensorConfig, SIPSensor, SIPSpec, Trajectory
from .torso_env import (
    CONFIGURATIONS,
    PUSHER_CONFIGURATIONS,
    BimanualTorsoEnvironment,
    MobilePusherEnvironment,
    pusher_testcases,
    testcases,
)

__all__ = [
    "ArmSpec",
    "BODIES",
    "BimanualTorso",
    "BimanualTorsoEnvironment",
    "CONFIGURATIONS",
    "ControlConfig",
    "EVENT_KINDS",
    "Event",
    "GotoResult",
    "MobilePusher",
    "MobilePusherEnvironment",
    "OBJECTS",
    "ObjectSpec",
    "Observation",
    "PUSHER_CONFIGURATIONS",
    "PusherWorld",
    "RobotState",
    "SIPSensor",
    "SIPSpec",
    "SensorConfig",
    "TorsoWorld",
    "Trajectory",
    "WorldState",
    "human_arm",
    "make_object",
    "pusher_testcases",
    "testcases",
]
