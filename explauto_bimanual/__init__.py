"""explauto-bimanual: bimanual affordance learning as an Explauto plugin.

Importing this package first repairs explauto 1.4.0 for this Python and numpy
(:mod:`explauto_bimanual.compat`), then registers this package's environments,
sensorimotor models and interest models in explauto's registries
(:mod:`explauto_bimanual.registration`).

Reference: M. Sánchez-Fibla, S. Forestier, C. Moulin-Frier, J.-Y. Puigbò and
P. F. M. J. Verschure, "From motor to visually guided bimanual affordance
learning", Adaptive Behavior 28(2), 2020 (online 2019).
"""

from . import compat as _compat

_compat.apply()

from ._version import __version__  # noqa: E402
from .registration import register_all as _register_all  # noqa: E402

_register_all()

__all__ = ["__version__"]
