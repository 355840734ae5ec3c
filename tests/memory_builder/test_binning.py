"""Numbers as intervals (memory_builder.binning): MDL cuts where outcomes
change, none where they do not, independent of the order of the episodes."""

from __future__ import annotations

import math
import random
from collections import Counter

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from memory_builder.binning import Bins, derive, mdl_cuts, number
from memory_builder.mln_design import HARD_CODED_POSE, TasklessFormula


def test_numbers_are_decimal_texts_only():
    assert [number(t) for t in ("0.635", "-2", "1e-3", " 3.5 ", "+.5")] == [0.635, -2.0, 0.001, 3.5, 0.5]
    for text in ("nan", "inf", "-Infinity", "0x10", "1,5", "(map,1,2,3)", HARD_CODED_POSE, "", "12 cm"):
        assert number(text) is None, text


def test_a_clear_threshold_is_found_and_noise_gets_no_cut():
    rng = random.Random(0)
    values = [round(rng.uniform(0, 2), 3) for _ in range(600)]
    labels = [("GRASP", "success" if rng.random() < (0.9 if v < 0.8 else 0.2) else "failed") for v in values]
    (cut,) = mdl_cuts(values, labels)
    assert 0.7 < cut < 0.9
    noise = [("GRASP", "success" if rng.random() < 0.6 else "failed") for _ in values]
    assert mdl_cuts(values, noise) == ()


def test_weights_count_like_repeated_instances():
    values, labels = [0.1, 0.2, 1.1, 1.2], ["a", "a", "b", "b"]
    assert mdl_cuts(values, labels, [25] * 4) == mdl_cuts(values * 25, labels * 25)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(["0.1", "0.25", "0.4", "0.9", "1.3", "2", "2.75"]), st.sampled_from([" ", "F", "G"])),
        min_size=1,
        max_size=60,
    ),
    st.randoms(use_true_random=False),
)
def test_bins_do_not_depend_on_the_order_of_the_episodes(tasks, shuffle):
    """The same tasks learned in another order (each episode's observations
    added to the running counts in turn) give the same bins."""

    def observations(order):
        found: Counter = Counter()
        for value, outcome in order:
            found[("object.DISTANCE", value, ("GRASP", " ", outcome))] += 1
        return found

    other = list(tasks)
    shuffle.shuffle(other)
    assert derive(observations(tasks)) == derive(observations(other))


def test_a_key_is_numeric_only_if_all_its_values_are_numbers_and_two_differ():
    found = Counter(
        {
            ("object.DISTANCE", "0.5", "s"): 3,
            ("object.DISTANCE", "1.5", "f"): 3,
            ("object.LEVEL", "2", "s"): 4,  # one value: a symbol
            ("object.TYPE", "MUG", "s"): 1,
            ("object.SIZE", "1.0", "s"): 1,
            ("object.SIZE", "big", "f"): 1,  # not all numbers
            ("object.POSE", HARD_CODED_POSE, "s"): 1,
        }
    )
    assert set(derive(found).cuts) == {"object.DISTANCE"}


def test_labels_pairs_and_counts_follow_the_cuts():
    bins = Bins({"object.DISTANCE": (0.8, 1.5)})
    assert [bins.label("object.DISTANCE", v) for v in ("0.1", "0.8", "1.49", "3")] == [
        "< 0.8",
        ">= 0.8 and < 1.5",
        ">= 0.8 and < 1.5",
        ">= 1.5",
    ]
    assert Bins({"object.DISTANCE": ()}).label("object.DISTANCE", "12") == "any number"
    assert bins.label("object.DISTANCE", HARD_CODED_POSE) == HARD_CODED_POSE
    assert bins.label("object.TYPE", "0.1") == "0.1"  # not a numeric key
    near, far = ("object.DISTANCE", "0.5"), ("object.DISTANCE", "0.7")
    mug = ("object.TYPE", "MUG")
    # two values of one interval make one property, and a pair of them none
    assert bins.properties([near, far, mug]) == (("object.DISTANCE", "< 0.8"), mug)
    assert bins.pair(TasklessFormula(near, far)) is None
    counts = bins.counts({TasklessFormula(*sorted((near, mug))): 2, TasklessFormula(*sorted((far, mug))): 3})
    assert counts == {TasklessFormula(*sorted((("object.DISTANCE", "< 0.8"), mug))): 5}
    assert Bins.from_rows(bins.rows()) == bins
    for bad in ([["k", [2.0, 1.0]]], [["k", [math.inf]]], [["k", [1.0]], ["k", [2.0]]]):
        with pytest.raises(ValueError):
            Bins.from_rows(bad)
