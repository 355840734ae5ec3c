"""The formula index answers as the whole MLN does (queries.formula_index).

Memories are generated directly as formula counts -- any set of formulas of
the final design, not only what learning writes -- and every question of
:class:`~queries.RobotMemory` is asked twice: on the formulas the index
selects and on the whole MLN.  The answers must agree to 1e-9, experience
included.
"""

from __future__ import annotations

import itertools
import tempfile
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from memory_builder.designator import Designator
from memory_builder.memory import CLOSED_FORM, WEIGHT_MODES, Memory
from memory_builder.mln_design import (
    NO_FAILURE,
    NO_OTHER_PROPERTY,
    NO_PARAMETER,
    NO_PROPERTY,
    TaskFormula,
    TasklessFormula,
)
from memory_builder.training import Example
from queries import QueryError, RobotMemory
from queries.formula_index import TaskIndex
from queries.question import PropertyObject, Question

TASKS = (("ACHIEVE", "OBJECT-IN-HAND ?OBJ"), ("ACHIEVE", "LOC ?OBJ ?LOC"), ("PERCEIVE", "A ?D"))
FAILURES = (NO_FAILURE, NO_FAILURE, "OBJECT-NOT-FOUND", "UNREACHABLE")
KEYS = ("object.TYPE", "object.COLOR", "object.AT::location.ON")
VALUES = ("A", "B")
PROPERTIES = [(k, v) for k in KEYS for v in VALUES]
PAIRS = [TasklessFormula(*pair) for pair in itertools.combinations(sorted(PROPERTIES), 2)]


def _parameters(pattern: str) -> list[str]:
    return [w for w in pattern.split() if w.startswith("?")]


task_formulas = st.builds(
    lambda task, failure, pair, which, parameterless: (
        TaskFormula(task[0], failure, task[1], NO_PARAMETER, TasklessFormula(NO_PROPERTY, NO_OTHER_PROPERTY))
        if parameterless
        else TaskFormula(task[0], failure, task[1], _parameters(task[1])[which % len(_parameters(task[1]))], pair)
    ),
    st.sampled_from(TASKS),
    st.sampled_from(FAILURES),
    st.sampled_from(PAIRS),
    st.integers(0, 1),
    st.integers(0, 5).map(lambda i: i == 0),  # now and then a parameterless execution
)
counts = st.integers(1, 6)
memories = st.tuples(
    st.dictionaries(task_formulas, counts, min_size=1, max_size=20),
    st.dictionaries(st.sampled_from(PAIRS), counts, min_size=1, max_size=8),
)
#: A question's properties: seen values and one the memory never saw.
any_properties = st.lists(
    st.tuples(st.sampled_from(KEYS), st.sampled_from(VALUES + ("UNSEEN",))), max_size=3, unique_by=lambda p: p[0]
)


@st.composite
def questions(draw, task_counts: dict):
    """(task, pattern, parameter, properties, a key to ask about): half of them
    about a learned formula, with one or both of its properties, maybe one more."""
    learned = [f for f in task_counts if f.parameter != NO_PARAMETER]
    if learned and draw(st.booleans()):
        f = draw(st.sampled_from(learned))
        properties = draw(st.lists(st.sampled_from(f.properties), min_size=1, max_size=2, unique_by=lambda p: p[0]))
        properties += [p for p in draw(any_properties)[:1] if p[0] not in {k for k, _ in properties}]
        task, parameter = (f.name, f.goal_pattern), f.parameter
    else:
        task, properties = draw(st.sampled_from(TASKS)), draw(any_properties)
        parameter = draw(st.sampled_from(_parameters(task[1])))
    return task, parameter, properties, draw(st.sampled_from(KEYS))


def _open_both(task_counts: dict, taskless_counts: dict, weights: str = CLOSED_FORM):
    """The memory of these counts in a weight mode (fitted weights: each count a
    task with one feature), opened with its saved index, with an index built from
    memory.json and whole, and its scratch folder."""
    scratch = tempfile.TemporaryDirectory()
    directory = Path(scratch.name) / "memory"
    memory = Memory(directory)
    memory.set_weights(CLOSED_FORM)
    memory.task_counts, memory.taskless_counts = Counter(task_counts), Counter(taskless_counts)
    memory.examples = Counter(
        {Example(f.name, f.goal_pattern, f.failure, ((f.parameter, f.properties),)): n for f, n in task_counts.items()}
    )
    memory.set_weights(weights)
    with Memory.lock(directory):
        memory.save()
    return (
        RobotMemory(directory),
        RobotMemory(directory, saved_index=False),
        RobotMemory(directory, indexed=False),
        scratch,
    )


def _assert_same(indexed, whole) -> None:
    """Two answers (any of RobotMemory's answer types) agree to 1e-9."""
    assert type(indexed) is type(whole)
    if isinstance(indexed, (list, tuple)):
        assert len(indexed) == len(whole)
        for a, b in zip(indexed, whole):
            _assert_same(a, b)
    elif isinstance(indexed, dict):
        assert indexed.keys() == whole.keys()
        for key in indexed:
            _assert_same(indexed[key], whole[key])
    elif isinstance(indexed, float):
        assert indexed == pytest.approx(whole, abs=1e-9)
    else:
        assert indexed == whole


