"""Queries on real-format memories: completions when every learned
object carries a hard-coded pose, designators that name fewer properties than
the memory learned, parameterless tasks, and what the answers carry."""

from __future__ import annotations

import math

import pytest

from memory_builder.log_writer import Goal
from memory_builder.mln_design import HARD_CODED_POSE, NO_FAILURE
from queries import RobotMemory, parse_designator, to_cram
from tests.helpers.designators import obj
from tests.helpers.query_episodes import experience

OIH = [["OBJECT-IN-HAND", "?OBJ"]]
TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
NOT_FOUND = "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
TOL = 1e-9


def pick(designator: str, failure: str | None = None, posed: bool = True) -> Goal:
    return experience(OIH, {"?OBJ": designator}, failure=failure, posed=posed)


def closed_form_success(memory: RobotMemory, named: tuple[str, str]) -> float:
    """P(failure(Task," ") | the task and one named property, one unnamed
    property open) from the memory's counts: every world fixes the failure f
    and the open property's key k (not the named one) and value v; it is true
    in one grounding of the formula (f, {named, (k, v)}) if that was learned n
    times (weight c + ln n), else in none (weight 0)."""
    counts, c = memory.memory.task_counts, memory.memory.constant
    keys = {k for f in counts for k, _ in f.properties}
    values = {v for f in counts for _, v in f.properties}
    failures = {f.failure for f in counts}
    learned = {}
    for f, n in counts.items():
        if (f.name, f.goal_pattern, f.parameter) == (TASK, GOAL, "?OBJ") and named in f.properties:
            (other,) = [p for p in f.properties if p != named]
            learned[(f.failure, other)] = n
    totals = {
        failure: sum(
            math.exp(c + math.log(learned[(failure, (k, v))])) if (failure, (k, v)) in learned else 1.0
            for k in keys - {named[0]}
            for v in values
        )
        for failure in failures
    }
    return totals[NO_FAILURE] / sum(totals.values())


@pytest.fixture
def posed(learn_memory):
    """A mug picked up twice, failed once (every object with a pose), and a
    plate; the thesis's closed form, whose partly known designators this file
    is about (the back-off weights have a formula per property: tests/queries/test_backoff_queries.py)."""
    return learn_memory(
        [
            pick(obj("mug", "Cupboard", "kitchen_sink_block")),
            pick(obj("mug", "Cupboard", "pancake_table")),
            pick(obj("mug", "CounterTop", "kitchen_sink_block"), NOT_FOUND),
            pick(obj("plate", "Cupboard", "kitchen_sink_block")),
        ],
        weights="closed-form",
    )


def test_every_learned_object_carries_a_hard_coded_pose(posed):
    for f in posed.memory.task_counts:
        assert any(
            key == "object.POSE" and value == HARD_CODED_POSE for key, value in f.properties
        ) or "object.POSE" not in {k for k, _ in f.properties}
    assert any(("object.POSE", HARD_CODED_POSE) in f.properties for f in posed.memory.task_counts)


def test_completion_skips_poses_and_still_completes_best_first(posed):
    candidates = list(posed.complete(parse_designator("(an object (type mug))"), TASK, GOAL))
    assert candidates, "a memory whose objects all carry a pose must still complete"
    designators = [c.designator for c in candidates]
    assert all(d.get("POSE") is None for d in designators)  # the pose is never added
    first = designators[0]
    assert first.get("AT").get("ON") == "Cupboard" and first.get("AT").get("NAME") == "kitchen_sink_block"
    assert designators[1].get("AT").get("NAME") == "pancake_table"  # backtracking: next value first
    probabilities = [c.probability for c in candidates]
    assert probabilities[0] >= probabilities[1] > 0 and all(c.experience for c in candidates)
    for c in candidates:  # the product along the walk of the key and value probabilities
        assert c.probability == pytest.approx(math.prod(s.key_probability * s.value_probability for s in c.steps))
        assert {s.key for s in c.steps} <= {"object.AT::location.ON", "object.AT::location.NAME"}
    seen = []
    for d in designators:  # every candidate new, no subset of an earlier one
        assert not any(set(d.flatten()) <= s for s in seen)
        seen.append(set(d.flatten()))


def test_success_with_one_named_property_comes_from_the_counts(posed):
    estimate = posed.success_probability(TASK, GOAL, {"?OBJ": parse_designator("(an object (type mug))")})
    assert estimate.experience
    expected = closed_form_success(posed, ("object.TYPE", "MUG"))
    assert estimate.success == pytest.approx(expected, abs=TOL)
    assert 0.6 < estimate.success < 0.7  # two of the three mugs succeeded, up to exp(c)-small terms
    assert estimate.failures.best == NOT_FOUND
    assert estimate.success + sum(p for _, p in estimate.failures.ranking) == pytest.approx(1.0, abs=TOL)
    enumeration = RobotMemory(posed.memory.directory, method="EnumerationAsk")
    other = enumeration.success_probability(TASK, GOAL, {"?OBJ": parse_designator("(an object (type mug))")})
    assert other.success == pytest.approx(estimate.success, abs=TOL)


