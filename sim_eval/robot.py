"""The simulated robot: a mobile base carrying a torso, a head camera and a Franka Panda arm.

It stands in for the thesis's PR2 (section 7.1.1).  The base is moved by
teleporting it to a standing pose that touches no furniture; the arm is
pybullet_data's ``franka_panda/panda.urdf`` mounted on the front of the base
with its shoulder at 1.05 m.  Whether a grasp works is decided by three
physical checks, nothing else:

* **reach** -- pybullet's inverse kinematics, started from each of
  :data:`IK_SEEDS` in turn, must bring the grasp frame within
  :data:`REACH_TOLERANCE` (and the orientation within
  :data:`ORIENTATION_TOLERANCE`) of the pre-grasp and the grasp pose;
* **collision** -- in both configurations no arm link may touch furniture or
  another object (``getClosestPoints``);
* **visibility** -- perception sees an object only inside the camera's field
  of view and when a ray from the camera reaches it before anything else
  (``rayTestBatch``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import pybullet

from sim_eval.geometry import Site
from sim_eval.world import KitchenWorld, SimObject

REACH_TOLERANCE = 0.01  #: metres between the IK solution's grasp frame and the target
ORIENTATION_TOLERANCE = 0.15  #: radians
IK_ROUNDS = 4  #: calls of calculateInverseKinematics, each from the last solution
IK_ITERATIONS = 100
BASE_RADIUS = 0.28
ARM_MOUNT = (0.10, 0.0, 0.72)  #: panda link 0 in the base frame
CAMERA = (-0.05, 0.0, 1.45)  #: camera in the base frame
FIELD_OF_VIEW = math.radians(45)  #: half angle, around the direction to the looked-at point
FINGERTIP_CLEARANCE = 0.015  #: lowest grasp frame height above the support (fingertips reach 11 mm below it)
PRE_GRASP = 0.12  #: distance of the pre-grasp pose from the grasp pose
STANDOFF = 0.60  #: wanted distance of the base centre from the target, along the facing axis
NAV_LATERAL = (0.0, 0.1, -0.1, 0.2, -0.2, 0.3, -0.3)
NAV_BACKOFF_STEP = 0.05
NAV_MAX_BACKOFF = 1.0
BASE_CLEARANCE = 0.02  #: navigation keeps the base this far from obstacles
ARM_CLEARANCE = 0.002  #: closer than this, an arm link counts as touching

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
GRASP_LINK = 11  #: panda_grasptarget
PARK = (-1.57, 1.0, 0.0, -2.8, 0.0, 3.5, 0.785)  #: folded to the side, out of the camera's view
READY = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785)  #: rest pose of inverse kinematics, and its first seed
#: Configurations inverse kinematics starts from, in turn, until one reaches the pose:
#: the ready pose, the arm stretched forward and low, and with the elbow up.
IK_SEEDS = (READY, (0.0, 0.4, 0.0, -1.6, 0.0, 2.0, 0.785), (0.0, -0.8, 0.0, -2.6, 0.0, 1.9, 0.785))
#: Standing poses a plan tries for one manipulation, and how far apart they must be.
STANDING_POSES = 3
STANDING_POSE_SPACING = 0.15
LOWER = (-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671)
UPPER = (2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671)


@dataclass(frozen=True)
class BasePose:
    """A pose of the robot's base in the world: position ``x``, ``y`` and heading ``yaw`` (radians)."""

    x: float
    y: float
    yaw: float


def _to_world(pose: BasePose, local: Sequence[float]) -> tuple[float, float, float]:
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return (pose.x + c * local[0] - s * local[1], pose.y + s * local[0] + c * local[1], local[2])


