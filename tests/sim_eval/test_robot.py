"""Grasps succeed or fail for physical reasons: reach, collision, visibility."""

import math

import pytest

from memory_builder.log_writer import Episode
from sim_eval.geometry import EAST
from sim_eval.plans import OBJECT_NOT_FOUND, POSE_UNREACHABLE, Plans, SimClock
from sim_eval.robot import IK_SEEDS, READY, STANDING_POSES, Robot
from sim_eval.sampling import SampledObject, location_designator
from sim_eval.strategies import target_designator
from sim_eval.world import KitchenWorld


@pytest.fixture
def world():
    w = KitchenWorld()
    yield w
    w.close()


def displace(world, *objects):
    world.spawn(objects)
    plans = Plans(Robot(world), Episode(seed=0), SimClock())
    return [plans.displace(o.training_designator(), target_designator()) for o in objects]


def test_dishwasher_pick_fails_out_of_reach(world):
    mug = SampledObject(0, "mug", "drawer_sinkblock_dishwasher", (1.45, 0.17, 0.25))
    [outcome] = displace(world, mug)
    assert not outcome.success and outcome.failure == POSE_UNREACHABLE


def test_reachable_counter_top_pick_succeeds(world):
    mug = SampledObject(0, "mug", "kitchen_sink_block_counter_top", (1.45, 0.90, 0.95))
    [outcome] = displace(world, mug)
    assert outcome.success and outcome.found_at == "kitchen_sink_block_counter_top"
    assert world.objects[0].location == "pancake_table"
    assert world.objects[0].position[2] == pytest.approx(0.75)


def test_wrong_location_is_not_found(world):
    mug = SampledObject(0, "mug", "kitchen_sink_block_counter_top", (1.45, 0.90, 0.95))
    world.spawn([mug])
    plans = Plans(Robot(world), Episode(seed=0), SimClock())
    wrong = mug.test_designator().with_property(
        "AT", SampledObject(0, "mug", "drawer_island_left_upper", (0, 0, 0)).training_designator().get("AT")
    )
    outcome = plans.displace(wrong, target_designator())
    assert not outcome.success and outcome.failure == OBJECT_NOT_FOUND


def test_occluded_object_is_not_seen(world):
    robot = Robot(world)
    apple, cereal = world.spawn(
        [
            SampledObject(0, "apple", "kitchen_sink_block_counter_top", (1.48, 0.30, 0.95)),
            SampledObject(1, "cereal", "kitchen_sink_block_counter_top", (1.40, 0.30, 0.95)),
        ]
    )
    robot.move_base(robot.standing_pose(EAST, (1.45, 0.30, 0.95), 0.9))
    assert robot.visible(cereal, cereal.centre)
    assert not robot.visible(apple, apple.centre)


def test_inverse_kinematics_reach_threshold(world):
    robot = Robot(world)
    far = (robot.pose.x + 1.5, robot.pose.y, 1.0)
    assert robot.solve_ik(far, (1.0, 0.0, 0.0, 0.0)) is None
    near = (robot.pose.x + 0.55, robot.pose.y, 0.9)
    assert robot.solve_ik(near, (1.0, 0.0, 0.0, 0.0)) is not None


def test_perception_reports_an_object_seen_outside_the_named_region(world):
    """Looking into the fridge drawer the camera also sees the sink block counter top's
    nearer end: an apple there is found (and taken), as the thesis's robot took the apple
    on the pancake table."""
    apple = SampledObject(0, "apple", "kitchen_sink_block_counter_top", (1.45, -0.40, 0.95))
    world.spawn([apple])
    plans = Plans(Robot(world), Episode(seed=0), SimClock())
    in_fridge = apple.test_designator().with_property("AT", location_designator("drawer_fridge_upper"))
    outcome = plans.displace(in_fridge, target_designator())
    assert outcome.success and outcome.found_at == "kitchen_sink_block_counter_top" and outcome.displaced == 0


def test_a_grasp_is_tried_from_several_standing_poses_with_each_grasp_and_ik_seed(world, monkeypatch):
    mug = SampledObject(0, "mug", "drawer_sinkblock_dishwasher", (1.45, 0.17, 0.25))
    world.spawn([mug])
    robot = Robot(world)
    tried = []
    real = Robot.solve_ik

    def recording(self, position, orientation, seed=READY):
        tried.append((self.pose, tuple(seed)))
        return real(self, position, orientation, seed)

    monkeypatch.setattr(Robot, "solve_ik", recording)
    outcome = Plans(robot, Episode(seed=0), SimClock()).displace(mug.training_designator(), target_designator())
    assert not outcome.success and outcome.failure == POSE_UNREACHABLE
    poses = {pose for pose, _ in tried}
    assert len(poses) == STANDING_POSES
    assert all(math.dist((a.x, a.y), (b.x, b.y)) >= 0.15 - 1e-9 for a in poses for b in poses if a != b)
    assert {seed for _, seed in tried} >= set(IK_SEEDS)


def test_check_motion_succeeds_when_any_seed_reaches(world, monkeypatch):
    robot = Robot(world)
    seeds = []

    def only_the_last_seed(self, position, orientation, seed=READY):
        seeds.append(tuple(seed))
        return tuple(seed) if tuple(seed) == IK_SEEDS[-1] else None

    monkeypatch.setattr(Robot, "solve_ik", only_the_last_seed)
    monkeypatch.setattr(Robot, "arm_collides", lambda self, ignore=(): False)
    assert robot.check_motion([((0.5, 0, 1), (1, 0, 0, 0)), ((0.5, 0, 0.9), (1, 0, 0, 0))]) is None
    assert seeds == [IK_SEEDS[0], IK_SEEDS[1], IK_SEEDS[2], IK_SEEDS[2]]  # the second pose from the first's solution
    monkeypatch.setattr(Robot, "solve_ik", lambda self, position, orientation, seed=READY: None)
    assert robot.check_motion([((0.5, 0, 1), (1, 0, 0, 0))]) == "unreachable"
