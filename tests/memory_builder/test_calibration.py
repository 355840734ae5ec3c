"""Calibrated weights: the fit is a logistic regression, incremental = batch."""

from __future__ import annotations

import json
import math
from collections import Counter

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.linear_model import LogisticRegression

from memory_builder import calibration
from memory_builder.errors import MemoryFormatError
from memory_builder.memory import CALIBRATED, CLOSED_FORM, EpisodeRecord, Memory
from memory_builder.mln_design import GoalFormula, TasklessFormula
from memory_builder.training import Example, counts_of_examples

PROPERTIES = [("object.TYPE", t) for t in ("MUG", "CUP", "PLATE")] + [("object.AT", a) for a in ("table", "sink")]
PAIRS = [TasklessFormula(*sorted((a, b))) for i, a in enumerate(PROPERTIES) for b in PROPERTIES[i + 1 :]]
FEATURES = [("?OBJ", pair) for pair in PAIRS]
GOAL = ("ACHIEVE", "OBJECT-IN-HAND ?OBJ")

#: a hand-made training set: (feature indices, failure, count)
HAND_MADE = [
    ((0, 3), " ", 5),
    ((0, 3), "DROPPED", 1),
    ((0, 4), " ", 2),
    ((0, 4), "UNREACHABLE", 3),
    ((1, 5), " ", 4),
    ((1, 5), "DROPPED", 2),
    ((2, 6), "UNREACHABLE", 2),
    ((2, 6), " ", 1),
    ((7, 8), " ", 3),
    ((7, 9), "DROPPED", 1),
    ((7, 9), "UNREACHABLE", 1),
    ((3, 4), " ", 1),
]


def _examples(rows) -> Counter:
    return Counter({Example(*GOAL, failure, tuple(sorted(FEATURES[i] for i in idx))): n for idx, failure, n in rows})


def _design(examples: Counter):
    features = sorted({f for e in examples for f in e.features})
    x = np.array([[e.features.count(f) for f in features] for e in examples], float)
    return features, x, [e.failure for e in examples], list(examples.values())


def _centred(matrix: np.ndarray) -> np.ndarray:
    return matrix - matrix.mean(axis=0, keepdims=True)


def test_the_fit_reproduces_scikit_learns_multinomial_logistic_regression():
    examples = _examples(HAND_MADE)
    variance = 2.0
    ours = calibration.fit_goal(examples, variance)
    features, x, y, counts = _design(examples)
    # scikit-learn minimises |W|^2 / 2 + C * sum of weighted log losses, the intercept unpenalised
    reference = LogisticRegression(C=variance, tol=1e-12, max_iter=100_000).fit(x, y, sample_weight=counts)
    classes = list(reference.classes_)
    assert classes == sorted(set(y)) and len(classes) == 3
    slopes = np.array([[ours[(F, f)] for f in features] for F in classes])
    intercepts = np.array([ours[(F, None)] for F in classes])
    assert np.abs(slopes - reference.coef_).max() < 1e-6
    assert np.abs(_centred(intercepts[:, None]) - _centred(reference.intercept_[:, None])).max() < 1e-6
    logits = x @ slopes.T + intercepts
    mine = np.exp(logits - logits.max(axis=1, keepdims=True))
    assert np.abs(mine / mine.sum(axis=1, keepdims=True) - reference.predict_proba(x)).max() < 1e-6


def test_two_outcomes_are_a_binary_logistic_regression_with_twice_the_variance():
    examples = _examples([(idx, " " if failure == " " else "FAILED", n) for idx, failure, n in HAND_MADE])
    variance = 0.7
    ours = calibration.fit_goal(examples, variance)
    features, x, y, counts = _design(examples)
    # theta_S = -theta_F = w/2, so |theta|^2 / (2 s2) = |w|^2 / (4 s2): scikit-learn's C = 2 s2
    reference = LogisticRegression(C=2 * variance, tol=1e-12, max_iter=100_000).fit(x, y, sample_weight=counts)
    positive = reference.classes_[1]
    negative = reference.classes_[0]
    w = np.array([ours[(positive, f)] - ours[(negative, f)] for f in features])
    assert np.abs(w - reference.coef_[0]).max() < 1e-6
    assert abs(ours[(positive, None)] - ours[(negative, None)] - reference.intercept_[0]) < 1e-6


def test_one_outcome_leaves_every_parameter_at_zero():
    examples = _examples([((0, 3), " ", 4), ((1, 5), " ", 2)])
    assert set(calibration.fit_goal(examples).values()) == {0.0}


def test_an_unusable_prior_variance_is_refused():
    for bad in (0, -1, math.inf, math.nan, "wide"):
        with pytest.raises(ValueError, match="prior variance"):
            calibration.check_prior_variance(bad)


def _record(i: int) -> EpisodeRecord:
    return EpisodeRecord(f"{i:064x}", f"episode-{i}", 1, 1, 1, 0)


