"""A question asked again is answered from the answers kept (RobotMemory's ``cached_answers``)."""

from __future__ import annotations

import threading

import pytest

from memory_builder import learn
from queries import RobotMemory, parse_designator
from queries.robot_memory import QueryTimeout
from tests.helpers.query_episodes import experience, write_episode

TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
MUG, PLATE, BOWL = ("(an object (type mug))", "(an object (type plate))", "(an object (type bowl))")


@pytest.fixture(scope="module")
def memory_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cache")
    goals = [experience(["OBJECT-IN-HAND", "?OBJ"], {"?OBJ": d}) for d in (MUG, MUG, PLATE, BOWL)]
    goals.append(experience(["OBJECT-IN-HAND", "?OBJ"], {"?OBJ": MUG}, failure="OBJECT-NOT-FOUND"))
    learn([write_episode(folder / "episode", goals)], folder / "memory")
    return folder / "memory"


def _counting(memory: RobotMemory) -> list:
    """Count the inferences ``memory`` runs."""
    calls: list = []
    original = memory._infer
    memory._infer = lambda *args: calls.append(args) or original(*args)  # type: ignore[method-assign]
    return calls


def _success(memory: RobotMemory, designator: str) -> float:
    return memory.success_probability(TASK, GOAL, {"?OBJ": parse_designator(designator)}).success


def test_a_question_asked_again_is_not_inferred_again_and_gets_the_same_answer(memory_dir):
    memory, fresh = RobotMemory(memory_dir), RobotMemory(memory_dir, cached_answers=0)
    calls = _counting(memory)
    first = _success(memory, MUG)
    assert len(calls) == 1
    assert _success(memory, MUG) == first == _success(fresh, MUG)
    assert len(calls) == 1
    _success(memory, PLATE)  # another question is inferred
    assert len(calls) == 2


def test_an_answer_given_is_a_copy(memory_dir):
    memory = RobotMemory(memory_dir)
    question = memory._completion_question([("object.TYPE", "MUG")], TASK, GOAL, "?OBJ")
    answer = memory.infer(question, "failure")
    answer.results.clear()
    assert memory.infer(question, "failure").results


def test_the_oldest_answers_are_dropped_and_none_are_kept_if_asked(memory_dir):
    memory = RobotMemory(memory_dir, cached_answers=2)
    calls = _counting(memory)
    for designator in (MUG, PLATE, BOWL, MUG):  # the mug's answer was the oldest of three
        _success(memory, designator)
    assert len(calls) == 4 and len(memory._answers) == 2
    uncached = RobotMemory(memory_dir, cached_answers=0)
    calls = _counting(uncached)
    _success(uncached, MUG)
    _success(uncached, MUG)
    assert len(calls) == 2 and not uncached._answers
    with pytest.raises(ValueError, match="cached_answers"):
        RobotMemory(memory_dir, cached_answers=-1)


def test_a_question_asked_again_is_answered_while_another_inference_runs(memory_dir):
    memory = RobotMemory(memory_dir)
    known = _success(memory, MUG)
    with memory.lock:  # an inference under way
        assert _success(memory, MUG) == known
        result: list = []
        asking = threading.Thread(target=lambda: result.append(_try_plate(memory)))
        asking.start()
        asking.join()
    assert isinstance(result[0], QueryTimeout)  # a new question waits for the inference, here past its budget


def _try_plate(memory: RobotMemory) -> object:
    try:
        with memory.budget(0.2):
            return _success(memory, PLATE)
    except QueryTimeout as exc:
        return exc


def test_serve_passes_the_answers_to_keep_and_refuses_a_negative_number(memory_dir, monkeypatch, capsys):
    from queries import service
    from robot_memory_cli.main import main

    asked: list = []
    monkeypatch.setattr(service, "serve", lambda *args, **options: asked.append(options) or 0)
    assert main(["serve", "--memory", str(memory_dir), "--cached-answers", "0"]) == 0
    assert main(["serve", "--memory", str(memory_dir)]) == 0
    assert asked[0]["cached_answers"] == 0 and "cached_answers" not in asked[1]  # the default: RobotMemory's
    assert main(["serve", "--memory", str(memory_dir), "--cached-answers", "-2"]) == 2
    assert "--cached-answers must be 0 or more, not -2" in capsys.readouterr().err
    assert len(asked) == 2
