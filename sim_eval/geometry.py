"""The geometry of the evaluation's kitchen as plain data (thesis section 7.1.1, figure 7.2).

The furniture stands where table 7.2 puts its locations: along the east wall
(robot facing +x) the fridge, the sink block with the dishwasher below its
counter top, and the oven; in the west the kitchen island with its counter
top and two drawers; in the south the ``pancake_table`` every object is
displaced to.  As in the thesis all doors and drawers are open.  Every part
that is not a counter top or a location's support is there for a door, a
drawer or a rack, and says why (see :data:`FURNITURE`); nothing else hangs
over a location.

Objects have simple shapes (:data:`SHAPES`) and always the orientation
(0, 0, 0, 1), so each one's footprint is an axis-aligned rectangle and
:func:`free_of` can tell without a physics engine whether an object placed
at a position would touch another object or a furniture part other than the
surface it stands on.  The sampler uses it to reject positions
(:mod:`sim_eval.sampling`), and :mod:`sim_eval.world` builds the pybullet
bodies from the same data, so both agree by construction.

>>> free_of("apple", (1.45, 0.0, 0.95), [])
True
>>> free_of("apple", (1.45, 0.0, 0.95), [("cereal", (1.45, 0.05, 0.95))])
False
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from sim_eval.tables import TARGET_LOCATION_NAME

Range = tuple[float, float]
Point = tuple[float, float, float]

#: Objects closer than this to each other or to furniture count as touching.
CLEARANCE = 0.005


@dataclass(frozen=True)
class Box:
    """An axis-aligned furniture part, given by its extent in the map frame."""

    part: str
    x: Range
    y: Range
    z: Range


#: The furniture, one entry per part.  Counter tops, racks and drawer bottoms
#: have their upper surface at the height z of table 7.2.
FURNITURE: tuple[Box, ...] = (
    # sink block, front at x = 1.30, counter top (0.95) overhanging to 1.25
    Box("sink_block_left", (1.30, 1.80), (-0.60, 0.00), (0.00, 0.90)),
    Box("sink_block_right", (1.30, 1.80), (0.35, 1.20), (0.00, 0.90)),
    Box("sink_block_counter_top", (1.25, 1.80), (-0.60, 1.20), (0.90, 0.95)),
    # the dishwasher below the counter top: its rack (0.25), its back wall, and
    # its door folded down in front of it (the thesis: always out of reach)
    Box("dishwasher_rack", (1.35, 1.80), (0.00, 0.35), (0.00, 0.25)),
    Box("dishwasher_back", (1.75, 1.80), (0.00, 0.35), (0.25, 0.90)),
    Box("dishwasher_door", (0.68, 1.30), (0.00, 0.35), (0.12, 0.16)),
    # fridge, opening x 1.30..1.80, y -1.42..-0.65, its door swung open to the
    # side; the drawer (0.60) is pulled out to 1.20 and has a low front
    Box("fridge_bottom", (1.25, 1.85), (-1.45, -0.62), (0.00, 0.50)),
    Box("fridge_top", (1.25, 1.85), (-1.45, -0.62), (1.75, 1.80)),
    Box("fridge_side_left", (1.25, 1.85), (-1.45, -1.42), (0.50, 1.75)),
    Box("fridge_side_right", (1.25, 1.85), (-0.65, -0.62), (0.50, 1.75)),
    Box("fridge_back", (1.80, 1.85), (-1.42, -0.65), (0.50, 1.75)),
    Box("fridge_drawer_bottom", (1.20, 1.75), (-1.20, -0.85), (0.55, 0.60)),
    Box("fridge_drawer_front", (1.20, 1.22), (-1.20, -0.85), (0.55, 0.66)),
    Box("fridge_door", (0.70, 1.25), (-1.50, -1.45), (0.05, 1.75)),
    # oven: the cabinet below (front at 1.30 like the sink block); the
    # compartment behind x = 1.55 with its door swung aside; its rack (0.95)
    # pulled out over the cabinet so far that table 7.2's range lies in front
    # of the compartment, as a pulled-out drawer's does
    Box("oven_lower", (1.30, 1.80), (1.40, 2.40), (0.00, 0.90)),
    Box("oven_ceiling", (1.55, 1.80), (1.40, 2.40), (1.42, 1.60)),
    Box("oven_side_left", (1.55, 1.80), (1.40, 1.55), (0.90, 1.42)),
    Box("oven_side_right", (1.55, 1.80), (2.25, 2.40), (0.90, 1.42)),
    Box("oven_rack", (1.20, 1.75), (1.65, 2.15), (0.90, 0.95)),
    Box("oven_door", (1.00, 1.55), (2.40, 2.45), (0.90, 1.42)),
    # kitchen island, front at x = -0.85, counter top (0.95) overhanging to
    # -0.80; its two drawers (0.55) pulled out to -0.50, each with a low front
    Box("island_body", (-1.40, -0.85), (0.50, 2.90), (0.00, 0.90)),
    Box("island_counter_top", (-1.40, -0.80), (0.50, 2.90), (0.90, 0.95)),
    Box("island_drawer_left_bottom", (-1.05, -0.50), (0.78, 1.07), (0.50, 0.55)),
    Box("island_drawer_left_front", (-0.52, -0.50), (0.78, 1.07), (0.50, 0.60)),
    Box("island_drawer_right_bottom", (-1.05, -0.50), (2.38, 2.67), (0.50, 0.55)),
    Box("island_drawer_right_front", (-0.52, -0.50), (2.38, 2.67), (0.50, 0.60)),
    # the pancake table
    Box("pancake_table_top", (-0.40, 0.60), (-2.00, -1.40), (0.72, 0.75)),
    Box("pancake_table_leg_0", (-0.38, -0.33), (-1.98, -1.93), (0.00, 0.72)),
    Box("pancake_table_leg_1", (0.53, 0.58), (-1.98, -1.93), (0.00, 0.72)),
    Box("pancake_table_leg_2", (-0.38, -0.33), (-1.47, -1.42), (0.00, 0.72)),
    Box("pancake_table_leg_3", (0.53, 0.58), (-1.47, -1.42), (0.00, 0.72)),
)


@dataclass(frozen=True)
class Site:
    """Where the robot works on a piece of furniture.

    The robot faces the furniture along ``axis`` (0: x, 1: y) in direction
    ``sign`` (+1 or -1).
    """

    axis: int
    sign: int

    @property
    def yaw(self) -> float:
        """The robot's yaw (radians) when it faces the furniture along ``axis`` in direction ``sign``."""
        return (0.0 if self.sign > 0 else math.pi) if self.axis == 0 else self.sign * math.pi / 2


