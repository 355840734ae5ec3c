"""The success baselines and the designator-only ceiling (sim_eval.baselines)."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_eval import baselines

TYPES, PLACES = ["mug", "pot", "plate"], ["sink", "oven"]
examples = st.lists(st.tuples(st.sampled_from(TYPES), st.sampled_from(PLACES), st.booleans()), min_size=2, max_size=60)


@settings(max_examples=200, deadline=None)
@given(examples, st.dictionaries(st.tuples(st.sampled_from(TYPES), st.sampled_from(PLACES)), st.booleans()))
def test_no_predictor_from_type_and_location_beats_the_in_sample_ceiling(objects, guesses):
    actual = [s for _, _, s in objects]
    predicted = [float(guesses.get((t, loc), True)) for t, loc, _ in objects]
    assert baselines.accuracy(predicted, actual) <= baselines.ceiling_in_sample(objects) + 1e-12
    assert baselines.ceiling_leave_one_out(objects) <= 1.0


@settings(max_examples=100, deadline=None)
@given(examples)
def test_the_frequency_baseline_is_the_laplace_smoothed_cell_share(train):
    cell = train[0][:2]
    n = sum(1 for e in train if e[:2] == cell)
    s = sum(1 for e in train if e[:2] == cell and e[2])
    assert baselines.frequency(train)([cell]) == [pytest.approx((s + 1) / (n + 2))]
    share = sum(e[2] for e in train) / len(train)
    assert baselines.majority(train)([cell, ("cup", "x")]) == [pytest.approx(share)] * 2


def test_leave_one_out_does_not_see_the_answer():
    # the cell's own majority (True) is right 2 of 3 times; so is each object's others' majority
    objects = [("mug", "sink", True), ("mug", "sink", True), ("mug", "sink", False)]
    assert baselines.ceiling_in_sample(objects) == pytest.approx(2 / 3)
    assert baselines.ceiling_leave_one_out(objects) == pytest.approx(
        2 / 3
    )  # the two True see (True, False): tie -> True
    lone = [("mug", "sink", True), ("pot", "oven", False), ("pot", "oven", False)]
    assert baselines.ceiling_leave_one_out(lone) == pytest.approx(2 / 3)  # the lone mug gets the others' majority


def test_the_decision_tree_learns_a_separable_rule_and_scores_are_right():
    train = [(t, loc, loc == "sink") for t in TYPES for loc in PLACES for _ in range(4)]
    tree = baselines.decision_tree(train)
    assert tree([("pot", "sink"), ("mug", "oven")]) == [1.0, 0.0]
    assert baselines.decision_tree([("mug", "sink", True)] * 3)([("pot", "oven")]) == [1.0]  # one class only
    assert baselines.brier([1.0, 0.0, 0.5], [True, True, False]) == pytest.approx((0 + 1 + 0.25) / 3)
    assert baselines.accuracy([0.5, 0.49], [True, False]) == 1.0


@settings(max_examples=200, deadline=None)
@given(examples)
def test_leave_one_out_is_each_object_s_others_in_its_cell(objects):
    right = 0
    for i, (t, loc, s) in enumerate(objects):  # the definition, object by object
        others = [o[2] for j, o in enumerate(objects) if j != i and o[:2] == (t, loc)]
        rest = [o[2] for j, o in enumerate(objects) if j != i]
        share = sum(others) / len(others) if others else sum(rest) / len(rest)
        right += (share >= 0.5) == s
    assert baselines.ceiling_leave_one_out(objects) == pytest.approx(right / len(objects), abs=1e-12)
