"""The queries a plan makes (thesis 4.6 listings 4.27-4.31, 6.3, 7.1, 7.2), on
memories learned from episodes written by the tests."""

from __future__ import annotations

import pytest

from memory_builder import NotAMemoryError
from memory_builder.log_writer import Goal
from memory_builder.mln_design import UNSEEN_FAILURE
from queries import QueryError, RobotMemory, parse_designator, to_cram, with_completed_designator
from queries.completion import NoCompletionLeft
from tests.helpers.designators import obj
from tests.helpers.query_episodes import experience

OIH = [["OBJECT-IN-HAND", "?OBJ"]]
TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
NOT_FOUND = "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
TOL = 1e-6  # appendix A: probabilities are exact up to (worlds / exp(c))


def pick(designator: str, failure: str = None) -> Goal:
    return experience(OIH, {"?OBJ": designator}, failure=failure)


#: Section 6.3's walk-through, with training data built so that its
#: probabilities come out: 2/3 vs 1/3, 3/4 vs 1/4, 3/5 vs 2/5.
WALKTHROUGH = [
    pick(obj("mug", "Cupboard", "kitchen_sink_block")),
    pick(obj("mug", "Cupboard", "pancake_table")),
    pick(obj("mug", "Cupboard")),
    pick(obj("mug", "CounterTop")),
    pick(obj("plate", "Cupboard", "kitchen_sink_block")),
    pick(obj("plate", "Cupboard", "kitchen_sink_block")),
    pick(obj("plate", "Cupboard", "pancake_table")),
]
MUG = (("object.TYPE", "MUG"),)
ON_CUPBOARD = MUG + (("object.AT::location.ON", "Cupboard"),)


def approx_ranking(dist, expected: dict):
    got = {v: p for v, p in dist.ranking if p > TOL}
    assert got.keys() == expected.keys()
    for value, p in expected.items():
        assert got[value] == pytest.approx(p, abs=TOL)


@pytest.fixture
def walkthrough(learn_memory):
    return learn_memory(WALKTHROUGH)


def test_complete_key_listing_4_27(walkthrough):
    dist = walkthrough.other_key(MUG, TASK, GOAL, None, 0.0)
    approx_ranking(dist, {"object.AT::location.ON": 2 / 3, "object.AT::location.NAME": 1 / 3})


def test_complete_value_listing_4_31(walkthrough):
    dist = walkthrough.other_value(MUG, "object.AT::location.ON", TASK, GOAL, None, 0.0)
    approx_ranking(dist, {"Cupboard": 3 / 4, "CounterTop": 1 / 4})


def test_walkthrough_second_step(walkthrough):
    keys = walkthrough.other_key(ON_CUPBOARD, TASK, GOAL, None, 0.0)
    assert keys.best == "object.AT::location.NAME"
    assert keys.probability("object.AT::location.NAME") == pytest.approx(1.0, abs=TOL)
    values = walkthrough.other_value(ON_CUPBOARD, "object.AT::location.NAME", TASK, GOAL, None, 0.0)
    approx_ranking(values, {"kitchen_sink_block": 3 / 5, "pancake_table": 2 / 5})


def test_completion_backtracks_best_first(walkthrough):
    candidates = (c.designator for c in walkthrough.complete(parse_designator("(an object (type mug))"), TASK, GOAL))
    first, second = next(candidates), next(candidates)
    assert first.flatten() == ON_CUPBOARD + (("object.AT::location.NAME", "kitchen_sink_block"),)
    assert second.flatten() == ON_CUPBOARD + (("object.AT::location.NAME", "pancake_table"),)
    rest = list(candidates)
    # every candidate is new: no repeats, no subsets of earlier ones
    seen = [set(first.flatten()), set(second.flatten())]
    for cand in rest:
        assert not any(set(cand.flatten()) <= s for s in seen)
        seen.append(set(cand.flatten()))


def test_with_completed_designator_tries_until_success(walkthrough):
    tried = []

    def grasp(designator):
        tried.append(to_cram(designator))
        if designator.get("AT").get("NAME") != "pancake_table":
            raise RuntimeError("object not found")
        return "grasped"

    used, result = with_completed_designator(walkthrough, parse_designator("(an object (type mug))"), grasp, TASK, GOAL)
    assert result == "grasped" and len(tried) == 2
    assert used.get("AT").get("NAME") == "pancake_table"
    with pytest.raises(NoCompletionLeft):
        with_completed_designator(
            walkthrough,
            parse_designator("(an object (type mug))"),
            lambda d: 1 / 0,
            TASK,
            GOAL,
            failures=(ZeroDivisionError,),
        )


