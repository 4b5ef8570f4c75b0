"""The learning algorithms as explauto ``Experiment`` subclasses.

* :class:`~.goal_babbling.ContextGoalBabbling` -- paper Algorithm 1 (delta motor maps);
* :class:`~.goal_babbling.AbsoluteGoalBabbling` -- the absolute-map baseline (Fig. 4d);
* :class:`~.event_based.EventBasedLearning` and :class:`~.event_based.EventLearner` --
  Algorithm 2 (sensory maps from events), as an experiment or an observer;
* :class:`~.behavior_based.BehaviorBasedBabbling` -- Algorithm 3 (the bimanual map), and
  :func:`~.behavior_based.sliding_mean` for its learning curves.
"""

from .base import BimanualExperiment, CheckpointError, CheckpointWarning, ExperimentConfigError
from .behavior_based import BEHIND_GRASP, GRASP_DISTANCE, BehaviorBasedBabbling, sliding_mean
from .behaviors import GraspReflex, arm_reacher
from .event_based import EventBasedLearning, EventLearner
from .goal_babbling import AbsoluteGoalBabbling, ContextGoalBabbling

__all__ = ["AbsoluteGoalBabbling", "BEHIND_GRASP", "BehaviorBasedBabbling", "BimanualExperiment", "CheckpointError",
           "CheckpointWarning", "ContextGoalBabbling", "EventBasedLearning", "EventLearner", "ExperimentConfigError",
           "GRASP_DISTANCE", "GraspReflex", "arm_reacher", "sliding_mean"]
