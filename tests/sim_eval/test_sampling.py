"""The kitchen sampler follows the rules of thesis section 7.1.1."""

from collections import Counter

import pytest

from memory_builder.designator import Designator
from sim_eval.sampling import DUMMY_KEYS, DUMMY_VALUES, ORIENTATION, location_designator, sample_kitchens
from sim_eval.tables import THESIS_TABLES as T


def test_sizes_roles_and_names():
    kitchens = sample_kitchens()
    assert [k.test for k in kitchens] == [False] * 20 + [True] * 5
    assert all(len(k.objects) == 10 for k in kitchens)
    assert kitchens[0].name == "train-00" and kitchens[-1].name == "test-04"
    assert [len(k.objects) for k in sample_kitchens(2, 1, 3, seed=7)] == [3, 3, 3]


def test_objects_obey_tables_7_1_and_7_2():
    for kitchen in sample_kitchens(n_train=40, n_test=10):
        for obj in kitchen.objects:
            loc = T.location(obj.location)
            assert loc.type in T.object_type(obj.type).location_types
            x, y, z = obj.position
            assert loc.x[0] <= x <= loc.x[1] and loc.y[0] <= y <= loc.y[1] and z == loc.z
            assert obj.orientation == ORIENTATION
            assert (obj.dummy is not None) == kitchen.test
            if obj.dummy:
                assert obj.dummy[0] in DUMMY_KEYS and obj.dummy[1] in DUMMY_VALUES


@pytest.mark.slow
def test_distributions_are_uniform_where_the_thesis_says_so():
    objects = [o for k in sample_kitchens(n_train=400, n_test=0) for o in k.objects]  # 4000 objects
    types = Counter(o.type for o in objects)
    assert set(types) == {o.name for o in T.objects}
    # uniform, but for pots: one fills the oven's range, two the fridge's, and a pot with no
    # room left is drawn again as another type (the sampler's docstring)
    assert all(abs(n - 4000 / 13) < 70 for t, n in types.items() if t != "pot")
    assert 0.6 * 4000 / 13 < types["pot"] < 4000 / 13
    # location type uniform over the object's types: plates are in each of 3 types about 1/3 of the time
    plates = Counter(T.location(o.location).type for o in objects if o.type == "plate")
    assert all(abs(n / sum(plates.values()) - 1 / 3) < 0.08 for n in plates.values())
    # location name uniform among locations of the type: the two drawers about equally often
    drawers = Counter(o.location for o in objects if T.location(o.location).type == "Drawer")
    assert abs(drawers["drawer_island_left_upper"] - drawers["drawer_island_right_upper"]) < 0.15 * sum(
        drawers.values()
    )


def test_seed_reproduces_and_differs():
    assert sample_kitchens(seed=0) == sample_kitchens(seed=0)
    assert sample_kitchens(seed=0) != sample_kitchens(seed=1)
    assert sample_kitchens(3, 1)[:3] == sample_kitchens(3, 4)[:3]  # training kitchens do not depend on the tests


def test_designators_follow_listings_7_1_and_7_2():
    test_kitchen = sample_kitchens()[20]
    obj = test_kitchen.objects[0]
    training, test = obj.training_designator(), obj.test_designator()
    assert training.kind == "object" and training.get("TYPE") == T.object_type(obj.type).symbol
    assert training.properties[1] == obj.dummy and test.properties == training.properties[:2]
    assert training.get("AT") == location_designator(obj.location)
    # NAME only where a location type has several locations
    assert location_designator("drawer_island_left_upper") == Designator(
        "location", (("IN", "Drawer"), ("NAME", "drawer_island_left_upper"))
    )
    assert location_designator("drawer_sinkblock_dishwasher") == Designator("location", (("IN", "Dishwasher"),))
    assert location_designator("kitchen_island_counter_top").get("ON") == "CounterTop"
