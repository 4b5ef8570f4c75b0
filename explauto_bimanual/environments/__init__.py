"""Environments: the pymunk worlds (physics), sensing, robots and their Explauto adapters.

Layers, each importing only the ones before it:

* physics: :mod:`.specs` (arms, objects, arena; plain data), :mod:`.state` (``WorldState``),
  :mod:`.contacts` (``ContactBlock``; numpy only), :mod:`.body_io`, :mod:`.batch_io` and
  :mod:`.chipmunk_io` (reading and writing bodies around each pymunk step; the last is the one module
  with pymunk's private names), :mod:`.world` (``PhysicsWorld``: space, object, damping,
  snapshots, the step loop), :mod:`.torso_world` (``TorsoWorld``), :mod:`.pusher_world` (``PusherWorld``);
* :mod:`.sensing` -- SIPs, velocities, haptics, events (no pymunk);
* robots: :mod:`.robot` (what every robot shares), :mod:`.torso_robot` (``BimanualTorso``),
  :mod:`.pusher_robot` (``MobilePusher``), gathered in :mod:`.robots`;
* :mod:`.reach` -- the environments' sensory bounds: what each SIP can reach;
* :mod:`.torso_env` -- the Explauto ``Environment`` subclasses registered as
  ``'bimanual_torso'`` and ``'mobile_pusher'``;
* :mod:`.checks` -- ``check_environment``;
* :mod:`.drawing` -- matplotlib rendering and animations (imported only when drawing);
* :mod:`.viewer` -- a live pygame window (extra ``viewer``; imported only when viewing).
"""

from .pusher_world import PusherWorld
from .robots import BimanualTorso, ControlConfig, GotoResult, MobilePusher, RobotState
from .sensing import EVENT_KINDS, Event, Glance, Observation, SensorConfig, SIPSensor, SIPSpec, Trajectory
from .specs import BODIES, OBJECTS, ArmSpec, ObjectSpec, human_arm, make_object
from .state import WorldState
from .torso_env import (
    CONFIGURATIONS,
    PUSHER_CONFIGURATIONS,
    BimanualTorsoEnvironment,
    MobilePusherEnvironment,
    pusher_testcases,
    testcases,
)
from .torso_world import TorsoWorld

__all__ = [
    "ArmSpec",
    "BODIES",
    "BimanualTorso",
    "BimanualTorsoEnvironment",
    "CONFIGURATIONS",
    "ControlConfig",
    "EVENT_KINDS",
    "Event",
    "Glance",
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