def test_fully_named_designators_keep_the_thesis_answer(posed):
    """Listing 4.30: with a learned pair among the named properties nothing is
    summed over -- each of the four pairs of the failed mug was learned once."""
    mug = parse_designator(obj("mug", "CounterTop", "kitchen_sink_block"))
    estimate = posed.success_probability(TASK, GOAL, {"?OBJ": mug})
    assert estimate.experience and estimate.success < 1e-3


def test_an_unknown_property_beside_a_known_one_answers_from_the_known(posed):
    estimate = posed.success_probability(
        TASK, GOAL, {"?OBJ": parse_designator('(an object (type mug) (color "purple"))')}
    )
    assert estimate.experience and 0.5 < estimate.success < 0.8


def test_never_seen_properties_have_no_experience(posed):
    estimate = posed.success_probability(TASK, GOAL, {"?OBJ": parse_designator("(an object (type unicorn))")})
    assert estimate.experience is False
    location = parse_designator('(a location (on "Moon"))')
    ranking = posed.expected_objects(location, TASK, GOAL)
    assert ranking.experience is False and ranking.ranking == ()  # not values of another key
    candidates = list(posed.complete(parse_designator("(an object (type unicorn))"), TASK, GOAL))
    assert [c.experience for c in candidates] == [False]


def test_expected_objects_and_general_queries_with_one_property(posed):
    ranking = posed.expected_objects(parse_designator('(a location (on "Cupboard"))'), TASK, GOAL)
    assert ranking.experience and ranking.best == "MUG" and set(dict(ranking.ranking)) == {"MUG", "PLATE"}
    answer = posed.query("failure(Task,?f)", TASK, GOAL, {"?OBJ": parse_designator("(an object (type plate))")})
    assert answer.experience and answer.distribution().best == NO_FAILURE


def test_parameterless_tasks_are_asked_with_their_placeholder(learn_memory):
    park = [["ARMS-PARKED"]]
    memory = learn_memory([experience(park, {}), experience(park, {}), experience(park, {}, failure="STUCK")])
    estimate = memory.success_probability("ACHIEVE", "ARMS-PARKED")
    assert estimate.experience and estimate.success == pytest.approx(2 / 3, abs=1e-6)
    assert memory.success_probability("ACHIEVE", "NOTHING-LEARNED").experience is False


def test_python_answers_and_cli_json_agree(posed, ask_cli):
    import json

    mem = str(posed.memory.directory)
    asked = ("--memory", mem, "--task", TASK, "--goal", GOAL)
    mug = "(an object (type mug))"
    estimate = posed.success_probability(TASK, GOAL, {"?OBJ": parse_designator(mug)})
    assert ask_cli("success", *asked, "--parameter", f"?OBJ={mug}") == json.loads(json.dumps(estimate.to_json()))
    ranking = posed.expected_objects(parse_designator('(a location (on "Cupboard"))'), TASK, GOAL)
    expected = ask_cli("expect", *asked, "--location", '(a location (on "Cupboard"))')
    assert expected == json.loads(json.dumps(ranking.to_json()))
    candidates = list(posed.complete(parse_designator(mug), TASK, GOAL))[:2]
    out = ask_cli("complete", *asked, "--max", "2", "--parameter", f"?OBJ={mug}")
    assert out == json.loads(json.dumps({"experience": True, "candidates": [c.to_json() for c in candidates]}))
    assert [c["designator"] for c in out["candidates"]] == [  # the keys tie: by name
        '(an object (type mug) (at (a location (name "kitchen_sink_block") (on "Cupboard"))))',
        '(an object (type mug) (at (a location (name "pancake_table") (on "Cupboard"))))',
    ]


def test_cram_forms_of_designators_are_read():
    """CRAM notation as real plans print it: list values, comments, CRAM's print form; kinds by the variable's words."""
    from queries.json_api import kind_for
    from queries.notation import DesignatorSyntaxError

    printed = parse_designator(
        '#<OBJECT-DESIGNATOR ((:TYPE :MUG) (:AT #<LOCATION-DESIGNATOR ((:ON "Cupboard")) {1008F3B113}>)) {1008F3B2E3}>'
    )
    assert printed == parse_designator('(an object (type mug) (at (a location (on "Cupboard"))))')
    posed = parse_designator('(an object (type mug) ; perceived\n (pose ((1.0 2.0 0.0) (0 0 0 1))))')
    assert posed.get("POSE") == "((1.0 2.0 0.0) (0 0 0 1))" and posed.get("TYPE") == "MUG"
    assert parse_designator(to_cram(posed)) == posed
    assert [kind_for(v) for v in ("?OBJ", "?BLOCK", "?LOC", "?PUTDOWN-LOCATION", "?ACTION-DESIGNATOR")] == [
        "object",
        "object",
        "location",
        "location",
        "action",
    ]
    with pytest.raises(DesignatorSyntaxError, match="more than one value"):
        parse_designator("(an object (type mug) (x 1 2))")