EAST = Site(axis=0, sign=1)
WEST = Site(axis=0, sign=-1)
SOUTH = Site(axis=1, sign=-1)

#: The site of every table 7.2 location and of the target.
SITES: dict[str, Site] = {
    "drawer_sinkblock_dishwasher": EAST,
    "drawer_island_left_upper": WEST,
    "drawer_island_right_upper": WEST,
    "drawer_oven_upper": EAST,
    "drawer_fridge_upper": EAST,
    "kitchen_island_counter_top": WEST,
    "kitchen_sink_block_counter_top": EAST,
    TARGET_LOCATION_NAME: SOUTH,
}

#: Where objects are put down on the pancake table, in the order they are tried.
PLACE_SLOTS: tuple[tuple[float, float], ...] = tuple(
    (x, y) for y in (-1.55, -1.80) for x in (-0.25, 0.00, 0.25, 0.50, -0.10, 0.15, 0.40)
)
TABLE_HEIGHT = 0.75


@dataclass(frozen=True)
class Shape:
    """An object's simple shape.

    ``kind`` is ``box`` (``size``: half extents), ``cylinder`` (radius,
    height), ``sphere`` (radius) or ``urdf`` (a pybullet_data path, with its
    measured ``footprint`` and ``height``).
    """

    kind: str
    size: tuple = ()
    urdf: str = ""
    urdf_footprint: tuple[Range, Range] = ((0.0, 0.0), (0.0, 0.0))
    urdf_height: float = 0.0
    urdf_bottom: float = 0.0  #: how far the model reaches below its origin

    @property
    def height(self) -> float:
        """The object's full height (twice a box's z half extent, a sphere's diameter)."""
        if self.kind == "box":
            return 2 * self.size[2]
        if self.kind == "sphere":
            return 2 * self.size[0]
        return self.size[1] if self.kind == "cylinder" else self.urdf_height

    @property
    def footprint(self) -> tuple[Range, Range]:
        """The x and y extent around the position, orientation (0, 0, 0, 1)."""
        if self.kind == "urdf":
            return self.urdf_footprint
        half = self.size[:2] if self.kind == "box" else (self.size[0], self.size[0])
        return ((-half[0], half[0]), (-half[1], half[1]))


