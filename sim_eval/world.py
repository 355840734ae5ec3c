"""The pybullet kitchen of the evaluation (thesis section 7.1.1, figure 7.2).

Its furniture and object shapes are :mod:`sim_eval.geometry`'s, built as
static bodies (the mug is pybullet_data's ``objects/mug.urdf``).  Nothing is
ever simulated forward: the world is kinematic and changes only when a plan
moves something, so a run is deterministic.  The sampler keeps objects from
touching each other or furniture other than their support
(:func:`sim_eval.geometry.free_of`); :meth:`KitchenWorld.contacts` asks
pybullet the same question about what was spawned.

Which physical facts make grasps fail is a consequence of this geometry and
of the robot (:mod:`sim_eval.robot`): the open dishwasher door keeps the base
far from the dishwasher, whose rack lies under the counter top; the pulled-out
island drawers keep the base away from the nearby part of the island counter
top.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import pybullet
import pybullet_data
from pybullet_utils.bullet_client import BulletClient

from sim_eval.geometry import FURNITURE, SHAPES, Box
from sim_eval.sampling import SampledObject

#: pybullet's fixed time step; the world is never stepped but the value is set
#: so that no default depends on the pybullet build.
TIME_STEP = 1.0 / 240.0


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
        """The centre of the object: half its height above ``position``."""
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
        x, y, z = sampled.position
        if shape.kind == "urdf":
            body = self.client.loadURDF(
                shape.urdf, [x, y, z + shape.urdf_bottom], sampled.orientation, useFixedBase=True
            )
        else:
            geom, size = _GEOMETRY[shape.kind]
            collision = self.client.createCollisionShape(geom, **size(shape.size))
            visual = self.client.createVisualShape(geom, rgbaColor=[0.2, 0.4, 0.8, 1], **_visual(size(shape.size)))
            body = self.client.createMultiBody(0, collision, visual, [x, y, z + shape.height / 2], sampled.orientation)
        return SimObject(sampled, body, (x, y, z), sampled.location, shape.height)

    def move_object(self, obj: SimObject, position: tuple[float, float, float], location: str) -> None:
        """Teleport ``obj`` so that its bottom face is centred at ``position``."""
        x, y, z = position
        shape = SHAPES[obj.sampled.type]
        base_z = z + (shape.urdf_bottom if shape.kind == "urdf" else obj.height / 2)
        self.client.resetBasePositionAndOrientation(obj.body, [x, y, base_z], obj.sampled.orientation)
        obj.position = position
        obj.location = location

    def obstacles(self, exclude: int | None = None) -> list[int]:
        """Bodies an arm or base must not touch: furniture and objects other than ``exclude``."""
        return list(self.furniture) + [o.body for o in self.objects if o.body != exclude]

    def contacts(self, clearance: float = 0.0) -> list[tuple[str, str]]:
        """Return the pairs (object, object or furniture part) closer than ``clearance``.

        An object's contact with the surface it stands on is left aside.
        """
        names = {o.body: f"{o.sampled.type}#{o.sampled.index}" for o in self.objects}
        names.update(self.furniture)
        found = []
        for i, obj in enumerate(self.objects):
            others = list(self.furniture) + [o.body for o in self.objects[i + 1 :]]
            for other in others:
                points = self.client.getClosestPoints(obj.body, other, clearance)
                # a point at the object's bottom height with the normal along z is its support
                if any(not _resting(obj, p) for p in points):
                    found.append((names[obj.body], names[other]))
        return found

    def close(self) -> None:
        """Disconnect the world's pybullet client."""
        self.client.disconnect()


def _resting(obj: SimObject, point: tuple) -> bool:
    """Whether a closest point is the object resting on a surface below it."""
    position_on_object, distance = point[5], point[8]
    return abs(position_on_object[2] - obj.position[2]) < 1e-3 and distance > -1e-3


#: pybullet geometry and keyword arguments of the simple shapes.
_GEOMETRY = {
    "box": (pybullet.GEOM_BOX, lambda size: {"halfExtents": list(size)}),
    "cylinder": (pybullet.GEOM_CYLINDER, lambda size: {"radius": size[0], "height": size[1]}),
    "sphere": (pybullet.GEOM_SPHERE, lambda size: {"radius": size[0]}),
}


def _visual(collision_arguments: dict) -> dict:
    """Return ``collision_arguments`` for createVisualShape, which names a cylinder's height ``length``."""
    arguments = dict(collision_arguments)
    if "height" in arguments:
        arguments["length"] = arguments.pop("height")
    return arguments
