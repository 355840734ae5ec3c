"""Grasps succeed or fail for physical reasons: reach, collision, visibility."""

import pytest

from memory_builder.log_writer import Episode
from sim_eval.plans import OBJECT_NOT_FOUND, POSE_UNREACHABLE, Plans, SimClock
from sim_eval.robot import Robot
from sim_eval.sampling import SampledObject
from sim_eval.strategies import target_designator
from sim_eval.world import EAST, KitchenWorld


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
