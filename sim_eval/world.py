"""The pybullet kitchen of the evaluation (thesis section 7.1.1, figure 7.2).

The furniture stands where table 7.2 puts its locations: along the east wall
(robot facing +x) the fridge, the sink block with the dishwasher below its
counter top, and the oven; in the west the kitchen island with its counter
top and two drawers; in the south the ``pancake_table`` every object is
displaced to.  As in the thesis all doors and drawers are open: the
dishwasher door lies folded down in front of the sink block, the fridge and
oven doors stand swung aside, the drawers are pulled out.  Furniture is made
of static boxes; objects of table 7.1 are simple static shapes (the mug is
pybullet_data's ``objects/mug.urdf``).  Nothing is ever simulated forward:
the world is kinematic and changes only when a plan moves something, so a
run is deterministic.

Which physical facts make grasps fail is a consequence of this geometry and
of the robot (:mod:`sim_eval.robot`): the open dishwasher door keeps the base
far from the dishwasher, whose rack lies under the counter top; the fridge's
shelf and the oven's ceiling hang over the back of their drawers; the island
drawers keep the base away from the nearby part of the island counter top.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from sim_eval.sampling import SampledObject
from sim_eval.tables import TARGET_LOCATION_NAME

#: pybullet's fixed time step; the world is never stepped but the value is set
#: so that no default depends on the pybullet build.
TIME_STEP = 1.0 / 240.0

Range = tuple[float, float]


@dataclass(frozen=True)
class Box:
    """An axis-aligned furniture part, given by its extent in the map frame."""

    part: str
    x: Range
    y: Range
    z: Range


#: The furniture, one entry per part.  Counter tops and racks have their upper
#: surface at the height z of table 7.2.
FURNITURE: tuple[Box, ...] = (
    # sink block, front at x = 1.30, counter top (0.95) overhanging to 1.25
    Box("sink_block_left", (1.30, 1.80), (-0.60, 0.00), (0.00, 0.90)),
    Box("sink_block_right", (1.30, 1.80), (0.35, 1.20), (0.00, 0.90)),
    Box("sink_block_counter_top", (1.25, 1.80), (-0.60, 1.20), (0.90, 0.95)),
    Box("dishwasher_rack", (1.35, 1.80), (0.00, 0.35), (0.00, 0.25)),
    Box("dishwasher_back", (1.75, 1.80), (0.00, 0.35), (0.25, 0.90)),
    Box("dishwasher_door", (0.68, 1.30), (0.00, 0.35), (0.12, 0.16)),
    # fridge, opening x 1.30..1.80, y -1.42..-0.65; drawer (0.60) pulled out to 1.20
    Box("fridge_bottom", (1.25, 1.85), (-1.45, -0.62), (0.00, 0.50)),
    Box("fridge_top", (1.25, 1.85), (-1.45, -0.62), (1.75, 1.80)),
    Box("fridge_side_left", (1.25, 1.85), (-1.45, -1.42), (0.50, 1.75)),
    Box("fridge_side_right", (1.25, 1.85), (-0.65, -0.62), (0.50, 1.75)),
    Box("fridge_back", (1.80, 1.85), (-1.42, -0.65), (0.50, 1.75)),
    Box("fridge_shelf", (1.50, 1.80), (-1.42, -0.65), (0.93, 0.95)),
    Box("fridge_drawer_bottom", (1.20, 1.75), (-1.20, -0.85), (0.55, 0.60)),
    Box("fridge_drawer_front", (1.20, 1.22), (-1.20, -0.85), (0.55, 0.66)),
    Box("fridge_door", (0.70, 1.25), (-1.50, -1.45), (0.05, 1.75)),
    # oven, compartment x 1.30..1.80, y 1.55..2.25, z 0.90..1.42; rack (0.95) pulled out to 1.20
    Box("oven_lower", (1.30, 1.80), (1.40, 2.40), (0.00, 0.90)),
    Box("oven_ceiling", (1.30, 1.80), (1.40, 2.40), (1.42, 1.60)),
    Box("oven_side_left", (1.30, 1.80), (1.40, 1.55), (0.90, 1.42)),
    Box("oven_side_right", (1.30, 1.80), (2.25, 2.40), (0.90, 1.42)),
    Box("oven_rack", (1.20, 1.75), (1.65, 2.15), (0.90, 0.95)),
    Box("oven_door", (0.85, 1.30), (2.40, 2.45), (0.90, 1.42)),
    # kitchen island, front at x = -0.85, counter top (0.95) overhanging to -0.80
    Box("island_body", (-1.40, -0.85), (0.50, 2.90), (0.00, 0.90)),
    Box("island_counter_top", (-1.40, -0.80), (0.50, 2.90), (0.90, 0.95)),
    Box("island_drawer_left_bottom", (-1.05, -0.50), (0.78, 1.07), (0.50, 0.55)),
    Box("island_drawer_left_front", (-0.52, -0.50), (0.78, 1.07), (0.45, 0.65)),
    Box("island_drawer_right_bottom", (-1.05, -0.50), (2.38, 2.67), (0.50, 0.55)),
    Box("island_drawer_right_front", (-0.52, -0.50), (2.38, 2.67), (0.45, 0.65)),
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

#: Simple shapes for the objects of table 7.1: ("box", half extents),
#: ("cylinder", radius, height), ("sphere", radius) or ("urdf", pybullet_data path, height).
SHAPES: dict[str, tuple] = {
    "plate": ("cylinder", 0.11, 0.02),
    "fork": ("box", (0.09, 0.012, 0.008)),
    "knife": ("box", (0.10, 0.012, 0.008)),
    "mug": ("urdf", "objects/mug.urdf", 0.103),
    "pot": ("cylinder", 0.10, 0.12),
    "bowl": ("cylinder", 0.075, 0.06),
    "mondamin": ("box", (0.035, 0.035, 0.10)),
    "spatula": ("box", (0.14, 0.03, 0.01)),
    "pancake-maker": ("cylinder", 0.14, 0.06),
    "orange": ("sphere", 0.04),
    "apple": ("sphere", 0.04),
    "sugar-box": ("box", (0.05, 0.03, 0.075)),
    "cereal": ("box", (0.10, 0.035, 0.14)),
}


def shape_height(type_name: str) -> float:
    shape = SHAPES[type_name]
    if shape[0] == "box":
        return 2 * shape[1][2]
    if shape[0] == "sphere":
        return 2 * shape[1]
    return shape[2]


@dataclass
class SimObject:
    """An object spawned in the world; ``position`` is the centre of its bottom face."""

    sampled: SampledObject
    body: int
    position: tuple[float, float, float]
    location: str
    height: float

    @property
    def centre(self) -> tuple[float, float, float]:
        x, y, z = self.position
        return (x, y, z + self.height / 2)


@contextmanager
def native_stdout_silenced() -> Iterator[None]:
    """Drop what C code writes to file descriptor 1 (pybullet prints ``argv[0]=`` on connecting)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class KitchenWorld:
    """A pybullet DIRECT-mode physics client holding the kitchen and its objects."""

    def __init__(self) -> None:
        with native_stdout_silenced():
            self.client = BulletClient(connection_mode=pybullet.DIRECT)
        self.client.setAdditionalSearchPath(pybullet_data.getDataPath())
        self.client.setTimeStep(TIME_STEP)
        self.client.setGravity(0, 0, -9.81)
        self.floor = self.client.loadURDF("plane.urdf")
        self.furniture: dict[int, str] = {}
        for box in FURNITURE:
            self.furniture[self._box_body(box)] = box.part
        self.objects: list[SimObject] = []

    def _box_body(self, box: Box) -> int:
        half = [(hi - lo) / 2 for lo, hi in (box.x, box.y, box.z)]
        centre = [(lo + hi) / 2 for lo, hi in (box.x, box.y, box.z)]
        shape = self.client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
        visual = self.client.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.8, 0.75, 0.65, 1])
        return self.client.createMultiBody(0, shape, visual, centre)

    def spawn(self, objects: Sequence[SampledObject]) -> list[SimObject]:
        """Remove all objects and spawn ``objects`` at their sampled poses (static bodies)."""
        for obj in self.objects:
            self.client.removeBody(obj.body)
        self.objects = [self._spawn(o) for o in objects]
        return self.objects

    def _spawn(self, sampled: SampledObject) -> SimObject:
        shape = SHAPES[sampled.type]
        height = shape_height(sampled.type)
        x, y, z = sampled.position
        if shape[0] == "urdf":
            body = self.client.loadURDF(shape[1], [x, y, z], sampled.orientation, useFixedBase=True)
        else:
            if shape[0] == "box":
                kw = {"halfExtents": shape[1]}
            elif shape[0] == "cylinder":
                kw = {"radius": shape[1], "height": shape[2]}
            else:
                kw = {"radius": shape[1]}
            geom = {"box": pybullet.GEOM_BOX, "cylinder": pybullet.GEOM_CYLINDER, "sphere": pybullet.GEOM_SPHERE}[
                shape[0]
            ]
            collision = self.client.createCollisionShape(geom, **kw)
            if shape[0] == "cylinder":
                kw["length"] = kw.pop("height")
            visual = self.client.createVisualShape(geom, rgbaColor=[0.2, 0.4, 0.8, 1], **kw)
            body = self.client.createMultiBody(0, collision, visual, [x, y, z + height / 2], sampled.orientation)
        return SimObject(sampled, body, (x, y, z), sampled.location, height)

    def move_object(self, obj: SimObject, position: tuple[float, float, float], location: str) -> None:
        """Teleport ``obj`` so that its bottom face is centred at ``position``."""
        x, y, z = position
        base_z = z if SHAPES[obj.sampled.type][0] == "urdf" else z + obj.height / 2
        self.client.resetBasePositionAndOrientation(obj.body, [x, y, base_z], obj.sampled.orientation)
        obj.position = position
        obj.location = location

    def obstacles(self, exclude: int | None = None) -> list[int]:
        """Bodies an arm or base must not touch: furniture and objects other than ``exclude``."""
        return list(self.furniture) + [o.body for o in self.objects if o.body != exclude]

    def close(self) -> None:
        self.client.disconnect()