def test_cross_designator_influence_section_7_2(learn_memory):
    """Mug on kitchen_sink_block, mug and plate on pancake_table: the plate
    raises (ON Cupboard, NAME pancake_table), so 2/3 vs 1/3, not 1/2 vs 1/2."""
    memory = learn_memory(
        [
            pick(obj("mug", "Cupboard", "kitchen_sink_block")),
            pick(obj("mug", "Cupboard", "pancake_table")),
            pick(obj("plate", "Cupboard", "pancake_table")),
        ]
    )
    dist = memory.other_value(ON_CUPBOARD, "object.AT::location.NAME", TASK, GOAL, None, 0.0)
    approx_ranking(dist, {"pancake_table": 2 / 3, "kitchen_sink_block": 1 / 3})


@pytest.mark.parametrize(
    "weights, success",
    # closed form: each of the three property pairs was seen twice with success, once failed: 2^3 / (2^3 + 1);
    # back-off: the three properties are in every task, so only the goal's share is left: 2 / 3
    [("closed-form", 8 / 9), ("backoff", 2 / 3)],
)
def test_success_probability_listing_4_30(learn_memory, weights, success):
    memory = learn_memory(
        [
            pick(obj("mug", "Cupboard", "kitchen_sink_block")),
            pick(obj("mug", "Cupboard", "kitchen_sink_block")),
            pick(obj("mug", "Cupboard", "kitchen_sink_block"), NOT_FOUND),
        ],
        weights=weights,
    )
    mug = parse_designator(obj("mug", "Cupboard", "kitchen_sink_block"))
    estimate = memory.success_probability(TASK, GOAL, {"?OBJ": mug})
    assert estimate.experience
    assert estimate.success == pytest.approx(success, abs=TOL)
    assert estimate.failures.probability(NOT_FOUND) == pytest.approx(1 - success, abs=TOL)


def test_expected_objects_listing_4_29(learn_memory):
    perceive = [["A", "?OBJ-DESIG"]]
    memory = learn_memory(
        [
            experience(
                perceive, {"?OBJ-DESIG": obj("mug", "Cupboard", "kitchen_sink_block")}, context="GOAL-PERCEIVE-OBJECT"
            ),
            experience(
                perceive, {"?OBJ-DESIG": obj("mug", "Cupboard", "kitchen_sink_block")}, context="GOAL-PERCEIVE-OBJECT"
            ),
            experience(
                perceive, {"?OBJ-DESIG": obj("bowl", "Cupboard", "kitchen_sink_block")}, context="GOAL-PERCEIVE-OBJECT"
            ),
            experience(
                perceive,
                {"?OBJ-DESIG": obj("fork", "Drawer", "drawer_island_left_upper")},
                context="GOAL-PERCEIVE-OBJECT",
            ),
        ]
    )
    location = parse_designator('(a location (on "Cupboard") (name "kitchen_sink_block"))')
    ranking = memory.expected_objects(location, "PERCEIVE-OBJECT", "A ?OBJ-DESIG")
    assert [v for v, _ in ranking.ranking] == ["MUG", "BOWL"]
    # (ON, NAME) is shared by all three; (TYPE, ON) and (TYPE, NAME): 2*2 vs 1*1
    assert ranking.probability("MUG") == pytest.approx(4 / 5, abs=TOL)
    # without a task the task-less MLN answers the same question
    taskless = memory.expected_objects(location)
    assert taskless.best == "MUG" and taskless.rank("FORK") is None


def test_generalisation_with_an_unseen_dummy_property(learn_memory):
    """Section 7.1: a test designator with a dummy key/value never seen in
    training still completes to its training location."""
    memory = learn_memory(
        [
            pick(obj("apple", "CounterTop", "kitchen_sink_block_counter_top")),
            pick(obj("fork", "Drawer", "drawer_island_left_upper")),
        ]
    )
    test = parse_designator('(an object (type apple) (dummy-key-0 "dummy-val-3"))')
    first = next(memory.complete(test, TASK, GOAL)).designator
    assert first.get("DUMMY-KEY-0") == "dummy-val-3"
    assert first.get("AT").get("NAME") == "kitchen_sink_block_counter_top"


