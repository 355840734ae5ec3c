"""Queries on a memory with back-off weights (the default): FastExact's
success estimate is the regression stored in memory.json; completions and
expected objects are the closed form's; numbers are asked in their interval."""

from __future__ import annotations

import itertools
import json
import math

import pytest

from memory_builder import learn
from memory_builder.designator import Designator
from memory_builder.log_writer import Goal
from memory_builder.mln_design import NO_FAILURE, UNSEEN_FAILURE
from queries import RobotMemory, parse_designator
from tests.helpers.designators import obj
from tests.helpers.query_episodes import experience, write_episode
from tests.queries.test_calibrated_queries import EXPERIENCES as CALIBRATED
from tests.queries.test_calibrated_queries import FAILED, UNREACHABLE

OIH = [["OBJECT-IN-HAND", "?OBJ"]]
TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
LOST = "CRAM-PLAN-FAILURES:OBJECT-LOST"  # a failure of another goal only


def pick(kind: str, on: str, failure: str | None = None, distance: str | None = None) -> Goal:
    extra = f' (distance "{distance}")' if distance else ""
    return experience(OIH, {"?OBJ": obj(kind, on, f"{on.lower()}_1", extra)}, failure=failure)


#: the calibrated weights' tests' grasps, and a failure of another goal
EXPERIENCES = [
    *CALIBRATED,
    experience([["OBJECT-PLACED"]], {"?OBJ": obj("mug", "Cupboard", "cupboard_1")}, failure=LOST),
]


@pytest.fixture(scope="module")
def memories(tmp_path_factory):
    folder = tmp_path_factory.mktemp("backoff")
    episode = write_episode(folder / "episode", EXPERIENCES)
    learn([episode], folder / "backoff")
    learn([episode], folder / "closed", weights="closed-form")
    return RobotMemory(folder / "backoff"), RobotMemory(folder / "closed")


def _regression(stored: dict, designator: Designator) -> dict[str, float]:
    """P(failure | designator) from memory.json's back-off rows, by hand: the
    goal's intercepts plus the slopes of its singles and pairs (relative to success)."""
    props = sorted(set(designator.flatten()))
    pairs = {tuple(sorted(p)) for p in itertools.combinations(props, 2)}
    logits = {r[1]: r[3] for r in stored["backoff_goals"] if (r[0], r[2]) == (TASK, GOAL)}
    for name, failure, pattern, parameter, k, v, theta in stored["backoff_singles"]:
        if (name, pattern, parameter) == (TASK, GOAL, "?OBJ") and (k, v) in props:
            logits[failure] += theta
    for name, failure, pattern, parameter, k0, v0, k1, v1, theta in stored["backoff_pairs"]:
        if (name, pattern, parameter) == (TASK, GOAL, "?OBJ") and ((k0, v0), (k1, v1)) in pairs:
            logits[failure] += theta
    top = max(logits.values())
    total = sum(math.exp(v - top) for v in logits.values())
    return {failure: math.exp(v - top) / total for failure, v in logits.items()}


@pytest.mark.parametrize(
    "designator",
    [
        obj("mug", "Cupboard", "cupboard_1"),
        obj("mug", "CounterTop", "countertop_1"),
        obj("plate", "Cupboard", "cupboard_1"),
        obj("plate", "CounterTop", "countertop_1"),  # a combination never learned
        "(an object (type mug))",  # partly known
        '(an object (type mug) (color "purple"))',  # with a property never seen
    ],
)
def test_the_success_estimate_is_the_stored_regression(memories, designator):
    memory, _ = memories
    stored = json.loads(memory.memory.memory_path.read_text())
    asked = parse_designator(designator)
    estimate = memory.success_probability(TASK, GOAL, {"?OBJ": asked})
    expected = _regression(stored, Designator("object", tuple(p for p in asked.properties if p[0] != "COLOR")))
    assert estimate.experience
    assert estimate.success == pytest.approx(expected[NO_FAILURE], abs=1e-9)
    assert dict(estimate.failures.ranking).keys() >= {FAILED, UNREACHABLE}
    for failure, p in estimate.failures.ranking:
        assert p == pytest.approx(expected.get(failure, 0.0), abs=1e-9)  # the other goal's failure: about exp(-c)
    whole = RobotMemory(memory.memory.directory, indexed=False).success_probability(TASK, GOAL, {"?OBJ": asked})
    assert whole.success == pytest.approx(estimate.success, abs=1e-9)


def test_pracmlns_own_enumeration_agrees(memories):
    memory, _ = memories
    enumeration = RobotMemory(memory.memory.directory, method="EnumerationAsk")
    for designator in (obj("mug", "CounterTop", "countertop_1"), "(an object (type plate))"):
        asked = {"?OBJ": parse_designator(designator)}
        assert enumeration.success_probability(TASK, GOAL, asked).success == pytest.approx(
            memory.success_probability(TASK, GOAL, asked).success, abs=1e-9
        )


def test_estimates_sit_between_the_cells_share_and_the_goals(memories):
    """Mugs on the counter top: 2 of 5 succeeded; the goal: 11 of 17.  The
    estimate is shrunk from the cell towards the goal, and less extreme than
    the closed form's product over the pairs."""
    memory, closed = memories
    asked = {"?OBJ": parse_designator(obj("mug", "CounterTop", "countertop_1"))}
    estimate = memory.success_probability(TASK, GOAL, asked).success
    assert 2 / 5 < estimate < 11 / 17
    assert closed.success_probability(TASK, GOAL, asked).success < 2 / 5


