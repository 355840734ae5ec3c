"""Leaving unusable property objects out of the evidence changes no answer
(queries.reduction): the same probabilities with and without, known and
unknown properties mixed, for success, expected objects and completion."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from memory_builder.designator import Designator
from queries import RobotMemory
from queries.reduction import unused_properties
from tests.helpers.query_episodes import experience

OIH = [["OBJECT-IN-HAND", "?OBJ"]]
KNOWN = [("TYPE", "MUG"), ("TYPE", "CUP"), ("COLOR", "RED"), ("SIZE", "BIG")]
UNKNOWN = [("TYPE", "UNICORN"), ("COLOR", "PLAID"), ("SMELL", "FRESH"), ("ZZ", "1")]


@pytest.fixture(scope="module")
def memories(tmp_path_factory):
    from memory_builder import learn
    from tests.helpers.query_episodes import write_episode

    root = tmp_path_factory.mktemp("reduction")
    experiences = [
        experience(OIH, {"?OBJ": '(an object (type mug) (color red) (size big))'}),
        experience(OIH, {"?OBJ": '(an object (type mug) (color red))'}, failure="DROPPED"),
        experience(OIH, {"?OBJ": '(an object (type cup) (size big))'}),
    ]
    learn([write_episode(root / "ep", experiences)], root / "memory")
    return RobotMemory(root / "memory"), RobotMemory(root / "memory", reduce=False)


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(st.lists(st.sampled_from(KNOWN + UNKNOWN), min_size=1, max_size=5, unique=True))
def test_answers_equal_with_and_without_the_reduction(memories, properties):
    reduced, full = memories
    designator = Designator("object", tuple(properties))
    a = reduced.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": designator})
    b = full.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": designator})
    assert a.experience == b.experience
    assert a.success == pytest.approx(b.success, abs=1e-12)
    for (name, p), (other, q) in zip(a.failures.ranking, b.failures.ranking):
        assert name == other and p == pytest.approx(q, abs=1e-12)
    keys_a = reduced.other_key(designator.flatten(), "ACHIEVE", "OBJECT-IN-HAND ?OBJ", None, 0.0)
    keys_b = full.other_key(designator.flatten(), "ACHIEVE", "OBJECT-IN-HAND ?OBJ", None, 0.0)
    assert dict(keys_a.ranking).keys() == dict(keys_b.ranking).keys()
    for key, p in keys_a.ranking:
        assert p == pytest.approx(keys_b.probability(key), abs=1e-12)


def test_only_fixed_property_objects_with_unknown_pairs_are_left_out():
    literals = [
        (True, "designatorProperty", ["P", "D"]),
        (True, "propertyKey", ["P", '"k"']),
        (True, "propertyValue", ["P", '"v"']),
        (True, "designatorProperty", ["Q", "D"]),
        (True, "propertyKey", ["Q", '"k"']),
        (True, "propertyValue", ["Q", '"known"']),
        (True, "designatorProperty", ["O", "D"]),
        (True, "propertyKey", ["O", '"k"']),  # open value
        (True, "designatorProperty", ["R", "D"]),
        (True, "propertyKey", ["R", '"x"']),
        (True, "propertyValue", ["R", '"y"']),
        (False, "propertyKey", ["R", '"z"']),
    ]  # more evidence
    unused, domains = unused_properties(literals, frozenset({('"k"', '"known"')}))
    assert unused == {"P"} and domains == {"designatorPropertyKey": ['"k"'], "designatorPropertyValue": ['"v"']}