def _answers(memory: RobotMemory, question) -> dict:
    """Every kind of question, with and without a task, as JSON."""
    (task, pattern), parameter, properties, asked_key = question
    designator = Designator.from_flat(tuple(properties)) if properties else Designator("object", ())
    location = Designator("location", (("ON", properties[0][1] if properties else "A"),))
    known = tuple(properties)
    answers = {
        "success": memory.success_probability(task, pattern, {parameter: designator}).to_json(),
        "parameterless": memory.success_probability(task, pattern).to_json(),
        "expect": memory.expected_objects(location, task, pattern, parameter, "object.TYPE").to_json(),
        "expect-taskless": memory.expected_objects(location, property_key="object.COLOR").to_json(),
        "query": dict(memory.query("failure", task, pattern, {parameter: designator}).results),
    }
    for label, extra in (
        ("narrowing", ['!failure(Task,"UNREACHABLE")']),  # only fixes an atom of the question's task
        ("new object", ["designatorProperty(ExtraProperty,Designator0)"]),  # may make more formulas true
    ):
        try:
            answer = memory.query("failure(Task,?f)", task, pattern, {parameter: designator}, extra_evidence=extra)
        except QueryError:  # the evidence leaves the task's failure no value: refused on both paths
            answers[f"query-{label}"] = "refused"
            continue
        answers[f"query-{label}"] = (dict(answer.results), answer.experience)
    for taskless in (False, True):
        args = (None, None, None) if taskless else (task, pattern, parameter)
        answers[f"key-{taskless}"] = memory.other_key(known, *args, 0.0).to_json()
        answers[f"value-{taskless}"] = memory.other_value(known, asked_key, *args, 0.0).to_json()
        completions = itertools.islice(memory.complete(designator, *args), 3)
        answers[f"complete-{taskless}"] = [c.to_json() for c in completions]
    return answers


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(memories, st.sampled_from(WEIGHT_MODES), st.data())
def test_indexed_answers_equal_the_whole_mln(memory_counts, weights, data):
    """The index saved with the generation, the one built from memory.json and the whole MLN answer alike."""
    saved, built, whole, scratch = _open_both(*memory_counts, weights)
    with scratch:
        assert saved._memory is None and built._memory is not None  # the saved index never read memory.json
        for question in data.draw(st.lists(questions(memory_counts[0]), min_size=1, max_size=3)):
            expected = _answers(whole, question)
            _assert_same(_answers(saved, question), expected)
            _assert_same(_answers(built, question), expected)


def test_selection_leaves_out_formulas_of_other_tasks_keys_and_values():
    """The index selects little of a memory: what a question's evidence can make true."""
    mug, red, blue = ("object.TYPE", "MUG"), ("object.COLOR", "RED"), ("object.COLOR", "BLUE")
    hand, loc = ("ACHIEVE", "OBJECT-IN-HAND ?OBJ"), ("ACHIEVE", "LOC ?OBJ ?LOC")
    fits = TaskFormula(*hand[:1], NO_FAILURE, hand[1], "?OBJ", TasklessFormula(red, mug))
    other_value = TaskFormula(*hand[:1], NO_FAILURE, hand[1], "?OBJ", TasklessFormula(blue, mug))
    other_task = TaskFormula(*loc[:1], NO_FAILURE, loc[1], "?OBJ", TasklessFormula(red, mug))
    other_key = TaskFormula(*loc[:1], NO_FAILURE, loc[1], "?LOC", TasklessFormula(red, mug))
    index = TaskIndex([fits, other_value, other_task, other_key])
    question = Question(*hand).with_designator("?OBJ", [red, mug])
    assert index.select(question) == [fits]
    # an open property object may take any value: both formulas of the task can be true
    open_value = Question(*hand).with_designator("?OBJ", [mug]).with_property(0, PropertyObject("P", "object.COLOR"))
    assert sorted(index.select(open_value)) == sorted([fits, other_value])
    # further evidence that only fixes more of the question's atoms keeps the selection ...
    narrowing = question.with_extra(['!failure(Task,"LOST")'])
    assert index.select(narrowing, [(False, "failure", ["Task", '"LOST"'])]) == [fits]
    # ... evidence about an object the question lacks, or one of its atoms, or not parsed: the whole MLN answers
    new_object = question.with_extra(["designatorProperty(P,Designator0)"])
    assert index.select(new_object, [(True, "designatorProperty", ["P", "Designator0"])]) is None
    undoing = question.with_extra(['!propertyValue(Property0_0,"RED")'])
    assert index.select(undoing, [(False, "propertyValue", ["Property0_0", '"RED"'])]) is None
    assert index.select(narrowing) is None
    # no formula fits: one that cannot be true keeps the predicates (pracmln drops those of an empty MLN)
    unknown = Question(*hand).with_designator("?OBJ", [("object.COLOR", "GREEN"), mug])
    assert index.select(unknown) == [other_task]