#: The objects of table 7.1 (the mug is pybullet_data's ``objects/mug.urdf``,
#: whose handle points to +y and whose bottom lies 3 mm below its origin).
SHAPES: dict[str, Shape] = {
    "plate": Shape("cylinder", (0.11, 0.02)),
    "fork": Shape("box", (0.09, 0.012, 0.008)),
    "knife": Shape("box", (0.10, 0.012, 0.008)),
    "mug": Shape(
        "urdf",
        urdf="objects/mug.urdf",
        urdf_footprint=((-0.044, 0.044), (-0.044, 0.084)),
        urdf_height=0.106,
        urdf_bottom=0.003,
    ),
    "pot": Shape("cylinder", (0.10, 0.12)),
    "bowl": Shape("cylinder", (0.075, 0.06)),
    "mondamin": Shape("box", (0.035, 0.035, 0.10)),
    "spatula": Shape("box", (0.14, 0.03, 0.01)),
    "pancake-maker": Shape("cylinder", (0.14, 0.06)),
    "orange": Shape("sphere", (0.04,)),
    "apple": Shape("sphere", (0.04,)),
    "sugar-box": Shape("box", (0.05, 0.03, 0.075)),
    "cereal": Shape("box", (0.10, 0.035, 0.14)),
}


def extent(type_name: str, position: Point) -> tuple[Range, Range, Range]:
    """Return the axis-aligned box an object of ``type_name`` fills, its bottom centred at ``position``."""
    shape = SHAPES[type_name]
    (x0, x1), (y0, y1) = shape.footprint
    x, y, z = position
    return ((x + x0, x + x1), (y + y0, y + y1), (z, z + shape.height))


def _gap(a: Range, b: Range) -> float:
    """Return the distance between two intervals (negative where they overlap)."""
    return max(a[0] - b[1], b[0] - a[1])


def _touching(a: tuple[Range, Range, Range], b: tuple[Range, Range, Range]) -> bool:
    """Closer than :data:`CLEARANCE` along every axis, unless one rests on the other."""
    gaps = [_gap(p, q) for p, q in zip(a, b)]
    resting = math.isclose(gaps[2], 0.0, abs_tol=1e-9)
    return all(g < CLEARANCE for g in gaps) and not resting


def free_of(type_name: str, position: Point, others: Iterable[tuple[str, Point]]) -> bool:
    """Return whether an object at ``position`` is clear of the ``others`` and of the furniture.

    It must keep :data:`CLEARANCE` from the ``others`` (type, position) and
    touch no furniture but the surface it stands on.
    """
    box = extent(type_name, position)
    if any(_touching(box, extent(t, p)) for t, p in others):
        return False
    return not any(_touching(box, (part.x, part.y, part.z)) for part in FURNITURE)