episodes = st.lists(
    st.lists(
        st.tuples(
            st.sampled_from([GOAL, ("ACHIEVE", "LOC ?OBJ ?LOC")]),
            st.lists(st.integers(0, len(FEATURES) - 1), min_size=1, max_size=3),
            st.sampled_from([" ", " ", "DROPPED", "UNREACHABLE"]),
        ),
        min_size=1,
        max_size=6,
    ),
    min_size=2,
    max_size=5,
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(episodes=episodes, variance=st.sampled_from([0.3, 1.0, 5.0]))
def test_learning_episodes_one_at_a_time_gives_the_memory_learned_at_once(tmp_path, episodes, variance):
    batches = [
        Counter(Example(*goal, failure, tuple(sorted(FEATURES[i] for i in idx))) for goal, idx, failure in tasks)
        for tasks in episodes
    ]
    at_once, one_by_one = Memory(tmp_path / "a"), Memory(tmp_path / "b")
    for memory in (at_once, one_by_one):
        memory.set_weights(CALIBRATED, variance)
    for i, batch in enumerate(batches):
        at_once.add_episode(_record(i), counts_of_examples(batch))
        one_by_one.add_episode(_record(i), counts_of_examples(batch))
        one_by_one.fit()  # warm-started from the previous episode's parameters
    at_once.fit()
    assert at_once.parameters.keys() == one_by_one.parameters.keys()
    a, b = at_once.task_mln.formula_weights(), one_by_one.task_mln.formula_weights()
    assert a.keys() == b.keys()
    assert max(abs(a[f] - b[f]) for f in a) < 1e-7  # the tolerance docs/calibrated-weights.md states


def test_the_success_weights_differ_only_by_theta_and_the_intercepts(tmp_path):
    memory = Memory(tmp_path / "m")
    memory.set_weights(CALIBRATED, 1.0)
    memory.add_episode(_record(0), counts_of_examples(_examples(HAND_MADE)))
    weights = memory.task_mln.formula_weights()
    c = memory.constant
    for f, w in weights.items():
        if isinstance(f, GoalFormula):
            assert w == c + memory.parameters[f]
        else:
            seen = sum(n for g, n in memory.task_counts.items() if g._replace(failure=f.failure) == f)
            assert w == pytest.approx(c + math.log(seen) + memory.parameters[f], abs=1e-12)
    failures = {e.failure for e in memory.examples}
    features = {f for e in memory.examples for f in e.features}
    assert len(weights) == len(failures) * (len(features) + 1)  # every outcome with every feature


def test_a_calibrated_memory_is_saved_reopened_and_switched_back(tmp_path):
    closed = Memory(tmp_path / "closed")
    closed.set_weights(CLOSED_FORM)
    closed.add_episode(_record(0), counts_of_examples(_examples(HAND_MADE)))
    closed.save()
    memory = Memory(tmp_path / "m")
    memory.add_episode(_record(0), counts_of_examples(_examples(HAND_MADE)))
    memory.set_weights(CALIBRATED, 3.0)
    memory.save()
    reopened = Memory.open(tmp_path / "m")
    assert (reopened.weight_mode, reopened.prior_variance) == (CALIBRATED, 3.0)
    assert reopened.task_mln.formula_weights() == memory.task_mln.formula_weights()
    assert reopened.stats()["weights"] == CALIBRATED
    assert reopened.set_weights(CLOSED_FORM)
    reopened.save()
    assert reopened.task_mln.mln_path.read_text() == closed.task_mln.mln_path.read_text()


def test_a_memory_learned_before_examples_were_kept_cannot_be_calibrated(tmp_path):
    memory = Memory(tmp_path / "m")
    memory.add_episode(_record(0), counts_of_examples(_examples(HAND_MADE)))
    memory.save()
    data = json.loads(memory.memory_path.read_text())
    del data["task_examples"]
    memory.memory_path.write_text(json.dumps(data))
    old = Memory.open(tmp_path / "m")
    for mode in ("calibrated", "backoff"):
        with pytest.raises(ValueError, match="learned before task examples were kept"):
            old.set_weights(mode)
    assert old.set_weights(CLOSED_FORM)  # the closed form needs only the counts


def test_a_calibration_row_of_an_unlearned_pair_is_a_damaged_memory(tmp_path):
    memory = Memory(tmp_path / "m")
    memory.add_episode(_record(0), counts_of_examples(_examples(HAND_MADE)))
    memory.set_weights(CALIBRATED)
    memory.save()
    data = json.loads(memory.memory_path.read_text())
    data["calibration"][0][5] = "NEVER-SEEN"
    memory.memory_path.write_text(json.dumps(data))
    with pytest.raises(MemoryFormatError, match=r"\$\.calibration\[0\]"):
        Memory.open(tmp_path / "m")