def test_a_designator_of_nothing_known_gets_the_goals_rate_without_experience(memories):
    memory, _ = memories
    estimate = memory.success_probability(TASK, GOAL, {"?OBJ": parse_designator("(an object (type unicorn))")})
    assert not estimate.experience
    stored = json.loads(memory.memory.memory_path.read_text())
    assert estimate.success == pytest.approx(_regression(stored, Designator("object", ()))[NO_FAILURE], abs=1e-9)
    assert estimate.failures.probability(LOST) < 1e-6  # another goal's failure


def test_completions_and_expected_objects_are_the_closed_forms(memories):
    memory, closed = memories
    start = parse_designator("(an object (type mug))")
    ours = list(memory.complete(start, TASK, GOAL))
    thesis = list(closed.complete(start, TASK, GOAL))
    assert [c.designator for c in ours] == [c.designator for c in thesis] and ours
    for a, b in zip(ours, thesis):
        assert a.probability == pytest.approx(b.probability, abs=1e-6)
        assert a.experience == b.experience
    location = parse_designator('(a location (on "Cupboard"))')
    ours_expected = memory.expected_objects(location, TASK, GOAL).ranking
    thesis_expected = closed.expected_objects(location, TASK, GOAL).ranking
    assert [v for v, _ in ours_expected] == [v for v, _ in thesis_expected] == ["MUG", "PLATE"]
    assert [p for _, p in ours_expected] == pytest.approx([p for _, p in thesis_expected], abs=1e-6)
    nothing = list(memory.complete(parse_designator("(an object (type unicorn))"), TASK, GOAL))
    assert [c.experience for c in nothing] == [False]


def test_a_number_never_seen_is_answered_from_its_interval(tmp_path):
    """Grasps closer than 0.8 m mostly succeeded, farther ones mostly failed;
    a distance never learned is asked in its interval."""
    experiences = []
    for i in range(40):
        near = f"{0.2 + 0.012 * i:.3f}"
        far = f"{1.0 + 0.02 * i:.3f}"
        experiences.append(pick("mug", "Cupboard", None if i % 8 else FAILED, distance=near))
        experiences.append(pick("mug", "Cupboard", FAILED if i % 8 else None, distance=far))
    learn([write_episode(tmp_path / "episode", experiences)], tmp_path / "memory")
    memory = RobotMemory(tmp_path / "memory")
    assert set(memory.memory.bins.cuts) == {"object.DISTANCE"}
    (cut,) = memory.memory.bins.cuts["object.DISTANCE"]
    assert 0.68 < cut <= 1.02  # between the near grasps and the far ones (the first far one succeeded)

    def success(distance: str) -> float:
        asked = {"?OBJ": parse_designator(obj("mug", "Cupboard", "cupboard_1", f' (distance "{distance}")'))}
        return memory.success_probability(TASK, GOAL, asked).success

    assert success("0.4567") == pytest.approx(success("0.3"), abs=1e-12)  # never seen, same interval
    assert success("0.4567") > 0.75 and success("1.2345") < 0.25
    mln = memory.memory.task_mln.mln_path.read_text()
    assert f'propertyValue(?p0,"< {cut!r}")' in mln and '"0.212"' not in mln
    completion = next(memory.complete(parse_designator("(an object (type mug))"), TASK, GOAL))
    assert completion.designator.get("DISTANCE") == f"< {cut!r}"  # an interval, as learned


@pytest.mark.parametrize("tasks", [1, 3, 12])
def test_a_goal_with_one_outcome_gets_the_rule_of_succession(tmp_path, tasks):
    """``n`` grasps that all succeeded, ``n`` placings that all failed: through
    FastExact, P(success) is Laplace's (n + 1) / (n + 2) and 1 / (n + 2), not 1
    and exp(-c); the closed form keeps the thesis's answers."""
    mug = obj("mug", "Cupboard", "cupboard_1")
    placed = [["OBJECT-PLACED", "?OBJ"]]
    experiences = [experience(OIH, {"?OBJ": mug}) for _ in range(tasks)]
    experiences += [experience(placed, {"?OBJ": mug}, failure=LOST) for _ in range(tasks)]
    episode = write_episode(tmp_path / "episode", experiences)
    learn([episode], tmp_path / "backoff")
    learn([episode], tmp_path / "closed", weights="closed-form")
    memory, closed = RobotMemory(tmp_path / "backoff"), RobotMemory(tmp_path / "closed")
    for asked in (mug, obj("plate", "CounterTop", "countertop_1")):  # learned, and never seen
        grasp = memory.success_probability(TASK, GOAL, {"?OBJ": parse_designator(asked)})
        assert grasp.success == pytest.approx((tasks + 1) / (tasks + 2), abs=1e-9)
        assert grasp.failures.best == UNSEEN_FAILURE
        assert grasp.failures.probability(UNSEEN_FAILURE) == pytest.approx(1 / (tasks + 2), abs=1e-9)
        placing = memory.success_probability(TASK, "OBJECT-PLACED ?OBJ", {"?OBJ": parse_designator(asked)})
        assert placing.success == pytest.approx(1 / (tasks + 2), abs=1e-9)
        assert placing.failures.probability(LOST) == pytest.approx((tasks + 1) / (tasks + 2), abs=1e-9)
    asked = {"?OBJ": parse_designator(mug)}
    assert closed.success_probability(TASK, GOAL, asked).success > 1 - 1e-6
    assert closed.success_probability(TASK, "OBJECT-PLACED ?OBJ", asked).success < 1e-6
    # a completion still only ranks successful executions, as under the closed form
    ours = [c.designator for c in memory.complete(parse_designator("(an object (type mug))"), TASK, GOAL)]
    assert ours == [c.designator for c in closed.complete(parse_designator("(an object (type mug))"), TASK, GOAL)]
