"""Queries on a memory with calibrated weights: FastExact's success
estimate is the fitted logistic regression; the other queries keep working."""

from __future__ import annotations

import math

import pytest

from memory_builder import learn
from memory_builder.log_writer import Goal
from memory_builder.memory import Memory
from memory_builder.mln_design import GoalFormula
from memory_builder.training import property_pairs
from queries import RobotMemory, parse_designator
from tests.helpers.designators import obj
from tests.helpers.query_episodes import experience, write_episode

OIH = [["OBJECT-IN-HAND", "?OBJ"]]
TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
FAILED = "CRAM-PLAN-FAILURES:MANIPULATION-FAILED"
UNREACHABLE = "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE"


def pick(kind: str, on: str, failure: str | None = None) -> Goal:
    """A grasp of an object designator with three properties: three pairs, each a feature."""
    return experience(OIH, {"?OBJ": obj(kind, on, f"{on.lower()}_1")}, failure=failure)


EXPERIENCES = (
    [pick("mug", "Cupboard")] * 6
    + [pick("mug", "Cupboard", FAILED)] * 2
    + [pick("mug", "CounterTop")] * 2
    + [pick("mug", "CounterTop", UNREACHABLE)] * 3
    + [pick("plate", "Cupboard")] * 3
    + [pick("plate", "Cupboard", FAILED)]
)


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calibrated")
    learn([write_episode(folder / "episode", EXPERIENCES)], folder / "memory", weights="calibrated")
    return RobotMemory(folder / "memory")


def _regression(memory: Memory, designator) -> dict[str, float]:
    """P(failure | designator) from the stored parameters, by hand."""
    features = [("?OBJ", pair) for pair in property_pairs(designator)]
    logits = {}
    for f, theta in memory.parameters.items():
        if isinstance(f, GoalFormula):
            logits[f.failure] = logits.get(f.failure, 0.0) + theta
    for f, theta in memory.parameters.items():
        if not isinstance(f, GoalFormula) and (f.parameter, f.properties) in features:
            logits[f.failure] += theta
    top = max(logits.values())
    total = sum(math.exp(v - top) for v in logits.values())
    return {failure: math.exp(v - top) / total for failure, v in logits.items()}


@pytest.mark.parametrize("kind, on", [("mug", "Cupboard"), ("mug", "CounterTop"), ("plate", "Cupboard")])
def test_the_success_estimate_is_the_fitted_logistic_regression(calibrated, kind, on):
    designator = parse_designator(obj(kind, on, f"{on.lower()}_1"))
    estimate = calibrated.success_probability(TASK, GOAL, {"?OBJ": designator})
    expected = _regression(calibrated.memory, designator)
    assert estimate.success == pytest.approx(expected[" "], abs=1e-9)
    for failure, p in estimate.failures.ranking:
        assert p == pytest.approx(expected[failure], abs=1e-9)


def test_estimates_are_less_extreme_than_the_closed_form(calibrated, tmp_path):
    learn([write_episode(tmp_path / "episode", EXPERIENCES)], tmp_path / "closed", weights="closed-form")
    closed = RobotMemory(tmp_path / "closed")
    mug = {"?OBJ": parse_designator(obj("mug", "Cupboard", "cupboard_1"))}
    thesis = closed.success_probability(TASK, GOAL, mug).success
    fitted = calibrated.success_probability(TASK, GOAL, mug).success
    assert thesis > 0.95  # 6 of 8 succeeded; each of the designator's three pairs counts them again
    assert 0.6 < fitted < 0.9


def test_completion_and_expected_objects_still_follow_the_experience(calibrated):
    first = next(calibrated.complete(parse_designator("(an object (type mug))"), TASK, GOAL))
    assert ("object.AT::location.ON", "Cupboard") in first.designator.flatten()  # where mugs were grasped most
    expected = calibrated.expected_objects(parse_designator('(a location (on "Cupboard"))'), TASK, GOAL)
    assert [value for value, _ in expected.ranking] == ["MUG", "PLATE"]


def test_a_completion_offers_only_what_succeeded(tmp_path):
    """Mugs at the sink only ever failed.  Calibrated weights give that place a
    small probability in the completion's value query; the completion still
    never offers it, and offers the closed form's designators."""
    experiences = EXPERIENCES + [pick("mug", "Sink", FAILED)] * 2
    memories = {}
    for weights in ("closed-form", "calibrated"):
        folder = tmp_path / weights
        learn([write_episode(folder / "episode", experiences)], folder / "memory", weights=weights)
        memories[weights] = RobotMemory(folder / "memory")
    mug = parse_designator("(an object (type mug))")
    places = memories["calibrated"].other_value(
        list(mug.flatten()), "object.AT::location.ON", TASK, GOAL, None, min_probability=0.0
    )
    assert places.probability("Sink") > 1e-6  # a candidate, by its probability
    offered = {w: {c.designator for c in memory.complete(mug, TASK, GOAL)} for w, memory in memories.items()}
    assert offered["calibrated"] == offered["closed-form"] and offered["calibrated"]
    assert not any(("object.AT::location.ON", "Sink") in d.flatten() for d in offered["calibrated"])


def test_fastexact_agrees_with_enumeration_on_calibrated_weights(calibrated):
    enumeration = RobotMemory(calibrated.path, method="EnumerationAsk")
    mug = {"?OBJ": parse_designator(obj("mug", "CounterTop", "countertop_1"))}
    exact = calibrated.success_probability(TASK, GOAL, mug)
    assert enumeration.success_probability(TASK, GOAL, mug).success == pytest.approx(exact.success, abs=1e-9)


def test_the_cli_learns_calibrated_weights_and_refuses_bad_ones(tmp_path, capsys):
    from robot_memory_cli.main import main

    episode = write_episode(tmp_path / "episode", EXPERIENCES)
    assert main(["learn", str(episode), "--memory", str(tmp_path / "m"), "--weights", "calibrated"]) == 0
    capsys.readouterr()
    assert main(["info", "--memory", str(tmp_path / "m")]) == 0
    assert "calibrated weights (prior variance 1)" in capsys.readouterr().out
    assert main(["learn", "--memory", str(tmp_path / "m"), "--prior-variance", "-1"]) == 2
    assert "prior variance must be positive" in capsys.readouterr().err
    assert Memory.open(tmp_path / "m").prior_variance == 1.0