class Robot:
    """The robot in a :class:`~sim_eval.world.KitchenWorld`."""

    def __init__(self, world: KitchenWorld) -> None:
        self.world = world
        c = self.client = world.client
        shape = c.createCollisionShapeArray(
            shapeTypes=[pybullet.GEOM_CYLINDER, pybullet.GEOM_BOX, pybullet.GEOM_BOX],
            radii=[BASE_RADIUS, 0, 0],
            lengths=[0.30, 0, 0],
            halfExtents=[[0, 0, 0], [0.10, 0.15, 0.40], [0.10, 0.10, 0.21]],
            collisionFramePositions=[[0, 0, 0.15], [-0.08, 0, 0.70], [0.08, 0, 0.51]],
        )
        self.base = c.createMultiBody(0, shape, -1, [0, 0, 0])
        self.arm = c.loadURDF("franka_panda/panda.urdf", useFixedBase=True)
        self.pose = BasePose(0.0, 0.0, 0.0)
        self.move_base(self.pose)

    # -- base -------------------------------------------------------------
    def move_base(self, pose: BasePose) -> None:
        """Teleport base and arm to ``pose`` and park the arm."""
        orn = self.client.getQuaternionFromEuler([0, 0, pose.yaw])
        self.client.resetBasePositionAndOrientation(self.base, [pose.x, pose.y, 0], orn)
        self.client.resetBasePositionAndOrientation(self.arm, _to_world(pose, ARM_MOUNT), orn)
        self.pose = pose
        self.set_arm(PARK)

    def base_collides(self, pose: BasePose) -> bool:
        """Move the robot to ``pose``; return whether base or arm is within :data:`BASE_CLEARANCE` of an obstacle."""
        self.move_base(pose)
        return self._touches((self.base, self.arm), self.world.obstacles(), BASE_CLEARANCE)

    def standing_poses(
        self, site: Site, target: Sequence[float], standoff: float = STANDOFF, count: int = 1
    ) -> list[BasePose]:
        """Return the ``count`` cheapest collision-free standing poses facing ``site`` for working at ``target``.

        The poses are at least :data:`STANDING_POSE_SPACING` apart.

        Like CRAM's reachability costmap, it wants the base ``standoff`` in
        front of the target point and accepts poses shifted sideways or
        stepped back from the furniture; the cost of a pose is the sum of
        both displacements, ties going to the smaller step back.
        """
        along0 = target[site.axis] - site.sign * standoff
        across0 = target[1 - site.axis]
        steps = int(round(NAV_MAX_BACKOFF / NAV_BACKOFF_STEP))
        candidates = sorted(
            (
                (step * NAV_BACKOFF_STEP + abs(offset), step, i)
                for step in range(steps + 1)
                for i, offset in enumerate(NAV_LATERAL)
            )
        )
        poses: list[BasePose] = []
        for _, step, i in candidates:
            along = along0 - site.sign * step * NAV_BACKOFF_STEP
            across = across0 + NAV_LATERAL[i]
            x, y = (along, across) if site.axis == 0 else (across, along)
            pose = BasePose(round(x, 3), round(y, 3), site.yaw)
            if any(math.hypot(pose.x - p.x, pose.y - p.y) < STANDING_POSE_SPACING for p in poses):
                continue
            if not self.base_collides(pose):
                poses.append(pose)
                if len(poses) == count:
                    break
        return poses

    def standing_pose(self, site: Site, target: Sequence[float], standoff: float = STANDOFF) -> BasePose | None:
        """Return the cheapest of :meth:`standing_poses`, or None if there is none."""
        poses = self.standing_poses(site, target, standoff)
        return poses[0] if poses else None

    # -- perception -------------------------------------------------------
    def camera(self) -> tuple[float, float, float]:
        """Return the camera's position in the world at the base's current pose."""
        return _to_world(self.pose, CAMERA)

    def visible(self, obj: SimObject, look_at: Sequence[float]) -> bool:
        """Whether ``obj`` is in view when the head looks at ``look_at``."""
        cam = self.camera()
        gaze = _unit([look_at[i] - cam[i] for i in range(3)])
        x, y, z = obj.centre
        targets = [(x, y, z), (x, y, obj.position[2] + obj.height * 0.95)]
        in_view = [t for t in targets if _angle(gaze, _unit([t[i] - cam[i] for i in range(3)])) <= FIELD_OF_VIEW]
        if not in_view:
            return False
        hits = self.client.rayTestBatch([cam] * len(in_view), in_view)
        return any(hit[0] == obj.body for hit in hits)

    # -- arm --------------------------------------------------------------
    def set_arm(self, joints: Sequence[float]) -> None:
        """Set the arm's joints to ``joints`` and open the fingers."""
        for j, q in zip(ARM_JOINTS, joints):
            self.client.resetJointState(self.arm, j, q)
        for j in FINGER_JOINTS:
            self.client.resetJointState(self.arm, j, 0.04)

    def solve_ik(
        self, position: Sequence[float], orientation: Sequence[float], seed: Sequence[float] = READY
    ) -> tuple[float, ...] | None:
        """Return joint angles putting the grasp frame at the pose, searched from ``seed``.

        None if the pose is out of reach from there.
        """
        c = self.client
        self.set_arm(seed)
        ranges = [hi - lo for lo, hi in zip(LOWER, UPPER)] + [0.04, 0.04]
        for _ in range(IK_ROUNDS):
            solution = c.calculateInverseKinematics(
                self.arm,
                GRASP_LINK,
                position,
                orientation,
                lowerLimits=list(LOWER) + [0, 0],
                upperLimits=list(UPPER) + [0.04, 0.04],
                jointRanges=ranges,
                restPoses=list(READY) + [0.04, 0.04],
                maxNumIterations=IK_ITERATIONS,
                residualThreshold=1e-5,
            )
            joints = tuple(min(max(q, lo), hi) for q, lo, hi in zip(solution[:7], LOWER, UPPER))
            self.set_arm(joints)
            if self._pose_error(position, orientation) <= (REACH_TOLERANCE, ORIENTATION_TOLERANCE):
                return joints
        return None

    def _pose_error(self, position: Sequence[float], orientation: Sequence[float]) -> tuple[float, float]:
        state = self.client.getLinkState(self.arm, GRASP_LINK, computeForwardKinematics=True)
        dist = math.dist(state[4], position)
        dot = abs(sum(a * b for a, b in zip(state[5], orientation)))
        return dist, 2 * math.acos(min(1.0, dot))

    def grasp_poses(self, obj: SimObject, grasp: str) -> list[tuple[tuple[float, ...], tuple[float, ...]]]:
        """Pre-grasp and grasp pose of the grasp frame for a ``TOP`` or ``FRONT`` grasp."""
        x, y, z = obj.position
        yaw = self.pose.yaw
        if grasp == "TOP":
            target = (x, y, max(z + obj.height - min(0.03, obj.height / 2), z + FINGERTIP_CLEARANCE))
            orn = self.client.getQuaternionFromEuler([math.pi, 0, yaw])
            pre = (target[0], target[1], target[2] + PRE_GRASP)
        else:
            target = (x, y, z + obj.height / 2)
            orn = self.client.multiplyTransforms(
                [0, 0, 0],
                self.client.getQuaternionFromEuler([0, 0, yaw]),
                [0, 0, 0],
                self.client.getQuaternionFromEuler([0, math.pi / 2, 0]),
            )[1]
            pre = (target[0] - PRE_GRASP * math.cos(yaw), target[1] - PRE_GRASP * math.sin(yaw), target[2])
        return [(tuple(pre), tuple(orn)), (tuple(target), tuple(orn))]

    def check_motion(
        self, poses: Sequence[tuple[Sequence[float], Sequence[float]]], ignore: Iterable[int] = ()
    ) -> str | None:
        """Why the arm cannot go through ``poses``: ``"unreachable"``, ``"collision"`` or None.

        Each of :data:`IK_SEEDS` is tried in turn, each pose searched from the
        solution of the one before; the motion fails only if it fails from
        every seed, as ``"collision"`` if some seed reached every pose.  The
        arm is left in the configuration of the last pose it reached.
        """
        skip = tuple(ignore)
        reasons = []
        for seed in IK_SEEDS:
            reason = self._check_motion_from(seed, poses, skip)
            if reason is None:
                return None
            reasons.append(reason)
        return "collision" if "collision" in reasons else "unreachable"

    def _check_motion_from(
        self, seed: Sequence[float], poses: Sequence[tuple[Sequence[float], Sequence[float]]], ignore: Sequence[int]
    ) -> str | None:
        joints: Sequence[float] = seed
        for position, orientation in poses:
            solution = self.solve_ik(position, orientation, joints)
            if solution is None:
                return "unreachable"
            if self.arm_collides(ignore):
                return "collision"
            joints = solution
        return None

    def arm_collides(self, ignore: Iterable[int] = ()) -> bool:
        """Whether the arm in its current configuration touches an obstacle."""
        skip = set(ignore)
        obstacles = [b for b in self.world.obstacles() if b not in skip]
        return self._touches((self.arm,), obstacles, ARM_CLEARANCE)

    def _touches(self, bodies: Sequence[int], obstacles: Sequence[int], clearance: float) -> bool:
        for body in bodies:
            for other in obstacles:
                if self.client.getClosestPoints(body, other, clearance):
                    return True
        return False


def _unit(v: Sequence[float]) -> list[float]:
    n = math.sqrt(sum(a * a for a in v)) or 1.0
    return [a / n for a in v]


def _angle(a: Sequence[float], b: Sequence[float]) -> float:
    return math.acos(max(-1.0, min(1.0, sum(x * y for x, y in zip(a, b)))))
