"""CRAM-like plans of the simulated robot, logged as CRAM logs them (thesis 2.3, 7.1.1).

The top-level plan of the evaluation is ``achieve (loc ?obj ?loc)``: displace
the object described by ``?obj`` to the location ``?loc`` (the
``pancake_table``).  It perceives the object, takes it in the hand and puts it
down, each step a CRAM goal with its own sub-plans::

    WITH-FAILURE-HANDLING                     evaluator: catches every failure
      GOAL-ACHIEVE (LOC ?OBJ ?LOC)
        GOAL-PERCEIVE-OBJECT (A ?OBJ-DESIG)
          GOAL-ACHIEVE (LOC ROBOT ?LOC)       ?LOC = (a location (TO SEE) (OBJ ...))
            REPLACEABLE-FUNCTION-NAVIGATE
              GOAL-PERFORM (?ACTION-DESIGNATOR)
                PERFORM-ACTION-DESIGNATOR     (an action (TYPE NAVIGATION) (GOAL ...))
          UIMA-PERCEIVE                       perceptionRequest / perceptionResult
        GOAL-ACHIEVE (OBJECT-IN-HAND ?OBJ)    ?OBJ = the perceived designator (with POSE)
          WITH-FAILURE-HANDLING               retries from the next standing pose
            GOAL-ACHIEVE (LOC ROBOT ?LOC)     ?LOC = (a location (TO REACH) (OBJ ...))
              ...
            WITH-FAILURE-HANDLING             retries with the next grasp
              GOAL-PERFORM (?ACTION-DESIGNATOR)
                PERFORM-ACTION-DESIGNATOR     (an action (TO GRASP) (OBJ ...) (GRASP TOP))
        GOAL-ACHIEVE (OBJECT-PLACED-AT ?OBJ ?LOC)
          WITH-FAILURE-HANDLING               retries with the next free put-down spot
            GOAL-ACHIEVE (LOC ROBOT ?LOC)     ?LOC = (a location (TO REACH) (LOCATION ...))
            GOAL-PERFORM (?ACTION-DESIGNATOR)
              PERFORM-ACTION-DESIGNATOR       (an action (TO PUT-DOWN) (OBJ ...) (AT ...))

Perception reports the nearest object of the wanted type that the camera
sees, wherever it stands (an object found where it was not expected is
taken, as the thesis's robot took the apple on the ``pancake_table``).  A
grasp is tried from up to :data:`~sim_eval.robot.STANDING_POSES` standing
poses, with each grasp, and each arm motion from several IK seeds
(:data:`~sim_eval.robot.IK_SEEDS`), before the plan gives up.

Failures are raised as in CRAM, by the innermost task, with CRAM's condition
names: ``OBJECT-NOT-FOUND`` when perception sees no matching object,
``MANIPULATION-POSE-UNREACHABLE`` when inverse kinematics cannot reach a
pose, ``MANIPULATION-FAILED`` when the arm would collide,
``MANIPULATION-POSE-OCCUPIED`` when the table is full, and
``LOCATION-NOT-REACHED`` when no collision-free standing pose exists.  A
handler that gives up rethrows; the failure is recorded as caught by the
handler that finally handles it (log format (docs/log-format.md) section 1.6), which is how
the learner attributes it to ``ACHIEVE (LOC ?OBJ ?LOC)`` and its sub-goals.

Time is simulated: a :class:`SimClock` advances by fixed durations per
action and per metre driven, so the same kitchen gives the same log.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, TypeVar

from memory_builder.designator import Designator
from memory_builder.log_writer import Episode, PoseStamped
from sim_eval.geometry import PLACE_SLOTS, SITES, TABLE_HEIGHT
from sim_eval.robot import STANDING_POSES, STANDOFF, BasePose, Robot
from sim_eval.tables import THESIS_TABLES, Tables
from sim_eval.world import SimObject

OBJECT_NOT_FOUND = "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
POSE_UNREACHABLE = "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE"
MANIPULATION_FAILED = "CRAM-PLAN-FAILURES:MANIPULATION-FAILED"
LOCATION_NOT_REACHED = "CRAM-PLAN-FAILURES:LOCATION-NOT-REACHED"
POSE_OCCUPIED = "CRAM-PLAN-FAILURES:MANIPULATION-POSE-OCCUPIED"
ARM_FAILURES = {"unreachable": POSE_UNREACHABLE, "collision": MANIPULATION_FAILED}

#: Grasps tried in order; flat objects can only be taken from the top.
GRASPS: dict[str, tuple[str, ...]] = {
    "plate": ("TOP",),
    "fork": ("TOP",),
    "knife": ("TOP",),
    "spatula": ("TOP",),
    "pancake-maker": ("TOP",),
}
DEFAULT_GRASPS = ("TOP", "FRONT")

#: Simulated durations in seconds.
START_TIME = 10.0
BASE_SPEED = 0.5  #: metres per second
NAVIGATION_OVERHEAD = 1.0
PERCEPTION_TIME = 2.0
ARM_MOTION_TIME = 3.0
ARM_PLANNING_TIME = 0.5  #: time to find out that a motion is impossible
STEP_TIME = 0.1  #: bookkeeping between contexts

VIEW_STANDOFF = 0.9  #: base distance from the centre of a location it looks at
SLOT_CLEARANCE = 0.2  #: a put-down spot is free if no object stands this close


class SimClock:
    """Simulated time in whole milliseconds, so that timestamps never drift."""

    def __init__(self, start: float = START_TIME) -> None:
        self._ms = round(start * 1000)

    def now(self) -> float:
        """Return the simulated time in seconds."""
        return self._ms / 1000

    def advance(self, seconds: float) -> float:
        """Advance the clock by ``seconds`` (rounded to whole milliseconds) and return the new time."""
        self._ms += round(seconds * 1000)
        return self.now()


class PlanFailure(Exception):
    """A CRAM failure: its condition name and the task that raised it."""

    def __init__(self, label: str, emitter: Any) -> None:
        super().__init__(label)
        self.label = label
        self.emitter = emitter


@dataclass(frozen=True)
class Outcome:
    """The result of one ``achieve (loc ?obj ?loc)``."""

    success: bool
    failure: str | None = None  #: the CRAM label of the failure that ended it
    found_at: str | None = None  #: the location the object was perceived at
    displaced: int | None = None  #: the sampled index of the object put down, if one was


T = TypeVar("T")


class Plans:
    """The robot's plans, executed in its world and logged through ``log``."""

    def __init__(self, robot: Robot, log: Episode, clock: SimClock, tables: Tables = THESIS_TABLES) -> None:
        self.robot = robot
        self.world = robot.world
        self.log = log
        self.clock = clock
        self.tables = tables
        self._stack: list[Any] = []

    # -- contexts and failures ------------------------------------------
    @contextmanager
    def task(
        self,
        context: str,
        goal_pattern: list | None = None,
        parameters: Mapping[str, Designator] | None = None,
        **designators: Designator,
    ) -> Iterator[Any]:
        """Open a plan context: begun at entry, ended at exit, failed if it raised."""
        parent = self._stack[-1] if self._stack else None
        handle = self.log.begin_task(
            context,
            start=self.clock.advance(STEP_TIME),
            parent=parent,
            goal_pattern=goal_pattern,
            parameters=parameters,
        )
        for role, designator in designators.items():
            self.log.attach(handle, designator, role=role)
        self._stack.append(handle)
        try:
            yield handle
        except PlanFailure as failure:
            self.log.end_task(handle, end=self.clock.advance(STEP_TIME), success=failure.emitter is not handle)
            raise
        else:
            self.log.end_task(handle, end=self.clock.advance(STEP_TIME), success=True)
        finally:
            self._stack.pop()

    def fail(self, label: str) -> PlanFailure:
        """Raise ``label`` from the innermost active task (call as ``raise self.fail(...)``)."""
        emitter = self._stack[-1]
        self.log.fail(emitter, label, time=self.clock.now())
        return PlanFailure(label, emitter)

    def with_failure_handling(self, attempts: Sequence[T], body: Callable[[T], Any]) -> Any:
        """Run ``body`` in a ``WITH-FAILURE-HANDLING`` that retries it with the next attempt.

        The failure of the last attempt is rethrown.
        """
        with self.task("WITH-FAILURE-HANDLING") as handler:
            for i, attempt in enumerate(attempts):
                try:
                    return body(attempt)
                except PlanFailure as failure:
                    if i == len(attempts) - 1:
                        raise
                    self.log.catch(handler, failure.emitter)
        raise ValueError("with_failure_handling needs at least one attempt")

    def perform(self, action: Designator, execute: Callable[[], str | None], duration: float) -> None:
        """``perform`` an action designator; ``execute`` returns a failure label or None."""
        with (
            self.task("GOAL-PERFORM", ["?ACTION-DESIGNATOR"], {"?ACTION-DESIGNATOR": action}),
            self.task("PERFORM-ACTION-DESIGNATOR", designator=action),
        ):
            label = execute()
            if label is not None:
                self.clock.advance(ARM_PLANNING_TIME)
                raise self.fail(label)
            self.clock.advance(duration)

    # -- the evaluation's top level -------------------------------------
    def displace(self, obj: Designator, target: Designator) -> Outcome:
        """Run ``achieve (loc ?obj ?loc)`` under a handler catching every failure."""
        with self.task("WITH-FAILURE-HANDLING") as handler:
            try:
                found_at, sim = self.achieve_loc(obj, target)
            except PlanFailure as failure:
                self.log.catch(handler, failure.emitter)
                return Outcome(False, failure.label)
        return Outcome(True, None, found_at, sim.sampled.index)

    def achieve_loc(self, obj: Designator, target: Designator) -> tuple[str, SimObject]:
        """``achieve (loc ?obj ?loc)``; returns where the object was found, and the object."""
        with self.task("GOAL-ACHIEVE", [["LOC", "?OBJ", "?LOC"]], {"?OBJ": obj, "?LOC": target}):
            sim, perceived = self.perceive_object(obj)
            found_at = sim.location
            self.object_in_hand(sim, perceived)
            self.object_placed_at(sim, perceived, target)
            return found_at, sim

    # -- perception -------------------------------------------------------
    def candidate_locations(self, obj: Designator) -> list[str]:
        """Return the table 7.2 locations an object designator's ``AT`` describes, in table order."""
        at = obj.get("AT")
        if not isinstance(at, Designator):
            return []
        name = at.get("NAME")
        return [loc.name for loc in self.tables.locations if at.get(loc.key) == loc.type and name in (None, loc.name)]

    def perceive_object(self, obj: Designator) -> tuple[SimObject, Designator]:
        """``perceive-object a ?obj-desig``: look at each location the designator names."""
        with self.task("GOAL-PERCEIVE-OBJECT", ["A", "?OBJ-DESIG"], {"?OBJ-DESIG": obj}):
            candidates = self.candidate_locations(obj)
            for i, name in enumerate(candidates):
                loc = self.tables.location(name)
                centre = ((loc.x[0] + loc.x[1]) / 2, (loc.y[0] + loc.y[1]) / 2, loc.z)
                self.go_to(Designator("location", (("TO", "SEE"), ("OBJ", obj))), name, centre, VIEW_STANDOFF)
                with self.task("UIMA-PERCEIVE", perceptionRequest=obj) as perceive:
                    self.clock.advance(PERCEPTION_TIME)
                    seen = self.find(obj, centre)
                    if seen is not None:
                        result = self.perceived_designator(obj, seen)
                        self.log.attach(
                            perceive,
                            Designator("object", result.properties[:-1]),
                            role="perceptionResult",
                            poses={"POSE": self.pose_of(seen)},
                        )
                        return seen, result
                    if i == len(candidates) - 1:
                        raise self.fail(OBJECT_NOT_FOUND)
            raise self.fail(OBJECT_NOT_FOUND)  # the designator names no known location

    def find(self, obj: Designator, look_at: Sequence[float]) -> SimObject | None:
        """Return the nearest object of the designator's type that the camera sees when looking at ``look_at``.

        The object may stand anywhere, but not be in the gripper.
        """
        symbol = obj.get("TYPE")
        cam = self.robot.camera()
        matches = [
            (math.dist(cam, sim.centre), sim.sampled.index, sim)
            for sim in self.world.objects
            if self.tables.object_type(sim.sampled.type).symbol == symbol
            and sim.location != "gripper"
            and self.robot.visible(sim, look_at)
        ]
        return min(matches)[2] if matches else None

    def pose_of(self, sim: SimObject) -> PoseStamped:
        """Return a simulated object's pose in the map frame."""
        return PoseStamped("map", sim.position, sim.sampled.orientation)

    def perceived_designator(self, request: Designator, sim: SimObject) -> Designator:
        """Return the perception result: the request's properties plus ``POSE`` in the map frame.

        A :class:`Designator` holds only texts, so the pose is the text the
        log readers make of a pose stamped value (log format (docs/log-format.md) 5.5); the
        perception result itself is logged with a real pose stamped document.
        """
        x, y, z = sim.position
        qx, qy, qz, qw = sim.sampled.orientation
        pose = f"(map,{x:.3f},{y:.3f},{z:.3f},{qw:.3f},{qx:.3f},{qy:.3f},{qz:.3f})"
        props = tuple((k, v) for k, v in request.properties if k != "POSE") + (("POSE", pose),)
        return Designator("object", props)

    # -- navigation -------------------------------------------------------
    def go_to(self, where: Designator, site_name: str, target: Sequence[float], standoff: float) -> None:
        """``achieve (loc robot ?loc)``: drive to the cheapest collision-free pose in front of ``target``."""
        self.drive_to(where, self.robot.standing_pose(SITES[site_name], target, standoff))

    def drive_to(self, where: Designator, pose: BasePose | None) -> None:
        """``achieve (loc robot ?loc)`` to ``pose``; None: no collision-free pose was found."""
        with (
            self.task("GOAL-ACHIEVE", [["LOC", "ROBOT", "?LOC"]], {"?LOC": where}),
            self.task("REPLACEABLE-FUNCTION-NAVIGATE", goalLocation=where),
        ):
            start = self.robot.pose
            action = Designator("action", (("TYPE", "NAVIGATION"), ("GOAL", where)))

            def drive() -> str | None:
                if pose is None:
                    self.robot.move_base(start)
                    return LOCATION_NOT_REACHED
                self.robot.move_base(pose)
                return None

            distance = 0.0 if pose is None else math.hypot(pose.x - start.x, pose.y - start.y)
            self.perform(action, drive, NAVIGATION_OVERHEAD + distance / BASE_SPEED)

    # -- manipulation -----------------------------------------------------
    def object_in_hand(self, sim: SimObject, obj: Designator) -> None:
        """Run ``achieve (object-in-hand ?obj)``: from each standing pose near the object in turn, try each grasp."""
        with self.task("GOAL-ACHIEVE", [["OBJECT-IN-HAND", "?OBJ"]], {"?OBJ": obj}):
            where = Designator("location", (("TO", "REACH"), ("OBJ", obj)))
            poses: list[BasePose | None] = list(
                self.robot.standing_poses(SITES[sim.location], sim.position, STANDOFF, STANDING_POSES)
            )

            def grasp(kind: str) -> None:
                action = Designator("action", (("TO", "GRASP"), ("OBJ", obj), ("GRASP", kind)))

                def execute() -> str | None:
                    why = self.robot.check_motion(self.robot.grasp_poses(sim, kind), ignore=[sim.body])
                    if why is None:
                        sim.location = "gripper"
                    return ARM_FAILURES.get(why) if why else None

                self.perform(action, execute, ARM_MOTION_TIME)

            def from_pose(pose: BasePose | None) -> None:
                self.drive_to(where, pose)
                self.with_failure_handling(GRASPS.get(sim.sampled.type, DEFAULT_GRASPS), grasp)

            self.with_failure_handling(poses or [None], from_pose)

    def object_placed_at(self, sim: SimObject, obj: Designator, target: Designator) -> None:
        """``achieve (object-placed-at ?obj ?loc)``: put the object down on a free spot."""
        name = str(target.get("NAME"))
        with self.task("GOAL-ACHIEVE", [["OBJECT-PLACED-AT", "?OBJ", "?LOC"]], {"?OBJ": obj, "?LOC": target}):
            taken = [o.position[:2] for o in self.world.objects if o.location == name]
            free = [s for s in PLACE_SLOTS if all(math.dist(s, t) > SLOT_CLEARANCE for t in taken)]
            if not free:
                raise self.fail(POSE_OCCUPIED)

            def put_down(slot: tuple[float, float]) -> None:
                position = (slot[0], slot[1], TABLE_HEIGHT)
                self.go_to(Designator("location", (("TO", "REACH"), ("LOCATION", target))), name, position, STANDOFF)
                action = Designator("action", (("TO", "PUT-DOWN"), ("OBJ", obj), ("AT", target)))

                def execute() -> str | None:
                    probe = SimObject(sim.sampled, sim.body, position, sim.location, sim.height)
                    why = self.robot.check_motion(self.robot.grasp_poses(probe, "TOP"), ignore=[sim.body])
                    if why is None:
                        self.world.move_object(sim, position, name)
                    return ARM_FAILURES.get(why) if why else None

                self.perform(action, execute, ARM_MOTION_TIME)

            self.with_failure_handling(free, put_down)