def test_unknown_task_is_no_experience_not_an_error(walkthrough):
    estimate = walkthrough.success_probability(
        "FLY-TO-MOON", GOAL, {"?OBJ": parse_designator("(an object (type mug))")}
    )
    assert estimate.experience is False
    first = next(walkthrough.complete(parse_designator("(an object (type mug))"), "FLY-TO-MOON", GOAL))
    assert first.designator.flatten() == MUG  # nothing learned: the designator comes back unchanged
    assert first.experience is False and first.steps == () and first.probability == 1.0


def test_general_query_and_bad_input(walkthrough, tmp_path):
    answer = walkthrough.query("failure(Task,?f)", TASK, GOAL, {"?OBJ": parse_designator(obj("mug", "Cupboard"))})
    assert answer.experience and answer.distribution().best == " "
    with pytest.raises(QueryError, match="predicates"):
        walkthrough.query("flies(Task)", TASK, GOAL)
    with pytest.raises(NotAMemoryError):
        RobotMemory(tmp_path / "nowhere")
    with pytest.raises(QueryError, match="unknown inference method"):
        RobotMemory(walkthrough.memory.directory, method="Magic")


def test_other_methods_agree(walkthrough):
    enum = RobotMemory(walkthrough.memory.directory, method="EnumerationAsk")
    a = walkthrough.other_value(MUG, "object.AT::location.ON", TASK, GOAL, None, 0.0)
    b = enum.other_value(MUG, "object.AT::location.ON", TASK, GOAL, None, 0.0)
    assert dict(a.ranking).keys() == dict(b.ranking).keys()
    for value, p in a.ranking:
        assert p == pytest.approx(b.probability(value), abs=1e-9)


def test_cli_json(walkthrough, ask_cli, capsys):
    from robot_memory_cli.main import main

    mem = str(walkthrough.memory.directory)
    asked = ("--memory", mem, "--task", TASK, "--goal", GOAL)
    out = ask_cli("success", *asked, "--parameter", '?OBJ=(:type :mug) (:at ((:on "Cupboard")))')
    # the goal never failed in its 7 tasks: the rule of succession's (7 + 1) / (7 + 2) (memory_builder.backoff)
    assert out["success"] == pytest.approx(8 / 9, abs=TOL) and out["experience"] is True
    unseen = {f["value"]: f["probability"] for f in out["failures"]}.pop(UNSEEN_FAILURE)
    assert unseen == pytest.approx(1 / 9, abs=TOL)
    assert all(f["probability"] < TOL for f in out["failures"] if f["value"] != UNSEEN_FAILURE)
    ranking = ask_cli("expect", *asked, "--location", '(:on "Cupboard") (:name "pancake_table")')["ranking"]
    assert {r["value"] for r in ranking} == {"MUG", "PLATE"}
    assert sum(r["probability"] for r in ranking) == pytest.approx(1.0, abs=TOL)
    out = ask_cli("complete", *asked, "--max", "2", "--parameter", "?OBJ=(:type :mug)")
    assert out["experience"] is True
    assert [c["designator"] for c in out["candidates"]] == [
        '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))',
        '(an object (type mug) (at (a location (on "Cupboard") (name "pancake_table"))))',
    ]
    # section 6.3's walk-through: ON Cupboard 2/3 * 3/4, then NAME 1 * 3/5 (resp. 2/5)
    first, second = out["candidates"]
    assert [(s["key"], s["value"]) for s in first["steps"]] == [
        ("object.AT::location.ON", "Cupboard"),
        ("object.AT::location.NAME", "kitchen_sink_block"),
    ]
    assert [s["key_probability"] for s in first["steps"]] == pytest.approx([2 / 3, 1.0], abs=TOL)
    assert [s["value_probability"] for s in first["steps"]] == pytest.approx([3 / 4, 3 / 5], abs=TOL)
    assert first["probability"] == pytest.approx(2 / 3 * 3 / 4 * 3 / 5, abs=TOL)
    assert second["probability"] == pytest.approx(2 / 3 * 3 / 4 * 2 / 5, abs=TOL)
    out = ask_cli("complete", *asked, "--max", "0", "--parameter", "?OBJ=(:type :mug)")
    assert out == {"experience": True, "candidates": []}
    assert main(["complete", "--memory", mem, "--parameter", "?OBJ=(:type :mug"]) == 2
    assert "unclosed" in capsys.readouterr().err
