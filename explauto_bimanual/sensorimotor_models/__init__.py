"""Sensorimotor models: an exact incremental NN store, the context-aware NN model and the paper's mappings.

* :class:`~.nn_store.NNStore` -- exact k-NN over any subset of dimensions, incremental;
* :class:`~.context_nn.ContextNearestNeighbor` -- an explauto ``SensorimotorModel``
  registered as ``'context_nn'`` (configurations ``'default'``, ``'exact'``, ``'normalized'``);
* :mod:`.mappings` -- ``AbsoluteMap``, ``DeltaMotorMap``, ``TwoSIPMap``,
  ``ThreeSIPMap``, ``TwoPointMap``, ``BimanualMap``;
* :mod:`.checks` -- ``check_sensorimotor_model``;
* :func:`~.modes.exploiting` -- a block of queries in exploit mode.
"""

from .context_nn import CONFIGURATIONS, ContextNearestNeighbor
from .mappings import (
    AbsoluteMap,
    BimanualMap,
    DeltaMotorMap,
    SensoryMap,
    ThreeSIPMap,
    TwoPointMap,
    TwoSIPMap,
)
from .modes import exploiting
from .nn_store import NNStore, brute_force_knn

__all__ = [
    "AbsoluteMap",
    "BimanualMap",
    "CONFIGURATIONS",
    "ContextNearestNeighbor",
    "DeltaMotorMap",
    "NNStore",
    "SensoryMap",
    "ThreeSIPMap",
    "TwoPointMap",
    "TwoSIPMap",
    "brute_force_knn",
    "exploiting",
]
