"""What a world is made of: arm and object specifications, the arena, the physical bounds.

Plain data (no pymunk): the worlds (:mod:`.world`, :mod:`.torso_world`,
:mod:`.pusher_world`) build their bodies from these, the sensing and the
fuzzer read the arena from here. Defaults are the original code's constants
(see ``docs/fidelity.md``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from explauto_bimanual._validation import check_array, check_choice, check_real

__all__ = [
    "ARENA",
    "BODIES",
    "HUMAN_LENGTHS",
    "OBJECTS",
    "WALLS",
    "ArmSpec",
    "ObjectSpec",
    "human_arm",
    "human_lengths",
    "lateralised_limits",
    "make_object",
]

PI = math.pi

#: The four arena walls: (centre, half-extents), torso at the origin.
WALLS = (
    ((0.0, -1.0), (3.0, 0.2)),
    ((0.0, 5.0), (3.0, 0.2)),
    ((-3.2, 2.0), (0.2, 2.8)),
    ((3.2, 2.0), (0.2, 2.8)),
)
#: Inner free arena (x_min, x_max, y_min, y_max).
ARENA = (-3.0, 3.0, -0.8, 4.8)

#: Bounds of the physical parameters a user may set: beyond them Chipmunk's solver diverges or asserts
#: (the original's values are well inside: links 0.5-0.7, gravity 0.001, pusher radius 0.2).
LINK_LENGTH_RANGE = (0.05, 3.0)
MAX_GRAVITY = 100.0
MAX_PUSHER_RADIUS = 1.0
OBJECT_SIZE_RANGE = (0.05, 2.0)

#: Collision group shared by the torso, the arm bases and the first links (Box2D group -1).
GROUP_TORSO = 1

#: Collision category bits of the shapes.
CAT_STATIC = 0b0001
CAT_ARM = 0b0010
CAT_OBJECT = 0b0100
CAT_PUSHER = 0b1000

#: The object kinds.
OBJECTS = ("box", "circle", "triangle")


@dataclasses.dataclass(frozen=True)
class ArmSpec:
    """Geometry, limits and gains of one planar arm of revolute joints.

    Links are stacked along +y from ``base`` at zero angles; joint ``i``'s angle
    is relative to link ``i-1`` (the static base for ``i = 0``), positive
    counter-clockwise.
    """

    base: tuple[float, float]
    lengths: tuple[float, ...]
    joint_mins: tuple[float, ...]
    joint_maxs: tuple[float, ...]
    width_ratio: float = 0.2
    gains: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.lengths)
        if n < 1:
            raise ValueError("The 'lengths' parameter of ArmSpec must have at least one link. Got %r instead."
                             % (self.lengths,))
        for name in ("joint_mins", "joint_maxs"):
            if len(getattr(self, name)) != n:
                raise ValueError("The %r parameter of ArmSpec must have one entry per link (%d). Got %r instead."
                                 % (name, n, getattr(self, name)))
        for length in self.lengths:
            check_real(length, "lengths", low=LINK_LENGTH_RANGE[0], high=LINK_LENGTH_RANGE[1], owner="ArmSpec")
        check_real(self.width_ratio, "width_ratio", low=0.0, low_inclusive=False, high=1.0, owner="ArmSpec")
        if any(lo >= hi for lo, hi in zip(self.joint_mins, self.joint_maxs)):
            raise ValueError("ArmSpec joint limits must satisfy joint_mins < joint_maxs. Got %r and %r instead."
                             % (self.joint_mins, self.joint_maxs))
        if self.gains is not None and len(self.gains) != n:
            raise ValueError("The 'gains' parameter of ArmSpec must have one entry per link (%d). Got %r instead."
                             % (n, self.gains))

    @property
    def n_joints(self) -> int:
        return len(self.lengths)

    @property
    def p_gains(self) -> tuple[float, ...]:
        """Proportional position gains: the original's 14 / max(1, 2 - i) (7, 14, 14, ...)."""
        if self.gains is not None:
            return tuple(float(g) for g in self.gains)
        return tuple(14.0 / max(1, 2 - i) for i in range(self.n_joints))

    @property
    def reach(self) -> float:
        return float(sum(self.lengths))

    def with_lengths(self, lengths: Sequence[float]) -> ArmSpec:
        """The same arm with other link lengths (e.g. a longer forearm)."""
        return dataclasses.replace(self, lengths=tuple(float(v) for v in lengths))


def human_lengths(n_links: int = 3, first: float = 1 / 1.5, shrink: float = 1.1) -> tuple[float, ...]:
    """The original's "human" links: 1/1.5, then each 1.1 times shorter."""
    return tuple(first / shrink**i for i in range(n_links))


HUMAN_LENGTHS = human_lengths()


