"""A question is a value rendered as evidence (queries.question): its literals are
what pracmln reads from its atoms, for any text in task names, keys and values."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from memory_builder.mln_design import PREDICATES, TASKLESS_PREDICATES
from queries.question import OTHER_PROPERTY, PropertyObject, Question

texts = st.text(max_size=10) | st.sampled_from(['"', "\\", ")", "(", ",", "::", "?OBJ", " ", "ünï", "a\nb"])
properties = st.lists(st.tuples(texts, texts), max_size=3)


@st.composite
def questions(draw):
    taskless = draw(st.booleans())
    question = (
        Question() if taskless else Question(draw(texts), draw(texts), success=draw(st.sampled_from([None, True])))
    )
    for _ in range(draw(st.integers(0, 2))):
        question = question.with_designator(None if taskless else draw(texts), draw(properties))
    for i in range(len(question.designators)):
        what = draw(st.sampled_from(["none", "open", "open key", "unnamed"]))
        if what == "open":
            question = question.with_open_property(i)
        elif what == "open key":
            question = question.with_open_property(i, draw(texts))
        elif what == "unnamed":
            question = question.with_unnamed_property(i)
    return question


def _template(taskless: bool):
    import pracmln_fastexact  # noqa: F401

    from pracmln import MLN

    mln = MLN(logic="FirstOrderLogic", grammar="PRACGrammar")
    for declaration in TASKLESS_PREDICATES if taskless else PREDICATES:
        mln << declaration
    return mln


TEMPLATES = {taskless: _template(taskless) for taskless in (False, True)}


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(questions())
def test_the_literals_are_what_pracmln_reads_from_the_atoms(question):
    logic = TEMPLATES[question.taskless].logic
    parsed = [tuple(logic.parse_literal(atom)) for atom in question.atoms()]
    assert [(t, p, list(a)) for t, p, a in parsed] == question.literals()


def test_atoms_in_the_final_design_order():
    question = Question("GRASP", "A ?OBJ", success=True).with_designator("?OBJ", [("object.TYPE", "MUG")])
    question = question.with_open_property(0, "object.COLOR").with_unnamed_property(0)
    assert question.atoms() == [
        'name(Task,"GRASP")',
        'failure(Task," ")',
        'goalPattern(Task,"A ?OBJ")',
        "goalParameter(Designator0,Task)",
        'goalParameterKey(Designator0,"?OBJ")',
        "designatorProperty(Property0_0,Designator0)",
        'propertyKey(Property0_0,"object.TYPE")',
        'propertyValue(Property0_0,"MUG")',
        f"designatorProperty({OTHER_PROPERTY},Designator0)",
        f'propertyKey({OTHER_PROPERTY},"object.COLOR")',
        "designatorProperty(UnnamedProperty0,Designator0)",
        '!propertyKey(UnnamedProperty0,"object.TYPE")',
    ]


def test_a_property_object_matches_what_its_evidence_allows():
    obj = PropertyObject("P", key="object.TYPE", excluded=("object.COLOR",))
    assert obj.matches(("object.TYPE", "MUG")) and not obj.matches(("object.SIZE", "BIG"))
    assert PropertyObject("Q", excluded=("object.COLOR",)).matches(("object.SIZE", "BIG"))
    assert not PropertyObject("Q", excluded=("object.COLOR",)).matches(("object.COLOR", "RED"))
    assert not obj.named and PropertyObject("R", "k", "v").named


def test_a_task_designator_needs_its_key_and_a_task_its_goal_pattern():
    with pytest.raises(TypeError):
        Question("GRASP", "A ?OBJ").with_designator(None, [("object.TYPE", "MUG")])
    with pytest.raises(ValueError, match="goal pattern"):
        Question("GRASP").atoms()
    assert Question().with_designator(None, [("object.TYPE", "MUG")]).taskless
