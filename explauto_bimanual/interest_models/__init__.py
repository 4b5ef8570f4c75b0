"""Interest models: discretized learning progress given a context, and reachability maps.

* :class:`~.context_progress.ContextDiscretizedProgress` -- an explauto
  ``InterestModel`` registered as ``'context_discretized_progress'``;
* :class:`~.reachability.ReachabilityMap`, :class:`~.reachability.ReachabilityMaps` --
  the SIPs' occupancy maps (paper Fig. 3) that give feasible absolute goals;
* :mod:`.checks` -- ``check_interest_model``.
"""

from .context_progress import CONFIGURATIONS, ContextDiscretizedProgress
from .reachability import ReachabilityMap, ReachabilityMaps, gaussian_kernel

__all__ = ["CONFIGURATIONS", "ContextDiscretizedProgress", "ReachabilityMap", "ReachabilityMaps",
           "gaussian_kernel"]