def lateralised_limits(side: str, n_links: int = 3) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The original's lateralised joint limits (radians) for ``side`` 'left' or 'right'."""
    mins, maxs = [], []
    for i in range(n_links):
        if i == 0:
            lo, hi = -0.4 * PI, 0.4 * PI
        elif i < n_links - 1:
            lo, hi = (-0.87 * PI, 0.0) if side == "left" else (0.0, 0.87 * PI)
        else:
            lo, hi = (-0.87 * PI, 0.2 * PI) if side == "left" else (-0.2 * PI, 0.87 * PI)
        mins.append(lo)
        maxs.append(hi)
    return tuple(mins), tuple(maxs)


def human_arm(side: str, lengths: Sequence[float] = HUMAN_LENGTHS, torso_x: float = 0.0,
              torso_y: float = 0.0) -> ArmSpec:
    """The paper's arm on ``side`` ('left' or 'right') of a torso at (torso_x, torso_y)."""
    check_choice(side, "side", ("left", "right"), owner="human_arm")
    lo, hi = lateralised_limits(side, len(lengths))
    base = (torso_x - 0.4, torso_y) if side == "left" else (torso_x + 0.4, torso_y)
    return ArmSpec(base=base, lengths=tuple(float(v) for v in lengths), joint_mins=lo, joint_maxs=hi)


def _long_forearm_lengths() -> tuple[float, ...]:
    lengths = list(HUMAN_LENGTHS)
    lengths[1] *= 1.5
    return tuple(lengths)


#: Named bodies: name -> link lengths of both arms.
BODIES: dict[str, tuple[float, ...]] = {
    "human": HUMAN_LENGTHS,
    "long_forearm": _long_forearm_lengths(),
}


@dataclasses.dataclass(frozen=True)
class ObjectSpec:
    """A pushable object.

    ``kind`` is 'box' (``size`` = side), 'circle' (``size`` = radius) or
    'triangle' (``size`` = base = height, isosceles, apex up). The body origin
    is the centre of mass (the centroid, for the triangle a third of the height
    above the base): Chipmunk turns a body about its centre of gravity, and
    only a body whose centre of gravity is its origin reads back exactly the
    pose it was given. ``marker`` is the second object SIP (s7): a corner for
    box and triangle (the bottom-left one), rotating with the object; for the
    circle a lateral point at (-radius, 0) in *world* axes (it does not
    rotate, as in the original's "laterals" mode), unless ``marker_rotates``
    is set.
    """

    kind: str
    size: float
    marker: tuple[float, float]
    marker_rotates: bool = True
    density: float = 1.0

    def __post_init__(self) -> None:
        check_choice(self.kind, "kind", OBJECTS, owner="ObjectSpec")
        check_real(self.size, "size", low=OBJECT_SIZE_RANGE[0], high=OBJECT_SIZE_RANGE[1], owner="ObjectSpec")
        check_real(self.density, "density", low=0.0, low_inclusive=False, high=1e3, owner="ObjectSpec")
        marker = check_array(self.marker, "marker", shape=(2,), owner="ObjectSpec")
        if np.abs(marker).max() > 2 * self.size:
            raise ValueError("The 'marker' parameter of ObjectSpec must lie on the object (within %g of its centre). "
                             "Got %r instead." % (2 * self.size, self.marker))

    def vertices(self) -> list[tuple[float, float]] | None:
        """Polygon vertices in body coordinates (None for the circle)."""
        if self.kind == "box":
            h = self.size / 2
            return [(-h, -h), (h, -h), (h, h), (-h, h)]
        if self.kind == "triangle":
            h, third = self.size / 2, self.size / 3  # the centroid lies a third of the height above the base
            return [(-h, -third), (0.0, 2 * third), (h, -third)]
        return None


def make_object(kind: str, size: float | None = None, marker_rotates: bool | None = None) -> ObjectSpec:
    """The original objects: box side 0.70, circle radius 0.45, triangle base/height 0.9."""
    check_choice(kind, "object", tuple(OBJECTS), owner="make_object")
    if size is None:
        size = {"box": 0.70, "circle": 0.45, "triangle": 0.9}[kind]
    size = check_real(size, "object_size", low=OBJECT_SIZE_RANGE[0], high=OBJECT_SIZE_RANGE[1], owner="make_object")
    if kind == "box":
        return ObjectSpec("box", size, (-size / 2, -size / 2), True if marker_rotates is None else marker_rotates)
    if kind == "triangle":
        return ObjectSpec("triangle", size, (-size / 2, -size / 3),
                          True if marker_rotates is None else marker_rotates)
    return ObjectSpec("circle", size, (-size, 0.0), False if marker_rotates is None else marker_rotates)

