"""The robots: a physics world + the SIP sensor + the original's motor controllers.

:class:`BimanualTorso` (:mod:`.torso_robot`) is what the Explauto
environments, the learning algorithms and the analyses drive;
:class:`MobilePusher` (:mod:`.pusher_robot`) is the paper's mobile robot. Both
share :class:`~.robot.Robot`: each physics step is sensed once, lazily, in
vectorised blocks (see ``docs/fidelity.md``).
"""

from __future__ import annotations

from .pusher_robot import MobilePusher
from .robot import GotoResult, Robot, RobotState
from .specs import ArmSpec
from .torso_robot import BimanualTorso, ControlConfig, SettlingRule

__all__ = ["ArmSpec", "BimanualTorso", "ControlConfig", "GotoResult", "MobilePusher", "Robot", "RobotState",
           "SettlingRule"]
