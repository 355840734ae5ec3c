"""Objects spawn apart: the sampler's footprint check and pybullet agree (issue: a physically honest kitchen)."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_eval.geometry import CLEARANCE, FURNITURE, SHAPES, extent, free_of
from sim_eval.sampling import sample_kitchens
from sim_eval.tables import THESIS_TABLES as T


def test_an_object_standing_on_its_support_is_free_and_one_inside_furniture_is_not():
    assert free_of("mug", (1.45, -0.3, 0.95), [])  # on the sink block counter top
    assert not free_of("mug", (1.45, -0.3, 0.90), [])  # sunk into it
    assert not free_of("pancake-maker", (-0.55, 0.9, 0.55), [])  # through the island drawer's front
    assert free_of("pancake-maker", (-0.70, 0.9, 0.55), [])


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(sorted(SHAPES)),
    st.sampled_from(sorted(SHAPES)),
    st.floats(-0.3, 0.3),
    st.floats(-0.3, 0.3),
)
def test_two_objects_are_free_of_each_other_exactly_when_their_footprints_keep_the_clearance(a, b, dx, dy):
    here, there = (1.45, 0.5, 0.95), (1.45 + dx, 0.5 + dy, 0.95)
    (ax, ay, _), (bx, by, _) = extent(a, here), extent(b, there)
    apart = max(ax[0] - bx[1], bx[0] - ax[1]) >= CLEARANCE or max(ay[0] - by[1], by[0] - ay[1]) >= CLEARANCE
    assert free_of(a, here, [(b, there)]) == (apart and free_of(a, here, []))


def test_sampled_objects_never_touch_each_other_or_furniture_in_the_sampler_s_geometry():
    for seed in range(3):
        for kitchen in sample_kitchens(seed=seed):
            placed = []
            for obj in kitchen.objects:
                assert free_of(obj.type, obj.position, placed), (seed, kitchen.name, obj)
                placed.append((obj.type, obj.position))


@pytest.mark.slow
def test_spawned_kitchens_have_no_contact_but_with_supports_in_pybullet():
    from sim_eval.world import KitchenWorld

    world = KitchenWorld()
    try:
        for seed in range(2):
            for kitchen in sample_kitchens(seed=seed):
                world.spawn(kitchen.objects)
                assert world.contacts() == [], (seed, kitchen.name)
        # the check finds what it is meant to find: two mugs in one place, a mug sunk into a counter top
        from sim_eval.sampling import SampledObject

        world.spawn([SampledObject(0, "mug", "x", (1.45, 0.5, 0.95)), SampledObject(1, "mug", "x", (1.47, 0.5, 0.95))])
        assert world.contacts() == [("mug#0", "mug#1")]
        world.spawn([SampledObject(0, "apple", "x", (1.45, 0.5, 0.93))])
        assert world.contacts() == [("apple#0", "sink_block_counter_top")]
    finally:
        world.close()


def test_every_location_stands_on_a_furniture_surface_at_its_height():
    for loc in T.locations:
        centre = ((loc.x[0] + loc.x[1]) / 2, (loc.y[0] + loc.y[1]) / 2)
        supports = [
            b for b in FURNITURE if b.x[0] <= centre[0] <= b.x[1] and b.y[0] <= centre[1] <= b.y[1] and b.z[1] == loc.z
        ]
        assert supports, loc.name
        # and nothing hangs over the range lower than 0.5 m above the surface
        over = [
            b.part
            for b in FURNITURE
            if b.x[0] < loc.x[1]
            and b.x[1] > loc.x[0]
            and b.y[0] < loc.y[1]
            and b.y[1] > loc.y[0]
            and loc.z < b.z[0] < loc.z + 0.5
        ]
        assert over == [] or loc.name == "drawer_sinkblock_dishwasher", (loc.name, over)
